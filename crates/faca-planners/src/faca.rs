//! FACA: the paper's "roundabout" artificial potential field (method.md
//! sections 4 to 6).

use serde::{Deserialize, Serialize};

use crate::ParamError;
use faca_core::geometry::{EPS, Vec2, unit, xi};
use faca_core::planner::{AgentView, Command, Neighbour, Planner};
use faca_core::world::{GapRef, StaticWorld, Target};

/// FACA's parameters. Every field has a serde default and can be set from a
/// scenario file under `[planner.faca]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FacaParams {
    /// `kappa^A`: attractive gain (force units; only ratios between gains
    /// matter, because the force sets the heading, not the speed).
    pub k_a: f64,
    /// `phi^A < 0`: attractive spread (1/m^2). `F_A = k_a (1 - exp(phi_a d^2)) e`.
    pub phi_a: f64,
    /// `c > 0`: decay of the attraction toward a gap subgoal (1/m^2),
    /// `k_a (1 - exp(-c d^2))`.
    pub c_subgoal: f64,
    /// `kappa^R`: gain of the tangential repulsion between agents.
    pub k_r: f64,
    /// `phi^R > 0`: its spread (1/m^2), `k_r exp(-phi_r d_ij^2)`, with
    /// `d_ij` surface to surface.
    pub phi_r: f64,
    /// `kappa^O`: gain of the tangential repulsion from obstacles and walls.
    pub k_o: f64,
    /// `phi^O > 0`: its spread (1/m^2), in the distance to the boundary.
    pub phi_o: f64,
    /// Obstacles and walls act within this distance of their boundary (m).
    pub obstacle_range: f64,
    /// Below this distance to the final goal the agent slows down
    /// proportionally (m).
    pub slow_radius: f64,
    /// `y_min`: least yield factor, the slowest a robot goes (as a fraction
    /// of `v_max`) when giving way to a higher-priority one.
    pub yield_min: f64,
    /// Exponent `k` of the yield factor `y = clamp((rho_hat_i /
    /// rho_hat_max)^k, y_min, 1)`; 1 is method.md's rule.
    pub yield_exponent: f64,
    /// `beta_max`: the largest smoothing weight on the previous velocity.
    pub beta_max: f64,
    /// Length over which smoothing fades with the distance to the nearest
    /// obstacle or wall, `beta = beta_max exp(-dist / blend_length)` (m).
    pub blend_length: f64,
    /// Largest heading change per second (rad/s); none if absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_turn_rate: Option<f64>,
    /// Gap queue (the option method.md section 6 allows): within this
    /// distance of the gap centre an agent follows the agents ahead of it
    /// in the queue (m). 0 disables the queue.
    pub queue_range: f64,
    /// In the queue, the follower stops at this surface distance from an
    /// agent ahead (m) ...
    pub queue_stop: f64,
    /// ... and goes at full speed from this distance on (m).
    pub queue_spacing: f64,
    /// Agent guard (a departure from the paper, see [`Faca`]): the least
    /// surface distance kept from other agents within one step, assuming
    /// they keep their velocity and take half the responsibility (m).
    /// Negative disables it.
    pub agent_clearance: f64,
    /// Contact guard (a departure from the paper, see [`Faca`]): the least
    /// distance the agent keeps from obstacle and wall boundaries (m).
    /// Negative disables the guard.
    pub clearance: f64,
}

impl Default for FacaParams {
    fn default() -> Self {
        Self {
            k_a: 1.0,
            phi_a: -0.5,
            c_subgoal: 0.5,
            k_r: 2.0,
            phi_r: 0.1,
            k_o: 1.5,
            phi_o: 0.5,
            obstacle_range: 3.0,
            slow_radius: 1.0,
            yield_min: 0.2,
            yield_exponent: 1.0,
            beta_max: 0.6,
            blend_length: 1.0,
            max_turn_rate: None,
            queue_range: 3.0,
            queue_stop: 0.3,
            queue_spacing: 1.0,
            agent_clearance: 0.15,
            clearance: 0.02,
        }
    }
}

