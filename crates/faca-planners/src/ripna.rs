//! RIPNA: reactive inverse proportional navigation (George & Ghose 2009),
//! the paper's third baseline (method.md section 11).
//!
//! Each robot flies at (nearly) constant speed and steers by a lateral
//! acceleration. Among its neighbours it finds the most threatening one:
//! the smallest zero-effort miss distance (ZEM, the miss distance if nobody
//! manoeuvres) below the protection radius, with a time to go inside the
//! window. Circular obstacles are treated as standing robots, in a separate
//! pool; when both a robot and an obstacle threaten, the one with the
//! shorter time to go is answered first. It then
//! turns **against** the rotation of the line of sight (LOS), the inverse of
//! proportional navigation, so that the LOS turns faster and the miss grows:
//!
//! `a = -N V_c lambda_dot`, with `V_c` the closing speed and `lambda_dot`
//! the LOS rate; a LOS rate below `los_rate_min` (a collision course) is
//! replaced by `los_rate_min` with a fixed sign (the robot turns right), and
//! the turn rate `a / V` is bounded by `max_turn_rate`. With no threat the
//! robot turns back toward its target at the same bounded rate. RIPNA has
//! no notion of priority; negotiation does not change it.
//!
//! For the paper's constrained scenarios two things are borrowed from the
//! other planners and documented: the gap subgoals (`route_target`) and the
//! contact guard against walls and obstacles (`guard`), without which a
//! constant-speed robot slides through a wall it cannot see as a threat.

use serde::{Deserialize, Serialize};

use crate::ParamError;
use faca_core::geometry::{EPS, Vec2, unit};
use faca_core::planner::{AgentView, Command, Planner};

/// RIPNA parameters (`[planner.ripna]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RipnaParams {
    /// `N`: navigation constant (dimensionless).
    pub nav_constant: f64,
    /// Protection radius: a predicted miss below this (surface to surface)
    /// is a threat (m).
    pub protection_radius: f64,
    /// Only threats whose time to go is within this window count (s).
    pub time_window: f64,
    /// LOS rates below this are a collision course: the robot then turns
    /// right at this rate's command (rad/s).
    pub los_rate_min: f64,
    /// Largest turn rate (rad/s).
    pub max_turn_rate: f64,
    /// Gain of the heading controller back to the target (1/s).
    pub heading_gain: f64,
    /// Below this distance to the final goal the robot slows down (m).
    pub slow_radius: f64,
    /// Aim for gap centres first (as the other planners do).
    pub subgoals: bool,
    /// Least distance kept from walls and obstacles by the contact guard
    /// (m); negative disables the guard.
    pub clearance: f64,
}

impl Default for RipnaParams {
    fn default() -> Self {
        Self {
            nav_constant: 3.0,
            protection_radius: 1.0,
            time_window: 5.0,
            los_rate_min: 0.05,
            max_turn_rate: 2.0,
            heading_gain: 2.0,
            slow_radius: 1.0,
            subgoals: true,
            clearance: 0.02,
        }
    }
}

impl RipnaParams {
    /// Refuses parameters the method cannot use, naming the field.
    pub fn validate(&self) -> Result<(), ParamError> {
        let checks = [
            ("nav_constant", self.nav_constant, self.nav_constant > 0.0),
            (
                "protection_radius",
                self.protection_radius,
                self.protection_radius > 0.0,
            ),
            ("time_window", self.time_window, self.time_window > 0.0),
            ("los_rate_min", self.los_rate_min, self.los_rate_min > 0.0),
            (
                "max_turn_rate",
                self.max_turn_rate,
                self.max_turn_rate > 0.0,
            ),
            ("heading_gain", self.heading_gain, self.heading_gain > 0.0),
            ("slow_radius", self.slow_radius, self.slow_radius >= 0.0),
            ("clearance", self.clearance, true),
        ];
        crate::check_ranges(&checks)?;
        Ok(())
    }
}

/// The RIPNA planner. Its memory is the robot's heading (rad).
#[derive(Debug, Clone, Default)]
pub struct Ripna {
    /// Parameters.
    pub params: RipnaParams,
}

/// A threat: its ZEM and the commanded turn rate against it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Threat {
    /// Zero-effort miss distance, surface to surface (m).
    pub zem: f64,
    /// Time to go to the closest approach (s).
    pub t_go: f64,
    /// Line-of-sight rate (rad/s, counter-clockwise positive).
    pub los_rate: f64,
    /// Closing speed (m/s, positive when approaching).
    pub closing: f64,
}

impl Ripna {
    /// RIPNA with the given parameters (validated).
    pub fn new(params: RipnaParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self { params })
    }

    /// The engagement of a robot at `s` moving at `v` with an object at
    /// `s_o` moving at `v_o` (combined radii `r`), if it is a threat.
    pub fn threat(&self, s: Vec2, v: Vec2, s_o: Vec2, v_o: Vec2, r: f64) -> Option<Threat> {
        let p = &self.params;
        let los = s_o - s;
        let range = los.length();
        let rel = v_o - v; // rate of change of the LOS vector
        let rr = rel.length_squared();
        if range <= EPS || rr <= EPS {
            return None;
        }
        let t_go = -los.dot(rel) / rr;
        if t_go <= 0.0 || t_go > p.time_window {
            return None;
        }
        let zem = (los + rel * t_go).length() - r;
        if zem >= p.protection_radius {
            return None;
        }
        Some(Threat {
            zem,
            t_go,
            los_rate: los.perp_dot(rel) / (range * range),
            closing: -los.dot(rel) / range,
        })
    }

    /// The turn rate RIPNA commands against `threat` at speed `speed`:
    /// `-N V_c lambda_dot / V`, with the collision-course rule and the bound.
    pub fn evasive_turn_rate(&self, threat: &Threat, speed: f64) -> f64 {
        let p = &self.params;
        // A collision course (LOS rate ~ 0): the fixed direction is a right
        // turn, which -N V_c lambda_dot gives for a positive lambda_dot.
        let rate = if threat.los_rate.abs() < p.los_rate_min {
            if threat.los_rate < 0.0 {
                -p.los_rate_min
            } else {
                p.los_rate_min
            }
        } else {
            threat.los_rate
        };
        let accel = -p.nav_constant * threat.closing * rate;
        (accel / speed.max(EPS)).clamp(-p.max_turn_rate, p.max_turn_rate)
    }
}

