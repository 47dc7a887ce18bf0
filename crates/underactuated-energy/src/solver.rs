//! The constrained minimiser of Eq. 9: Newton's method on the KKT system with an active set for
//! the joint limits (and, optionally, for slack tendons).
//!
//! ```text
//! q* = argmin_q Σ_i ½ Σ_j k_ij (θ_ij − θ0_ij)²              (Eq. 8, 9)
//!   s.t. c_i(q) = Σ_j r_ij θ_ij − r_a,i a_i = 0   i = 1..3  (Eq. 5, tendons; ≥ 0 if slack-able)
//!        g_k(q) = |p_i(q) − p_j(q)| − T_k = 0     k = 12, 23, 31  (the triangle constraint)
//!        lower ≤ q ≤ upper                                  (joint limits)
//! ```
//!
//! With the Lagrangian L = E − τᵀc − λᵀg, the multipliers are the tendon tensions τ (N) and the
//! internal contact forces λ (N, compression positive: the force each pair of fingertips
//! exerts on the object along the line between them).

use grasp_frame::ContactTriangle;

use crate::error::{EnergyError, Result};
use crate::kinematics::{FingerKin, finger_kin};
use crate::linalg::Lu;
use crate::model::HandModel;

/// The contact pairs of the triangle constraint in the paper's order (t_12, t_23, t_31).
pub(crate) const PAIRS: [(usize, usize); 3] = [(0, 1), (1, 2), (2, 0)];

/// Options of the equilibrium solve, validated when used.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolveOptions {
    max_iterations: usize,
    tolerance: f64,
    max_step: f64,
    slack_tendons: bool,
    #[serde(default = "stops_default")]
    joint_stops: bool,
}

fn stops_default() -> bool {
    true
}

impl Default for SolveOptions {
    fn default() -> Self {
        Self::new()
    }
}

impl SolveOptions {
    /// Defaults: 50 iterations, constraint tolerance 1e-11 (m, per constraint), Newton steps
    /// limited to 0.3 rad per joint, tendons always taut.
    #[must_use]
    pub fn new() -> Self {
        Self {
            max_iterations: 50,
            tolerance: 1e-11,
            max_step: 0.3,
            slack_tendons: false,
            joint_stops: true,
        }
    }

    /// The iteration limit (≥ 1).
    #[must_use]
    pub fn max_iterations(mut self, n: usize) -> Self {
        self.max_iterations = n;
        self
    }

    /// The constraint-residual tolerance, in (0, 1e-6].
    #[must_use]
    pub fn tolerance(mut self, t: f64) -> Self {
        self.tolerance = t;
        self
    }

    /// The largest Newton step per joint, rad (> 0).
    #[must_use]
    pub fn max_step(mut self, s: f64) -> Self {
        self.max_step = s;
        self
    }

    /// Whether a tendon may go slack (its constraint becomes c_i ≥ 0 with τ_i ≥ 0 and
    /// τ_i·c_i = 0): a tendon whose tension would be negative is released.
    #[must_use]
    pub fn slack_tendons(mut self, slack: bool) -> Self {
        self.slack_tendons = slack;
        self
    }

    /// Whether tendons may go slack.
    #[must_use]
    pub fn allows_slack(&self) -> bool {
        self.slack_tendons
    }

    /// Whether the joint limits bound the solve (the default). Without stops the limits are
    /// ignored: the joints may turn as far as the constraints take them. A [`crate::Grasp`] sets
    /// this from its [`crate::ValidityRule`].
    #[must_use]
    pub fn joint_stops(mut self, stops: bool) -> Self {
        self.joint_stops = stops;
        self
    }

    /// Whether the joint limits bound the solve.
    #[must_use]
    pub fn has_joint_stops(&self) -> bool {
        self.joint_stops
    }

