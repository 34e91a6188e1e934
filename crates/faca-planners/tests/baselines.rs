//! Every planner behind the same interface: the encounters each must
//! resolve, and the failure modes that must be detected and reported.

use faca_core::presets::Preset;
use faca_core::result::RunResult;
use faca_core::scenario::Scenario;
use faca_negotiation::NoNegotiation;
use faca_planners::{PlannerKind, RunToEnd, with_simulation};

mod common;
use common::{agent, scenario};

fn run(kind: PlannerKind, s: Scenario) -> RunResult {
    with_simulation(kind, s, Box::new(NoNegotiation), 0, RunToEnd).expect("valid")
}

fn head_on() -> Scenario {
    scenario(
        "head-on",
        vec![
            agent(0, [-20.0, 0.0], [20.0, 0.0]),
            agent(1, [20.0, 0.0], [-20.0, 0.0]),
        ],
    )
}

fn crossing() -> Scenario {
    scenario(
        "crossing",
        vec![
            agent(0, [-20.0, 0.0], [20.0, 0.0]),
            agent(1, [20.0, 0.0], [-20.0, 0.0]),
            agent(2, [0.0, -20.0], [0.0, 20.0]),
            agent(3, [0.0, 20.0], [0.0, -20.0]),
        ],
    )
}

/// The same encounters, nudged off perfect symmetry by 0.3 m.
fn nudged(mut s: Scenario) -> Scenario {
    s.name = format!("{} (nudged)", s.name);
    s.agents[0].start.y += 0.3;
    s.agents[0].goal.y += 0.3;
    s
}

#[test]
fn every_planner_resolves_a_head_on_pair_and_a_four_way_crossing() {
    for kind in PlannerKind::ALL {
        for s in [head_on(), crossing(), nudged(head_on()), nudged(crossing())] {
            let name = s.name.clone();
            let symmetric = !name.contains("nudged");
            let m = run(kind, s).metrics;
            if kind == PlannerKind::Apf && symmetric {
                // Classical APF's known failure: in a perfectly symmetric
                // encounter repulsion exactly cancels attraction and the
                // robots stop nose to nose. Detected as a time-out, with
                // no collision.
                assert!(
                    !m.success && m.arrived == 0 && m.collisions == 0,
                    "{kind} on {name}: {m:?}"
                );
                continue;
            }
            assert!(
                m.success && m.collisions == 0 && m.planner_fallbacks == 0,
                "{kind} on {name}: {m:?}"
            );
        }
    }
}

#[test]
fn classical_apf_jams_at_the_gap_and_the_run_says_so() {
    // The textbook local minimum: robots repel each other at the gap's
    // mouth and none gets through. It must show as a failure (time out),
    // not as a collision or a silent success.
    let r = run(PlannerKind::Apf, Preset::Gap.build(8));
    let m = &r.metrics;
    assert!(!m.success);
    assert!(m.arrived < 8, "{m:?}");
    assert_eq!(m.collisions, 0);
    assert_eq!(m.wall_crossings, 0);
    assert_eq!(m.ttg_mean, None);
    assert!(
        (r.sim_time - r.scenario.sim.time_limit).abs() < 1e-9,
        "ran to the time limit"
    );
}

#[test]
fn mpc_solver_failures_are_counted_never_hidden() {
    let mut s = head_on();
    s.planner.insert(
        "mpc".into(),
        toml::from_str("max_iterations = 1").expect("table"),
    );
    s.sim.time_limit = 2.0;
    let r = run(PlannerKind::Mpc, s);
    // Every planned agent-step fell back (one iteration never converges).
    assert_eq!(r.metrics.planner_fallbacks as u64, r.agent_steps);
    assert!(r.agent_steps > 0);
}
