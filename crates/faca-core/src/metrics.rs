//! The paper's metrics (method.md section 10), recorded during a run
//! without any all-pairs pass.

use std::collections::{BTreeSet, HashSet};

use rayon::prelude::*;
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

    /// Updates each agent's minimum distance with its nearest neighbour in
    /// the sampled state (exact, from the grid). Parallel over agents; each
    /// writes only its own slot, so the result does not depend on threads.
    pub fn observe(
        &mut self,
        grid: &Grid,
        positions: &[Vec2],
        radii: &[f64],
        present: impl Fn(usize) -> bool + Sync,
    ) {
        let (uniform, r_max) = (self.uniform_radius, self.r_max);
        self.min_dist
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, mins)| {
                for (k, m) in mins.iter_mut().enumerate() {
                    let i = c * CHUNK + k;
                    if !present(i) {
                        continue;
                    }
                    let p = positions[i];
                    let Some((_, dc)) = grid.nearest(positions, p, i) else {
                        continue;
                    };
                    // With equal radii the nearest centre is the nearest
                    // surface. Otherwise any closer surface has its centre
                    // within dc + r_max.
                    let best = if uniform {
                        dc - 2.0 * radii[i]
                    } else {
                        let mut best = f64::INFINITY;
                        grid.for_each_within(positions, p, dc + r_max, |j, d2| {
                            if j != i {
                                best = best.min(d2.sqrt() - radii[i] - radii[j]);
                            }
                        });
                        best
                    };
                    *m = m.min(best);
                }
            });
    }

    /// Checks one step of motion, `from -> to` for every agent, in
    /// continuous time: for pairs that come near, the closest approach along
    /// their straight-line motion updates minimum distances and collisions,
    /// so robots cannot pass through each other between samples. `grid`
    /// indexes `from`; `max_step` bounds any agent's displacement.
    ///
    /// Parallel over agents: each agent computes its own pairs (the
    /// closest approach is bit-identical from either side, by symmetry) and
    /// writes only its own minimum; collisions are gathered per chunk and
    /// merged in agent order.
    #[allow(clippy::too_many_arguments)]
    pub fn observe_motion(
        &mut self,
        t: f64,
        grid: &Grid,
        from: &[Vec2],
        to: &[Vec2],
        radii: &[f64],
        ids: &[u32],
        max_step: f64,
        present: impl Fn(usize) -> bool + Sync,
    ) {
        let collision_distance = self.collision_distance;
        let thr_max = (2.0 * self.r_max).max(collision_distance);
        let reach = thr_max + 2.0 * max_step;
        let found: Vec<Vec<((u32, u32), SafetyEvent)>> = self
            .min_dist
            .par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(c, mins)| {
                let mut found = Vec::new();
                for (k, m) in mins.iter_mut().enumerate() {
                    let i = c * CHUNK + k;
                    if !present(i) {
                        continue;
                    }
                    grid.for_each_within(from, from[i], reach, |j, _| {
                        if j == i {
                            return;
                        }
                        let p = from[i] - from[j];
                        let w = (to[i] - from[i]) - (to[j] - from[j]);
                        let ww = w.length_squared();
                        let s = if ww > 0.0 {
                            (-p.dot(w) / ww).clamp(0.0, 1.0)
                        } else {
                            0.0
                        };
                        let closest = (p + w * s).length();
                        *m = m.min(closest - radii[i] - radii[j]);
                        let thr = (radii[i] + radii[j]).max(collision_distance);
                        // A nanometre of slack: two robots that graze at
                        // exactly their combined radius (ORCA does) have not
                        // collided.
                        if j > i && closest < thr - 1e-9 {
                            let at =
                                (from[i] + (to[i] - from[i]) * s + from[j] + (to[j] - from[j]) * s)
                                    / 2.0;
                            found.push((
                                ordered(ids[i], ids[j]),
                                SafetyEvent {
                                    t,
                                    kind: "collision".into(),
                                    agents: vec![ids[i], ids[j]],
                                    at,
                                },
                            ));
                        }
                    });
                }
                found
            })
            .collect();
        for (pair, event) in found.into_iter().flatten() {
            if self.collisions.insert(pair) {
                self.events.push(event);
            }
        }
    }
}

/// Agents per parallel chunk in the metric passes.
const CHUNK: usize = 512;