    fn validate(&self) -> Result<()> {
        if self.max_iterations == 0 {
            return Err(EnergyError::InvalidParameter {
                name: "max_iterations",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        if !(self.tolerance > 0.0 && self.tolerance <= 1e-6) {
            return Err(EnergyError::InvalidParameter {
                name: "tolerance",
                value: self.tolerance,
                reason: "must lie in (0, 1e-6]",
            });
        }
        if !(self.max_step > 0.0 && self.max_step.is_finite()) {
            return Err(EnergyError::InvalidParameter {
                name: "max_step",
                value: self.max_step,
                reason: "must be finite and positive",
            });
        }
        Ok(())
    }
}

/// A joint's state in the active set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum BoundState {
    /// Between its limits.
    Free,
    /// Held at its lower limit.
    AtLower,
    /// Held at its upper limit.
    AtUpper,
}

/// An equilibrium q* of Eq. 9 with its multipliers.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Equilibrium {
    /// q*, rad (finger 0's joints first, proximal first).
    pub joint_angles: Vec<f64>,
    /// Tendon tensions τ, N (0 for a slack tendon).
    pub tensions: [f64; 3],
    /// Internal contact forces λ for the pairs 12, 23, 31, N (positive = squeezing the object).
    pub contact_forces: [f64; 3],
    /// Which tendons are taut (always all three unless slack tendons are allowed).
    pub taut: [bool; 3],
    /// Each joint's state in the active set.
    pub bounds: Vec<BoundState>,
    /// The limit multipliers (joint torque the stop supplies, N·m; 0 for free joints).
    pub bound_multipliers: Vec<f64>,
    /// Newton iterations used.
    pub iterations: usize,
    /// Max-norm of the equality-constraint residuals at q*, m.
    pub constraint_residual: f64,
    /// Max-norm of the stationarity residual ∇E − Jᵀμ over the free joints, N·m.
    pub stationarity_residual: f64,
    /// The energy Σ E^i at q*, J.
    pub energy: f64,
}

/// The constraints, their Jacobian, the energy gradient and the Lagrangian's Hessian at a point.
#[derive(Debug, Default, Clone)]
pub(crate) struct Evaluation {
    pub(crate) n: usize,
    /// Active constraint rows: tendon f is `Row::Tendon(f)`, pair k is `Row::Pair(k)`.
    pub(crate) rows: Vec<Row>,
    pub(crate) h: Vec<f64>,
    /// m × n row-major.
    pub(crate) jac: Vec<f64>,
    pub(crate) grad: Vec<f64>,
    /// n × n row-major Hessian of the Lagrangian (only when requested).
    pub(crate) hess: Vec<f64>,
    pub(crate) kin: Vec<FingerKin>,
    pub(crate) dist: [f64; 3],
}

/// An active equality constraint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Row {
    Tendon(usize),
    Pair(usize),
}

