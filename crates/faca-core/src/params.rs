//! Simulation-wide parameters, each with its unit and a serde default, all
//! overridable from a scenario file (`[sim]`, `[conflict]`, `[negotiation]`).

use serde::{Deserialize, Serialize};

/// Slack for comparing simulated times built from multiples of `dt` (s).
pub const TIME_EPS: f64 = 1e-9;

/// Time stepping, arrival and safety accounting (`[sim]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimParams {
    /// Fixed time step `dt` (s).
    pub dt: f64,
    /// The run stops at this simulated time even if agents are still moving (s).
    pub time_limit: f64,
    /// An agent has arrived when `|s - g| <= goal_tolerance` (m).
    pub goal_tolerance: f64,
    /// Point agents (`r = 0`) collide when closer than this (m). For agents
    /// with a radius the threshold is `max(r_i + r_j, collision_distance)`.
    pub collision_distance: f64,
    /// Agents perceive positions and velocities of others within this
    /// centre-to-centre distance (m).
    pub sensing_range: f64,
    /// When true, arrived agents leave the world; otherwise they stay at
    /// their goal as obstacles for the others.
    pub arrived_agents_leave: bool,
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            dt: 0.05,
            time_limit: 300.0,
            goal_tolerance: 0.25,
            collision_distance: 0.1,
            sensing_range: 10.0,
            arrived_agents_leave: false,
        }
    }
}

/// Conflict detection, method.md section 3 (`[conflict]`). A conflict
/// switches on FACA's pairwise repulsion and triggers negotiation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConflictParams {
    /// `d_safe`: a predicted closest approach below this is a conflict (m).
    pub distance: f64,
    /// Horizon that clamps the time of closest approach `t*` (s).
    pub horizon: f64,
}

impl Default for ConflictParams {
    fn default() -> Self {
        Self {
            distance: 2.0,
            horizon: 4.0,
        }
    }
}

/// The negotiation protocol, method.md section 7 (`[negotiation]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NegotiationParams {
    /// Simulated time one message takes to be written and delivered (s).
    /// Agents keep moving meanwhile.
    pub message_latency: f64,
    /// A dialogue that has not reached consensus after this many messages
    /// ends without agreement.
    pub max_turns: u32,
    /// After a dialogue without agreement, the pair waits this long before
    /// trying again (unless a priority changes first) (s).
    pub retry_after: f64,
}

impl Default for NegotiationParams {
    fn default() -> Self {
        Self {
            message_latency: 0.25,
            max_turns: 6,
            retry_after: 5.0,
        }
    }
}
