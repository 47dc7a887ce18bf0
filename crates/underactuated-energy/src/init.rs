//! Grasp initialisation: from joint angles, from three contacts (inverse kinematics), from a
//! contact triangle at a grasp-frame pose, for a given triangle near the nominal pose, and at
//! random (the paper's re-initialisation of q, which defines T).

use std::sync::Arc;

use grasp_frame::{ContactTriangle, GraspFrame};
use nalgebra::{DMatrix, DVector, Point3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{EnergyError, Result};
use crate::grasp::{Grasp, GraspSettings};
use crate::model::HandModel;
use crate::solver::{Evaluation, Solver};

/// How random initial grasps are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RandomGraspParams {
    radius: (f64, f64),
    spread: f64,
    max_attempts: usize,
}

impl Default for RandomGraspParams {
    fn default() -> Self {
        Self::new()
    }
}

impl RandomGraspParams {
    /// Defaults: virtual radius in [3.5, 5.5] cm (Sec. IV-B), each joint uniform within ±0.25 rad
    /// of its nominal angle (clipped to the limits), at most 10 000 attempts.
    #[must_use]
    pub fn new() -> Self {
        Self {
            radius: (0.035, 0.055),
            spread: 0.25,
            max_attempts: 10_000,
        }
    }

    /// The admissible virtual-radius range, m.
    #[must_use]
    pub fn radius(mut self, min: f64, max: f64) -> Self {
        self.radius = (min, max);
        self
    }

    /// The half-width of each joint's uniform distribution around its nominal angle, rad.
    #[must_use]
    pub fn spread(mut self, spread: f64) -> Self {
        self.spread = spread;
        self
    }

    /// The attempt limit (≥ 1).
    #[must_use]
    pub fn max_attempts(mut self, n: usize) -> Self {
        self.max_attempts = n;
        self
    }

    /// The virtual-radius range, m.
    #[must_use]
    pub fn radius_range(&self) -> (f64, f64) {
        self.radius
    }