impl Evaluation {
    /// Evaluates at `q` with the tendons `taut`; the Hessian uses the multipliers `mu` (ordered
    /// as `rows`) when given.
    pub(crate) fn eval(
        &mut self,
        model: &HandModel,
        q: &[f64],
        a: &[f64; 3],
        t: &[f64; 3],
        taut: &[bool; 3],
        mu: Option<&[f64]>,
    ) {
        let n = model.joint_count();
        self.n = n;
        self.rows.clear();
        for f in 0..3 {
            if rigid_row(model, taut, f) {
                self.rows.push(Row::Tendon(f));
            }
        }
        for k in 0..3 {
            self.rows.push(Row::Pair(k));
        }
        let m = self.rows.len();
        self.kin.clear();
        for i in 0..3 {
            self.kin
                .push(finger_kin(&model.fingers[i], &q[model.finger_joints(i)]));
        }
        self.h.clear();
        self.jac.clear();
        self.jac.resize(m * n, 0.0);
        for (r, row) in self.rows.iter().enumerate() {
            match *row {
                Row::Tendon(f) => {
                    let fm = &model.fingers[f];
                    let off = model.offsets[f];
                    let mut s = -fm.actuator_radius * a[f];
                    for (j, joint) in fm.joints.iter().enumerate() {
                        s += joint.pulley_radius * q[off + j];
                        self.jac[r * n + off + j] = joint.pulley_radius;
                    }
                    self.h.push(s);
                }
                Row::Pair(k) => {
                    let (i, j) = PAIRS[k];
                    let d = self.kin[i].tip - self.kin[j].tip;
                    let len = d.norm();
                    self.dist[k] = len;
                    let e = d / len;
                    self.h.push(len - t[k]);
                    let (oi, oj) = (model.offsets[i], model.offsets[j]);
                    for c in 0..self.kin[i].n {
                        self.jac[r * n + oi + c] += e.dot(&self.kin[i].jac[c]);
                    }
                    for c in 0..self.kin[j].n {
                        self.jac[r * n + oj + c] -= e.dot(&self.kin[j].jac[c]);
                    }
                }
            }
        }
        self.grad.clear();
        self.grad.resize(n, 0.0);
        for f in 0..3 {
            let fm = &model.fingers[f];
            let off = model.offsets[f];
            for (j, joint) in fm.joints.iter().enumerate() {
                self.grad[off + j] = joint.stiffness * (q[off + j] - joint.rest_angle);
            }
            // An elastic tendon's ½ k_t c²: gradient k_t c r_j.
            if let Some(k) = fm.tendon_stiffness {
                let c = fm.tendon_gap(&q[model.finger_joints(f)], a[f]);
                for (j, joint) in fm.joints.iter().enumerate() {
                    self.grad[off + j] += k * c * joint.pulley_radius;
                }
            }
        }
        if let Some(mu) = mu {
            self.hessian(model, mu);
        }
    }

    fn hessian(&mut self, model: &HandModel, mu: &[f64]) {
        let n = self.n;
        self.hess.clear();
        self.hess.resize(n * n, 0.0);
        for f in 0..3 {
            let off = model.offsets[f];
            let fm = &model.fingers[f];
            for (j, joint) in fm.joints.iter().enumerate() {
                self.hess[(off + j) * n + off + j] = joint.stiffness;
            }
            // An elastic tendon's ½ k_t c²: Hessian k_t r_j r_k.
            if let Some(k) = fm.tendon_stiffness {
                for (j, jj) in fm.joints.iter().enumerate() {
                    for (l, jl) in fm.joints.iter().enumerate() {
                        self.hess[(off + j) * n + off + l] +=
                            k * jj.pulley_radius * jl.pulley_radius;
                    }
                }
            }
        }
        // Column index → (finger, sign, local joint) for the two fingers of a pair.
        for (r, row) in self.rows.iter().enumerate() {
            let Row::Pair(k) = *row else { continue };
            let lam = mu[r];
            if lam == 0.0 {
                continue;
            }
            let (i, j) = PAIRS[k];
            let ki = &self.kin[i];
            let kj = &self.kin[j];
            let d = ki.tip - kj.tip;
            let len = self.dist[k];
            let e = d / len;
            // D columns: finger i's joints (+jac), finger j's joints (−jac).
            let mut cols: [(usize, nalgebra::Vector3<f64>, usize, usize); 16] =
                [(0, nalgebra::Vector3::zeros(), 0, 0); 16];
            let mut nc = 0;
            for c in 0..ki.n {
                cols[nc] = (model.offsets[i] + c, ki.jac[c], 0, c);
                nc += 1;
            }
            for c in 0..kj.n {
                cols[nc] = (model.offsets[j] + c, -kj.jac[c], 1, c);
                nc += 1;
            }
            for x in 0..nc {
                let (qa, da, fa, ca) = cols[x];
                let pa = da - e * e.dot(&da);
                for y in 0..nc {
                    let (qb, db, fb, cb) = cols[y];
                    let mut v = pa.dot(&db) / len;
                    if fa == fb {
                        let second = if fa == 0 {
                            ki.second(&model.fingers[i].axis, ca, cb)
                        } else {
                            -kj.second(&model.fingers[j].axis, ca, cb)
                        };
                        v += e.dot(&second);
                    }
                    self.hess[qa * n + qb] -= lam * v;
                }
            }
        }
    }
}

