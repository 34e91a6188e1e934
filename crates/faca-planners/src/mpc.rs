//! Model predictive control, the paper's second baseline (method.md
//! section 11).
//!
//! Each robot solves, every step, a convex program over a receding horizon
//! of `horizon` planning steps of `step` seconds, for a **single
//! integrator** `x_{k+1} = x_k + step * u_k` (the controls are velocities,
//! as the simulator's robots are velocity-controlled):
//!
//! ```text
//! minimise   sum_k  w_goal |x_k - g|^2  +  w_effort |u_k|^2  +  w_smooth |u_k - u_{k-1}|^2
//! subject to |u_k| <= v_max                                   (second-order cones)
//!            n_jk . (x_k - p_j(k)) >= d_j - s_j   for close neighbours j (half-planes)
//!            n_ok . (x_k - q_o(k)) >= d_o - s_o   for obstacles and walls
//!            s >= 0, charged w_slack * sum(s) in the cost
//! ```
//!
//! with `u_{-1}` the current velocity, `p_j(k)` neighbour `j` predicted at
//! constant velocity, and each non-convex keep-out disc replaced by the
//! half-plane tangent to it in the direction of the robot's nominal position
//! at step `k` (the previous plan, shifted): the usual separating-hyperplane
//! linearisation, which keeps the problem convex. The target `g` is the gap
//! subgoal while a wall is in the way, clipped to the distance the horizon
//! can cover (a far goal's quadratic cost would swamp every other term).
//! The first control is applied; the rest warm-starts the next step's
//! linearisation.
//!
//! The keep-outs are soft: each neighbour, obstacle or wall piece has one
//! slack, charged `w_slack` per metre (an exact L1 penalty, so whenever the
//! keep-outs can all hold, they do). Hard keep-outs made crowded programs
//! infeasible at every other step. The program is solved by Clarabel
//! (interior point, pure Rust). When the solver fails (iteration limit,
//! numerical trouble), the robot brakes to half its current velocity, and
//! the step is counted as a planner fallback in the run's metrics
//! (`planner_fallbacks`), never hidden.
//!
//! "With negotiation": a robot keeps a larger margin from a neighbour it
//! believes has higher priority: `d_j = r_i + r_j + margin (1 + k_p
//! (ratio - 1))` for `ratio = rho_hat_j / rho_i > 1` (ratio capped at
//! `ratio_cap`).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT, SolverStatus,
    SupportedConeT,
};
use serde::{Deserialize, Serialize};

use crate::ParamError;
use faca_core::geometry::{Vec2, unit};
use faca_core::planner::{AgentView, Command, Planner, closest_approach};

/// MPC parameters (`[planner.mpc]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MpcParams {
    /// `H`: planning steps in the horizon.
    pub horizon: usize,
    /// Length of one planning step (s); independent of the simulator's `dt`.
    pub step: f64,
    /// Weight on the squared distance to the target at every planning step
    /// (1/m^2, relative).
    pub w_goal: f64,
    /// Weight on the squared speed (control effort) (s^2/m^2, relative).
    pub w_effort: f64,
    /// Weight on the squared change of velocity between steps (smoothness).
    pub w_smooth: f64,
    /// Extra weight on the last step's distance to the target.
    pub w_terminal: f64,
    /// Margin kept from other robots, surface to surface (m).
    pub margin: f64,
    /// Margin kept from obstacles and walls (m).
    pub margin_static: f64,
    /// Neighbours constrained: the nearest this many within reach.
    pub max_neighbors: usize,
    /// The separating planes between robots are turned clockwise by this
    /// angle (rad), the same for every robot, so that two robots meeting
    /// head-on both give way to the same side instead of stopping nose to
    /// nose: a right-hand traffic rule. 0 is the bare linearisation.
    pub normal_bias: f64,
    /// `k_p`: how much the margin grows with the believed priority ratio.
    pub priority_margin_gain: f64,
    /// Ratios above this count as this.
    pub ratio_cap: f64,
    /// Penalty per metre of violated keep-out distance. The keep-outs are
    /// soft (one slack per neighbour, obstacle or wall piece, exact L1
    /// penalty): hard ones make crowded programs infeasible; with a large
    /// penalty the solution keeps every keep-out whenever that is possible.
    pub w_slack: f64,
    /// The same for obstacles and walls, which do not move and share no
    /// responsibility: violating them is far dearer.
    pub w_slack_static: f64,
    /// Clarabel's iteration limit per solve.
    pub max_iterations: u32,
    /// Clarabel's gap and feasibility tolerances.
    pub tolerance: f64,
}

