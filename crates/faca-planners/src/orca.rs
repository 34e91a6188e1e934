//! ORCA (van den Berg et al. 2011), in f64: placeholder, being written.

use serde::{Deserialize, Serialize};

use faca_core::planner::{AgentView, Command, Planner};

/// ORCA's parameters (`[planner.orca]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct OrcaParams {}

/// The ORCA planner.
#[derive(Debug, Clone, Default)]
pub struct Orca {
    /// Parameters.
    pub params: OrcaParams,
}

impl Planner for Orca {
    type Memory = ();

    fn name(&self) -> &str {
        "orca"
    }

    fn plan(&self, view: &AgentView<'_>, _: &mut ()) -> Command {
        (view.agent.goal - view.agent.pos)
            .clamp_length_max(view.agent.max_speed)
            .into()
    }
}
