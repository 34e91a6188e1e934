//! The static world: circular obstacles and walls with gaps, and the
//! geometric queries every planner shares (subgoals through gaps, nearest
//! boundary, a contact guard against walking into walls).

use serde::{Deserialize, Serialize};

use crate::geometry::{EPS, Segment, Vec2, unit, xi};

/// A circular obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    /// Centre `mu` (m).
    pub center: Vec2,
    /// Radius `R` (m).
    pub radius: f64,
}

/// An opening in a wall. Its centre is the subgoal of agents that must pass.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gap {
    /// Centre of the opening, a point on the wall (m).
    pub center: Vec2,
    /// Width `z` of the opening along the wall (m).
    pub width: f64,
}

/// A straight wall from `from` to `to`, solid except at its gaps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wall {
    /// One end (m).
    pub from: Vec2,
    /// The other end (m).
    pub to: Vec2,
    /// Openings along the wall.
    #[serde(default)]
    pub gaps: Vec<Gap>,
}

impl Wall {
    /// The wall's full line segment, gaps included.
    pub fn line(&self) -> Segment {
        Segment::new(self.from, self.to)
    }

    /// Intervals `[lo, hi]` (m along the wall from `from`) covered by gaps,
    /// sorted.
    pub fn gap_intervals(&self) -> Vec<(f64, f64)> {
        let line = self.line();
        let dir = line.direction();
        let mut out: Vec<(f64, f64)> = self
            .gaps
            .iter()
            .map(|g| {
                let c = (g.center - self.from).dot(dir);
                (c - g.width / 2.0, c + g.width / 2.0)
            })
            .collect();
        out.sort_by(|a, b| a.0.total_cmp(&b.0));
        out
    }

    /// The solid parts of the wall.
    pub fn solid_segments(&self) -> Vec<Segment> {
        let line = self.line();
        let dir = line.direction();
        let len = line.length();
        let mut out = Vec::new();
        let mut at = 0.0_f64;
        for (lo, hi) in self.gap_intervals() {
            let lo = lo.clamp(0.0, len);
            if lo > at + EPS {
                out.push(Segment::new(self.from + dir * at, self.from + dir * lo));
            }
            at = at.max(hi.clamp(0.0, len));
        }
        if len > at + EPS {
            out.push(Segment::new(self.from + dir * at, self.to));
        }
        out
    }
}

/// Where an agent is heading this step: its goal, or the centre of the gap
/// it must pass first (method.md section 6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// The point to steer to (m).
    pub point: Vec2,
    /// The gap the agent is bound for, while it is on the near side of that
    /// gap's wall; `None` when `point` is the goal.
    pub gap: Option<GapRef>,
}

/// A gap, by its centre and the index of its wall in [`StaticWorld::walls`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GapRef {
    /// Centre of the gap (m).
    pub center: Vec2,
    /// Index of the wall that holds it.
    pub wall: usize,
}

impl Target {
    /// True when the agent steers for a gap rather than its goal.
    pub fn is_subgoal(&self) -> bool {
        self.gap.is_some()
    }
}

/// A wall line crossing made by one step of motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallCrossing {
    /// Index of the wall in [`StaticWorld::walls`].
    pub wall: usize,
    /// Where the wall line was crossed (m).
    pub point: Vec2,
    /// True when the crossing point lies in one of the wall's gaps.
    pub through_gap: bool,
}

/// The static part of a world, with derived solid wall segments.
#[derive(Debug, Clone, Default)]
pub struct StaticWorld {
    obstacles: Vec<Obstacle>,
    walls: Vec<Wall>,
    solid: Vec<Segment>,
}

impl StaticWorld {
    /// Builds the world. Geometry is assumed validated (see
    /// [`crate::scenario::Scenario::validate`]).
    pub fn new(obstacles: Vec<Obstacle>, walls: Vec<Wall>) -> Self {
        let solid = walls.iter().flat_map(Wall::solid_segments).collect();
        Self {
            obstacles,
            walls,
            solid,
        }
    }

    /// Circular obstacles.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// Walls, gaps included.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }

    /// The solid parts of all walls.
    pub fn solid_segments(&self) -> &[Segment] {
        &self.solid
    }

    /// Total width of all gaps (m): the `z` of the flow rate.
    pub fn total_gap_width(&self) -> f64 {
        self.walls
            .iter()
            .flat_map(|w| &w.gaps)
            .map(|g| g.width)
            .sum()
    }