impl Default for MpcParams {
    fn default() -> Self {
        Self {
            horizon: 15,
            step: 0.2,
            w_goal: 1.0,
            w_effort: 0.1,
            w_smooth: 1.0,
            w_terminal: 5.0,
            margin: 0.3,
            margin_static: 0.05,
            max_neighbors: 8,
            normal_bias: 0.15,
            priority_margin_gain: 0.5,
            ratio_cap: 5.0,
            w_slack: 1.0e4,
            w_slack_static: 1.0e5,
            max_iterations: 100,
            tolerance: 1e-6,
        }
    }
}

impl MpcParams {
    /// Refuses parameters the method cannot use, naming the field.
    pub fn validate(&self) -> Result<(), ParamError> {
        if self.horizon == 0 || self.horizon > 200 {
            return Err(ParamError::new(
                "horizon",
                self.horizon as f64,
                "must be in 1..=200",
            ));
        }
        if self.max_iterations == 0 {
            return Err(ParamError::new("max_iterations", 0.0, "must be at least 1"));
        }
        let checks = [
            ("step", self.step, self.step > 0.0),
            ("w_goal", self.w_goal, self.w_goal > 0.0),
            ("w_effort", self.w_effort, self.w_effort >= 0.0),
            ("w_smooth", self.w_smooth, self.w_smooth >= 0.0),
            ("w_terminal", self.w_terminal, self.w_terminal >= 0.0),
            ("margin", self.margin, self.margin >= 0.0),
            (
                "margin_static",
                self.margin_static,
                self.margin_static >= 0.0,
            ),
            (
                "priority_margin_gain",
                self.priority_margin_gain,
                self.priority_margin_gain >= 0.0,
            ),
            ("ratio_cap", self.ratio_cap, self.ratio_cap >= 1.0),
            (
                "normal_bias",
                self.normal_bias,
                self.normal_bias.abs() < 1.5,
            ),
            ("w_slack", self.w_slack, self.w_slack > 0.0),
            (
                "w_slack_static",
                self.w_slack_static,
                self.w_slack_static > 0.0,
            ),
            (
                "tolerance",
                self.tolerance,
                self.tolerance > 0.0 && self.tolerance < 1.0,
            ),
        ];
        crate::check_ranges(&checks)?;
        Ok(())
    }
}

/// A keep-out constraint `n . (x_k - point) >= distance` at planning step
/// `k` (1-based: `x_k` is the position after `k` controls).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfPlane {
    /// Planning step, `1..=horizon`.
    pub k: usize,
    /// Unit normal, pointing to the allowed side.
    pub normal: Vec2,
    /// A point of the thing kept out of (m).
    pub point: Vec2,
    /// Least distance along `normal` from `point` (m).
    pub distance: f64,
    /// The object it keeps out of; half-planes of one object share a slack.
    pub object: usize,
    /// Penalty per metre of violation, for the object's slack.
    pub weight: f64,
}

/// One robot's program for one step.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// Current position (m).
    pub x0: Vec2,
    /// Current velocity, `u_{-1}` (m/s).
    pub v0: Vec2,
    /// Target (m).
    pub target: Vec2,
    /// Speed bound (m/s).
    pub v_max: f64,
    /// Keep-out half-planes.
    pub constraints: Vec<HalfPlane>,
}

