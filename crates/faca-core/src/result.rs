//! What a run produces: per-agent results, metrics, priority changes and
//! dialogue transcripts. Serialised as `faca run --json`.

use serde::{Deserialize, Serialize};

use crate::geometry::Vec2;
use crate::metrics::Metrics;
use crate::negotiation::Dialogue;
use crate::scenario::Scenario;

/// One agent's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentResult {
    /// Its id.
    pub id: u32,
    /// Its role.
    pub role: String,
    /// Its mission.
    pub mission: String,
    /// Start position (m).
    pub start: Vec2,
    /// Goal (m).
    pub goal: Vec2,
    /// Final position (m).
    pub end: Vec2,
    /// True priority at the start.
    pub initial_priority: f64,
    /// True priority at the end.
    pub final_priority: f64,
    /// Whether it reached its goal.
    pub arrived: bool,
    /// Its time to goal (s), if it arrived.
    pub arrival_time: Option<f64>,
    /// Distance travelled (m).
    pub path_length: f64,
    /// Its minimum distance to any other agent over the run (m).
    pub min_distance: Option<f64>,
    /// Wall lines crossed through a gap.
    pub gap_passages: u32,
    /// Wall lines crossed through solid wall.
    pub wall_crossings: u32,
}

/// A change of one agent's true priority.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PriorityEvent {
    /// When it took effect (s).
    pub t: f64,
    /// Whose priority changed.
    pub agent: u32,
    /// Old value.
    pub from: f64,
    /// New value.
    pub to: f64,
    /// `redraw` or `explicit`.
    pub cause: String,
}

/// A safety violation, for the record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SafetyEvent {
    /// When (s).
    pub t: f64,
    /// What: `collision`, `obstacle` or `wall`.
    pub kind: String,
    /// Agents involved (ids).
    pub agents: Vec<u32>,
    /// Where (m).
    pub at: Vec2,
}

/// Everything about one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// The scenario, with every default filled in.
    pub scenario: Scenario,
    /// Planner name.
    pub planner: String,
    /// The planner's parameters.
    pub planner_params: serde_json::Value,
    /// Negotiator name.
    pub negotiator: String,
    /// The seed.
    pub seed: u64,
    /// Steps simulated.
    pub steps: u64,
    /// Agent-steps planned (agents that had not yet arrived, summed over
    /// steps).
    pub agent_steps: u64,
    /// Simulated time at the end (s).
    pub sim_time: f64,
    /// The metrics.
    pub metrics: Metrics,
    /// Per-agent results, in scenario order.
    pub agents: Vec<AgentResult>,
    /// Priority changes, in time order.
    pub priority_changes: Vec<PriorityEvent>,
    /// Safety violations (first occurrence of each collision pair,
    /// obstacle entry and wall crossing).
    pub safety_events: Vec<SafetyEvent>,
    /// Every dialogue, message by message.
    pub dialogues: Vec<Dialogue>,
}
