//! Shared test helpers: runs a real simulation and records its trajectory.

#![allow(dead_code)]

use std::path::PathBuf;

use faca_core::planner::Planner;
use faca_core::presets::Preset;
use faca_core::result::RunResult;
use faca_core::sim::Simulation;
use faca_planners::{PlannerKind, SimVisitor};
use faca_viz::Trajectory;

/// Records every `every`-th step while running to the end.
struct Record {
    every: usize,
}

impl SimVisitor for Record {
    type Output = (RunResult, Trajectory);
    fn visit<P: Planner>(self, mut sim: Simulation<P>) -> Self::Output {
        let mut rec = Trajectory::recorder(self.every);
        rec.push(sim.time(), sim.agents());
        while !sim.is_done() {
            sim.step();
            rec.push(sim.time(), sim.agents());
        }
        (sim.finish(), rec.finish())
    }
}

/// The default run (`gap`, 8 agents, rule negotiation, seed 0) with `kind`.
pub fn run(kind: PlannerKind, every: usize) -> (RunResult, Trajectory) {
    faca_planners::with_simulation(
        kind,
        Preset::Gap.build(8),
        Box::new(faca_negotiation::RuleNegotiator),
        0,
        Record { every },
    )
    .expect("the default scenario sets up")
}

/// A folder for test artifacts, kept after the run.
pub fn out_dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("faca-viz");
    std::fs::create_dir_all(&d).unwrap();
    d
}
