//! Grasp validity ("validated for force closure", Sec. III): tendon tensions, contact forces in
//! the friction cones, stability of the equilibrium and conditioning.

use nalgebra::{DMatrix, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{EnergyError, Result};
use crate::model::HandModel;
use crate::rule::Checks;
use crate::solver::{BoundState, Equilibrium, Evaluation, PAIRS, Row};

/// The thresholds of the validity check, validated when used.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ValidityParams {
    friction: f64,
    max_condition: f64,
    min_tension: f64,
    min_height: f64,
}

impl Default for ValidityParams {
    fn default() -> Self {
        Self::new()
    }
}

impl ValidityParams {
    /// Defaults: friction coefficient μ = 1.0 (soft rubber fingertips, estimated), condition bound
    /// 100 on the row-normalised constraint Jacobian, tensions ≥ 0 N, contacts ≥ 5 mm above the
    /// palm.
    #[must_use]
    pub fn new() -> Self {
        Self {
            friction: 1.0,
            max_condition: 100.0,
            min_tension: 0.0,
            min_height: 0.005,
        }
    }

    /// The friction coefficient μ (> 0): the cone's half-angle is atan μ.
    #[must_use]
    pub fn friction(mut self, mu: f64) -> Self {
        self.friction = mu;
        self
    }

    /// The largest admissible condition number (> 1).
    #[must_use]
    pub fn max_condition(mut self, c: f64) -> Self {
        self.max_condition = c;
        self
    }

    /// The least admissible tendon tension, N (≥ 0).
    #[must_use]
    pub fn min_tension(mut self, t: f64) -> Self {
        self.min_tension = t;
        self
    }

    /// The least admissible contact height above the palm, m.
    #[must_use]
    pub fn min_height(mut self, h: f64) -> Self {
        self.min_height = h;
        self
    }

    /// The friction coefficient μ.
    #[must_use]
    pub fn friction_coefficient(&self) -> f64 {
        self.friction
    }

    pub(crate) fn validate(&self) -> Result<()> {
        let bad = |name, value, reason| {
            Err(EnergyError::InvalidParameter {
                name,
                value,
                reason,
            })
        };
        if !(self.friction > 0.0 && self.friction.is_finite()) {
            return bad("friction", self.friction, "must be finite and positive");
        }
        if !(self.max_condition > 1.0) {
            return bad("max_condition", self.max_condition, "must exceed 1");
        }
        if !(self.min_tension >= 0.0 && self.min_tension.is_finite()) {
            return bad(
                "min_tension",
                self.min_tension,
                "must be finite and non-negative",
            );
        }
        if !self.min_height.is_finite() {
            return bad("min_height", self.min_height, "must be finite");
        }
        Ok(())
    }
}

/// Why a grasp is not valid, with the values involved.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, thiserror::Error)]
#[non_exhaustive]
pub enum Invalidity {
    /// The constraint Jacobian is near-singular.
    #[error("near-singular configuration: condition number {condition:.3e} > {bound:.3e}")]
    IllConditioned {
        /// The condition number of the row-normalised active constraint Jacobian.
        condition: f64,
        /// The bound.
        bound: f64,
    },
    /// A taut tendon would have to push.
    #[error("tendon {finger} tension {tension} N is below {min} N")]
    NegativeTension {
        /// The finger.
        finger: usize,
        /// Its tension, N.
        tension: f64,
        /// The least admissible tension, N.
        min: f64,
    },
    /// A contact is too close to (or below) the palm.
    #[error("contact {contact} is {height} m above the palm (minimum {min} m)")]
    BelowPalm {
        /// The contact (0-based).
        contact: usize,
        /// Its height, m.
        height: f64,
        /// The minimum, m.
        min: f64,
    },
    /// A fingertip would have to pull the object instead of pressing on it.
    #[error("contact {contact} does not press into the object (normal force {normal_force} N)")]
    NotPressing {
        /// The contact (0-based).
        contact: usize,
        /// The force's component along the fingertip normal, N.
        normal_force: f64,
    },
    /// A contact force lies outside the friction cone.
    #[error(
        "contact {contact} force is {angle} rad off the normal, beyond the cone's {max_angle} rad"
    )]
    OutsideFrictionCone {
        /// The contact (0-based).
        contact: usize,
        /// The angle between the force and the fingertip normal, rad.
        angle: f64,
        /// atan μ, rad.
        max_angle: f64,
    },
    /// The Hessian of the Lagrangian projected on the constraints' null space is not positive
    /// definite: the equilibrium is not a minimum of the energy.
    #[error("unstable equilibrium: reduced Hessian eigenvalue {min_eigenvalue}")]
    NotStable {
        /// Its least eigenvalue, N·m/rad.
        min_eigenvalue: f64,
    },
}