    /// True when some wall has a gap.
    pub fn has_gaps(&self) -> bool {
        self.walls.iter().any(|w| !w.gaps.is_empty())
    }

    /// The point an agent at `pos` bound for `goal` steers to: if the
    /// straight path crosses a wall that has gaps, the centre of the gap
    /// nearest to the first such crossing (or, within one gap width of that
    /// centre, a point half a gap width through it); otherwise the goal.
    /// Stateless, so an agent switches to its goal as soon as it is past the
    /// wall line.
    pub fn route_target(&self, pos: Vec2, goal: Vec2) -> Target {
        let mut best: Option<(f64, Vec2, GapRef)> = None;
        for (wi, wall) in self.walls.iter().enumerate() {
            if wall.gaps.is_empty() {
                continue;
            }
            let line = wall.line();
            // Strictly on opposite sides: an agent on the line counts as past it.
            let (sp, sg) = (line.side(pos), line.side(goal));
            if sp.abs() <= 1e-9 || sp * sg >= 0.0 {
                continue;
            }
            let Some((_, t)) = line.crossing(pos, goal) else {
                continue;
            };
            if best.is_some_and(|(bt, _, _)| bt <= t) {
                continue;
            }
            let hit = pos + (goal - pos) * t;
            let gap = wall.gaps.iter().min_by(|a, b| {
                (a.center - hit)
                    .length_squared()
                    .total_cmp(&(b.center - hit).length_squared())
            });
            if let Some(g) = gap {
                // In the mouth of the gap the centre itself, which lies on the
                // wall line, is no longer a useful aim: it would only draw the
                // agent sideways. Aim half a gap width through instead.
                let mut aim = g.center;
                if (pos - g.center).length() <= g.width {
                    let n = crate::geometry::xi(line.direction()) * -sg.signum();
                    aim += n * (g.width / 2.0);
                }
                best = Some((
                    t,
                    aim,
                    GapRef {
                        center: g.center,
                        wall: wi,
                    },
                ));
            }
        }
        match best {
            Some((_, point, gap)) => Target {
                point,
                gap: Some(gap),
            },
            None => Target {
                point: goal,
                gap: None,
            },
        }
    }

    /// The point to steer to: [`StaticWorld::route_target`]'s when
    /// `subgoals` is on, the goal itself otherwise (for planners that can
    /// switch the gap subgoals off).
    pub fn steer_point(&self, pos: Vec2, goal: Vec2, subgoals: bool) -> Vec2 {
        if subgoals {
            self.route_target(pos, goal).point
        } else {
            goal
        }
    }

    /// The gap nearest to `p`, if any wall has one.
    pub fn nearest_gap(&self, p: Vec2) -> Option<GapRef> {
        self.walls
            .iter()
            .enumerate()
            .flat_map(|(wall, w)| {
                w.gaps.iter().map(move |g| GapRef {
                    center: g.center,
                    wall,
                })
            })
            .min_by(|a, b| {
                (a.center - p)
                    .length_squared()
                    .total_cmp(&(b.center - p).length_squared())
            })
    }

    /// Distance from a disc (centre `pos`, radius `radius`) to the nearest
    /// obstacle or solid wall boundary (m); `f64::INFINITY` in an empty world.
    pub fn nearest_boundary_distance(&self, pos: Vec2, radius: f64) -> f64 {
        let obs = self
            .obstacles
            .iter()
            .map(|o| (pos - o.center).length() - o.radius - radius);
        let walls = self.solid.iter().map(|s| s.distance(pos) - radius);
        obs.chain(walls).fold(f64::INFINITY, f64::min)
    }

    /// The first wall line that the motion `from -> to` crosses, if any.
    pub fn wall_crossing(&self, from: Vec2, to: Vec2) -> Option<WallCrossing> {
        let mut best: Option<(f64, WallCrossing)> = None;
        for (wi, wall) in self.walls.iter().enumerate() {
            let line = wall.line();
            let Some((s, t)) = line.crossing(from, to) else {
                continue;
            };
            if best.is_some_and(|(bt, _)| bt <= t) {
                continue;
            }
            let along = s * line.length();
            let through_gap = wall
                .gap_intervals()
                .iter()
                .any(|&(lo, hi)| along >= lo && along <= hi);
            let point = from + (to - from) * t;
            best = Some((
                t,
                WallCrossing {
                    wall: wi,
                    point,
                    through_gap,
                },
            ));
        }
        best.map(|(_, c)| c)
    }

