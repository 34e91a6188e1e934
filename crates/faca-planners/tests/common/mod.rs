//! Scenario building shared by the planner tests.
// Each test file uses its own subset of these.
#![allow(dead_code)]

use faca_core::geometry::Vec2;
use faca_core::presets::Preset;
use faca_core::scenario::{AgentSpec, Origin, Scenario};

/// A point robot at 2 m/s with priority 3 from `start` to `goal`.
pub fn agent(id: u32, start: [f64; 2], goal: [f64; 2]) -> AgentSpec {
    AgentSpec {
        id,
        role: "robot".into(),
        mission: "test".into(),
        start: Vec2::from(start),
        goal: Vec2::from(goal),
        max_speed: 2.0,
        radius: 0.0,
        priority: Some(3.0),
    }
}

/// An open world (no obstacle, no wall, no priority change, 120 s) with
/// the given robots.
pub fn scenario(name: &str, agents: Vec<AgentSpec>) -> Scenario {
    let mut s = Preset::Free.build(1);
    s.name = name.into();
    s.agents = agents;
    s.priorities.redraw_at = None;
    s.sim.time_limit = 120.0;
    s.origin = Origin::Code;
    s
}