/// The quantities of the validity check and its verdict.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ValidityReport {
    /// Tendon tensions, N.
    pub tensions: [f64; 3],
    /// The force each fingertip exerts on the object, palm frame, N.
    pub contact_forces: [Vector3<f64>; 3],
    /// Each force's component along the fingertip's outward normal, N.
    pub normal_forces: [f64; 3],
    /// Each force's angle from the fingertip normal, rad.
    pub cone_angles: [f64; 3],
    /// Contact heights above the palm, m.
    pub heights: [f64; 3],
    /// The condition number of the row-normalised active constraint Jacobian.
    pub condition: f64,
    /// The least eigenvalue of the reduced Hessian, N·m/rad (`None` when the constraints leave no
    /// freedom, as for the Model O).
    pub min_reduced_eigenvalue: Option<f64>,
    /// The first failed check, if any.
    pub failure: Option<Invalidity>,
}

impl ValidityReport {
    /// True when every check passed.
    #[must_use]
    pub fn is_valid(&self) -> bool {
        self.failure.is_none()
    }

    /// `Ok(self)` when valid.
    ///
    /// # Errors
    /// [`EnergyError::InvalidGrasp`] with the failed check.
    pub fn into_result(self) -> Result<Self> {
        match self.failure {
            None => Ok(self),
            Some(reason) => Err(EnergyError::InvalidGrasp { reason }),
        }
    }
}

/// Checks an equilibrium of `model` at actuation `a` and triangle `t`.
///
/// Contact normals are the fingertips' outward surface normals at the contact (each finger's
/// `contact_normal_angle` from its last link), so the check needs no object shape. (A grasp of a
/// hand with object normals is checked against the object's normals instead: see
/// [`crate::HandSpec::object_normals`] and [`crate::Grasp::contact_normals`].)
///
/// # Errors
/// [`EnergyError::InvalidParameter`] for bad thresholds, [`EnergyError::DimensionMismatch`] for an
/// equilibrium of another model.
pub fn check(
    model: &HandModel,
    eq: &Equilibrium,
    a: &[f64; 3],
    t: &[f64; 3],
    params: &ValidityParams,
) -> Result<ValidityReport> {
    params.validate()?;
    model.check_q(&eq.joint_angles)?;
    let mut ev = Evaluation::default();
    let mu = multipliers(model, eq);
    ev.eval(model, &eq.joint_angles, a, t, &eq.taut, Some(&mu));
    Ok(report(eq, &ev, &mu, params, None, Checks::ALL))
}

/// The multipliers of an equilibrium in row order (taut tendons, then the pairs).
pub(crate) fn multipliers(model: &HandModel, eq: &Equilibrium) -> Vec<f64> {
    let mut mu: Vec<f64> = (0..3)
        .filter(|&f| crate::solver::rigid_row(model, &eq.taut, f))
        .map(|f| eq.tensions[f])
        .collect();
    mu.extend_from_slice(&eq.contact_forces);
    mu
}