impl FacaParams {
    /// Refuses parameters the method cannot use, naming the field.
    pub fn validate(&self) -> Result<(), ParamError> {
        let checks: [(&str, f64, bool); 16] = [
            (
                "yield_exponent",
                self.yield_exponent,
                self.yield_exponent >= 0.0,
            ),
            ("k_a", self.k_a, self.k_a > 0.0),
            ("phi_a", self.phi_a, self.phi_a < 0.0),
            ("c_subgoal", self.c_subgoal, self.c_subgoal > 0.0),
            ("k_r", self.k_r, self.k_r >= 0.0),
            ("phi_r", self.phi_r, self.phi_r > 0.0),
            ("k_o", self.k_o, self.k_o >= 0.0),
            ("phi_o", self.phi_o, self.phi_o > 0.0),
            (
                "obstacle_range",
                self.obstacle_range,
                self.obstacle_range >= 0.0,
            ),
            ("slow_radius", self.slow_radius, self.slow_radius >= 0.0),
            (
                "yield_min",
                self.yield_min,
                (0.0..=1.0).contains(&self.yield_min),
            ),
            (
                "beta_max",
                self.beta_max,
                (0.0..1.0).contains(&self.beta_max),
            ),
            ("blend_length", self.blend_length, self.blend_length > 0.0),
            ("queue_range", self.queue_range, self.queue_range >= 0.0),
            ("queue_stop", self.queue_stop, self.queue_stop >= 0.0),
            (
                "queue_spacing",
                self.queue_spacing,
                self.queue_spacing > self.queue_stop,
            ),
        ];
        crate::check_ranges(&checks)?;
        if let Some(r) = self.max_turn_rate
            && !(r.is_finite() && r > 0.0)
        {
            return Err(ParamError::new("max_turn_rate", r, "must be > 0"));
        }
        for (name, v) in [
            ("agent_clearance", self.agent_clearance),
            ("clearance", self.clearance),
        ] {
            if !v.is_finite() {
                return Err(ParamError::new(name, v, "is not finite"));
            }
        }
        Ok(())
    }
}

/// The FACA planner.
///
/// Per step, for agent `i` with target `g` (goal, or the gap centre while
/// its straight path still crosses a wall):
///
/// 1. `F = F_A + sum_j F_R(j) + sum_o F_O(o)`, with the exponential
///    attraction, the tangential repulsion `xi u_ij` scaled by the believed
///    priority ratio `rho_hat_j / rho_hat_i` (only for neighbours in
///    conflict) and the tangential obstacle/wall terms signed toward the
///    target.
/// 2. Heading `theta* = atan2(F)`; speed `v_max min(1, d/slow_radius) y`
///    with the yield factor `y = clamp(1 / max_j ratio_j, y_min, 1)`.
/// 3. Smoothing `v = beta v_prev + (1 - beta) v_cmd`, `beta` growing near
///    obstacles and walls; `|v| <= v_max`.
///
/// Departures from method.md, all documented in the README:
/// - A **contact guard** ([`faca_core::world::StaticWorld::guard_velocity`])
///   limits the velocity component into an obstacle or wall so the agent
///   never enters one. A purely tangential field cannot stop an agent whose
///   target lies behind a boundary from drifting into it; the guard only
///   removes inward motion within one step of contact. Set `clearance < 0`
///   to disable it.
/// - Distances in the exponentials are surface to surface (they equal the
///   paper's centre distances for point agents).
/// - The slow-down near the target uses the distance to the final goal, not
///   to a gap subgoal, so agents do not brake in front of a gap.
#[derive(Debug, Clone, Default)]
pub struct Faca {
    /// Parameters.
    pub params: FacaParams,
}

