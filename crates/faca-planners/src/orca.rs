//! ORCA, Optimal Reciprocal Collision Avoidance (van den Berg, Guy, Lin and
//! Manocha, "Reciprocal n-body collision avoidance", Robotics Research,
//! STAR 70, 2011): a faithful f64 port of the RVO2 C++ library's
//! `Agent::computeNewVelocity` and its linear programs.
//!
//! # The method
//!
//! For every neighbour `j` the velocity obstacle `VO^tau_ij` is the set of
//! relative velocities that lead to a collision within the time horizon
//! `tau`: a cone truncated by a cut-off circle of radius `(r_i + r_j)/tau`
//! centred at `(p_j - p_i)/tau`. With `u` the smallest change of the
//! relative velocity that takes it out of the velocity obstacle and `n`
//! the outward normal there, agent `i` takes a share of `u`: its admissible
//! velocities form the half-plane
//! `ORCA_ij = {v : (v - (v_i + share u)) . n >= 0}`.
//! Standard ORCA uses `share = 1/2`; because both agents run the
//! same rule, their new relative velocity lies outside `VO^tau_ij` and the
//! pair does not collide within `tau` at constant velocities. Static
//! obstacles (polygons) give half-planes of the same kind, with the whole
//! responsibility and their own horizon. The new velocity is the one
//! closest to the preferred velocity in the intersection of all half-planes
//! and the disc `|v| <= v_max`, found by an incremental 2-D linear program
//! (RVO2 adds the lines in their order, without Seidel's shuffle). When the
//! half-planes leave nothing (a dense crowd), a 3-D linear program finds
//! the velocity that violates the agent half-planes the least, keeping the
//! obstacle half-planes hard.
//!
//! # Mapping to RVO2
//!
//! | RVO2 (C++) | here |
//! | --- | --- |
//! | `RVOSimulator::addObstacle` | [`Orca::prepare`] (vertex lists, unit directions, convexity) |
//! | `KdTree::computeObstacleNeighbors`, `Agent::insertObstacleNeighbor` | `Orca::obstacle_neighbours` |
//! | `KdTree::computeAgentNeighbors`, `Agent::insertAgentNeighbor` | `insert_agent_neighbour` |
//! | `Agent::computeNewVelocity`, obstacle part | `Orca::obstacle_lines` |
//! | `Agent::computeNewVelocity`, agent part | `agent_line` |
//! | `linearProgram1`, `linearProgram2`, `linearProgram3` | `linear_program1`, `linear_program2`, `linear_program3` |
//! | Circle example's `setPreferredVelocities` | `Orca::preferred_velocity` |
//! | `Agent::update` | the simulator (clamp to `v_max`, `s += v dt`) |
//!
//! Variable names follow RVO2's, in snake case, and so do the comments in
//! the ported functions. With the same inputs (RVO2 built with `double`
//! for `float`, the same preferred velocities) this port reproduced RVO2's
//! trajectories to the printed micrometre in crossing, obstacle and wall
//! scenarios.
//!
//! Static world: each circular obstacle becomes a counter-clockwise convex
//! polygon with [`OrcaParams::circle_sides`] sides that *circumscribes* the
//! circle (so avoiding the polygon avoids the circle); each solid wall
//! segment becomes a 2-vertex obstacle, which RVO2 treats as convex with
//! `next` and `previous` pointing at each other, so both faces act.
//!
//! # Parameters
//!
//! See [`OrcaParams`]. The defaults are the values of RVO2's `Circle`
//! example (`setAgentDefaults(15, 10, 10, 10, 1.5, 2)`); the agent radius
//! and maximum speed come from the scenario. [`OrcaParams::margin`] adds
//! clearance to every constraint: 0 is RVO2; faca's default is 0.15 m so
//! that the paper's point robots have a body to avoid.
//!
//! # Priority extension
//!
//! With [`OrcaParams::priority_responsibility`] (the default) agent `i`
//! takes the share `ratio / (1 + ratio)` of the avoidance for neighbour
//! `j`, with `ratio = rho_hat_j / rho_hat_i` the believed priority ratio
//! from negotiation. Equal or unknown priorities (`ratio = 1`) give `1/2`,
//! standard ORCA. The two shares of a pair sum to 1, so the pair keeps
//! ORCA's reciprocity guarantee, and the agent believed to have the higher
//! priority deviates less. With the option off every moving neighbour gets
//! `1/2`.
//!
//! An arrived neighbour stands still and will not react in this simulator,
//! so it always gets share 1 (all of the avoidance), like an obstacle.
//! RVO2 keeps running ORCA for agents at their goal, so it has no such case.
//!
//! # Departures from RVO2
//!
//! - f64 instead of f32; RVO2's `RVO_EPSILON = 1e-5` is kept as is.
//! - No k-d trees: agent neighbours come from the simulator's view (within
//!   `sim.sensing_range`, so the effective neighbour distance is
//!   `min(neighbor_dist, sensing_range)`; set `sensing_range >=
//!   neighbor_dist` to match RVO2) and obstacle edges are scanned linearly.
//!   The selection rules are RVO2's: the `max_neighbors` nearest agents with
//!   `dist < neighbor_dist`, nearest first (ties by simulation index, where
//!   RVO2's order depends on its tree), and every obstacle edge within
//!   `time_horizon_obst v_max + r` whose outer side the agent is on, sorted
//!   by distance (ties by vertex order). RVO2's obstacle tree also splits
//!   edges that straddle its split lines; without a tree nothing is split.
//! - Degenerate geometry that gives 0/0 in RVO2 (coincident agents, an
//!   agent exactly on an obstacle vertex, a velocity exactly at a cut-off
//!   centre) uses a fixed fallback direction instead, so the output is
//!   always finite. Coincident agents separate along `+x` / `-x` by index
//!   order.
//! - The preferred velocity points at the route target (a gap centre while
//!   the straight path still crosses a wall with a gap) at
//!   [`OrcaParams::pref_speed`], capped at `distance to goal / dt` so the
//!   agent does not overshoot (RVO2's Circle example caps at `distance /
//!   1 s`).
//! - The priority shares, the share 1 for arrived neighbours and the
//!   margin (all described above).
//!
//! ORCA never reports a fallback: the 3-D linear program is part of the
//! method, not a failure, so [`Command::fallback`] stays false.
//!
//! # Known behaviour (RVO2's as well)
//!
//! - Exact ORCA changes velocities as little as it can, so avoiding agents
//!   graze at exactly `r_i + r_j`; a continuous-time collision check with no
//!   slack sees rounding on either side of that. Agents that touch at a
//!   step fall into RVO2's collision case, which restores the distance only
//!   at the end of the step (cut-off at `1/dt`), so the straight motion in
//!   between can dip a few millimetres inside. A small `margin` absorbs
//!   both.
//! - In dense crowds (RVO2's Circle example) the linear program is often
//!   infeasible and the 3-D program's least-violating velocity lets agents
//!   overlap; RVO2 itself overlaps by up to 0.9 m in its 250-agent Circle.
//! - Point agents (`r = 0`) with no margin have velocity obstacles of zero
//!   width and do not avoid each other at all.
//! - Perfectly symmetric situations can stall: agents aimed straight at an
//!   obstacle's centre, or a collinear head-on pair with a short horizon.
//!
//! The hot path allocates nothing per agent and step: lines and neighbour
//! lists live in thread-local scratch buffers that keep their capacity.