/// Reusable buffers of a solve.
#[derive(Debug, Default)]
pub(crate) struct Workspace {
    pub(crate) ev: Evaluation,
    pub(crate) lu: Lu,
    pub(crate) rhs: Vec<f64>,
    pub(crate) tmp: Vec<f64>,
    pub(crate) free: Vec<usize>,
}

impl Workspace {
    /// Builds and factors the KKT matrix over the free joints from `self.ev` (which must hold a
    /// Hessian). Returns false if singular.
    pub(crate) fn factor_kkt(&mut self, bounds: &[BoundState]) -> bool {
        let n = self.ev.n;
        self.free.clear();
        self.free
            .extend((0..n).filter(|&j| bounds[j] == BoundState::Free));
        let nf = self.free.len();
        let m = self.ev.rows.len();
        let s = nf + m;
        self.lu.reset(s);
        for (a, &qa) in self.free.iter().enumerate() {
            for (b, &qb) in self.free.iter().enumerate() {
                self.lu.set(a, b, self.ev.hess[qa * n + qb]);
            }
            for r in 0..m {
                let v = self.ev.jac[r * n + qa];
                self.lu.set(a, nf + r, -v);
                self.lu.set(nf + r, a, v);
            }
        }
        self.lu.factor()
    }
}

/// The equilibrium solver's buffers, kept between calls so that repeated solves (a control loop,
/// a collection, a benchmark) allocate only their result. Everything that solves or
/// differentiates an equilibrium takes one: [`Solver::solve`], [`Grasp::form`](crate::Grasp::form),
/// [`Grasp::step`](crate::Grasp::step) and the transition maps. A solver holds no state between
/// calls that changes an answer; one per thread.
#[derive(Debug, Default)]
pub struct Solver {
    pub(crate) ws: Workspace,
}

impl Solver {
    /// A solver with empty buffers.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Solves Eq. 9 for the hand `model` holding an object of contact triangle `triangle` at
    /// actuation `a` (rad), from the joint angles `start` (rad).
    ///
    /// # Errors
    /// [`EnergyError::DimensionMismatch`]/[`EnergyError::NonFinite`] for a start or actuation of
    /// the wrong length or not finite, [`EnergyError::InvalidParameter`] for bad options,
    /// [`EnergyError::Singular`] for a singular KKT system, [`EnergyError::JointLimit`] when the
    /// equilibrium needs a joint beyond its stop while every constraint stays active,
    /// [`EnergyError::NotConverged`] with the iterations and the last residual.
    pub fn solve(
        &mut self,
        model: &HandModel,
        triangle: &ContactTriangle,
        a: &[f64; 3],
        start: &[f64],
        options: &SolveOptions,
    ) -> Result<Equilibrium> {
        solve_with(
            model,
            a,
            &triangle.sides(),
            start,
            options,
            &mut self.ws,
            None,
        )
    }
}

/// [`Solver::solve`] with buffers of its own (for a single solve; reuse a [`Solver`] in a loop).
///
/// # Errors
/// As [`Solver::solve`].
pub fn solve(
    model: &HandModel,
    triangle: &ContactTriangle,
    a: &[f64; 3],
    start: &[f64],
    options: &SolveOptions,
) -> Result<Equilibrium> {
    Solver::new().solve(model, triangle, a, start, options)
}

