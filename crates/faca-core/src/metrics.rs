//! The paper's metrics (method.md section 10), recorded during a run
//! without any all-pairs pass.

use std::collections::{BTreeSet, HashSet};

use serde::{Deserialize, Serialize};

use crate::geometry::Vec2;
use crate::grid::Grid;
use crate::result::SafetyEvent;

/// Per-run metrics, under stable names.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Number of agents.
    pub agents: usize,
    /// Agents that reached their goal.
    pub arrived: usize,
    /// All agents arrived and nothing collided (agents, obstacles, walls).
    pub success: bool,
    /// Mean time to goal over agents (s); null unless all arrived.
    pub ttg_mean: Option<f64>,
    /// Time of the last arrival `T` (s); null unless all arrived.
    pub makespan: Option<f64>,
    /// Mean over agents of each agent's minimum distance to any other agent
    /// over the run (m, surface to surface); null with fewer than 2 agents.
    pub mmd: Option<f64>,
    /// The smallest distance between any two agents over the run (m).
    pub min_distance: Option<f64>,
    /// Distinct pairs of agents that ever came closer than their collision
    /// distance.
    pub collisions: usize,
    /// Distinct (agent, obstacle) pairs where an agent entered an obstacle.
    pub obstacle_collisions: usize,
    /// Times an agent crossed a wall line through solid wall.
    pub wall_crossings: usize,
    /// Flow rate `N / (z T)`; null without a gap or unless all arrived.
    pub flow_rate: Option<f64>,
    /// Arrival order equals the order of final true priorities: all agents
    /// arrived and every agent arrived strictly before every agent of lower
    /// final priority.
    pub priority_order_match: bool,
    /// Kendall tau-b between arrival order and final priority order over
    /// arrived agents (1 = same order); null when undefined.
    pub kendall_tau: Option<f64>,
    /// Pairs ever in conflict where the higher-priority agent arrived later
    /// (or not at all while the other arrived): the paper's constraint 3.
    pub fairness_violations: usize,
    /// Dialogues started.
    pub negotiations: usize,
    /// Dialogues that reached an agreement.
    pub agreements: usize,
    /// Messages sent.
    pub messages: usize,
    /// Planner outputs that were not finite and were replaced by a stop.
    pub invalid_commands: usize,
    /// Agent-steps in which the planner fell back to a safe action (e.g. an
    /// infeasible or failed MPC solve).
    pub planner_fallbacks: usize,
}

/// Running distance and safety accounting.
#[derive(Debug, Clone)]
pub(crate) struct Recorder {
    pub min_dist: Vec<f64>,
    pub collisions: BTreeSet<(u32, u32)>,
    pub obstacle_hits: BTreeSet<(u32, u32)>,
    pub wall_crossings: usize,
    pub conflict_pairs: HashSet<(u32, u32)>,
    pub invalid_commands: usize,
    pub planner_fallbacks: usize,
    pub events: Vec<SafetyEvent>,
    r_max: f64,
    uniform_radius: bool,
    collision_distance: f64,
}

impl Recorder {
    pub fn new(radii: &[f64], collision_distance: f64) -> Self {
        let r_max = radii.iter().copied().fold(0.0, f64::max);
        let uniform_radius = radii.windows(2).all(|w| w[0] == w[1]);
        Self {
            min_dist: vec![f64::INFINITY; radii.len()],
            collisions: BTreeSet::new(),
            obstacle_hits: BTreeSet::new(),
            wall_crossings: 0,
            conflict_pairs: HashSet::new(),
            invalid_commands: 0,
            planner_fallbacks: 0,
            events: Vec::new(),
            r_max,
            uniform_radius,
            collision_distance,
        }
    }

    /// Updates minimum distances and collisions for the agents in `grid`.
    pub fn observe(
        &mut self,
        t: f64,
        grid: &Grid,
        positions: &[Vec2],
        radii: &[f64],
        ids: &[u32],
        present: impl Fn(usize) -> bool,
    ) {
        let reach = (2.0 * self.r_max).max(self.collision_distance);
        for i in 0..positions.len() {
            if !present(i) {
                continue;
            }
            let p = positions[i];
            let Some((_, dc)) = grid.nearest(positions, p, i) else {
                continue;
            };
            // With equal radii the nearest centre is the nearest surface.
            // Otherwise any closer surface has its centre within dc + r_max.
            let best = if self.uniform_radius {
                dc - 2.0 * radii[i]
            } else {
                let mut best = f64::INFINITY;
                grid.for_each_within(positions, p, dc + self.r_max, |j, d2| {
                    if j != i {
                        best = best.min(d2.sqrt() - radii[i] - radii[j]);
                    }
                });
                best
            };
            if best < self.min_dist[i] {
                self.min_dist[i] = best;
            }
            if dc <= reach {
                grid.for_each_within(positions, p, reach, |j, d2| {
                    if j > i {
                        let thr = (radii[i] + radii[j]).max(self.collision_distance);
                        if d2 < thr * thr && self.collisions.insert(ordered(ids[i], ids[j])) {
                            self.events.push(SafetyEvent {
                                t,
                                kind: "collision".into(),
                                agents: vec![ids[i], ids[j]],
                                at: (p + positions[j]) / 2.0,
                            });
                        }
                    }
                });
            }
        }
    }
}

pub(crate) fn ordered(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

/// Kendall tau-b between "arrived earlier" and "has higher priority".
pub fn kendall_tau(ttg: &[f64], priority: &[f64]) -> Option<f64> {
    let n = ttg.len();
    let (mut c, mut d, mut tx, mut ty, mut n0) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for i in 0..n {
        for j in i + 1..n {
            n0 += 1.0;
            let a = (ttg[j] - ttg[i]).signum() * f64::from(ttg[j] != ttg[i]);
            let b = (priority[i] - priority[j]).signum() * f64::from(priority[i] != priority[j]);
            if a == 0.0 {
                tx += 1.0;
            }
            if b == 0.0 {
                ty += 1.0;
            }
            if a * b > 0.0 {
                c += 1.0;
            } else if a * b < 0.0 {
                d += 1.0;
            }
        }
    }
    let denom = ((n0 - tx) * (n0 - ty)).sqrt();
    (denom > 0.0).then(|| (c - d) / denom)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kendall_tau_extremes() {
        let ttg = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(kendall_tau(&ttg, &[4.0, 3.0, 2.0, 1.0]), Some(1.0));
        assert_eq!(kendall_tau(&ttg, &[1.0, 2.0, 3.0, 4.0]), Some(-1.0));
        assert_eq!(kendall_tau(&[1.0], &[1.0]), None);
        assert_eq!(kendall_tau(&[1.0, 1.0], &[1.0, 2.0]), None);
        let t = kendall_tau(&ttg, &[4.0, 2.0, 3.0, 1.0]).expect("defined");
        assert!((t - 4.0 / 6.0).abs() < 1e-12);
    }
}