/// The program in Clarabel's form: minimise `1/2 z'Pz + q'z` subject to
/// `Az + s = b`, `s` in `cones`, with `z = (u_0x, u_0y, u_1x, ...)`.
pub struct Qp {
    /// Quadratic cost (upper triangle).
    pub p: CscMatrix<f64>,
    /// Linear cost.
    pub q: Vec<f64>,
    /// Constraint matrix.
    pub a: CscMatrix<f64>,
    /// Constraint right-hand side.
    pub b: Vec<f64>,
    /// Cones, in row order: half-planes first, then one 3-cone per step.
    pub cones: Vec<SupportedConeT<f64>>,
}

/// Why a solve gave no usable plan.
#[derive(Debug, Clone, PartialEq)]
pub enum SolveError {
    /// Clarabel refused the problem data.
    Setup(String),
    /// Clarabel ended without a solution (infeasible, iteration limit, ...).
    Status(SolverStatus),
}

/// The MPC planner. Its memory is the previous plan (the controls).
#[derive(Debug, Clone, Default)]
pub struct Mpc {
    /// Parameters.
    pub params: MpcParams,
}

impl Mpc {
    /// MPC with the given parameters (validated).
    pub fn new(params: MpcParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self { params })
    }

    /// Builds the convex program of `problem`. Variables: the controls
    /// `(u_0x, u_0y, ..., u_{H-1}y)`, then one slack per keep-out object.
    pub fn build(&self, problem: &Problem) -> Qp {
        let p = &self.params;
        let h = p.horizon;
        let tau = p.step;
        let objects = problem
            .constraints
            .iter()
            .map(|c| c.object + 1)
            .max()
            .unwrap_or(0);
        let nz = 2 * h + objects;
        // Weight of x_k in the goal term, k = 1..=h.
        let w = |k: usize| p.w_goal + if k == h { p.w_terminal } else { 0.0 };
        // tail[m] = sum of w(k) for k > m: control m moves every later x_k.
        let mut tail = vec![0.0; h + 1];
        for m in (0..h).rev() {
            tail[m] = tail[m + 1] + w(m + 1);
        }
        let c = problem.x0 - problem.target;
        let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
        let mut q = vec![0.0; nz];
        for m in 0..h {
            for (n, &later) in tail.iter().enumerate().take(h).skip(m) {
                // tau^2 sum_{k > max(m, n)} w_k + effort + smoothness (D'D).
                let mut v = tau * tau * later;
                if m == n {
                    v += p.w_effort + p.w_smooth * if m + 1 < h { 2.0 } else { 1.0 };
                } else if n == m + 1 {
                    v -= p.w_smooth;
                }
                for axis in 0..2 {
                    pi.push(2 * m + axis);
                    pj.push(2 * n + axis);
                    pv.push(2.0 * v);
                }
            }
            let ca = [c.x, c.y];
            let va = [problem.v0.x, problem.v0.y];
            for axis in 0..2 {
                q[2 * m + axis] = 2.0 * tau * tail[m] * ca[axis];
                if m == 0 {
                    q[axis] -= 2.0 * p.w_smooth * va[axis];
                }
            }
        }
        for hp in &problem.constraints {
            q[2 * h + hp.object] = hp.weight;
        }
        let pm = CscMatrix::new_from_triplets(nz, nz, pi, pj, pv);

        let (mut ai, mut aj, mut av) = (Vec::new(), Vec::new(), Vec::new());
        let mut b = Vec::new();
        let mut row = 0;
        // n . (x0 + tau sum_{m<k} u_m - point) >= d - slack
        //   <=>  -tau n . sum_{m<k} u_m - slack <= n . (x0 - point) - d
        for hp in &problem.constraints {
            for m in 0..hp.k.min(h) {
                for (axis, nv) in [(0, hp.normal.x), (1, hp.normal.y)] {
                    if nv != 0.0 {
                        ai.push(row);
                        aj.push(2 * m + axis);
                        av.push(-tau * nv);
                    }
                }
            }
            ai.push(row);
            aj.push(2 * h + hp.object);
            av.push(-1.0);
            b.push(hp.normal.dot(problem.x0 - hp.point) - hp.distance);
            row += 1;
        }
        // slack >= 0
        for o in 0..objects {
            ai.push(row);
            aj.push(2 * h + o);
            av.push(-1.0);
            b.push(0.0);
            row += 1;
        }
        let n_linear = row;
        // (v_max, u_kx, u_ky) in the second-order cone.
        for m in 0..h {
            b.push(problem.v_max);
            for axis in 0..2 {
                ai.push(row + 1 + axis);
                aj.push(2 * m + axis);
                av.push(-1.0);
                b.push(0.0);
            }
            row += 3;
        }
        let am = CscMatrix::new_from_triplets(row, nz, ai, aj, av);
        let mut cones = Vec::with_capacity(h + 1);
        if n_linear > 0 {
            cones.push(NonnegativeConeT(n_linear));
        }
        cones.extend((0..h).map(|_| SecondOrderConeT(3)));
        Qp {
            p: pm,
            q,
            a: am,
            b,
            cones,
        }
    }

    /// Solves `qp` quietly; the controls on success.
    pub fn solve(&self, qp: &Qp) -> Result<Vec<f64>, SolveError> {
        let tol = self.params.tolerance;
        let settings = DefaultSettings {
            verbose: false,
            max_iter: self.params.max_iterations,
            tol_gap_abs: tol,
            tol_gap_rel: tol,
            tol_feas: tol,
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(&qp.p, &qp.q, &qp.a, &qp.b, &qp.cones, settings)
            .map_err(|e| SolveError::Setup(e.to_string()))?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved
                if solver.solution.x.iter().all(|x| x.is_finite()) =>
            {
                Ok(solver.solution.x.clone())
            }
            status => Err(SolveError::Status(status)),
        }
    }

    /// The keep-out half-planes of this step, linearised about the nominal
    /// trajectory `nominal[k-1] = x_k`.
    fn constraints(&self, view: &AgentView<'_>, nominal: &[Vec2]) -> Vec<HalfPlane> {
        let p = &self.params;
        let me = view.agent;
        let h = p.horizon;
        let tau = p.step;
        let lookahead = h as f64 * tau;
        let mut out = Vec::new();
        // Neighbours that can matter during the horizon: close now, or on a
        // course (at constant velocities) that brings them within two
        // planning steps of this robot's motion.
        let mut close: Vec<(f64, usize)> = view
            .neighbours
            .iter()
            .enumerate()
            .filter_map(|(k, n)| {
                let rel = me.pos - n.pos;
                let d = rel.length() - me.radius - n.radius;
                let (_, miss) = closest_approach(rel, me.vel - n.vel, lookahead);
                let keep = p.margin * (1.0 + p.priority_margin_gain * (p.ratio_cap - 1.0));
                let near = d <= keep + me.max_speed * tau * 2.0;
                let coming = miss - me.radius - n.radius <= keep + me.max_speed * tau * 2.0;
                (near || coming).then_some((d, k))
            })
            .collect();
        close.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        close.truncate(p.max_neighbors);
        let mut object = 0;
        for &(_, k) in &close {
            let n = &view.neighbours[k];
            let ratio = n.priority_ratio.min(p.ratio_cap);
            let margin = p.margin * (1.0 + p.priority_margin_gain * (ratio - 1.0).max(0.0));
            let d = me.radius + n.radius + margin;
            let now = unit(me.pos - n.pos).unwrap_or(if view.index < n.index {
                Vec2::X
            } else {
                -Vec2::X
            });
            for step in 1..=h {
                let pj = n.pos + n.vel * (tau * step as f64);
                // A nominal plan that already passes through the neighbour
                // would flip the plane to its far side and let the robot
                // drive through: keep the plane on today's side.
                let normal = unit(nominal[step - 1] - pj)
                    .filter(|u| u.dot(now) > 0.0)
                    .unwrap_or(now);
                let normal = Vec2::from_angle(-p.normal_bias).rotate(normal);
                out.push(HalfPlane {
                    k: step,
                    normal,
                    point: pj,
                    distance: d,
                    object,
                    weight: p.w_slack,
                });
            }
            object += 1;
        }
        let reach = me.max_speed * lookahead + p.margin_static + me.radius;
        for o in view.world.obstacles() {
            if (me.pos - o.center).length() - o.radius > reach {
                continue;
            }
            let now = unit(me.pos - o.center).unwrap_or(Vec2::X);
            for step in 1..=h {
                let normal = unit(nominal[step - 1] - o.center)
                    .filter(|u| u.dot(now) > 0.0)
                    .unwrap_or(now);
                out.push(HalfPlane {
                    k: step,
                    normal,
                    point: o.center,
                    distance: o.radius + me.radius + p.margin_static,
                    object,
                    weight: p.w_slack_static,
                });
            }
            object += 1;
        }
        for seg in view.world.solid_segments() {
            if seg.distance(me.pos) > reach {
                continue;
            }
            let Some(now) = unit(me.pos - seg.nearest_point(me.pos)) else {
                continue;
            };
            for step in 1..=h {
                let q = seg.nearest_point(nominal[step - 1]);
                // As for robots: a nominal plan through the wall must not
                // move the plane to the wall's far side.
                let normal = unit(nominal[step - 1] - q)
                    .filter(|u| u.dot(now) > 0.0)
                    .unwrap_or(now);
                out.push(HalfPlane {
                    k: step,
                    normal,
                    point: q,
                    distance: me.radius + p.margin_static,
                    object,
                    weight: p.w_slack_static,
                });
            }
            object += 1;
        }
        out
    }
}