impl Faca {
    /// FACA with the given parameters (validated).
    pub fn new(params: FacaParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self { params })
    }

    /// The total force on the agent and the largest believed priority ratio
    /// among neighbours in conflict.
    pub fn force(&self, view: &AgentView<'_>) -> (Vec2, f64, f64) {
        let target = view.world.route_target(view.agent.pos, view.agent.goal);
        self.force_to(view, target)
    }

    fn force_to(&self, view: &AgentView<'_>, target: Target) -> (Vec2, f64, f64) {
        let p = &self.params;
        let me = view.agent;
        let to = target.point - me.pos;
        let d = to.length();
        let e = unit(to).unwrap_or(Vec2::ZERO);
        // Toward a gap the pull must not fade at the gap itself, or the agent
        // hovers at the wall: its strength follows the remaining route
        // length through the gap, |w - s| + |g - w|.
        let (spread, reach) = if target.is_subgoal() {
            (-p.c_subgoal, d + (me.goal - target.point).length())
        } else {
            (p.phi_a, d)
        };
        let mut f = e * (p.k_a * (1.0 - (spread * reach * reach).exp()));

        let mut max_ratio = 1.0_f64;
        let mut f_r = Vec2::ZERO;
        for n in view.neighbours.iter().filter(|n| n.conflict) {
            let rel = me.pos - n.pos;
            max_ratio = max_ratio.max(n.priority_ratio);
            if self.both_queued(view, target, n) || self.ahead_in_queue(view, n) {
                // The queue orders them (the one behind waits); swirling at
                // the gap mouth would not.
                continue;
            }
            // Coincident agents: a fixed direction by index order.
            let u = unit(rel).unwrap_or(if view.index < n.index {
                Vec2::X
            } else {
                -Vec2::X
            });
            let dij = (rel.length() - me.radius - n.radius).max(0.0);
            // Beyond 1 / y_min a higher priority changes nothing more, as
            // with the yield; uncapped, a ratio of 40 (priorities are drawn
            // down to 0.1) would pin a robot against any wall.
            let ratio = n.priority_ratio.min(1.0 / p.yield_min.max(EPS));
            f_r += xi(u) * (ratio * p.k_r * (-p.phi_r * dij * dij).exp());
        }

        // The nearest boundary within range and its outward normal.
        let mut contact: Option<(f64, Vec2)> = None;
        let mut touch = |dist: f64, normal: Vec2| {
            if dist <= p.obstacle_range && contact.is_none_or(|(d, _)| dist < d) {
                contact = Some((dist, normal));
            }
        };
        let mut nearest = f64::INFINITY;
        for o in view.world.obstacles() {
            let rel = me.pos - o.center;
            let dist = rel.length() - o.radius - me.radius;
            nearest = nearest.min(dist);
            if dist > p.obstacle_range {
                continue;
            }
            let normal = unit(rel).unwrap_or(Vec2::X);
            touch(dist, normal);
            let tangent = normal.perp();
            let s = tangent.dot(e);
            // Round the side that leads to the target; a tie goes the way
            // `xi` turns.
            let sign = if s.abs() > EPS {
                s.signum()
            } else if tangent.dot(xi(normal)) >= 0.0 {
                1.0
            } else {
                -1.0
            };
            f += tangent * (sign * p.k_o * (-p.phi_o * dist * dist).exp());
        }
        for seg in view.world.solid_segments() {
            let q = seg.nearest_point(me.pos);
            let dist = (me.pos - q).length() - me.radius;
            nearest = nearest.min(dist);
            if dist > p.obstacle_range {
                continue;
            }
            // Along the wall toward the target, scaled by how much the target
            // lies along the wall: full strength when the wall stands between
            // the agent and its target at an angle, none when the target (a
            // gap) lies straight ahead through it.
            let t = seg.direction();
            touch(dist, unit(me.pos - q).unwrap_or(xi(t)));
            f += t * (t.dot(e) * p.k_o * (-p.phi_o * dist * dist).exp());
        }
        // Next to an obstacle or wall a robot can dodge along it, not into
        // it: drop the inward part of the pairwise repulsion.
        if let Some((_, n)) = contact {
            let inward = f_r.dot(n);
            if inward < 0.0 {
                f_r -= n * inward;
            }
        }
        (f + f_r, max_ratio, nearest)
    }
}

/// One robot as the gap queue sees it.
#[derive(Debug, Clone, Copy)]
struct InQueue {
    index: usize,
    pos: Vec2,
    vel: Vec2,
}

impl Faca {
    /// Whether `a` goes before `b` through `gap`: `a` has come through
    /// already (it is on the other side of the wall from `b` and moving away
    /// from it), or it is nearer the gap centre (ties by index). A robot on
    /// the far side that is still approaching queues like everyone else, so
    /// two-way traffic takes turns instead of each side waiting for the
    /// other.
    fn precedes(world: &StaticWorld, gap: GapRef, a: InQueue, b: InQueue) -> bool {
        let line = world.walls()[gap.wall].line();
        let (side_a, side_b) = (line.side(a.pos), line.side(b.pos));
        if side_a * side_b < 0.0 {
            let away = xi(line.direction()) * -side_a.signum();
            if a.vel.dot(away) > 0.0 {
                return true;
            }
        }
        let (da, db) = ((a.pos - gap.center).length(), (b.pos - gap.center).length());
        da < db || (da == db && a.index < b.index)
    }

    fn me(view: &AgentView<'_>) -> InQueue {
        InQueue {
            index: view.index,
            pos: view.agent.pos,
            vel: view.agent.vel,
        }
    }

    fn them(n: &Neighbour) -> InQueue {
        InQueue {
            index: n.index,
            pos: n.pos,
            vel: n.vel,
        }
    }