use crate::ParamError;
use std::cell::RefCell;
use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use faca_core::geometry::{Vec2, unit};
use faca_core::planner::{AgentState, AgentView, Command, Neighbour, Planner};
use faca_core::world::StaticWorld;

/// RVO2's `RVO_EPSILON`: tolerance for parallel lines (dimensionless, for
/// unit directions) and for the "already covered" test (m/s).
const RVO_EPSILON: f64 = 1e-5;

/// ORCA's parameters (`[planner.orca]`). Defaults are RVO2's Circle example.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OrcaParams {
    /// Largest centre distance at which other agents are taken into account
    /// (m). The simulator only shows agents within `sim.sensing_range`, so
    /// the effective value is the smaller of the two. RVO2 Circle: 15.
    pub neighbor_dist: f64,
    /// Most agents taken into account, the nearest first (count). RVO2
    /// Circle: 10.
    pub max_neighbors: usize,
    /// `tau`: time horizon of the agent velocity obstacles (s); the larger,
    /// the earlier (and more cautiously) agents react to each other. RVO2
    /// Circle: 10.
    pub time_horizon: f64,
    /// `tau_obst`: time horizon of the obstacle velocity obstacles (s).
    /// Obstacle edges within `time_horizon_obst v_max + r` are considered.
    /// RVO2 Circle: 10.
    pub time_horizon_obst: f64,
    /// Sides of the polygon that stands in for each circular obstacle
    /// (count, at least 3). The polygon circumscribes the circle, so it
    /// contains it.
    pub circle_sides: usize,
    /// Preferred speed toward the target (m/s); absent means the agent's
    /// maximum speed. RVO2's Circle example uses 1 m/s with a maximum speed
    /// of 2 m/s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pref_speed: Option<f64>,
    /// Extra clearance kept from other agents and from obstacles, surface
    /// to surface (m): ORCA uses the combined radius `r_i + r_j + margin`
    /// against agents and `r_i + margin` against obstacles. RVO2 has none
    /// (0); faca's default is 0.15 m, because the paper's robots are points
    /// (`r = 0`), whose velocity obstacles have no width without a margin,
    /// and 0.15 m is FACA's own `agent_clearance`.
    pub margin: f64,
    /// Share the avoidance by believed priority: agent `i` takes
    /// `ratio / (1 + ratio)` of it for neighbour `j`, `ratio = rho_hat_j /
    /// rho_hat_i` (1/2 for equal or unknown priorities, standard ORCA).
    /// False: 1/2 for every moving neighbour. Arrived neighbours always get
    /// share 1.
    pub priority_responsibility: bool,
    /// Prefer the tangent round a circular obstacle that lies on the
    /// straight way to the target, as RVO2's examples do with a roadmap;
    /// without it robots aimed at an obstacle's centre stop against it.
    /// False is plain RVO2 (straight at the target).
    pub detour_obstacles: bool,
}

impl Default for OrcaParams {
    fn default() -> Self {
        Self {
            neighbor_dist: 15.0,
            max_neighbors: 10,
            time_horizon: 10.0,
            time_horizon_obst: 10.0,
            circle_sides: 16,
            pref_speed: None,
            margin: 0.15,
            priority_responsibility: true,
            detour_obstacles: true,
        }
    }
}

impl OrcaParams {
    /// Refuses parameters the method cannot use, naming the field.
    pub fn validate(&self) -> Result<(), ParamError> {
        let checks: [(&str, f64, bool); 4] = [
            (
                "neighbor_dist",
                self.neighbor_dist,
                self.neighbor_dist >= 0.0,
            ),
            ("time_horizon", self.time_horizon, self.time_horizon > 0.0),
            (
                "time_horizon_obst",
                self.time_horizon_obst,
                self.time_horizon_obst > 0.0,
            ),
            ("margin", self.margin, self.margin >= 0.0),
        ];
        crate::check_ranges(&checks)?;
        if self.circle_sides < 3 {
            return Err(ParamError::new(
                "circle_sides",
                self.circle_sides as f64,
                "must be at least 3",
            ));
        }
        if let Some(s) = self.pref_speed
            && !(s.is_finite() && s >= 0.0)
        {
            return Err(ParamError::new("pref_speed", s, "must be >= 0"));
        }
        Ok(())
    }
}

/// A directed line; the admissible half-plane lies on its left
/// (RVO2's `Line`).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Line {
    /// A point on the line (m/s).
    point: Vec2,
    /// Unit direction.
    direction: Vec2,
}

/// One vertex of an RVO2 obstacle polygon, with the edge to `next`
/// (RVO2's `Obstacle`).
#[derive(Debug, Clone, Copy, PartialEq)]
struct ObstacleVertex {
    /// The vertex (m).
    point: Vec2,
    /// Unit direction of the edge from this vertex to `next`.
    direction: Vec2,
    /// True when the polygon is convex at this vertex (always for 2-vertex
    /// obstacles).
    convex: bool,
    /// Index of the next vertex (counter-clockwise).
    next: usize,
    /// Index of the previous vertex.
    previous: usize,
}

/// Per-thread working memory, reused from agent to agent and step to step.
#[derive(Debug, Default)]
struct Scratch {
    /// ORCA lines: obstacle lines first, then agent lines.
    lines: Vec<Line>,
    /// Projected lines of `linear_program3`.
    proj: Vec<Line>,
    /// Selected agent neighbours: `(dist^2, simulation index, slot in the
    /// view)`, nearest first.
    agents: Vec<(f64, usize, usize)>,
    /// Obstacle neighbours: `(dist^2, vertex index)`, nearest first.
    obstacles: Vec<(f64, usize)>,
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

/// The ORCA planner. Call [`Planner::prepare`] with the world before
/// planning (the simulator does); it builds the obstacle polygons.
#[derive(Debug, Clone, Default)]
pub struct Orca {
    /// Parameters.
    pub params: OrcaParams,
    /// Obstacle vertices of all polygons, RVO2 style.
    vertices: Vec<ObstacleVertex>,
    /// Counts of circles and solid segments `prepare` saw (a debug check
    /// that `plan` gets the same world).
    prepared_for: (usize, usize),
}

impl Orca {
    /// ORCA with the given parameters (validated).
    pub fn new(params: OrcaParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self {
            params,
            ..Default::default()
        })
    }

    /// RVO2's `RVOSimulator::addObstacle`: appends a polygon (vertices
    /// counter-clockwise; 2 vertices for a line segment).
    fn add_obstacle(&mut self, polygon: &[Vec2]) {
        let n = polygon.len();
        if n < 2 {
            return;
        }
        let first = self.vertices.len();
        for i in 0..n {
            let next = if i + 1 == n { 0 } else { i + 1 };
            let prev = if i == 0 { n - 1 } else { i - 1 };
            let convex = n == 2 || left_of(polygon[prev], polygon[i], polygon[next]) >= 0.0;
            self.vertices.push(ObstacleVertex {
                point: polygon[i],
                direction: unit(polygon[next] - polygon[i]).unwrap_or(Vec2::X),
                convex,
                next: first + next,
                previous: first + prev,
            });
        }
    }