    /// Contact guard: limits the part of `vel` that points into any obstacle
    /// or solid wall so that within one step `dt` the disc (centre `pos`,
    /// radius `radius`) stays at least `clearance` from it. Motion along or
    /// away from a boundary is untouched. This is a safety filter, not part of
    /// the paper's field; see the planner docs for where it is used.
    pub fn guard_velocity(
        &self,
        pos: Vec2,
        mut vel: Vec2,
        radius: f64,
        clearance: f64,
        dt: f64,
    ) -> Vec2 {
        let reach = vel.length() * dt + radius + clearance;
        let mut limit = |nearest: Vec2, boundary_gap: f64, id_hint: Vec2| {
            // boundary_gap: free distance from the disc to the boundary.
            if boundary_gap > reach {
                return;
            }
            let n = unit(pos - nearest).unwrap_or(id_hint);
            let inward = -vel.dot(n);
            let allowed = (boundary_gap - clearance).max(0.0) / dt;
            if inward > allowed {
                vel += n * (inward - allowed);
            }
        };
        for o in &self.obstacles {
            let n = unit(pos - o.center).unwrap_or(Vec2::X);
            let nearest = o.center + n * o.radius;
            let gap = (pos - o.center).length() - o.radius - radius;
            limit(nearest, gap, n);
        }
        for s in &self.solid {
            let nearest = s.nearest_point(pos);
            let gap = (pos - nearest).length() - radius;
            limit(nearest, gap, xi(s.direction()));
        }
        vel
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gap_world() -> StaticWorld {
        StaticWorld::new(
            vec![],
            vec![Wall {
                from: Vec2::new(0.0, -10.0),
                to: Vec2::new(0.0, 10.0),
                gaps: vec![Gap {
                    center: Vec2::ZERO,
                    width: 1.0,
                }],
            }],
        )
    }

    #[test]
    fn solid_segments_leave_the_gap_open() {
        let w = gap_world();
        let s = w.solid_segments();
        assert_eq!(s.len(), 2);
        assert!((s[0].b.y + 0.5).abs() < 1e-12);
        assert!((s[1].a.y - 0.5).abs() < 1e-12);
        assert_eq!(w.total_gap_width(), 1.0);
    }

    #[test]
    fn subgoal_until_past_the_wall() {
        let w = gap_world();
        let goal = Vec2::new(5.0, 3.0);
        let before = w.route_target(Vec2::new(-5.0, 4.0), goal);
        assert_eq!(before.gap.map(|g| g.center), Some(Vec2::ZERO));
        assert_eq!(before.point, Vec2::ZERO);
        // In the gap's mouth it aims through the gap.
        let mouth = w.route_target(Vec2::new(-0.3, 0.2), goal);
        assert_eq!(mouth.gap.map(|g| (g.center, g.wall)), Some((Vec2::ZERO, 0)));
        assert_eq!(mouth.point, Vec2::new(0.5, 0.0));
        let after = w.route_target(Vec2::new(0.1, 0.0), goal);
        assert!(!after.is_subgoal());
        assert_eq!(after.point, goal);
    }

    #[test]
    fn crossings_tell_gap_from_wall() {
        let w = gap_world();
        let through = w
            .wall_crossing(Vec2::new(-0.1, 0.2), Vec2::new(0.1, 0.2))
            .expect("crosses");
        assert!(through.through_gap);
        let bad = w
            .wall_crossing(Vec2::new(-0.1, 3.0), Vec2::new(0.1, 3.0))
            .expect("crosses");
        assert!(!bad.through_gap);
        assert!(
            w.wall_crossing(Vec2::new(-1.0, 3.0), Vec2::new(-0.5, 3.0))
                .is_none()
        );
    }

    #[test]
    fn guard_stops_motion_into_a_wall_but_not_along_it() {
        let w = gap_world();
        let pos = Vec2::new(-0.05, 3.0);
        let v = w.guard_velocity(pos, Vec2::new(2.0, 1.0), 0.0, 0.02, 0.1);
        assert!((v.x - 0.3).abs() < 1e-9, "inward speed limited: {v}");
        assert_eq!(v.y, 1.0);
        let away = w.guard_velocity(pos, Vec2::new(-2.0, 1.0), 0.0, 0.02, 0.1);
        assert_eq!(away, Vec2::new(-2.0, 1.0));
    }

    #[test]
    fn nearest_boundary_in_empty_world_is_infinite() {
        let w = StaticWorld::default();
        assert!(w.nearest_boundary_distance(Vec2::ZERO, 0.0).is_infinite());
    }
}