impl Planner for Ripna {
    type Memory = Option<f64>;

    fn name(&self) -> &str {
        "ripna"
    }

    fn params(&self) -> serde_json::Value {
        serde_json::to_value(&self.params).unwrap_or_default()
    }

    fn plan(&self, view: &AgentView<'_>, heading: &mut Option<f64>) -> Command {
        let p = &self.params;
        let me = view.agent;
        let target = view.world.steer_point(me.pos, me.goal, p.subgoals);
        let to = target - me.pos;
        let goal_dist = (me.goal - me.pos).length();
        let wanted = to.y.atan2(to.x);
        let theta = heading.unwrap_or(wanted);
        let slow = if p.slow_radius > 0.0 {
            (goal_dist / p.slow_radius).min(1.0)
        } else {
            1.0
        };
        let speed = me.max_speed * slow;
        let v = Vec2::new(theta.cos(), theta.sin()) * speed;

        // The most threatening robot (smallest ZEM, as RIPNA specifies) and
        // the most threatening obstacle; the more imminent of the two acts.
        let most = |best: Option<Threat>, t: Option<Threat>| match (best, t) {
            (Some(b), Some(t)) if t.zem < b.zem || (t.zem == b.zem && t.t_go < b.t_go) => Some(t),
            (None, t) => t,
            (b, _) => b,
        };
        let robot = view.neighbours.iter().fold(None, |best, n| {
            most(
                best,
                self.threat(me.pos, v, n.pos, n.vel, me.radius + n.radius),
            )
        });
        let obstacle = view.world.obstacles().iter().fold(None, |best, o| {
            most(
                best,
                self.threat(me.pos, v, o.center, Vec2::ZERO, me.radius + o.radius),
            )
        });
        let worst = match (robot, obstacle) {
            (Some(r), Some(o)) => Some(if o.t_go < r.t_go { o } else { r }),
            (r, o) => r.or(o),
        };
        let omega = match worst {
            Some(t) => self.evasive_turn_rate(&t, speed),
            None => {
                let err = (wanted - theta + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI;
                (p.heading_gain * err).clamp(-p.max_turn_rate, p.max_turn_rate)
            }
        };
        let new_theta = theta + omega * view.dt;
        *heading = Some(new_theta);
        let mut vel = Vec2::new(new_theta.cos(), new_theta.sin()) * speed;
        // Do not overshoot the goal.
        if goal_dist < speed * view.dt {
            vel = unit(me.goal - me.pos).unwrap_or(Vec2::ZERO) * (goal_dist / view.dt);
        }
        if p.clearance >= 0.0 {
            vel = view
                .world
                .guard_velocity(me.pos, vel, me.radius, p.clearance, view.dt);
        }
        vel.into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn head_on_is_a_threat_with_zero_los_rate_and_turns_right() {
        let r = Ripna::default();
        let t = r
            .threat(
                Vec2::ZERO,
                Vec2::new(2.0, 0.0),
                Vec2::new(10.0, 0.0),
                Vec2::new(-2.0, 0.0),
                0.0,
            )
            .expect("threat");
        assert!((t.t_go - 2.5).abs() < 1e-12 && t.zem.abs() < 1e-12 && t.los_rate == 0.0);
        assert!((t.closing - 4.0).abs() < 1e-12);
        assert!(r.evasive_turn_rate(&t, 2.0) < 0.0, "clockwise = right");
    }

    #[test]
    fn turns_against_the_line_of_sight_rotation() {
        let r = Ripna::default();
        // The other robot passes slightly to the left: LOS turns
        // counter-clockwise, so RIPNA turns clockwise (right, away).
        let t = r
            .threat(
                Vec2::ZERO,
                Vec2::new(2.0, 0.0),
                Vec2::new(10.0, 0.5),
                Vec2::new(-2.0, 0.0),
                0.0,
            )
            .expect("threat");
        assert!(t.los_rate > 0.0);
        assert!(r.evasive_turn_rate(&t, 2.0) < 0.0);
        // Passing to the right: turn left.
        let t = r
            .threat(
                Vec2::ZERO,
                Vec2::new(2.0, 0.0),
                Vec2::new(10.0, -0.5),
                Vec2::new(-2.0, 0.0),
                0.0,
            )
            .expect("threat");
        assert!(r.evasive_turn_rate(&t, 2.0) > 0.0);
    }

    #[test]
    fn receding_or_wide_misses_are_no_threat() {
        let r = Ripna::default();
        assert!(
            r.threat(
                Vec2::ZERO,
                Vec2::new(-2.0, 0.0),
                Vec2::new(10.0, 0.0),
                Vec2::ZERO,
                0.0
            )
            .is_none()
        );
        assert!(
            r.threat(
                Vec2::ZERO,
                Vec2::new(2.0, 0.0),
                Vec2::new(10.0, 5.0),
                Vec2::ZERO,
                0.0
            )
            .is_none()
        );
    }
}