pub(crate) fn solve_with(
    model: &HandModel,
    a: &[f64; 3],
    t: &[f64; 3],
    start: &[f64],
    options: &SolveOptions,
    ws: &mut Workspace,
    initial_multipliers: Option<(&[f64; 3], &[f64; 3])>,
) -> Result<Equilibrium> {
    /// Stationarity tolerance for problems with freedom, N·m.
    const STATIONARITY_TOLERANCE: f64 = 1e-10;
    options.validate()?;
    model.check_q(start)?;
    if !a.iter().all(|v| v.is_finite()) {
        return Err(EnergyError::NonFinite { what: "actuation" });
    }
    // `t` comes from a `ContactTriangle`: its sides form a triangle.
    let n = model.joint_count();
    let mut q = Vec::with_capacity(n);
    let mut lo = Vec::with_capacity(n);
    let mut hi = Vec::with_capacity(n);
    for f in &model.fingers {
        for joint in &f.joints {
            if options.joint_stops {
                lo.push(joint.lower);
                hi.push(joint.upper);
            } else {
                lo.push(f64::NEG_INFINITY);
                hi.push(f64::INFINITY);
            }
        }
    }
    q.extend(
        start
            .iter()
            .zip(lo.iter().zip(&hi))
            .map(|(v, (l, h))| v.clamp(*l, *h)),
    );
    let mut bounds = vec![BoundState::Free; n];
    let mut taut = [true; 3];
    let mut mu: Vec<f64> = match initial_multipliers {
        Some((tau, lam)) => (0..3)
            .filter(|&f| rigid_row(model, &taut, f))
            .map(|f| tau[f])
            .chain(lam.iter().copied())
            .collect(),
        None => vec![0.0; 3 + (0..3).filter(|&f| rigid_row(model, &taut, f)).count()],
    };
    let mut last_residual = f64::INFINITY;
    let mut stationarity = vec![0.0; n];
    for iteration in 1..=options.max_iterations {
        let m = (0..3).filter(|&f| rigid_row(model, &taut, f)).count() + 3;
        let nf = bounds.iter().filter(|b| **b == BoundState::Free).count();
        if nf < m {
            return Err(limit_error(model, &q, &bounds, &lo, &hi));
        }
        let square = nf == m;
        if mu.len() != m {
            mu.clear();
            mu.resize(m, 0.0);
        }
        ws.ev.eval(
            model,
            &q,
            a,
            t,
            &taut,
            if square { None } else { Some(&mu) },
        );
        ws.free.clear();
        ws.free
            .extend((0..n).filter(|&j| bounds[j] == BoundState::Free));
        let r_h = ws.ev.h.iter().fold(0.0f64, |x, v| x.max(v.abs()));
        if square {
            // Multipliers from Jᵀμ = ∇E over the free joints (exact at a feasible point).
            if r_h <= options.tolerance {
                if !factor_free(ws, true) {
                    return Err(EnergyError::Singular { iteration });
                }
                ws.rhs.clear();
                ws.rhs.extend(ws.free.iter().map(|&j| ws.ev.grad[j]));
                let mut rhs = std::mem::take(&mut ws.rhs);
                ws.lu.solve(&mut rhs, &mut ws.tmp);
                mu.clear();
                mu.extend_from_slice(&rhs[..m]);
                ws.rhs = rhs;
            }
        }
        stationarity_into(&ws.ev, &mu, &mut stationarity);
        let r_s = ws
            .free
            .iter()
            .fold(0.0f64, |x, &j| x.max(stationarity[j].abs()));
        if !(r_h.is_finite() && r_s.is_finite()) {
            // Undefined constraint gradients (coincident contacts): a singular configuration.
            return Err(EnergyError::Singular { iteration });
        }
        last_residual = r_h.max(if square { 0.0 } else { r_s });
        if r_h <= options.tolerance && (square || r_s <= STATIONARITY_TOLERANCE) {
            // Converged on this active set: check the set.
            if let Some(change) = active_set_change(
                model,
                &q,
                a,
                &lo,
                &hi,
                &bounds,
                &taut,
                &mu,
                &stationarity,
                options,
                ws,
            ) {
                match change {
                    Change::Hold(j, lower) => {
                        let value = q[j];
                        bounds[j] = if lower {
                            BoundState::AtLower
                        } else {
                            BoundState::AtUpper
                        };
                        q[j] = if lower { lo[j] } else { hi[j] };
                        let nf_new = nf - 1;
                        if nf_new < m && !options.slack_tendons {
                            let (f, jj) = locate(model, j);
                            return Err(EnergyError::JointLimit {
                                finger: f,
                                joint: jj,
                                angle: value,
                                lower: lo[j],
                                upper: hi[j],
                            });
                        }
                    }
                    Change::Release(j) => bounds[j] = BoundState::Free,
                    Change::Slacken(f) => taut[f] = false,
                    Change::Tighten(f) => taut[f] = true,
                }
                mu.clear();
                continue;
            }
            let mut tensions = [0.0; 3];
            for (f, tension) in tensions.iter_mut().enumerate() {
                if let Some(e) =
                    model.fingers[f].tension_unchecked(&q[model.finger_joints(f)], a[f])
                {
                    *tension = e;
                }
            }
            let mut contact_forces = [0.0; 3];
            for (r, row) in ws.ev.rows.iter().enumerate() {
                match *row {
                    Row::Tendon(f) => tensions[f] = mu[r],
                    Row::Pair(k) => contact_forces[k] = mu[r],
                }
            }
            let mut bound_multipliers = vec![0.0; n];
            for j in 0..n {
                if bounds[j] != BoundState::Free {
                    bound_multipliers[j] = stationarity[j];
                }
            }
            return Ok(Equilibrium {
                energy: model.energy_at_unchecked(&q, a),
                joint_angles: q,
                tensions,
                contact_forces,
                taut,
                bounds,
                bound_multipliers,
                iterations: iteration,
                constraint_residual: r_h,
                stationarity_residual: r_s,
            });
        }
        // A Newton step: J Δq = −h when square, the KKT system otherwise.
        let ok = if square {
            factor_free(ws, false)
        } else {
            ws.factor_kkt(&bounds)
        };
        if !ok {
            return Err(EnergyError::Singular { iteration });
        }
        ws.rhs.clear();
        if !square {
            ws.rhs.extend(ws.free.iter().map(|&j| -ws.ev.grad[j]));
        }
        ws.rhs.extend(ws.ev.h.iter().map(|v| -v));
        let mut rhs = std::mem::take(&mut ws.rhs);
        ws.lu.solve(&mut rhs, &mut ws.tmp);
        let step = rhs[..nf].iter().fold(0.0f64, |x, v| x.max(v.abs()));
        if !step.is_finite() {
            ws.rhs = rhs;
            return Err(EnergyError::NotConverged {
                iterations: iteration,
                residual: f64::INFINITY,
            });
        }
        let scale = if step > options.max_step {
            options.max_step / step
        } else {
            1.0
        };
        for (x, &qa) in ws.free.iter().enumerate() {
            q[qa] += scale * rhs[x];
        }
        if !square {
            mu.clear();
            mu.extend_from_slice(&rhs[nf..nf + m]);
        }
        ws.rhs = rhs;
    }
    Err(EnergyError::NotConverged {
        iterations: options.max_iterations,
        residual: last_residual,
    })
}