pub(crate) fn ordered(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

/// Kendall tau-b between "arrived earlier" and "has higher priority",
/// in O(n log n) (Knight's algorithm); `None` when undefined (fewer than
/// two agents, or all tied on one side).
pub fn kendall_tau(ttg: &[f64], priority: &[f64]) -> Option<f64> {
    let n = ttg.len();
    if n < 2 || priority.len() != n {
        return None;
    }
    // Concordance of (ttg, -priority): earlier arrival with higher priority.
    let mut pairs: Vec<(f64, f64)> = ttg.iter().zip(priority).map(|(&t, &p)| (t, -p)).collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let n0 = (n * (n - 1) / 2) as f64;
    let n1 = tied_pairs(&pairs, |a, b| a.0 == b.0);
    let n3 = tied_pairs(&pairs, |a, b| a == b);
    // Discordant pairs are the inversions of the second key.
    let mut ys: Vec<f64> = pairs.iter().map(|p| p.1).collect();
    let swaps = merge_count(&mut ys);
    let n2 = tied_pairs(&ys, |a, b| a == b);
    let denom = ((n0 - n1) * (n0 - n2)).sqrt();
    (denom > 0.0).then(|| (n0 - n1 - n2 + n3 - 2.0 * swaps as f64) / denom)
}

/// Number of pairs within runs of consecutive equal elements.
fn tied_pairs<T>(sorted: &[T], same: impl Fn(&T, &T) -> bool) -> f64 {
    let mut total = 0.0;
    let mut run = 1.0;
    for w in sorted.windows(2) {
        if same(&w[0], &w[1]) {
            run += 1.0;
        } else {
            total += run * (run - 1.0) / 2.0;
            run = 1.0;
        }
    }
    total + run * (run - 1.0) / 2.0
}

/// Sorts `v` and returns its number of inversions (strictly out of order).
fn merge_count(v: &mut [f64]) -> u64 {
    let n = v.len();
    if n < 2 {
        return 0;
    }
    let mid = n / 2;
    let mut swaps = merge_count(&mut v[..mid]) + merge_count(&mut v[mid..]);
    let mut merged = Vec::with_capacity(n);
    let (mut i, mut j) = (0, mid);
    while i < mid && j < n {
        if v[j] < v[i] {
            swaps += (mid - i) as u64;
            merged.push(v[j]);
            j += 1;
        } else {
            merged.push(v[i]);
            i += 1;
        }
    }
    merged.extend_from_slice(&v[i..mid]);
    merged.extend_from_slice(&v[j..n]);
    v.copy_from_slice(&merged);
    swaps
}

/// True when every agent arrived strictly before every agent of lower
/// priority (`None` = never arrived, which fails the match). O(n log n).
pub fn priority_order_match(ttg: &[Option<f64>], priority: &[f64]) -> bool {
    let Some(times) = ttg.iter().copied().collect::<Option<Vec<f64>>>() else {
        return false;
    };
    let mut order: Vec<usize> = (0..times.len()).collect();
    order.sort_by(|&a, &b| priority[b].total_cmp(&priority[a]));
    // Walk the priority levels from the highest down: each level must
    // arrive strictly after everyone above it.
    let mut latest_above = f64::NEG_INFINITY;
    let mut k = 0;
    while k < order.len() {
        let level = priority[order[k]];
        let (mut first, mut last) = (f64::INFINITY, f64::NEG_INFINITY);
        while k < order.len() && priority[order[k]] == level {
            first = first.min(times[order[k]]);
            last = last.max(times[order[k]]);
            k += 1;
        }
        if first <= latest_above {
            return false;
        }
        latest_above = latest_above.max(last);
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute_tau(ttg: &[f64], prio: &[f64]) -> Option<f64> {
        let n = ttg.len();
        let (mut c, mut d, mut tx, mut ty, mut n0) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
        for i in 0..n {
            for j in i + 1..n {
                n0 += 1.0;
                let a = ttg[j].total_cmp(&ttg[i]) as i32;
                let b = prio[i].total_cmp(&prio[j]) as i32;
                tx += f64::from(a == 0);
                ty += f64::from(b == 0);
                c += f64::from(a * b > 0);
                d += f64::from(a * b < 0);
            }
        }
        let denom = ((n0 - tx) * (n0 - ty)).sqrt();
        (denom > 0.0).then(|| (c - d) / denom)
    }

    #[test]
    fn fast_kendall_tau_matches_the_definition() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for n in [2, 3, 10, 57] {
            for _ in 0..20 {
                // Coarse values, so that ties occur on both sides.
                let t: Vec<f64> = (0..n)
                    .map(|_| f64::from(rng.random_range(0..6u8)))
                    .collect();
                let p: Vec<f64> = (0..n)
                    .map(|_| f64::from(rng.random_range(0..6u8)))
                    .collect();
                match (kendall_tau(&t, &p), brute_tau(&t, &p)) {
                    (Some(a), Some(b)) => assert!((a - b).abs() < 1e-12, "{a} vs {b}"),
                    (a, b) => assert_eq!(a, b),
                }
            }
        }
    }

    #[test]
    fn priority_order_needs_strictly_earlier_arrival() {
        let p = [3.0, 2.0, 1.0];
        assert!(priority_order_match(&[Some(1.0), Some(2.0), Some(3.0)], &p));
        assert!(
            !priority_order_match(&[Some(1.0), Some(1.0), Some(3.0)], &p),
            "tie"
        );
        assert!(!priority_order_match(
            &[Some(2.0), Some(1.0), Some(3.0)],
            &p
        ));
        assert!(!priority_order_match(&[Some(1.0), Some(2.0), None], &p));
        // Equal priorities may arrive in any order.
        assert!(priority_order_match(
            &[Some(2.0), Some(1.0), Some(3.0)],
            &[2.0, 2.0, 1.0]
        ));
    }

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
