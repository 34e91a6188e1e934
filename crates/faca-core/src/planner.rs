//! The planner interface: one agent's next velocity from a read-only view.

use crate::geometry::Vec2;
use crate::params::ConflictParams;
use crate::world::StaticWorld;

/// An agent's own state, as its planner sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentState {
    /// The agent's id.
    pub id: u32,
    /// Position `s` (m).
    pub pos: Vec2,
    /// Velocity `v` (m/s).
    pub vel: Vec2,
    /// Goal `g` (m).
    pub goal: Vec2,
    /// Radius `r` (m).
    pub radius: f64,
    /// Maximum speed `v_max` (m/s).
    pub max_speed: f64,
    /// Own current true priority `rho`.
    pub priority: f64,
}

/// A sensed neighbour (within the sensing range).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbour {
    /// Index of the neighbour in the simulation (stable for the run).
    pub index: usize,
    /// The neighbour's id.
    pub id: u32,
    /// Position (m).
    pub pos: Vec2,
    /// Velocity (m/s).
    pub vel: Vec2,
    /// Radius (m).
    pub radius: f64,
    /// True when the neighbour has arrived and stands still.
    pub arrived: bool,
    /// True when the pair is in conflict this step (method.md section 3).
    pub conflict: bool,
    /// Believed priority ratio `rho_hat_j / rho_hat_i` from the pair's last
    /// agreement; 1 ("equal") when the pair has never agreed.
    pub priority_ratio: f64,
}

/// Everything a planner may read to plan one agent's step.
#[derive(Debug, Clone, Copy)]
pub struct AgentView<'a> {
    /// Index of the agent in the simulation.
    pub index: usize,
    /// The agent itself.
    pub agent: &'a AgentState,
    /// Its neighbours within sensing range, in a deterministic order.
    pub neighbours: &'a [Neighbour],
    /// Obstacles and walls.
    pub world: &'a StaticWorld,
    /// Conflict detection parameters of the run.
    pub conflict: &'a ConflictParams,
    /// Simulated time (s).
    pub time: f64,
    /// Time step (s).
    pub dt: f64,
}

/// What a planner returns for one agent and one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// The velocity to move at during the next step (m/s). The simulator
    /// clamps it to `max_speed`; it must be finite.
    pub velocity: Vec2,
    /// True when the planner could not plan normally (e.g. a solver failed)
    /// and `velocity` is its safe fallback. Counted in the run's metrics.
    pub fallback: bool,
}

impl From<Vec2> for Command {
    fn from(velocity: Vec2) -> Self {
        Self {
            velocity,
            fallback: false,
        }
    }
}

/// A local planner: computes one agent's velocity for the next step.
///
/// Planners are pure functions of the view plus an optional per-agent
/// `Memory` (e.g. a warm start). The simulator calls them for all agents in
/// parallel from one snapshot, so the result does not depend on the order
/// or the thread count.
pub trait Planner: Sync {
    /// Per-agent state kept between steps (use `()` for none).
    type Memory: Default + Clone + Send;

    /// Short name, e.g. `faca`.
    fn name(&self) -> &str;

    /// The planner's parameters, for the run's record.
    fn params(&self) -> serde_json::Value {
        serde_json::Value::Null
    }

    /// Called once before the run with the static world, for planners that
    /// precompute from it (e.g. obstacle polygons).
    fn prepare(&mut self, world: &StaticWorld) {
        let _ = world;
    }

    /// The command for the agent's next step.
    fn plan(&self, view: &AgentView<'_>, memory: &mut Self::Memory) -> Command;
}

/// Predicted closest approach of two agents at relative position
/// `p = s_i - s_j` and relative velocity `w = v_i - v_j`: returns
/// `(t*, Sigma)` with `t* = clamp(-(p.w)/(w.w), 0, horizon)` (0 when
/// `w = 0`) and `Sigma = |p + w t*|` (method.md section 3).
#[inline]
pub fn closest_approach(p: Vec2, w: Vec2, horizon: f64) -> (f64, f64) {
    let ww = w.length_squared();
    let t = if ww > 0.0 {
        (-p.dot(w) / ww).clamp(0.0, horizon)
    } else {
        0.0
    };
    (t, (p + w * t).length())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_approach_head_on_and_parallel() {
        let (t, s) = closest_approach(Vec2::new(-10.0, 1.0), Vec2::new(4.0, 0.0), 10.0);
        assert!((t - 2.5).abs() < 1e-12 && (s - 1.0).abs() < 1e-12);
        // Clamped by the horizon.
        let (t, s) = closest_approach(Vec2::new(-10.0, 1.0), Vec2::new(4.0, 0.0), 1.0);
        assert_eq!(t, 1.0);
        assert!((s - (36.0f64 + 1.0).sqrt()).abs() < 1e-12);
        // Same velocity: the distance now.
        assert_eq!(
            closest_approach(Vec2::new(3.0, 4.0), Vec2::ZERO, 5.0),
            (0.0, 5.0)
        );
        // Moving apart: t* = 0.
        assert_eq!(
            closest_approach(Vec2::new(3.0, 0.0), Vec2::new(1.0, 0.0), 5.0).0,
            0.0
        );
    }
}