/// A change of the active set.
enum Change {
    Hold(usize, bool),
    Release(usize),
    Slacken(usize),
    Tighten(usize),
}

#[allow(clippy::too_many_arguments)]
fn active_set_change(
    model: &HandModel,
    q: &[f64],
    a: &[f64; 3],
    lo: &[f64],
    hi: &[f64],
    bounds: &[BoundState],
    taut: &[bool; 3],
    mu: &[f64],
    stationarity: &[f64],
    options: &SolveOptions,
    ws: &Workspace,
) -> Option<Change> {
    let n = q.len();
    // Violated limits on free joints: hold the most violated.
    let mut worst: Option<(usize, f64)> = None;
    for j in 0..n {
        if bounds[j] == BoundState::Free {
            let v = (lo[j] - q[j]).max(q[j] - hi[j]);
            if v > 1e-12 && worst.is_none_or(|(_, w)| v > w) {
                worst = Some((j, v));
            }
        }
    }
    if let Some((j, _)) = worst {
        return Some(Change::Hold(j, q[j] < lo[j]));
    }
    // Release a held joint whose stop pulls instead of pushes.
    let mut release: Option<(usize, f64)> = None;
    for j in 0..n {
        let nu = stationarity[j];
        let wrong = match bounds[j] {
            BoundState::AtLower => -nu,
            BoundState::AtUpper => nu,
            BoundState::Free => 0.0,
        };
        if wrong > 1e-12 && release.is_none_or(|(_, w)| wrong > w) {
            release = Some((j, wrong));
        }
    }
    if let Some((j, _)) = release {
        return Some(Change::Release(j));
    }
    if options.slack_tendons {
        let mut r = 0;
        for f in 0..3 {
            if model.fingers[f].tendon_stiffness.is_some() {
                // An elastic tendon is never released: its energy decides its tension.
                continue;
            }
            if taut[f] {
                if mu[r] < -1e-12 {
                    return Some(Change::Slacken(f));
                }
                r += 1;
            } else if ws.ev_tendon_violation(model, q, a, f) < -options.tolerance {
                return Some(Change::Tighten(f));
            }
        }
    }
    None
}

