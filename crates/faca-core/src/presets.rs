//! Built-in scenarios: the paper's arc layouts (`free`, `obstacle`, `gap`,
//! method.md section 9) and the classic antipodal `circle` swap.

use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

use crate::geometry::Vec2;
use crate::scenario::{AgentSpec, Origin, PrioritySchedule, Scenario};
use crate::world::{Gap, Obstacle, Wall};

/// Radius of the paper's arena circle (m).
pub const ARENA_RADIUS: f64 = 50.0;
/// Default width `z` of the gap in `gap` (m); see method.md section 9.
pub const GAP_WIDTH: f64 = 0.5;
/// Radius of the obstacle in `obstacle` (m).
pub const OBSTACLE_RADIUS: f64 = 5.0;

/// Roles cycled through by the presets, with a mission for each.
pub const ROLES: [(&str, &str); 5] = [
    (
        "medical",
        "transporting a critical patient to City General Hospital",
    ),
    (
        "delivery",
        "delivering food and water to the relief shelter",
    ),
    (
        "surveillance",
        "monitoring the perimeter of the evacuation zone",
    ),
    ("logistics", "moving spare batteries to the charging depot"),
    ("rescue", "carrying a rescue kit to a collapsed building"),
];

/// A built-in scenario family.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Preset {
    /// The arc, no obstacle.
    Free,
    /// The arc with one circular obstacle at the centre.
    Obstacle,
    /// The arc with a wall along `x = 0` and one small gap at `y = 0`.
    Gap,
    /// Agents evenly round a whole circle, each bound for the antipode.
    Circle,
}

impl Preset {
    /// All presets.
    pub const ALL: [Preset; 4] = [Preset::Free, Preset::Obstacle, Preset::Gap, Preset::Circle];