impl Planner for Mpc {
    type Memory = Vec<f64>;

    fn name(&self) -> &str {
        "mpc"
    }

    fn params(&self) -> serde_json::Value {
        serde_json::to_value(&self.params).unwrap_or_default()
    }

    fn plan(&self, view: &AgentView<'_>, plan: &mut Vec<f64>) -> Command {
        let p = &self.params;
        let me = view.agent;
        let h = p.horizon;
        // The reference is the target clipped to what the horizon can
        // reach: a far goal's quadratic cost would otherwise outweigh any
        // keep-out penalty.
        let route = view.world.route_target(me.pos, me.goal).point;
        let reach = me.max_speed * p.step * h as f64;
        let target = me.pos + (route - me.pos).clamp_length_max(reach);
        // Nominal trajectory: the previous plan shifted by one step (the
        // current velocity held, before the first plan).
        let mut nominal = Vec::with_capacity(h);
        let mut x = me.pos;
        for k in 0..h {
            let u = if plan.len() == 2 * h {
                let m = (k + 1).min(h - 1);
                Vec2::new(plan[2 * m], plan[2 * m + 1])
            } else {
                me.vel
            };
            x += u * p.step;
            nominal.push(x);
        }
        let problem = Problem {
            x0: me.pos,
            v0: me.vel,
            target,
            v_max: me.max_speed,
            constraints: self.constraints(view, &nominal),
        };
        let qp = self.build(&problem);
        match self.solve(&qp) {
            Ok(mut z) => {
                let mut u = Vec2::new(z[0], z[1]);
                z.truncate(2 * h);
                // Do not overshoot the goal within the simulator's step.
                let to_goal = (me.goal - me.pos).length();
                if u.length() * view.dt > to_goal {
                    u = u.normalize_or_zero() * (to_goal / view.dt);
                }
                *plan = z;
                u.into()
            }
            Err(_) => {
                plan.clear();
                Command {
                    velocity: me.vel * 0.5,
                    fallback: true,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_step(w_goal: f64, w_effort: f64, w_smooth: f64) -> Mpc {
        Mpc::new(MpcParams {
            horizon: 1,
            step: 0.5,
            w_goal,
            w_effort,
            w_smooth,
            w_terminal: 0.0,
            ..Default::default()
        })
        .expect("valid")
    }

    #[test]
    fn one_step_qp_matches_the_hand_solution() {
        // min w_g |x0 + tau u - g|^2 + w_e |u|^2 + w_s |u - v0|^2
        // => u* = (w_g tau (g - x0) + w_s v0) / (w_g tau^2 + w_e + w_s)
        let mpc = one_step(1.0, 0.5, 0.25);
        let problem = Problem {
            x0: Vec2::new(1.0, -1.0),
            v0: Vec2::new(0.2, 0.4),
            target: Vec2::new(1.5, -0.5),
            v_max: 10.0,
            constraints: vec![],
        };
        let z = mpc.solve(&mpc.build(&problem)).expect("solves");
        let tau = 0.5;
        let expected = (Vec2::new(0.5, 0.5) * tau + problem.v0 * 0.25) / (tau * tau + 0.5 + 0.25);
        assert!(
            (z[0] - expected.x).abs() < 1e-6 && (z[1] - expected.y).abs() < 1e-6,
            "{z:?} vs {expected}"
        );
    }

    #[test]
    fn one_step_qp_with_an_active_half_plane() {
        // Without the constraint u* = (0.8, 0) (target 0.4 m ahead, tau 0.5,
        // w_g 1, no other terms: tau u = 0.4). The half-plane x_1.x <= 0.1
        // (normal -x through 0.1) caps tau u_x at 0.1: u = (0.2, 0).
        let mpc = one_step(1.0, 0.0, 0.0);
        let problem = Problem {
            x0: Vec2::ZERO,
            v0: Vec2::ZERO,
            target: Vec2::new(0.4, 0.0),
            v_max: 10.0,
            constraints: vec![HalfPlane {
                k: 1,
                normal: -Vec2::X,
                point: Vec2::new(0.1, 0.0),
                distance: 0.0,
                object: 0,
                weight: 1.0e4,
            }],
        };
        let z = mpc.solve(&mpc.build(&problem)).expect("solves");
        // Interior point, tolerance 1e-6: agreement to 1e-5.
        assert!((z[0] - 0.2).abs() < 1e-5 && z[1].abs() < 1e-5, "{z:?}");
    }

    #[test]
    fn speed_bound_is_a_disc() {
        let mpc = one_step(1.0, 0.0, 0.0);
        let problem = Problem {
            x0: Vec2::ZERO,
            v0: Vec2::ZERO,
            target: Vec2::new(30.0, 40.0),
            v_max: 2.0,
            constraints: vec![],
        };
        let z = mpc.solve(&mpc.build(&problem)).expect("solves");
        // Straight at the target at full speed: (1.2, 1.6).
        assert!(
            (z[0] - 1.2).abs() < 1e-5 && (z[1] - 1.6).abs() < 1e-5,
            "{z:?}"
        );
    }

    #[test]
    fn an_impossible_keep_out_is_violated_as_little_as_possible() {
        let mpc = one_step(1.0, 0.0, 0.0);
        // Must be 10 m away within one 0.5 s step at 2 m/s: the best is to
        // flee at full speed (1 m), violating by 9 m through the slack.
        let problem = Problem {
            x0: Vec2::ZERO,
            v0: Vec2::ZERO,
            target: Vec2::ZERO,
            v_max: 2.0,
            constraints: vec![HalfPlane {
                k: 1,
                normal: Vec2::X,
                point: Vec2::ZERO,
                distance: 10.0,
                object: 0,
                weight: 1.0e4,
            }],
        };
        let z = mpc
            .solve(&mpc.build(&problem))
            .expect("soft keep-outs always solve");
        assert!((z[0] - 2.0).abs() < 1e-4 && z[1].abs() < 1e-4, "{z:?}");
        assert!((z[2] - 9.0).abs() < 1e-4, "slack {z:?}");
    }

    #[test]
    fn solver_failures_are_reported() {
        let mpc = Mpc::new(MpcParams {
            max_iterations: 1,
            ..Default::default()
        })
        .expect("valid");
        let problem = Problem {
            x0: Vec2::ZERO,
            v0: Vec2::ZERO,
            target: Vec2::new(30.0, 40.0),
            v_max: 2.0,
            constraints: vec![],
        };
        assert!(matches!(
            mpc.solve(&mpc.build(&problem)),
            Err(SolveError::Status(SolverStatus::MaxIterations))
        ));
    }
}