/// The validity report of an evaluated equilibrium; `normals` are the contact normals (palm
/// frame) when they are not the fingertips' (object normals). Only the `checks` asked for can
/// fail (the quantities are always computed); stability is always checked.
pub(crate) fn report(
    eq: &Equilibrium,
    ev: &Evaluation,
    mu: &[f64],
    params: &ValidityParams,
    normals: Option<&[Vector3<f64>; 3]>,
    checks: Checks,
) -> ValidityReport {
    let n = ev.n;
    let free: Vec<usize> = (0..n)
        .filter(|&j| eq.bounds[j] == BoundState::Free)
        .collect();
    let nf = free.len();
    let m = ev.rows.len();
    // Row-normalised active Jacobian over the free joints.
    let mut jn = DMatrix::<f64>::zeros(m, nf);
    for r in 0..m {
        let norm = free
            .iter()
            .map(|&j| ev.jac[r * n + j].powi(2))
            .sum::<f64>()
            .sqrt();
        for (c, &j) in free.iter().enumerate() {
            jn[(r, c)] = if norm > 0.0 {
                ev.jac[r * n + j] / norm
            } else {
                0.0
            };
        }
    }
    let (mut lmin, mut lmax) = (f64::INFINITY, 0.0f64);
    if m == 6 {
        // The Model O's case, on the stack.
        let j6 = nalgebra::Matrix6xX::from_fn(nf, |r, c| jn[(r, c)]);
        let gram: nalgebra::Matrix6<f64> = &j6 * j6.transpose();
        for v in gram.symmetric_eigenvalues().iter() {
            lmin = lmin.min(*v);
            lmax = lmax.max(*v);
        }
    } else {
        let gram = &jn * jn.transpose();
        for v in gram.symmetric_eigenvalues().iter() {
            lmin = lmin.min(*v);
            lmax = lmax.max(*v);
        }
    }
    let condition = if lmin > 0.0 && lmin.is_finite() {
        (lmax / lmin).sqrt()
    } else {
        f64::INFINITY
    };
    // Contact forces on the object: F_i = −Σ_k λ_k ∂g_k/∂p_i.
    let mut forces = [Vector3::zeros(); 3];
    for (r, row) in ev.rows.iter().enumerate() {
        if let Row::Pair(k) = *row {
            let (i, j) = PAIRS[k];
            let e = (ev.kin[i].tip - ev.kin[j].tip) / ev.dist[k];
            forces[i] -= e * mu[r];
            forces[j] += e * mu[r];
        }
    }
    let mut normal_forces = [0.0; 3];
    let mut cone_angles = [0.0; 3];
    let mut heights = [0.0; 3];
    for i in 0..3 {
        let nrm = normals.map_or(ev.kin[i].normal, |n| n[i]);
        normal_forces[i] = forces[i].dot(&nrm);
        let fnorm = forces[i].norm();
        cone_angles[i] = if fnorm > 0.0 {
            (normal_forces[i] / fnorm).clamp(-1.0, 1.0).acos()
        } else {
            0.0
        };
        heights[i] = ev.kin[i].tip.z;
    }
    // Reduced Hessian on the null space of the active Jacobian.
    let min_reduced_eigenvalue = if nf > m {
        let mut j = DMatrix::<f64>::zeros(m, nf);
        let mut w = DMatrix::<f64>::zeros(nf, nf);
        for (c, &qa) in free.iter().enumerate() {
            for r in 0..m {
                j[(r, c)] = ev.jac[r * n + qa];
            }
            for (d, &qb) in free.iter().enumerate() {
                w[(c, d)] = ev.hess[qa * n + qb];
            }
        }
        let jtj = j.transpose() * &j;
        let se = jtj.symmetric_eigen();
        let mut order: Vec<usize> = (0..nf).collect();
        order.sort_by(|x, y| se.eigenvalues[*x].total_cmp(&se.eigenvalues[*y]));
        let z = DMatrix::from_fn(nf, nf - m, |r, c| se.eigenvectors[(r, order[c])]);
        let reduced = z.transpose() * w * &z;
        let ev2 = reduced.symmetric_eigenvalues();
        Some(ev2.iter().fold(f64::INFINITY, |x, v| x.min(*v)))
    } else {
        None
    };
    let max_angle = params.friction.atan();
    let mut failure = None;
    if checks.forces && !(condition <= params.max_condition) {
        failure = Some(Invalidity::IllConditioned {
            condition,
            bound: params.max_condition,
        });
    }
    if failure.is_none() && checks.tension {
        for f in 0..3 {
            if eq.taut[f] && !(eq.tensions[f] >= params.min_tension) {
                failure = Some(Invalidity::NegativeTension {
                    finger: f,
                    tension: eq.tensions[f],
                    min: params.min_tension,
                });
                break;
            }
        }
    }
    if failure.is_none() && checks.forces {
        for i in 0..3 {
            if !(heights[i] >= params.min_height) {
                failure = Some(Invalidity::BelowPalm {
                    contact: i,
                    height: heights[i],
                    min: params.min_height,
                });
                break;
            }
        }
    }
    if failure.is_none() && checks.forces {
        for i in 0..3 {
            if !(normal_forces[i] > 0.0) {
                failure = Some(Invalidity::NotPressing {
                    contact: i,
                    normal_force: normal_forces[i],
                });
                break;
            }
            if !(cone_angles[i] <= max_angle) {
                failure = Some(Invalidity::OutsideFrictionCone {
                    contact: i,
                    angle: cone_angles[i],
                    max_angle,
                });
                break;
            }
        }
    }
    if failure.is_none() {
        if let Some(e) = min_reduced_eigenvalue {
            if !(e > 0.0) {
                failure = Some(Invalidity::NotStable { min_eigenvalue: e });
            }
        }
    }
    ValidityReport {
        tensions: eq.tensions,
        contact_forces: forces,
        normal_forces,
        cone_angles,
        heights,
        condition,
        min_reduced_eigenvalue,
        failure,
    }
}