    /// The preferred velocity: toward the route target at the preferred
    /// speed, no faster than reaching the goal within one step.
    fn preferred_velocity(&self, view: &AgentView<'_>) -> Vec2 {
        let me = view.agent;
        let target = view.world.route_target(me.pos, me.goal).point;
        let Some(mut dir) = unit(target - me.pos) else {
            return Vec2::ZERO;
        };
        if self.params.detour_obstacles {
            dir = self.detour(me.pos, target, dir, me.radius, view.world);
        }
        let speed = self.params.pref_speed.unwrap_or(me.max_speed);
        let to_goal = (me.goal - me.pos).length();
        let cap = if view.dt > 0.0 {
            to_goal / view.dt
        } else {
            f64::INFINITY
        };
        dir * speed.min(cap)
    }

    /// The roadmap stand-in: when the straight way to `target` runs into a
    /// circular obstacle (inflated by the radius and margin), head for the
    /// tangent of the inflated circle on the side the robot is already on
    /// (right on an exact tie), instead of straight at it.
    fn detour(&self, pos: Vec2, target: Vec2, dir: Vec2, radius: f64, world: &StaticWorld) -> Vec2 {
        let mut best: Option<(f64, Vec2)> = None;
        for o in world.obstacles() {
            let reach = o.radius + radius + self.params.margin;
            let rel = o.center - pos;
            let along = rel.dot(dir);
            let dist = rel.length();
            // Ahead, nearer than the target, and the line passes within reach.
            if along <= 0.0 || along > (target - pos).length() || dir.perp_dot(rel).abs() >= reach {
                continue;
            }
            if best.is_some_and(|(d, _)| d <= along) {
                continue;
            }
            let tangent = if dist > reach {
                // Turn from the centre's bearing by the tangent angle, to the
                // side that the line already passes on.
                let half = (reach / dist).asin();
                let side = if dir.perp_dot(rel) > 0.0 { -1.0 } else { 1.0 };
                Vec2::from_angle(side * half).rotate(rel / dist)
            } else {
                // Already within reach: slide along the circle.
                let out = -rel / dist.max(1e-12);
                let side = if dir.perp_dot(rel) > 0.0 { -1.0 } else { 1.0 };
                Vec2::new(-out.y, out.x) * -side
            };
            best = Some((along, tangent));
        }
        best.map_or(dir, |(_, t)| t)
    }

    /// RVO2's obstacle neighbour query: every edge within `range_sq` whose
    /// outer (right) side the agent is on, sorted by squared distance.
    fn obstacle_neighbours(&self, pos: Vec2, range_sq: f64, out: &mut Vec<(f64, usize)>) {
        out.clear();
        for (k, o1) in self.vertices.iter().enumerate() {
            let o2 = &self.vertices[o1.next];
            // KdTree::queryObstacleTreeRecursive: only edges the agent is
            // on the right of (outside, for counter-clockwise polygons).
            if left_of(o1.point, o2.point, pos) >= 0.0 {
                continue;
            }
            // Agent::insertObstacleNeighbor.
            let edge = o2.point - o1.point;
            let r = (pos - o1.point).dot(edge) / edge.length_squared();
            let dist_sq = if r < 0.0 {
                (pos - o1.point).length_squared()
            } else if r > 1.0 {
                (pos - o2.point).length_squared()
            } else {
                (pos - (o1.point + edge * r)).length_squared()
            };
            if dist_sq < range_sq {
                // After equal distances: RVO2's insertion is stable.
                let at = out.partition_point(|e| e.0 <= dist_sq);
                out.insert(at, (dist_sq, k));
            }
        }
    }

