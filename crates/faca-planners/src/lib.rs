//! # faca-planners
//!
//! Local planners behind [`faca_core::planner::Planner`]: FACA (the paper's
//! roundabout potential field) and the baselines it is compared with.
//! [`PlannerKind`] and [`with_simulation`] build any of them by name from a
//! scenario's `[planner.<name>]` table.

use std::fmt;
use std::str::FromStr;

use faca_core::negotiation::Negotiator;
use faca_core::planner::Planner;
use faca_core::scenario::{Scenario, ScenarioError};
use faca_core::sim::Simulation;

pub mod apf;
pub mod faca;
pub mod mpc;
pub mod orca;
pub mod ripna;

pub use apf::{Apf, ApfParams};
pub use faca::{Faca, FacaParams};
pub use mpc::{Mpc, MpcParams};
pub use orca::{Orca, OrcaParams};
pub use ripna::{Ripna, RipnaParams};

/// The planners faca ships.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PlannerKind {
    /// FACA, the paper's roundabout potential field.
    Faca,
    /// Classical APF (Khatib 1985).
    Apf,
    /// Model predictive control with a convex solver (Clarabel).
    Mpc,
    /// Reactive inverse proportional navigation (George & Ghose 2009).
    Ripna,
    /// Optimal reciprocal collision avoidance (van den Berg et al. 2011).
    Orca,
}

impl PlannerKind {
    /// Every planner, in the order tables list them.
    pub const ALL: [PlannerKind; 5] = [
        PlannerKind::Faca,
        PlannerKind::Apf,
        PlannerKind::Mpc,
        PlannerKind::Ripna,
        PlannerKind::Orca,
    ];

    /// The planner's name, as on the command line and in `[planner.<name>]`.
    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::Faca => "faca",
            PlannerKind::Apf => "apf",
            PlannerKind::Mpc => "mpc",
            PlannerKind::Ripna => "ripna",
            PlannerKind::Orca => "orca",
        }
    }
}

impl fmt::Display for PlannerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for PlannerKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        PlannerKind::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = PlannerKind::ALL.iter().map(|p| p.name()).collect();
                format!(
                    "unknown planner `{s}` (expected one of {})",
                    names.join(", ")
                )
            })
    }
}

/// A planner parameter that parses but cannot be used.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamError {
    /// The field, e.g. `phi_a`.
    pub field: &'static str,
    /// Why, including the value.
    pub message: String,
}

impl ParamError {
    /// `field = value` is out of range because `why`.
    pub fn new(field: &'static str, value: f64, why: &str) -> Self {
        Self {
            field,
            message: format!("{value} {why}"),
        }
    }
}

/// Checks `(field, value, in_range)` triples: the first value that is not
/// finite or not in range is an error naming its field.
pub fn check_ranges(checks: &[(&'static str, f64, bool)]) -> Result<(), ParamError> {
    match checks.iter().find(|(_, v, ok)| !v.is_finite() || !ok) {
        Some(&(name, v, _)) => Err(ParamError::new(name, v, "is out of range")),
        None => Ok(()),
    }
}

/// Why a run could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The scenario, or its `[planner.<name>]` table, is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
}

/// Reads `[planner.<name>]` into `T` and builds the planner with `make`,
/// turning an out-of-range parameter into an error located in the file.
fn configure<T, P>(
    scenario: &Scenario,
    name: &str,
    make: impl FnOnce(T) -> Result<P, ParamError>,
) -> Result<P, ScenarioError>
where
    T: serde::de::DeserializeOwned + Default,
{
    let params: T = scenario.planner_params(name)?;
    make(params).map_err(|e| scenario.planner_error(name, e.field, e.message))
}

/// Something to do with a ready simulation, whatever its planner type
/// (stream a trace, just run it, ...).
pub trait SimVisitor {
    /// What the visit returns.
    type Output;
    /// Receives the simulation.
    fn visit<P: Planner>(self, sim: Simulation<P>) -> Self::Output;
}

/// Runs `visitor` on a simulation of `scenario` with the planner `kind`,
/// configured from the scenario's `[planner.<name>]` table.
pub fn with_simulation<V: SimVisitor>(
    kind: PlannerKind,
    scenario: Scenario,
    negotiator: Box<dyn Negotiator>,
    seed: u64,
    visitor: V,
) -> Result<V::Output, SetupError> {
    match kind {
        PlannerKind::Faca => {
            let planner = configure(&scenario, kind.name(), Faca::new)?;
            Ok(visitor.visit(Simulation::new(scenario, planner, negotiator, seed)?))
        }
        PlannerKind::Apf => {
            let planner = configure(&scenario, kind.name(), Apf::new)?;
            Ok(visitor.visit(Simulation::new(scenario, planner, negotiator, seed)?))
        }
        PlannerKind::Mpc => {
            let planner = configure(&scenario, kind.name(), Mpc::new)?;
            Ok(visitor.visit(Simulation::new(scenario, planner, negotiator, seed)?))
        }
        PlannerKind::Ripna => {
            let planner = configure(&scenario, kind.name(), Ripna::new)?;
            Ok(visitor.visit(Simulation::new(scenario, planner, negotiator, seed)?))
        }
        PlannerKind::Orca => {
            let planner = configure(&scenario, kind.name(), Orca::new)?;
            Ok(visitor.visit(Simulation::new(scenario, planner, negotiator, seed)?))
        }
    }
}

/// A visitor that runs the simulation to its end.
#[derive(Debug, Clone, Copy, Default)]
pub struct RunToEnd;

impl SimVisitor for RunToEnd {
    type Output = faca_core::result::RunResult;
    fn visit<P: Planner>(self, sim: Simulation<P>) -> Self::Output {
        sim.run()
    }
}
