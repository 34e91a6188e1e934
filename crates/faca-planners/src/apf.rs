//! Classical artificial potential field (Khatib 1985), the paper's first
//! baseline (method.md section 11).

use serde::{Deserialize, Serialize};

use crate::ParamError;
use faca_core::geometry::{EPS, Vec2, unit};
use faca_core::planner::{AgentView, Command, Planner};

/// Classical APF parameters (`[planner.apf]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ApfParams {
    /// `eta_A`: attractive gain (1/s). `U_A = 1/2 eta_A |g - s|^2`, so the
    /// force `eta_A (g - s)` is a velocity.
    pub eta_a: f64,
    /// `d*`: beyond this distance the attraction stays at its value at `d*`
    /// (the quadratic/conic potential of Choset et al., *Principles of Robot
    /// Motion*, ch. 4), so that far goals do not drown every repulsion
    /// (m). Set it large (e.g. 1e9) for Khatib's pure quadratic.
    pub d_star: f64,
    /// `eta_R` for other agents (m^3/s): `U_R = 1/2 eta_R (1/d - 1/sigma)^2`.
    pub eta_r: f64,
    /// `sigma` for other agents: influence distance, surface to surface (m).
    pub sigma: f64,
    /// `eta_R` for obstacles and walls (m^3/s).
    pub eta_o: f64,
    /// `sigma` for circular obstacles (m).
    pub sigma_o: f64,
    /// `sigma` for walls (m). It must stay below half the narrowest gap's
    /// width, or the two edges of a gap push a robot back at its mouth (a
    /// 0.5 m gap: below 0.25 m).
    pub sigma_w: f64,
    /// Head for the gap centre first when the straight path crosses a wall
    /// (the same subgoals FACA uses). Without them classical APF stalls at
    /// the wall, the method's textbook local minimum.
    pub subgoals: bool,
    /// Smallest distance used in `1/d` terms, so contact stays finite (m).
    pub min_distance: f64,
    /// `y_min` of the yield rule used with negotiation (as FACA's).
    pub yield_min: f64,
}

impl Default for ApfParams {
    fn default() -> Self {
        Self {
            eta_a: 1.0,
            d_star: 5.0,
            eta_r: 2.0,
            sigma: 2.0,
            eta_o: 1.0,
            sigma_o: 1.0,
            sigma_w: 0.2,
            subgoals: true,
            min_distance: 0.01,
            yield_min: 0.2,
        }
    }
}

impl ApfParams {
    /// Refuses parameters the method cannot use, naming the field.
    pub fn validate(&self) -> Result<(), ParamError> {
        let checks = [
            ("eta_a", self.eta_a, self.eta_a > 0.0),
            ("d_star", self.d_star, self.d_star > 0.0),
            ("eta_r", self.eta_r, self.eta_r >= 0.0),
            ("sigma", self.sigma, self.sigma > 0.0),
            ("eta_o", self.eta_o, self.eta_o >= 0.0),
            ("sigma_o", self.sigma_o, self.sigma_o > 0.0),
            ("sigma_w", self.sigma_w, self.sigma_w > 0.0),
            ("min_distance", self.min_distance, self.min_distance > 0.0),
            (
                "yield_min",
                self.yield_min,
                (0.0..=1.0).contains(&self.yield_min),
            ),
        ];
        crate::check_ranges(&checks)?;
        Ok(())
    }
}

/// Classical APF: velocity along `F = -grad(U_A + sum U_R)`, clamped to
/// `v_max`.
///
/// "With negotiation" (method.md section 11): the repulsion from agent `j`
/// is scaled by the believed priority ratio `rho_hat_j / rho_hat_i` (capped
/// at `1 / y_min`, as in FACA) and the speed by FACA's yield factor over
/// neighbours in conflict. Without negotiation every ratio is 1 and the
/// method is Khatib's.
#[derive(Debug, Clone, Default)]
pub struct Apf {
    /// Parameters.
    pub params: ApfParams,
}

impl Apf {
    /// APF with the given parameters (validated).
    pub fn new(params: ApfParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self { params })
    }

    /// Repulsive force magnitude at surface distance `d` for `(eta, sigma)`:
    /// `eta (1/d - 1/sigma) / d^2`, zero beyond `sigma`.
    fn repulsion(&self, d: f64, eta: f64, sigma: f64) -> f64 {
        if d >= sigma {
            return 0.0;
        }
        let d = d.max(self.params.min_distance);
        eta * (1.0 / d - 1.0 / sigma) / (d * d)
    }
}

impl Planner for Apf {
    type Memory = ();

    fn name(&self) -> &str {
        "apf"
    }

    fn params(&self) -> serde_json::Value {
        serde_json::to_value(&self.params).unwrap_or_default()
    }

    fn plan(&self, view: &AgentView<'_>, _: &mut ()) -> Command {
        let p = &self.params;
        let me = view.agent;
        let target = view.world.steer_point(me.pos, me.goal, p.subgoals);
        let to = target - me.pos;
        let d = to.length();
        let mut f = if d > p.d_star {
            to * (p.eta_a * p.d_star / d)
        } else {
            to * p.eta_a
        };
        let cap = 1.0 / p.yield_min.max(EPS);
        let mut max_ratio = 1.0_f64;
        for n in view.neighbours {
            let rel = me.pos - n.pos;
            let dist = rel.length() - me.radius - n.radius;
            let u = unit(rel).unwrap_or(if view.index < n.index {
                Vec2::X
            } else {
                -Vec2::X
            });
            let ratio = n.priority_ratio.min(cap);
            if n.conflict {
                max_ratio = max_ratio.max(ratio);
            }
            f += u * (ratio * self.repulsion(dist, p.eta_r, p.sigma));
        }
        for o in view.world.obstacles() {
            let rel = me.pos - o.center;
            let dist = rel.length() - o.radius - me.radius;
            let u = unit(rel).unwrap_or(Vec2::X);
            f += u * self.repulsion(dist, p.eta_o, p.sigma_o);
        }
        for s in view.world.solid_segments() {
            let rel = me.pos - s.nearest_point(me.pos);
            let dist = rel.length() - me.radius;
            let Some(u) = unit(rel) else {
                continue;
            };
            f += u * self.repulsion(dist, p.eta_o, p.sigma_w);
        }
        let y = (1.0 / max_ratio).clamp(p.yield_min, 1.0);
        f.clamp_length_max(me.max_speed * y).into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repulsion_follows_khatib_and_vanishes_at_sigma() {
        let apf = Apf::default();
        assert_eq!(apf.repulsion(2.0, 2.0, 2.0), 0.0);
        let d: f64 = 0.5;
        let expected = 2.0 * (1.0 / d - 1.0 / 2.0) / (d * d);
        assert!((apf.repulsion(d, 2.0, 2.0) - expected).abs() < 1e-12);
        assert!(apf.repulsion(0.0, 2.0, 2.0).is_finite());
    }
}