    /// The obstacle part of RVO2's `Agent::computeNewVelocity`: appends one
    /// ORCA line per obstacle neighbour not already covered.
    fn obstacle_lines(
        &self,
        position: Vec2,
        velocity: Vec2,
        radius: f64,
        neighbours: &[(f64, usize)],
        lines: &mut Vec<Line>,
    ) {
        let inv_time_horizon_obst = 1.0 / self.params.time_horizon_obst;
        let v = &self.vertices;
        for &(_, first) in neighbours {
            let mut obstacle1 = first;
            let mut obstacle2 = v[obstacle1].next;

            let relative_position1 = v[obstacle1].point - position;
            let relative_position2 = v[obstacle2].point - position;

            // Check if the velocity obstacle of this obstacle is already
            // taken care of by previously constructed obstacle ORCA lines.
            let already_covered = lines.iter().any(|l| {
                det(
                    relative_position1 * inv_time_horizon_obst - l.point,
                    l.direction,
                ) - inv_time_horizon_obst * radius
                    >= -RVO_EPSILON
                    && det(
                        relative_position2 * inv_time_horizon_obst - l.point,
                        l.direction,
                    ) - inv_time_horizon_obst * radius
                        >= -RVO_EPSILON
            });
            if already_covered {
                continue;
            }

            // Not yet covered. Check for collisions.
            let dist_sq1 = relative_position1.length_squared();
            let dist_sq2 = relative_position2.length_squared();
            let radius_sq = radius * radius;

            let obstacle_vector = v[obstacle2].point - v[obstacle1].point;
            let s = (-relative_position1).dot(obstacle_vector) / obstacle_vector.length_squared();
            let dist_sq_line = (-relative_position1 - obstacle_vector * s).length_squared();

            if s < 0.0 && dist_sq1 <= radius_sq {
                // Collision with left vertex. Ignore if non-convex.
                if v[obstacle1].convex {
                    lines.push(Line {
                        point: Vec2::ZERO,
                        direction: unit(relative_position1.perp())
                            .unwrap_or(-v[obstacle1].direction),
                    });
                }
                continue;
            }

            if s > 1.0 && dist_sq2 <= radius_sq {
                // Collision with right vertex. Ignore if non-convex or if it
                // will be taken care of by the neighbouring obstacle.
                if v[obstacle2].convex && det(relative_position2, v[obstacle2].direction) >= 0.0 {
                    lines.push(Line {
                        point: Vec2::ZERO,
                        direction: unit(relative_position2.perp())
                            .unwrap_or(-v[obstacle1].direction),
                    });
                }
                continue;
            }

            if (0.0..=1.0).contains(&s) && dist_sq_line <= radius_sq {
                // Collision with obstacle segment.
                lines.push(Line {
                    point: Vec2::ZERO,
                    direction: -v[obstacle1].direction,
                });
                continue;
            }

            // No collision. Compute legs. When obliquely viewed, both legs can
            // come from a single vertex. Legs extend the cut-off line when
            // the vertex is non-convex.
            let mut left_leg_direction: Vec2;
            let mut right_leg_direction: Vec2;

            if s < 0.0 && dist_sq_line <= radius_sq {
                // Obstacle viewed obliquely so that the left vertex defines
                // the velocity obstacle.
                if !v[obstacle1].convex {
                    continue;
                }
                obstacle2 = obstacle1;
                let leg1 = (dist_sq1 - radius_sq).max(0.0).sqrt();
                left_leg_direction = left_leg(relative_position1, leg1, radius, dist_sq1);
                right_leg_direction = right_leg(relative_position1, leg1, radius, dist_sq1);
            } else if s > 1.0 && dist_sq_line <= radius_sq {
                // Obstacle viewed obliquely so that the right vertex defines
                // the velocity obstacle.
                if !v[obstacle2].convex {
                    continue;
                }
                obstacle1 = obstacle2;
                let leg2 = (dist_sq2 - radius_sq).max(0.0).sqrt();
                left_leg_direction = left_leg(relative_position2, leg2, radius, dist_sq2);
                right_leg_direction = right_leg(relative_position2, leg2, radius, dist_sq2);
            } else {
                // Usual situation.
                left_leg_direction = if v[obstacle1].convex {
                    let leg1 = (dist_sq1 - radius_sq).max(0.0).sqrt();
                    left_leg(relative_position1, leg1, radius, dist_sq1)
                } else {
                    // Left vertex non-convex; left leg extends cut-off line.
                    -v[obstacle1].direction
                };
                right_leg_direction = if v[obstacle2].convex {
                    let leg2 = (dist_sq2 - radius_sq).max(0.0).sqrt();
                    right_leg(relative_position2, leg2, radius, dist_sq2)
                } else {
                    // Right vertex non-convex; right leg extends cut-off line.
                    v[obstacle1].direction
                };
            }

            // Legs can never point into the neighbouring edge when the vertex
            // is convex; take the cut-off line of the neighbouring edge
            // instead. If the velocity is projected on a "foreign" leg, no
            // constraint is added.
            let left_neighbour = v[obstacle1].previous;
            let mut is_left_leg_foreign = false;
            let mut is_right_leg_foreign = false;

            if v[obstacle1].convex && det(left_leg_direction, -v[left_neighbour].direction) >= 0.0 {
                // Left leg points into obstacle.
                left_leg_direction = -v[left_neighbour].direction;
                is_left_leg_foreign = true;
            }

            if v[obstacle2].convex && det(right_leg_direction, v[obstacle2].direction) <= 0.0 {
                // Right leg points into obstacle.
                right_leg_direction = v[obstacle2].direction;
                is_right_leg_foreign = true;
            }

            // Compute cut-off centres.
            let left_cutoff = (v[obstacle1].point - position) * inv_time_horizon_obst;
            let right_cutoff = (v[obstacle2].point - position) * inv_time_horizon_obst;
            let cutoff_vector = right_cutoff - left_cutoff;
            let same = obstacle1 == obstacle2;

            // Project the current velocity on the velocity obstacle.

            // Check if the current velocity is projected on cut-off circles.
            let t = if same {
                0.5
            } else {
                (velocity - left_cutoff).dot(cutoff_vector) / cutoff_vector.length_squared()
            };
            let t_left = (velocity - left_cutoff).dot(left_leg_direction);
            let t_right = (velocity - right_cutoff).dot(right_leg_direction);

            if (t < 0.0 && t_left < 0.0) || (same && t_left < 0.0 && t_right < 0.0) {
                // Project on left cut-off circle.
                let unit_w = unit(velocity - left_cutoff)
                    .or_else(|| unit(-left_cutoff))
                    .unwrap_or(Vec2::X);
                lines.push(Line {
                    direction: Vec2::new(unit_w.y, -unit_w.x),
                    point: left_cutoff + unit_w * (radius * inv_time_horizon_obst),
                });
                continue;
            }

            if t > 1.0 && t_right < 0.0 {
                // Project on right cut-off circle.
                let unit_w = unit(velocity - right_cutoff)
                    .or_else(|| unit(-right_cutoff))
                    .unwrap_or(Vec2::X);
                lines.push(Line {
                    direction: Vec2::new(unit_w.y, -unit_w.x),
                    point: right_cutoff + unit_w * (radius * inv_time_horizon_obst),
                });
                continue;
            }

            // Project on left leg, right leg, or cut-off line, whichever is
            // closest to the velocity.
            let dist_sq_cutoff = if !(0.0..=1.0).contains(&t) || same {
                f64::INFINITY
            } else {
                (velocity - (left_cutoff + cutoff_vector * t)).length_squared()
            };
            let dist_sq_left = if t_left < 0.0 {
                f64::INFINITY
            } else {
                (velocity - (left_cutoff + left_leg_direction * t_left)).length_squared()
            };
            let dist_sq_right = if t_right < 0.0 {
                f64::INFINITY
            } else {
                (velocity - (right_cutoff + right_leg_direction * t_right)).length_squared()
            };

            if dist_sq_cutoff <= dist_sq_left && dist_sq_cutoff <= dist_sq_right {
                // Project on cut-off line.
                let direction = -v[obstacle1].direction;
                lines.push(Line {
                    direction,
                    point: left_cutoff + direction.perp() * (radius * inv_time_horizon_obst),
                });
                continue;
            }

            if dist_sq_left <= dist_sq_right {
                // Project on left leg.
                if is_left_leg_foreign {
                    continue;
                }
                lines.push(Line {
                    direction: left_leg_direction,
                    point: left_cutoff
                        + left_leg_direction.perp() * (radius * inv_time_horizon_obst),
                });
                continue;
            }

            // Project on right leg.
            if is_right_leg_foreign {
                continue;
            }
            let direction = -right_leg_direction;
            lines.push(Line {
                direction,
                point: right_cutoff + direction.perp() * (radius * inv_time_horizon_obst),
            });
        }
    }
}

/// Responsibility of agent `i` for avoiding neighbour `n`.
fn share(n: &Neighbour, by_priority: bool) -> f64 {
    if n.arrived {
        return 1.0;
    }
    if !by_priority {
        return 0.5;
    }
    let ratio = n.priority_ratio;
    if ratio.is_nan() || ratio <= 0.0 {
        // Meaningless belief: standard ORCA.
        0.5
    } else if ratio.is_infinite() {
        1.0
    } else {
        ratio / (1.0 + ratio)
    }
}

/// The agent part of RVO2's `Agent::computeNewVelocity` for one neighbour,
/// with agent `i` taking `share` of the avoidance (RVO2: 1/2).
/// `fallback` is the unit direction (from the neighbour to the agent) used
/// when the geometry leaves none, e.g. coincident agents.
fn agent_line(
    me: &AgentState,
    other: &Neighbour,
    margin: f64,
    share: f64,
    inv_time_horizon: f64,
    inv_time_step: f64,
    fallback: Vec2,
) -> Line {
    let velocity = me.vel;
    let relative_position = other.pos - me.pos;
    let relative_velocity = velocity - other.vel;
    let dist_sq = relative_position.length_squared();
    let combined_radius = me.radius + other.radius + margin;
    let combined_radius_sq = combined_radius * combined_radius;

    let direction: Vec2;
    let u: Vec2;

    if dist_sq > combined_radius_sq {
        // No collision.
        let w = relative_velocity - relative_position * inv_time_horizon;
        // Vector from cut-off centre to relative velocity.
        let w_length_sq = w.length_squared();
        let dot_product = w.dot(relative_position);

        if dot_product < 0.0 && dot_product * dot_product > combined_radius_sq * w_length_sq {
            // Project on cut-off circle (w != 0 here since dot_product < 0).
            let w_length = w_length_sq.sqrt();
            let unit_w = w / w_length;
            direction = Vec2::new(unit_w.y, -unit_w.x);
            u = unit_w * (combined_radius * inv_time_horizon - w_length);
        } else {
            // Project on legs.
            let leg = (dist_sq - combined_radius_sq).sqrt();
            direction = if det(relative_position, w) > 0.0 {
                // Project on left leg.
                left_leg(relative_position, leg, combined_radius, dist_sq)
            } else {
                // Project on right leg.
                -right_leg(relative_position, leg, combined_radius, dist_sq)
            };
            u = direction * relative_velocity.dot(direction) - relative_velocity;
        }
    } else {
        // Collision. Project on cut-off circle of time timeStep.
        let w = relative_velocity - relative_position * inv_time_step;
        let w_length = w.length();
        let unit_w = unit(w)
            .or_else(|| unit(-relative_position))
            .unwrap_or(fallback);
        direction = Vec2::new(unit_w.y, -unit_w.x);
        u = unit_w * (combined_radius * inv_time_step - w_length);
    }

    Line {
        point: velocity + u * share,
        direction,
    }
}