    /// The preset's name.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Free => "free",
            Preset::Obstacle => "obstacle",
            Preset::Gap => "gap",
            Preset::Circle => "circle",
        }
    }

    /// Most agents the preset can hold. The arc spaces agents pi/16 apart
    /// round the bearing pi; beyond 16 the outermost start at or past
    /// `x = 0`, on the gap preset's wall or on the goals' side.
    pub fn max_agents(self) -> usize {
        match self {
            Preset::Circle => 1_000_000,
            _ => 16,
        }
    }

    /// Builds the scenario with `n` agents, refusing counts it cannot hold.
    /// Priorities are left to be drawn from the run's seed, so one preset
    /// file serves every seed.
    pub fn try_build(self, n: usize) -> Result<Scenario, String> {
        if n == 0 {
            return Err(format!("preset `{self}` needs at least 1 agent, got 0"));
        }
        if n > self.max_agents() {
            return Err(format!(
                "preset `{self}` holds at most {} agents (its arc spaces them pi/16 apart, all on the side x < 0), got {n}",
                self.max_agents()
            ));
        }
        Ok(self.build(n))
    }

    /// Builds the scenario with `n` agents (see [`Preset::try_build`] for
    /// user-supplied counts).
    pub fn build(self, n: usize) -> Scenario {
        let (agents, radius) = match self {
            Preset::Circle => {
                // Spacing grows with n so that large swaps start uncrowded:
                // 0.8 m of radius per agent, as in RVO2's Circle example.
                let r = ARENA_RADIUS.max(0.8 * n as f64);
                let agents = (0..n)
                    .map(|k| 2.0 * PI * k as f64 / n.max(1) as f64)
                    .collect::<Vec<_>>();
                (agents, r)
            }
            _ => {
                let bearings = (0..n)
                    .map(|k| PI + (k as f64 - (n as f64 - 1.0) / 2.0) * PI / 16.0)
                    .collect();
                (bearings, ARENA_RADIUS)
            }
        };
        let agents: Vec<AgentSpec> = agents
            .iter()
            .enumerate()
            .map(|(k, &b)| {
                let start = Vec2::new(b.cos(), b.sin()) * radius;
                let (role, mission) = ROLES[k % ROLES.len()];
                AgentSpec {
                    id: k as u32,
                    role: role.into(),
                    mission: mission.into(),
                    start: snap(start),
                    goal: snap(-start),
                    max_speed: 2.0,
                    radius: 0.0,
                    priority: None,
                }
            })
            .collect();
        let mut s = Scenario {
            name: self.name().into(),
            description: self.description().into(),
            sim: Default::default(),
            conflict: Default::default(),
            negotiation: Default::default(),
            priorities: PrioritySchedule::default(),
            obstacles: Vec::new(),
            walls: Vec::new(),
            planner: Default::default(),
            agents,
            origin: Origin::Preset(self.name().into()),
        };
        // method.md section 8: the redraw comes at half of the free-space
        // straight-line travel time (the mean over agents).
        let travel = s
            .agents
            .iter()
            .map(|a| (a.goal - a.start).length() / a.max_speed)
            .sum::<f64>()
            / s.agents.len().max(1) as f64;
        s.priorities.redraw_at = Some(round_to(travel / 2.0, 3));
        s.sim.time_limit = (6.0 * travel).max(300.0).ceil();
        match self {
            Preset::Obstacle => s.obstacles.push(Obstacle {
                center: Vec2::ZERO,
                radius: OBSTACLE_RADIUS,
            }),
            Preset::Gap => s.walls.push(Wall {
                from: Vec2::new(0.0, -(ARENA_RADIUS + 10.0)),
                to: Vec2::new(0.0, ARENA_RADIUS + 10.0),
                gaps: vec![Gap {
                    center: Vec2::ZERO,
                    width: GAP_WIDTH,
                }],
            }),
            Preset::Free | Preset::Circle => {}
        }
        s
    }

    fn description(self) -> &'static str {
        match self {
            Preset::Free => {
                "The paper's arc: agents on a pi/16 arc of a 50 m circle, bound for the antipodes; no obstacle."
            }
            Preset::Obstacle => {
                "The paper's arc with one circular obstacle (radius 5 m) at the centre."
            }
            Preset::Gap => {
                "The paper's arc with a wall along x = 0 and one gap of width 0.5 m at y = 0."
            }
            Preset::Circle => "The classic antipodal swap: agents evenly round a whole circle.",
        }
    }
}

/// Rounds away float noise (e.g. `cos(pi/2)`) so preset files read cleanly:
/// positions to the micrometre.
fn snap(p: Vec2) -> Vec2 {
    Vec2::new(round_to(p.x, 6), round_to(p.y, 6))
}

/// `x` rounded to `digits` decimals, as the nearest double to that decimal.
fn round_to(x: f64, digits: usize) -> f64 {
    let r: f64 = format!("{x:.digits$}").parse().unwrap_or(x);
    if r == 0.0 { 0.0 } else { r }
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Preset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Preset::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| format!("unknown preset `{s}` (expected free, obstacle, gap or circle)"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arc_matches_method_md() {
        let s = Preset::Free.build(4);
        assert_eq!(s.agents.len(), 4);
        // Bearings pi + (k - 1.5) pi/16: symmetric about the -x axis.
        let a0 = s.agents[0].start;
        let a3 = s.agents[3].start;
        assert!((a0.x - a3.x).abs() < 1e-9 && (a0.y + a3.y).abs() < 1e-9);
        assert!((a0.length() - ARENA_RADIUS).abs() < 1e-6);
        assert_eq!(s.agents[1].goal, -s.agents[1].start);
        assert_eq!(s.priorities.redraw_at, Some(25.0));
        s.validate().expect("preset valid");
    }

    #[test]
    fn every_preset_is_valid() {
        for p in Preset::ALL {
            for n in [1, 4, 8, 16, 17, 100] {
                match p.try_build(n) {
                    Ok(s) => s.validate().unwrap_or_else(|e| panic!("{p} {n}: {e}")),
                    Err(e) => assert!(n > p.max_agents(), "{e}"),
                }
            }
            assert!(p.try_build(0).is_err());
        }
    }
}