    /// True when this agent goes before `n` in the queue of the gap `n` is
    /// waiting at (the gap nearest to `n`, whose target this agent cannot
    /// know), so `n` waits for it and it need not dodge `n`.
    fn ahead_in_queue(&self, view: &AgentView<'_>, n: &Neighbour) -> bool {
        let r = self.params.queue_range;
        if r <= 0.0 {
            return false;
        }
        match view.world.nearest_gap(n.pos) {
            Some(gap) if (n.pos - gap.center).length() <= r => {
                Self::precedes(view.world, gap, Self::me(view), Self::them(n))
            }
            _ => false,
        }
    }

    /// True when this agent and `n` both stand in the queue zone of the gap
    /// this agent is bound for.
    fn both_queued(&self, view: &AgentView<'_>, target: Target, n: &Neighbour) -> bool {
        let r = self.params.queue_range;
        target.gap.is_some_and(|g| {
            r > 0.0 && (view.agent.pos - g.center).length() <= r && (n.pos - g.center).length() <= r
        })
    }

    /// Speed factor from the gap queue: 1 unless a robot that goes before
    /// this one is closer than `queue_spacing`; 0 at `queue_stop`.
    ///
    /// The queue is first come, first served. Ordering it by believed
    /// priority instead would make a robot already in the gap stop for one
    /// still approaching, which blocks the gap; priority acts through the
    /// yield factor while the robots approach.
    fn queue_factor(&self, view: &AgentView<'_>, target: Target) -> f64 {
        let p = &self.params;
        let Some(gap) = target.gap else {
            return 1.0;
        };
        if p.queue_range <= 0.0 || (view.agent.pos - gap.center).length() > p.queue_range {
            return 1.0;
        }
        let mut factor = 1.0_f64;
        for n in view.neighbours.iter().filter(|n| !n.arrived) {
            if (n.pos - gap.center).length() > p.queue_range + p.queue_spacing
                || !Self::precedes(view.world, gap, Self::them(n), Self::me(view))
            {
                continue;
            }
            let d = (view.agent.pos - n.pos).length() - view.agent.radius - n.radius;
            let f = ((d - p.queue_stop) / (p.queue_spacing - p.queue_stop)).clamp(0.0, 1.0);
            factor = factor.min(f);
        }
        factor
    }

    /// Agent guard: limits this agent's own approach speed toward each
    /// close neighbour to half of what keeps their surface distance at least
    /// `agent_clearance` after one step (all of it for an arrived neighbour,
    /// which stands still). Every agent running the same guard bounds the
    /// pair's closing speed whatever the other does, without trusting
    /// anybody's velocity to stay the same. Like the contact guard it acts
    /// only within a step of contact; elsewhere the field alone decides.
    fn guard_agents(&self, view: &AgentView<'_>, mut v: Vec2) -> Vec2 {
        let me = view.agent;
        let dt = view.dt;
        let keep = self.params.agent_clearance;
        // A second pass catches what fixing one neighbour did to another.
        for _ in 0..2 {
            for n in view.neighbours {
                let rel = me.pos - n.pos;
                let gap = rel.length() - me.radius - n.radius;
                if gap > 2.0 * me.max_speed * dt + keep {
                    continue;
                }
                let normal = unit(rel).unwrap_or(if view.index < n.index {
                    Vec2::X
                } else {
                    -Vec2::X
                });
                let share = if n.arrived { 1.0 } else { 0.5 };
                let allowed = share * (gap - keep).max(0.0) / dt;
                let approach = -v.dot(normal);
                if approach > allowed {
                    v += normal * (approach - allowed);
                }
            }
        }
        v.clamp_length_max(me.max_speed)
    }
}

impl Planner for Faca {
    type Memory = ();

    fn name(&self) -> &str {
        "faca"
    }

    fn params(&self) -> serde_json::Value {
        serde_json::to_value(&self.params).unwrap_or_default()
    }