/// Left leg direction of the cone from the origin tangent to the disc of
/// radius `radius` at `rel` (`leg = sqrt(|rel|^2 - radius^2)`).
#[inline]
fn left_leg(rel: Vec2, leg: f64, radius: f64, dist_sq: f64) -> Vec2 {
    Vec2::new(rel.x * leg - rel.y * radius, rel.x * radius + rel.y * leg) / dist_sq
}

/// Right leg direction, as [`left_leg`].
#[inline]
fn right_leg(rel: Vec2, leg: f64, radius: f64, dist_sq: f64) -> Vec2 {
    Vec2::new(rel.x * leg + rel.y * radius, -rel.x * radius + rel.y * leg) / dist_sq
}

/// RVO2's `det`: the 2-D cross product.
#[inline]
fn det(a: Vec2, b: Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// RVO2's `leftOf`: positive when `c` lies left of the line `a -> b`.
#[inline]
fn left_of(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    det(a - c, b - a)
}

/// Keeps the `max` nearest agent neighbours in `list`, sorted by
/// `(dist_sq, index)` (RVO2's `Agent::insertAgentNeighbor`, which breaks
/// ties by its k-d tree order instead).
fn insert_agent_neighbour(
    list: &mut Vec<(f64, usize, usize)>,
    max: usize,
    dist_sq: f64,
    index: usize,
    slot: usize,
) {
    if max == 0 {
        return;
    }
    let before = |e: &(f64, usize, usize)| e.0.total_cmp(&dist_sq).then(e.1.cmp(&index)).is_lt();
    if list.len() >= max {
        match list.last() {
            Some(last) if before(last) => return,
            _ => {
                list.pop();
            }
        }
    }
    let at = list.partition_point(before);
    list.insert(at, (dist_sq, index, slot));
}

/// RVO2's `linearProgram1`: the optimum on line `line_no` subject to lines
/// `0..line_no` and `|v| <= radius`; `None` when that is empty.
fn linear_program1(
    lines: &[Line],
    line_no: usize,
    radius: f64,
    opt_velocity: Vec2,
    direction_opt: bool,
) -> Option<Vec2> {
    let line = lines[line_no];
    let dot_product = line.point.dot(line.direction);
    let discriminant = dot_product * dot_product + radius * radius - line.point.length_squared();

    if discriminant < 0.0 {
        // Max speed circle fully invalidates line line_no.
        return None;
    }

    let sqrt_discriminant = discriminant.sqrt();
    let mut t_left = -dot_product - sqrt_discriminant;
    let mut t_right = -dot_product + sqrt_discriminant;

    for other in &lines[..line_no] {
        let denominator = det(line.direction, other.direction);
        let numerator = det(other.direction, line.point - other.point);

        if denominator.abs() <= RVO_EPSILON {
            // Lines line_no and i are (almost) parallel.
            if numerator < 0.0 {
                return None;
            }
            continue;
        }

        let t = numerator / denominator;
        if denominator >= 0.0 {
            // Line i bounds line line_no on the right.
            t_right = t_right.min(t);
        } else {
            // Line i bounds line line_no on the left.
            t_left = t_left.max(t);
        }

        if t_left > t_right {
            return None;
        }
    }

    let t = if direction_opt {
        // Optimise direction: take the extreme that goes furthest along it.
        if opt_velocity.dot(line.direction) > 0.0 {
            t_right
        } else {
            t_left
        }
    } else {
        // Optimise closest point.
        line.direction
            .dot(opt_velocity - line.point)
            .clamp(t_left, t_right)
    };
    Some(line.point + line.direction * t)
}

/// RVO2's `linearProgram2`: the velocity in all half-planes and
/// `|v| <= radius` closest to `opt_velocity` (or furthest along the unit
/// `opt_velocity` with `direction_opt`). Returns the index of the line it
/// failed on (`result` then holds the optimum of the lines before it), or
/// `lines.len()` on success.
fn linear_program2(
    lines: &[Line],
    radius: f64,
    opt_velocity: Vec2,
    direction_opt: bool,
    result: &mut Vec2,
) -> usize {
    *result = if direction_opt {
        // Optimise direction; the optimisation velocity is of unit length.
        opt_velocity * radius
    } else if opt_velocity.length_squared() > radius * radius {
        // Optimise closest point and outside circle.
        opt_velocity.normalize() * radius
    } else {
        // Optimise closest point and inside circle.
        opt_velocity
    };

    for (i, line) in lines.iter().enumerate() {
        if det(line.direction, line.point - *result) > 0.0 {
            // Result does not satisfy constraint i. Compute new optimal result.
            match linear_program1(lines, i, radius, opt_velocity, direction_opt) {
                Some(r) => *result = r,
                None => return i,
            }
        }
    }
    lines.len()
}

/// RVO2's `linearProgram3`: when the lines from `begin_line` on leave no
/// velocity, the one that minimises the largest violation of the agent
/// lines (`num_obst_lines..`), with the obstacle lines kept hard. `proj`
/// is scratch space.
fn linear_program3(
    lines: &[Line],
    num_obst_lines: usize,
    begin_line: usize,
    radius: f64,
    result: &mut Vec2,
    proj: &mut Vec<Line>,
) {
    let mut distance = 0.0;

    for i in begin_line..lines.len() {
        let li = lines[i];
        if det(li.direction, li.point - *result) > distance {
            // Result does not satisfy constraint of line i.
            proj.clear();
            proj.extend_from_slice(&lines[..num_obst_lines]);

            for lj in &lines[num_obst_lines..i] {
                let determinant = det(li.direction, lj.direction);
                let point = if determinant.abs() <= RVO_EPSILON {
                    // Line i and line j are parallel.
                    if li.direction.dot(lj.direction) > 0.0 {
                        // Line i and line j point in the same direction.
                        continue;
                    }
                    // Line i and line j point in opposite directions.
                    (li.point + lj.point) * 0.5
                } else {
                    li.point + li.direction * (det(lj.direction, li.point - lj.point) / determinant)
                };
                let direction = unit(lj.direction - li.direction).unwrap_or(lj.direction);
                proj.push(Line { point, direction });
            }

            let temp_result = *result;
            if linear_program2(
                proj,
                radius,
                Vec2::new(-li.direction.y, li.direction.x),
                true,
                result,
            ) < proj.len()
            {
                // This should in principle not happen. The result is by
                // definition already in the feasible region of this linear
                // program. If it fails, it is due to small floating point
                // error, and the current result is kept.
                *result = temp_result;
            }

            distance = det(li.direction, li.point - *result);
        }
    }
}

impl Planner for Orca {
    type Memory = ();

    fn name(&self) -> &str {
        "orca"
    }

    fn params(&self) -> serde_json::Value {
        serde_json::to_value(&self.params).unwrap_or_default()
    }

    /// Builds the obstacle polygons (RVO2's `addObstacle`): each circle a
    /// counter-clockwise polygon with `circle_sides` sides circumscribing
    /// it, each solid wall segment a 2-vertex obstacle.
    fn prepare(&mut self, world: &StaticWorld) {
        self.vertices.clear();
        let n = self.params.circle_sides.max(3);
        // Circumradius of the regular n-gon whose edges touch the circle.
        let scale = 1.0 / (PI / n as f64).cos();
        let mut polygon = Vec::with_capacity(n);
        for o in world.obstacles() {
            polygon.clear();
            polygon.extend((0..n).map(|k| {
                let a = 2.0 * PI * k as f64 / n as f64;
                o.center + Vec2::new(a.cos(), a.sin()) * (o.radius * scale)
            }));
            self.add_obstacle(&polygon);
        }
        for s in world.solid_segments() {
            self.add_obstacle(&[s.a, s.b]);
        }
        self.prepared_for = (world.obstacles().len(), world.solid_segments().len());
    }

    fn plan(&self, view: &AgentView<'_>, _: &mut ()) -> Command {
        debug_assert_eq!(
            self.prepared_for,
            (
                view.world.obstacles().len(),
                view.world.solid_segments().len()
            ),
            "Orca::prepare was not called with this world"
        );
        let p = &self.params;
        let me = view.agent;
        let pref_velocity = self.preferred_velocity(view);

        let v = SCRATCH.with_borrow_mut(|s| {
            let Scratch {
                lines,
                proj,
                agents,
                obstacles,
            } = s;

            // Agent::computeNeighbors.
            let radius = me.radius + p.margin;
            let range = p.time_horizon_obst * me.max_speed + radius;
            self.obstacle_neighbours(me.pos, range * range, obstacles);
            agents.clear();
            let range_sq = p.neighbor_dist * p.neighbor_dist;
            for (slot, n) in view.neighbours.iter().enumerate() {
                let dist_sq = (me.pos - n.pos).length_squared();
                if dist_sq < range_sq {
                    insert_agent_neighbour(agents, p.max_neighbors, dist_sq, n.index, slot);
                }
            }

            // Agent::computeNewVelocity.
            lines.clear();
            self.obstacle_lines(me.pos, me.vel, radius, obstacles, lines);
            let num_obst_lines = lines.len();
            let inv_time_horizon = 1.0 / p.time_horizon;
            let inv_time_step = 1.0 / view.dt;
            for &(_, index, slot) in agents.iter() {
                let n = &view.neighbours[slot];
                let fallback = if view.index < index {
                    -Vec2::X
                } else {
                    Vec2::X
                };
                lines.push(agent_line(
                    me,
                    n,
                    p.margin,
                    share(n, p.priority_responsibility),
                    inv_time_horizon,
                    inv_time_step,
                    fallback,
                ));
            }

            let mut new_velocity = Vec2::ZERO;
            let line_fail =
                linear_program2(lines, me.max_speed, pref_velocity, false, &mut new_velocity);
            if line_fail < lines.len() {
                linear_program3(
                    lines,
                    num_obst_lines,
                    line_fail,
                    me.max_speed,
                    &mut new_velocity,
                    proj,
                );
            }
            new_velocity
        });
        debug_assert!(v.is_finite(), "ORCA produced {v} for agent {}", view.index);
        Command::from(if v.is_finite() { v } else { Vec2::ZERO })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faca_core::params::ConflictParams;
    use faca_core::world::{Gap, Obstacle, Wall};

    fn close(a: Vec2, b: Vec2) -> bool {
        (a - b).length() < 1e-9
    }

    /// Half-plane `{v : v . normal <= offset}` as a line (admissible side
    /// on the left).
    fn half_plane(normal: Vec2, offset: f64) -> Line {
        let n = normal.normalize();
        Line {
            point: n * offset,
            // Left of the direction is -n.
            direction: n.perp(),
        }
    }

    fn violation(l: &Line, v: Vec2) -> f64 {
        det(l.direction, l.point - v)
    }

    #[test]
    fn lp2_without_lines_clips_to_the_speed_circle() {
        let mut r = Vec2::ZERO;
        assert_eq!(
            linear_program2(&[], 1.0, Vec2::new(3.0, 4.0), false, &mut r),
            0
        );
        assert!(close(r, Vec2::new(0.6, 0.8)), "{r}");
        assert_eq!(
            linear_program2(&[], 10.0, Vec2::new(3.0, 4.0), false, &mut r),
            0
        );
        assert!(close(r, Vec2::new(3.0, 4.0)), "{r}");
    }

    #[test]
    fn lp2_one_half_plane_cuts_the_optimum() {
        // x <= 1, optimum (2, 0.5): the projection (1, 0.5).
        let lines = [half_plane(Vec2::X, 1.0)];
        assert!(violation(&lines[0], Vec2::new(2.0, 0.0)) > 0.0);
        assert!(violation(&lines[0], Vec2::ZERO) < 0.0);
        let mut r = Vec2::ZERO;
        assert_eq!(
            linear_program2(&lines, 5.0, Vec2::new(2.0, 0.5), false, &mut r),
            1
        );
        assert!(close(r, Vec2::new(1.0, 0.5)), "{r}");
        // An optimum already inside is kept.
        linear_program2(&lines, 5.0, Vec2::new(-2.0, 0.5), false, &mut r);
        assert!(close(r, Vec2::new(-2.0, 0.5)), "{r}");
        // The line and the speed circle: x <= 1 with |v| <= 2 and optimum
        // (3, 3): the corner (1, sqrt 3).
        linear_program2(&lines, 2.0, Vec2::new(3.0, 3.0), false, &mut r);
        assert!(close(r, Vec2::new(1.0, 3f64.sqrt())), "{r}");
    }

    #[test]
    fn lp2_two_half_planes_give_their_corner() {
        // x <= 1 and y <= 1, optimum (3, 3): the corner (1, 1).
        let lines = [half_plane(Vec2::X, 1.0), half_plane(Vec2::Y, 1.0)];
        let mut r = Vec2::ZERO;
        assert_eq!(
            linear_program2(&lines, 10.0, Vec2::new(3.0, 3.0), false, &mut r),
            2
        );
        assert!(close(r, Vec2::new(1.0, 1.0)), "{r}");
        // Optimum (3, 0.5): only the first binds.
        linear_program2(&lines, 10.0, Vec2::new(3.0, 0.5), false, &mut r);
        assert!(close(r, Vec2::new(1.0, 0.5)), "{r}");
        // A half-plane that misses the speed circle fails LP2 on it.
        let far = [half_plane(Vec2::X, 1.0), half_plane(-Vec2::X, -5.0)];
        assert_eq!(linear_program2(&far, 2.0, Vec2::ZERO, false, &mut r), 1);
    }

    #[test]
    fn lp3_finds_the_least_violating_velocity() {
        // x <= -1 and x >= 1: infeasible; the least largest violation is
        // 1, at x = 0.
        let lines = [half_plane(Vec2::X, -1.0), half_plane(-Vec2::X, -1.0)];
        let mut r = Vec2::ZERO;
        let fail = linear_program2(&lines, 2.0, Vec2::new(0.5, 0.0), false, &mut r);
        assert_eq!(fail, 1);
        let mut proj = Vec::new();
        linear_program3(&lines, 0, fail, 2.0, &mut r, &mut proj);
        assert!(r.x.abs() < 1e-9, "{r}");
        assert!(r.length() <= 2.0 + 1e-9);
        let worst = lines
            .iter()
            .map(|l| violation(l, r))
            .fold(f64::MIN, f64::max);
        assert!((worst - 1.0).abs() < 1e-9, "{worst}");

        // With an obstacle line y >= 0.5 first, it stays hard.
        let lines = [
            half_plane(-Vec2::Y, -0.5),
            half_plane(Vec2::X, -1.0),
            half_plane(-Vec2::X, -1.0),
        ];
        let fail = linear_program2(&lines, 2.0, Vec2::ZERO, false, &mut r);
        assert!(fail < lines.len());
        linear_program3(&lines, 1, fail, 2.0, &mut r, &mut proj);
        assert!(violation(&lines[0], r) <= 1e-9, "{r}");
        assert!(r.x.abs() < 1e-9 && r.length() <= 2.0 + 1e-9, "{r}");

        // Three agent lines x <= -1, y <= -1 and x + y >= 2: the largest
        // violation is least where all three are violated equally, at
        // (a, a) with a + 1 = sqrt(2) (1 - a), a = (sqrt(2) - 1)^2.
        let lines = [
            half_plane(Vec2::X, -1.0),
            half_plane(Vec2::Y, -1.0),
            half_plane(Vec2::new(-1.0, -1.0), -2f64.sqrt()),
        ];
        let fail = linear_program2(&lines, 4.0, Vec2::ZERO, false, &mut r);
        assert!(fail < lines.len());
        linear_program3(&lines, 0, fail, 4.0, &mut r, &mut proj);
        let a = (2f64.sqrt() - 1.0).powi(2);
        assert!(close(r, Vec2::new(a, a)), "{r}");
        for l in &lines {
            assert!((violation(l, r) - (a + 1.0)).abs() < 1e-9);
        }
    }

    fn agent(pos: Vec2, goal: Vec2) -> AgentState {
        AgentState {
            id: 0,
            pos,
            vel: Vec2::ZERO,
            goal,
            radius: 0.5,
            max_speed: 2.0,
            priority: 3.0,
        }
    }

    fn neighbour(index: usize, pos: Vec2, vel: Vec2, ratio: f64) -> Neighbour {
        Neighbour {
            index,
            id: index as u32,
            pos,
            vel,
            radius: 0.5,
            arrived: false,
            conflict: true,
            priority_ratio: ratio,
        }
    }

    fn plan_with(orca: &Orca, me: &AgentState, nbs: &[Neighbour], world: &StaticWorld) -> Vec2 {
        let cp = ConflictParams::default();
        let view = AgentView {
            index: 0,
            agent: me,
            neighbours: nbs,
            world,
            conflict: &cp,
            time: 0.0,
            dt: 0.1,
        };
        orca.plan(&view, &mut ()).velocity
    }

    fn planner(world: &StaticWorld) -> Orca {
        let mut o = Orca::default();
        o.prepare(world);
        o
    }

    #[test]
    fn free_agent_goes_straight_at_preferred_speed_and_stops_at_its_goal() {
        let w = StaticWorld::default();
        let o = planner(&w);
        let me = agent(Vec2::ZERO, Vec2::new(10.0, 0.0));
        assert!(close(plan_with(&o, &me, &[], &w), Vec2::new(2.0, 0.0)));
        let slow = Orca::new(OrcaParams {
            pref_speed: Some(1.0),
            ..Default::default()
        })
        .expect("valid");
        assert!(close(plan_with(&slow, &me, &[], &w), Vec2::new(1.0, 0.0)));
        // 0.05 m from the goal with dt = 0.1: 0.5 m/s, no overshoot.
        let near = agent(Vec2::new(9.95, 0.0), Vec2::new(10.0, 0.0));
        assert!(close(plan_with(&o, &near, &[], &w), Vec2::new(0.5, 0.0)));
        let at = agent(Vec2::new(10.0, 0.0), Vec2::new(10.0, 0.0));
        assert_eq!(plan_with(&o, &at, &[], &w), Vec2::ZERO);
    }

    #[test]
    fn head_on_pair_dodges_reciprocally() {
        let w = StaticWorld::default();
        let o = planner(&w);
        let mut a = agent(Vec2::new(-3.0, 0.0), Vec2::new(10.0, 0.0));
        a.vel = Vec2::new(2.0, 0.0);
        let mut b = agent(Vec2::new(3.0, 0.0), Vec2::new(-10.0, 0.0));
        b.vel = Vec2::new(-2.0, 0.0);
        let va = plan_with(&o, &a, &[neighbour(1, b.pos, b.vel, 1.0)], &w);
        let vb = {
            let cp = ConflictParams::default();
            let nb = [neighbour(0, a.pos, a.vel, 1.0)];
            let view = AgentView {
                index: 1,
                agent: &b,
                neighbours: &nb,
                world: &w,
                conflict: &cp,
                time: 0.0,
                dt: 0.1,
            };
            o.plan(&view, &mut ()).velocity
        };
        assert!(va.y.abs() > 0.1, "a dodges: {va}");
        // Point symmetry of the situation: vb = -va.
        assert!(close(va, -vb), "{va} {vb}");
        // Both leave the velocity obstacle with their halves: the relative
        // velocity is outside the cone of the pair.
        let rel = va - vb;
        let p = b.pos - a.pos;
        let cone_half = (1.0f64 / 6.0).asin();
        let angle = rel.angle_to(p).abs();
        assert!(angle >= cone_half - 1e-6, "{angle} < {cone_half}");
    }

    #[test]
    fn responsibility_follows_priority_and_arrived_neighbours_get_all_of_it() {
        let w = StaticWorld::default();
        let o = planner(&w);
        let mut me = agent(Vec2::new(-3.0, 0.0), Vec2::new(10.0, 0.0));
        me.vel = Vec2::new(2.0, 0.0);
        let other = |ratio| neighbour(1, Vec2::new(3.0, 0.0), Vec2::new(-2.0, 0.0), ratio);
        let dev = |ratio: f64| plan_with(&o, &me, &[other(ratio)], &w).y.abs();
        let (high, equal, low) = (dev(1.0 / 3.0), dev(1.0), dev(3.0));
        // A neighbour believed higher (ratio 3) makes this agent take 3/4.
        assert!(high < equal && equal < low, "{high} {equal} {low}");
        let off = Orca::new(OrcaParams {
            priority_responsibility: false,
            ..Default::default()
        })
        .expect("valid");
        let y_off = plan_with(&off, &me, &[other(3.0)], &w).y.abs();
        assert!((y_off - equal).abs() < 1e-12);

        let mut n = other(1.0);
        assert_eq!(share(&n, true), 0.5);
        assert_eq!(share(&other(3.0), true), 0.75);
        assert_eq!(share(&other(f64::NAN), true), 0.5);
        n.arrived = true;
        n.vel = Vec2::ZERO;
        assert_eq!(share(&n, true), 1.0);
        assert_eq!(share(&n, false), 1.0);
    }

    #[test]
    fn coincident_agents_separate_without_nan() {
        let w = StaticWorld::default();
        let o = planner(&w);
        let me = agent(Vec2::ZERO, Vec2::new(10.0, 0.0));
        let v = plan_with(&o, &me, &[neighbour(1, Vec2::ZERO, Vec2::ZERO, 1.0)], &w);
        assert!(v.is_finite(), "{v}");
        // Agent 0 (lower index) moves to -x, away from agent 1.
        assert!(v.x < 0.0, "{v}");
        // A crowd of coincident agents with zero velocities.
        let nbs: Vec<Neighbour> = (1..6)
            .map(|k| neighbour(k, Vec2::ZERO, Vec2::ZERO, 1.0))
            .collect();
        assert!(plan_with(&o, &me, &nbs, &w).is_finite());
    }

    #[test]
    fn neighbour_selection_keeps_the_nearest_ties_by_index() {
        let mut list = Vec::new();
        for (d, i) in [(4.0, 7), (1.0, 3), (4.0, 2), (9.0, 1), (0.5, 9), (4.0, 5)] {
            insert_agent_neighbour(&mut list, 4, d, i, i);
        }
        let got: Vec<(f64, usize)> = list.iter().map(|e| (e.0, e.1)).collect();
        assert_eq!(got, vec![(0.5, 9), (1.0, 3), (4.0, 2), (4.0, 5)]);
        insert_agent_neighbour(&mut list, 0, 0.1, 0, 0);
        assert_eq!(list.len(), 4);
    }

    #[test]
    fn circle_polygon_circumscribes_and_is_convex_and_ccw() {
        let w = StaticWorld::new(
            vec![Obstacle {
                center: Vec2::new(1.0, 2.0),
                radius: 5.0,
            }],
            vec![],
        );
        let o = planner(&w);
        assert_eq!(o.vertices.len(), 16);
        for (k, v) in o.vertices.iter().enumerate() {
            assert!(v.convex);
            let next = &o.vertices[v.next];
            assert_eq!(o.vertices[v.previous].next, k);
            // The edge is tangent to the circle: its midpoint is at R.
            let mid = (v.point + next.point) / 2.0;
            assert!(((mid - Vec2::new(1.0, 2.0)).length() - 5.0).abs() < 1e-9);
            // Counter-clockwise: the centre is left of every edge.
            assert!(left_of(v.point, next.point, Vec2::new(1.0, 2.0)) > 0.0);
            assert!((v.direction.length() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn wall_segments_are_two_vertex_obstacles_acting_on_both_sides() {
        let w = StaticWorld::new(
            vec![],
            vec![Wall {
                from: Vec2::new(0.0, -10.0),
                to: Vec2::new(0.0, 10.0),
                gaps: vec![Gap {
                    center: Vec2::ZERO,
                    width: 1.0,
                }],
            }],
        );
        let o = planner(&w);
        assert_eq!(o.vertices.len(), 4);
        for (k, v) in o.vertices.iter().enumerate() {
            assert!(v.convex);
            assert_eq!(v.next, v.previous);
            assert_eq!(o.vertices[v.next].next, k);
            assert_eq!(v.direction, -o.vertices[v.next].direction);
        }
        // Heading straight into the solid wall from either side, the agent
        // does not move into it within the obstacle horizon.
        for side in [-1.0, 1.0] {
            let me = agent(Vec2::new(side * 1.0, 5.0), Vec2::new(-side * 10.0, 5.0));
            let v = plan_with(&o, &me, &[], &w);
            // Reaches the wall (0.5 m of free space) no sooner than tau_obst.
            assert!(-side * v.x <= 0.5 / 10.0 + 1e-9, "{side}: {v}");
        }
        // The obstacle neighbour query sees each face from its own side only.
        let mut out = Vec::new();
        o.obstacle_neighbours(Vec2::new(-1.0, 5.0), 100.0, &mut out);
        assert!(!out.is_empty());
        for &(_, k) in &out {
            let v = &o.vertices[k];
            assert!(left_of(v.point, o.vertices[v.next].point, Vec2::new(-1.0, 5.0)) < 0.0);
        }
    }

    #[test]
    fn obstacle_is_avoided_not_entered() {
        let w = StaticWorld::new(
            vec![Obstacle {
                center: Vec2::ZERO,
                radius: 2.0,
            }],
            vec![],
        );
        let o = planner(&w);
        let mut me = agent(Vec2::new(-4.0, 0.0), Vec2::new(10.0, 0.0));
        me.vel = Vec2::new(2.0, 0.0);
        let v = plan_with(&o, &me, &[], &w);
        assert!(v.y.abs() > 1e-3, "turns aside: {v}");
        // At an obstacle vertex exactly (radius 0): finite.
        let mut at = agent(o.vertices[0].point, Vec2::new(10.0, 0.0));
        at.radius = 0.0;
        assert!(plan_with(&o, &at, &[], &w).is_finite());
    }

    #[test]
    fn bad_parameters_are_refused_by_name() {
        let bad = [
            OrcaParams {
                time_horizon: 0.0,
                ..Default::default()
            },
            OrcaParams {
                neighbor_dist: f64::NAN,
                ..Default::default()
            },
            OrcaParams {
                circle_sides: 2,
                ..Default::default()
            },
            OrcaParams {
                pref_speed: Some(-1.0),
                ..Default::default()
            },
        ];
        let names = [
            "time_horizon",
            "neighbor_dist",
            "circle_sides",
            "pref_speed",
        ];
        for (p, name) in bad.iter().zip(names) {
            let e = Orca::new(p.clone()).expect_err("invalid");
            assert_eq!(e.field, name, "{e:?}");
        }
        OrcaParams::default().validate().expect("defaults valid");
    }

    #[test]
    fn params_serialise_with_defaults_and_refuse_unknown_fields() {
        let p: OrcaParams = serde_json::from_str(r#"{"time_horizon": 5.0}"#).expect("parses");
        assert_eq!(p.time_horizon, 5.0);
        assert_eq!(p.neighbor_dist, 15.0);
        assert_eq!(p.max_neighbors, 10);
        assert!(p.priority_responsibility);
        assert!(serde_json::from_str::<OrcaParams>(r#"{"tau": 5.0}"#).is_err());
        let v = Orca::default().params();
        assert_eq!(v["time_horizon_obst"], 10.0);
        assert!(v.get("pref_speed").is_none());
    }
}