/// Factors the square active Jacobian over the free joints (or its transpose).
fn factor_free(ws: &mut Workspace, transpose: bool) -> bool {
    let n = ws.ev.n;
    let m = ws.ev.rows.len();
    ws.lu.reset(m);
    for r in 0..m {
        for (c, &j) in ws.free.iter().enumerate() {
            let v = ws.ev.jac[r * n + j];
            if transpose {
                ws.lu.set(c, r, v);
            } else {
                ws.lu.set(r, c, v);
            }
        }
    }
    ws.lu.factor()
}

impl Workspace {
    fn ev_tendon_violation(&self, model: &HandModel, q: &[f64], a: &[f64; 3], f: usize) -> f64 {
        model.fingers[f].tendon_gap(&q[model.finger_joints(f)], a[f])
    }
}

/// Whether finger `f`'s tendon is an active constraint row: taut and rigid (an elastic tendon is
/// part of the energy instead).
pub(crate) fn rigid_row(model: &HandModel, taut: &[bool; 3], f: usize) -> bool {
    taut[f] && model.fingers[f].tendon_stiffness.is_none()
}

/// ∇E − Jᵀμ for every joint, into `out`.
pub(crate) fn stationarity_into(ev: &Evaluation, mu: &[f64], out: &mut [f64]) {
    let n = ev.n;
    for j in 0..n {
        let mut s = ev.grad[j];
        for (r, m) in mu.iter().enumerate().take(ev.rows.len()) {
            s -= ev.jac[r * n + j] * m;
        }
        out[j] = s;
    }
}

/// (finger, joint within finger) of a hand joint index.
pub(crate) fn locate(model: &HandModel, j: usize) -> (usize, usize) {
    for f in 0..3 {
        if model.finger_joints(f).contains(&j) {
            return (f, j - model.offsets[f]);
        }
    }
    (2, j - model.offsets[2])
}

fn limit_error(
    model: &HandModel,
    q: &[f64],
    bounds: &[BoundState],
    lo: &[f64],
    hi: &[f64],
) -> EnergyError {
    let j = bounds
        .iter()
        .position(|b| *b != BoundState::Free)
        .unwrap_or(0);
    let (f, jj) = locate(model, j);
    EnergyError::JointLimit {
        finger: f,
        joint: jj,
        angle: q[j],
        lower: lo[j],
        upper: hi[j],
    }
}