    fn plan(&self, view: &AgentView<'_>, _: &mut ()) -> Command {
        let p = &self.params;
        let me = view.agent;
        let target = view.world.route_target(me.pos, me.goal);
        let (f, max_ratio, nearest) = self.force_to(view, target);
        let goal_dist = (me.goal - me.pos).length();
        if goal_dist <= EPS {
            return Vec2::ZERO.into();
        }
        let mut heading = if f.length() > EPS {
            f.y.atan2(f.x)
        } else {
            let to = me.goal - me.pos;
            to.y.atan2(to.x)
        };
        if let Some(rate) = p.max_turn_rate
            && me.vel.length() > EPS
        {
            let current = me.vel.y.atan2(me.vel.x);
            let mut delta = heading - current;
            delta = (delta + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            let max = rate * view.dt;
            heading = current + delta.clamp(-max, max);
        }
        let y = (1.0 / max_ratio)
            .powf(p.yield_exponent)
            .clamp(p.yield_min, 1.0);
        let slow = if p.slow_radius > 0.0 {
            (goal_dist / p.slow_radius).min(1.0)
        } else {
            1.0
        };
        let dir = Vec2::new(heading.cos(), heading.sin());
        let speed = me.max_speed * slow * y * self.queue_factor(view, target);
        let cmd = dir * speed;
        let beta = if nearest.is_finite() {
            p.beta_max * (-nearest.max(0.0) / p.blend_length).exp()
        } else {
            0.0
        };
        let mut v = (me.vel * beta + cmd * (1.0 - beta)).clamp_length_max(me.max_speed);
        if p.agent_clearance >= 0.0 {
            v = self.guard_agents(view, v);
        }
        if p.clearance >= 0.0 {
            v = view
                .world
                .guard_velocity(me.pos, v, me.radius, p.clearance, view.dt);
        }
        v.into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faca_core::params::ConflictParams;
    use faca_core::planner::{AgentState, Neighbour};
    use faca_core::world::StaticWorld;

    fn agent(pos: Vec2, goal: Vec2) -> AgentState {
        AgentState {
            id: 0,
            pos,
            vel: Vec2::ZERO,
            goal,
            radius: 0.0,
            max_speed: 2.0,
            priority: 3.0,
        }
    }

    fn neighbour(pos: Vec2, ratio: f64) -> Neighbour {
        Neighbour {
            index: 1,
            id: 1,
            pos,
            vel: Vec2::ZERO,
            radius: 0.0,
            arrived: false,
            conflict: true,
            priority_ratio: ratio,
        }
    }

    fn plan(me: &AgentState, nbs: &[Neighbour], world: &StaticWorld) -> Vec2 {
        let cp = ConflictParams::default();
        let view = AgentView {
            index: 0,
            agent: me,
            neighbours: nbs,
            world,
            conflict: &cp,
            time: 0.0,
            dt: 0.05,
        };
        Faca::default().plan(&view, &mut ()).velocity
    }

    #[test]
    fn attraction_is_exponential_and_zero_at_the_goal() {
        let w = StaticWorld::default();
        let me = agent(Vec2::ZERO, Vec2::new(2.0, 0.0));
        let cp = ConflictParams::default();
        let view = AgentView {
            index: 0,
            agent: &me,
            neighbours: &[],
            world: &w,
            conflict: &cp,
            time: 0.0,
            dt: 0.05,
        };
        let (f, _, _) = Faca::default().force(&view);
        assert!((f.x - (1.0 - (-0.5f64 * 4.0).exp())).abs() < 1e-12 && f.y == 0.0);
        let at_goal = agent(Vec2::new(2.0, 0.0), Vec2::new(2.0, 0.0));
        assert_eq!(plan(&at_goal, &[], &w), Vec2::ZERO);
    }

    #[test]
    fn repulsion_is_tangential_and_scaled_by_priority() {
        let w = StaticWorld::default();
        let me = agent(Vec2::ZERO, Vec2::new(10.0, 0.0));
        // Neighbour straight ahead: u_ij = -x, xi(-x) = +y: turn left.
        let v = plan(&me, &[neighbour(Vec2::new(1.0, 0.0), 1.0)], &w);
        assert!(v.y > 0.0, "{v}");
        let stronger = plan(&me, &[neighbour(Vec2::new(1.0, 0.0), 3.0)], &w);
        assert!(
            stronger.y / stronger.x > v.y / v.x,
            "more deviation for a higher-priority neighbour"
        );
        // ... and the lower-priority agent yields speed.
        assert!(
            (stronger.length() - 2.0 / 3.0).abs() < 1e-9,
            "{}",
            stronger.length()
        );
    }

    #[test]
    fn no_nan_for_coincident_agents() {
        let w = StaticWorld::default();
        let me = agent(Vec2::ZERO, Vec2::new(10.0, 0.0));
        let v = plan(&me, &[neighbour(Vec2::ZERO, 1.0)], &w);
        assert!(v.is_finite() && v.length() > 0.0, "{v}");
    }

    #[test]
    fn bad_parameters_are_refused() {
        let p = FacaParams {
            phi_a: 0.5,
            ..Default::default()
        };
        assert_eq!(p.validate().map_err(|e| e.field), Err("phi_a"));
    }
}