    pub(crate) fn validate(&self) -> Result<()> {
        let (lo, hi) = self.radius;
        if !(lo > 0.0 && hi.is_finite() && hi > lo) {
            return Err(EnergyError::InvalidParameter {
                name: "radius",
                value: if lo > 0.0 { hi } else { lo },
                reason: "need 0 < min < max < ∞",
            });
        }
        if !(self.spread > 0.0 && self.spread.is_finite()) {
            return Err(EnergyError::InvalidParameter {
                name: "spread",
                value: self.spread,
                reason: "must be finite and positive",
            });
        }
        if self.max_attempts == 0 {
            return Err(EnergyError::InvalidParameter {
                name: "max_attempts",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        Ok(())
    }
}

impl Grasp {
    /// The grasp at joint angles `q` (rad): T is the triangle of the fingertips and a the
    /// actuation that keeps the tendons taut there (for elastic tendons, stretched by the rigid
    /// hand's tensions at q, so that q is an equilibrium of the elastic hand too); for models with
    /// freedom the equilibrium at that a and T is then solved from q.
    ///
    /// # Errors
    /// [`EnergyError::JointLimit`] for an angle outside the limits, the triangle errors of
    /// degenerate contacts, the solver's errors, [`EnergyError::InvalidGrasp`].
    pub fn from_joint_angles(
        model: impl Into<Arc<HandModel>>,
        q: &[f64],
        settings: GraspSettings,
    ) -> Result<Self> {
        let model = model.into();
        model.check_q(q)?;
        check_limits(&model, q)?;
        let p = model.contacts(q)?;
        let triangle = ContactTriangle::from_contacts(p[0], p[1], p[2])?;
        let mut solver = Solver::new();
        let a = holding_actuation(&model, q, &triangle, &settings, &mut solver)?;
        Self::form(model, triangle, a, q, settings, &mut solver)
    }

    /// The grasp with its contacts at `contacts` (palm frame, m): per-finger inverse kinematics
    /// (closed form for two joints, choosing the elbow branch inside the joint limits; otherwise
    /// the pose nearest the nominal one by Gauss–Newton), actuation from the tendon equation,
    /// then the equilibrium and the validity check.
    ///
    /// # Errors
    /// [`EnergyError::OutOfPlane`] (a point off its finger's plane), [`EnergyError::Unreachable`],
    /// [`EnergyError::JointLimit`], [`EnergyError::NotConverged`] (iterative inverse kinematics),
    /// and the errors of
    /// [`Grasp::from_joint_angles`].
    pub fn from_contacts(
        model: impl Into<Arc<HandModel>>,
        contacts: [Point3<f64>; 3],
        settings: GraspSettings,
    ) -> Result<Self> {
        let model = model.into();
        for p in &contacts {
            if !p.coords.iter().all(|c| c.is_finite()) {
                return Err(EnergyError::NonFinite { what: "contact" });
            }
        }
        let mut q = Vec::with_capacity(model.joint_count());
        for (i, f) in model.fingers().iter().enumerate() {
            if f.joint_count() == 2 {
                q.extend_from_slice(&f.inverse_2r(i, &contacts[i])?);
            } else {
                q.extend(f.inverse_nr(i, &contacts[i])?);
            }
        }
        Self::from_joint_angles(model, &q, settings)
    }

    /// The grasp realising `triangle` at grasp-frame pose `frame` (its canonical contacts placed
    /// at the pose, [`ContactTriangle::canonical_contacts`]).
    ///
    /// # Errors
    /// As [`Grasp::from_contacts`]: most poses put some contact off its finger's plane.
    pub fn at_pose(
        model: impl Into<Arc<HandModel>>,
        triangle: &ContactTriangle,
        frame: &GraspFrame,
        settings: GraspSettings,
    ) -> Result<Self> {
        let c = triangle.canonical_contacts().map(|p| frame.to_palm(&p));
        Self::from_contacts(model, c, settings)
    }

    /// A grasp of `triangle` near the nominal pose: the joint angles closest to the nominal pose
    /// (least squares) whose fingertip distances are T, by Gauss–Newton steps on the minimum-norm
    /// correction, then the grasp there. If that grasp is invalid, the same from 24 shifted
    /// nominal poses (each joint group ±0.1, ±0.2 rad), in a fixed order; the first valid grasp
    /// is returned.
    ///
    /// # Errors
    /// The first attempt's error: [`EnergyError::NotConverged`] when no pose has those distances
    /// (the triangle is too large or too small for the hand), [`EnergyError::JointLimit`],
    /// [`EnergyError::InvalidGrasp`], and the errors of [`Grasp::form`].
    pub fn for_triangle(
        model: impl Into<Arc<HandModel>>,
        triangle: &ContactTriangle,
        settings: GraspSettings,
    ) -> Result<Self> {
        let model = model.into();
        let nominal = model.nominal_pose();
        let mut first_error = None;
        let mut solver = Solver::new();
        // The pose nearest the nominal one first; if that grasp is not valid, the poses nearest
        // shifted nominal poses (proximal joints ±0.1, ±0.2 rad, the others likewise).
        const SHIFTS: [f64; 5] = [0.0, -0.1, 0.1, -0.2, 0.2];
        for dp in SHIFTS {
            for dd in SHIFTS {
                let mut start = nominal.clone();
                for f in 0..3 {
                    for (k, j) in model.finger_joints(f).enumerate() {
                        start[j] += if k == 0 { dp } else { dd };
                    }
                }
                let attempt = pose_for_triangle(&model, &triangle.sides(), &start).and_then(|q| {
                    check_limits(&model, &q)?;
                    // Keep T exactly as asked: q meets it to 1e-12 m (below the solver tolerance).
                    let a = holding_actuation(&model, &q, triangle, &settings, &mut solver)?;
                    Self::form(Arc::clone(&model), *triangle, a, &q, settings, &mut solver)
                });
                match attempt {
                    Ok(g) => return Ok(g),
                    Err(e) => {
                        first_error.get_or_insert(e);
                    }
                }
            }
        }
        Err(first_error.expect("at least one attempt was made"))
    }

    /// A random valid grasp: joint angles uniform around the nominal pose until the fingertips'
    /// triangle has a virtual radius in range and the grasp is valid. Returns the grasp and the
    /// number of rejected draws.
    ///
    /// # Errors
    /// [`EnergyError::InvalidParameter`] for bad parameters, [`EnergyError::NoGraspFound`].
    pub fn random<R: Rng>(
        model: impl Into<Arc<HandModel>>,
        rng: &mut R,
        params: &RandomGraspParams,
        settings: GraspSettings,
    ) -> Result<(Self, usize)> {
        params.validate()?;
        let model = model.into();
        let nominal = model.nominal_pose();
        let (lo, hi) = model.joint_limits();
        let mut q = nominal.clone();
        let mut rejected = crate::GraspRejections::default();
        for attempt in 0..params.max_attempts {
            for j in 0..q.len() {
                let u: f64 = rng.random_range(-1.0..1.0);
                q[j] = (nominal[j] + params.spread * u).clamp(lo[j], hi[j]);
            }
            let Ok(p) = model.contacts(&q) else {
                rejected.kinematics += 1;
                continue;
            };
            let Ok(t) = ContactTriangle::from_contacts(p[0], p[1], p[2]) else {
                rejected.triangle += 1;
                continue;
            };
            let r = t.virtual_radius();
            if !(r >= params.radius.0 && r <= params.radius.1) {
                rejected.radius += 1;
                continue;
            }
            if let Ok(g) = Self::from_joint_angles(Arc::clone(&model), &q, settings) {
                return Ok((g, attempt));
            }
            rejected.validity += 1;
        }
        Err(EnergyError::NoGraspFound {
            attempts: params.max_attempts,
            rejected,
        })
    }

    /// [`Grasp::random`] with a seeded ChaCha8 generator.
    ///
    /// # Errors
    /// As [`Grasp::random`].
    pub fn random_seeded(
        model: impl Into<Arc<HandModel>>,
        seed: u64,
        params: &RandomGraspParams,
        settings: GraspSettings,
    ) -> Result<Self> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        Self::random(model, &mut rng, params, settings).map(|(g, _)| g)
    }
}

/// The actuation that holds the hand at `q` with triangle `t`: for rigid tendons the tendon
/// equation's a = Σ r θ / r_a; an elastic tendon is stretched further by τ/k_t, τ the tension the
/// rigid hand needs at q (from Jᵀμ = ∇E), so that q is an equilibrium of the elastic hand with the
/// same multipliers.
pub(crate) fn holding_actuation(
    model: &HandModel,
    q: &[f64],
    triangle: &ContactTriangle,
    settings: &GraspSettings,
    solver: &mut Solver,
) -> Result<[f64; 3]> {
    let mut a = model.actuation_for(q)?;
    if !model.has_elastic_tendons() {
        return Ok(a);
    }
    let rigid = model.with_tendon_stiffness(None)?;
    let eq = solver.solve(&rigid, triangle, &a, q, &settings.solve)?;
    for (f, af) in a.iter_mut().enumerate() {
        let fm = &model.fingers()[f];
        if let Some(k) = fm.tendon_stiffness() {
            *af += eq.tensions[f] / (k * fm.actuator_radius());
        }
    }
    Ok(a)
}

fn check_limits(model: &HandModel, q: &[f64]) -> Result<()> {
    let (lo, hi) = model.joint_limits();
    for j in 0..q.len() {
        if !(q[j] >= lo[j] && q[j] <= hi[j]) {
            let (finger, joint) = crate::solver::locate(model, j);
            return Err(EnergyError::JointLimit {
                finger,
                joint,
                angle: q[j],
                lower: lo[j],
                upper: hi[j],
            });
        }
    }
    Ok(())
}

/// Joint angles near `start` whose fingertip distances are `t`: Gauss–Newton on
/// min ½|q − start|² s.t. g(q) = t, each step the minimum-norm correction.
pub(crate) fn pose_for_triangle(
    model: &HandModel,
    t: &[f64; 3],
    start: &[f64],
) -> Result<Vec<f64>> {
    let n = model.joint_count();
    let mut q = start.to_vec();
    let mut ev = Evaluation::default();
    let mut residual = f64::INFINITY;
    const ITERATIONS: usize = 50;
    for _ in 0..ITERATIONS {
        ev.eval(model, &q, &[0.0; 3], t, &[false; 3], None);
        let g = DVector::from_column_slice(&ev.h);
        residual = g.amax();
        let jac = DMatrix::from_row_slice(3, n, &ev.jac);
        let dev = DVector::from_iterator(n, q.iter().zip(start).map(|(a, b)| b - a));
        // dq = dev − Jᵀ (J Jᵀ)⁻¹ (g + J dev)
        let jjt = &jac * jac.transpose();
        let Some(inv) = jjt.try_inverse() else {
            return Err(EnergyError::Singular { iteration: 0 });
        };
        let dq = &dev - jac.transpose() * (inv * (&g + &jac * &dev));
        let step = dq.amax();
        for j in 0..n {
            q[j] += dq[j].clamp(-0.3, 0.3);
        }
        if residual < 1e-12 && step < 1e-9 {
            return Ok(q);
        }
    }
    Err(EnergyError::NotConverged {
        iterations: ITERATIONS,
        residual,
    })
}
