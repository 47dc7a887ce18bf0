//! Forward kinematics of the planar fingers, analytic Jacobians and second derivatives, and the
//! closed-form inverse kinematics of two-joint fingers.

use std::f64::consts::PI;

use nalgebra::{Matrix3xX, Point3, Vector3};

use crate::error::{EnergyError, Result};
use crate::model::{FingerModel, HandModel};

/// The most joints a finger may have (models are validated against it).
pub(crate) const MAX_JOINTS: usize = 8;

/// The kinematic state of one finger at given joint angles.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FingerKin {
    /// The contact point, palm frame.
    pub(crate) tip: Point3<f64>,
    /// The fingertip's outward unit normal at the contact, palm frame.
    pub(crate) normal: Vector3<f64>,
    /// The pivots, palm frame.
    pub(crate) pivots: [Point3<f64>; MAX_JOINTS],
    /// ∂tip/∂θ_j.
    pub(crate) jac: [Vector3<f64>; MAX_JOINTS],
    pub(crate) n: usize,
}

impl FingerKin {
    /// ∂²tip/∂θ_j∂θ_k = ω × (ω × (tip − pivot_max(j,k))).
    pub(crate) fn second(&self, axis: &Vector3<f64>, j: usize, k: usize) -> Vector3<f64> {
        let r = self.tip - self.pivots[j.max(k)];
        axis.cross(&axis.cross(&r))
    }
}

pub(crate) fn finger_kin(f: &FingerModel, angles: &[f64]) -> FingerKin {
    let n = f.joints.len();
    let mut pivots = [Point3::origin(); MAX_JOINTS];
    let mut jac = [Vector3::zeros(); MAX_JOINTS];
    let mut pos = f.base;
    let mut phi = 0.0;
    let mut d = f.x_axis;
    for (j, joint) in f.joints.iter().enumerate() {
        phi += angles[j];
        pivots[j] = pos;
        let (s, c) = phi.sin_cos();
        d = f.x_axis * c + f.z_axis * s;
        pos += d * joint.link_length;
    }
    let (s, c) = phi.sin_cos();
    let nrm = f.z_axis * c - f.x_axis * s;
    let tip = pos + d * f.tip_offset[0] + nrm * f.tip_offset[1];
    let (sp, cp) = f.contact_normal_angle.sin_cos();
    let normal = d * cp + nrm * sp;
    for j in 0..n {
        jac[j] = f.axis.cross(&(tip - pivots[j]));
    }
    FingerKin {
        tip,
        normal,
        pivots,
        jac,
        n,
    }
}

impl FingerModel {
    /// The contact point (fingertip) in the palm frame at joint angles `angles`, m.
    ///
    /// # Errors
    /// [`EnergyError::DimensionMismatch`] for the wrong number of angles,
    /// [`EnergyError::NonFinite`] for a NaN or infinite angle.
    pub fn fingertip(&self, angles: &[f64]) -> Result<Point3<f64>> {
        self.check_angles(angles)?;
        Ok(finger_kin(self, angles).tip)
    }

    /// The fingertip's outward unit surface normal at the contact, palm frame.
    ///
    /// # Errors
    /// As [`FingerModel::fingertip`].
    pub fn contact_normal(&self, angles: &[f64]) -> Result<Vector3<f64>> {
        self.check_angles(angles)?;
        Ok(finger_kin(self, angles).normal)
    }

    /// The analytic Jacobian ∂p/∂θ (3 × joints) of the fingertip, m/rad: column j is
    /// ω × (p − pivot_j) with ω the joint axis.
    ///
    /// # Errors
    /// As [`FingerModel::fingertip`].
    pub fn jacobian(&self, angles: &[f64]) -> Result<Matrix3xX<f64>> {
        self.check_angles(angles)?;
        let k = finger_kin(self, angles);
        Ok(Matrix3xX::from_columns(&k.jac[..k.n]))
    }

    /// `Ok` if `angles` has one finite angle per joint.
    pub(crate) fn check_angles(&self, angles: &[f64]) -> Result<()> {
        if angles.len() != self.joints.len() {
            return Err(EnergyError::DimensionMismatch {
                what: "finger joint angles",
                expected: self.joints.len(),
                found: angles.len(),
            });
        }
        if !angles.iter().all(|a| a.is_finite()) {
            return Err(EnergyError::NonFinite {
                what: "joint angle",
            });
        }
        Ok(())
    }

    /// `target` relative to the finger's base, checked to lie in the finger's plane (within
    /// 1 nm). `finger` only labels errors.
    fn in_plane(&self, finger: usize, target: &Point3<f64>) -> Result<Vector3<f64>> {
        const PLANE_TOLERANCE: f64 = 1e-9;
        let rel = target - self.base;
        let off_plane = rel.dot(&self.axis);
        if off_plane.abs() > PLANE_TOLERANCE {
            return Err(EnergyError::OutOfPlane {
                finger,
                distance: off_plane.abs(),
                tolerance: PLANE_TOLERANCE,
            });
        }
        Ok(rel)
    }

    /// Closed-form inverse kinematics of a two-joint finger: the joint angles that put the contact
    /// at `target` (palm frame), choosing the elbow branch inside the joint limits (the one closer
    /// to the nominal pose if both are).
    ///
    /// `finger` only labels errors.
    pub(crate) fn inverse_2r(&self, finger: usize, target: &Point3<f64>) -> Result<[f64; 2]> {
        let rel = self.in_plane(finger, target)?;
        let (x, z) = (rel.dot(&self.x_axis), rel.dot(&self.z_axis));
        let l1 = self.joints[0].link_length;
        let a = self.joints[1].link_length + self.tip_offset[0];
        let b = self.tip_offset[1];
        let l2 = a.hypot(b);
        let beta = b.atan2(a);
        let r = x.hypot(z);
        let (min, max) = ((l1 - l2).abs(), l1 + l2);
        if !(r >= min && r <= max) {
            return Err(EnergyError::Unreachable {
                finger,
                distance: r,
                min,
                max,
            });
        }
        let c2 = ((r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).clamp(-1.0, 1.0);
        let mut best: Option<([f64; 2], f64)> = None;
        let mut first_violation = None;
        for sign in [1.0, -1.0] {
            let t2p = sign * c2.acos();
            let t1 = z.atan2(x) - (l2 * t2p.sin()).atan2(l1 + l2 * t2p.cos());
            let t = [
                wrap_into(t1, self.joints[0].lower, self.joints[0].upper),
                wrap_into(t2p - beta, self.joints[1].lower, self.joints[1].upper),
            ];
            let mut ok = true;
            for (j, tj) in t.iter().enumerate() {
                let jm = &self.joints[j];
                if *tj < jm.lower - 1e-12 || *tj > jm.upper + 1e-12 {
                    ok = false;
                    first_violation.get_or_insert(EnergyError::JointLimit {
                        finger,
                        joint: j,
                        angle: *tj,
                        lower: jm.lower,
                        upper: jm.upper,
                    });
                    break;
                }
            }
            if ok {
                let t = [
                    t[0].clamp(self.joints[0].lower, self.joints[0].upper),
                    t[1].clamp(self.joints[1].lower, self.joints[1].upper),
                ];
                let dist = (t[0] - self.joints[0].nominal).powi(2)
                    + (t[1] - self.joints[1].nominal).powi(2);
                if best.is_none_or(|(_, d)| dist < d) {
                    best = Some((t, dist));
                }
            }
        }
        match (best, first_violation) {
            (Some((t, _)), _) => Ok(t),
            (None, Some(e)) => Err(e),
            (None, None) => unreachable!("a branch is either valid or records its violation"),
        }
    }
}

impl FingerModel {
    /// Inverse kinematics of a finger with any number of joints: the joint angles nearest the
    /// nominal pose (least squares) that put the contact at `target`, by Gauss–Newton steps on
    /// the minimum-norm correction in the finger plane. `finger` only labels errors.
    pub(crate) fn inverse_nr(&self, finger: usize, target: &Point3<f64>) -> Result<Vec<f64>> {
        const ITERATIONS: usize = 100;
        let rel = self.in_plane(finger, target)?;
        let n = self.joints.len();
        let nominal: Vec<f64> = self.joints.iter().map(|j| j.nominal).collect();
        let mut q = nominal.clone();
        let mut residual = f64::INFINITY;
        for _ in 0..ITERATIONS {
            let k = finger_kin(self, &q);
            let e = k.tip - target;
            let g = [e.dot(&self.x_axis), e.dot(&self.z_axis)];
            residual = g[0].abs().max(g[1].abs());
            // Rows of the in-plane Jacobian, and dq = dev − Jᵀ(JJᵀ)⁻¹(g + J dev).
            let row =
                |axis: &Vector3<f64>| -> Vec<f64> { (0..n).map(|j| axis.dot(&k.jac[j])).collect() };
            let (jx, jz) = (row(&self.x_axis), row(&self.z_axis));
            let dev: Vec<f64> = (0..n).map(|j| nominal[j] - q[j]).collect();
            let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
            let (a11, a12, a22) = (dot(&jx, &jx), dot(&jx, &jz), dot(&jz, &jz));
            let det = a11 * a22 - a12 * a12;
            if !(det.abs() > 1e-18) {
                // A stretched (or folded) finger: the target is at the edge of the workspace.
                let reach: f64 = self.joints.iter().map(|j| j.link_length).sum::<f64>()
                    + self.tip_offset[0].hypot(self.tip_offset[1]);
                return Err(EnergyError::Unreachable {
                    finger,
                    distance: rel.norm(),
                    min: 0.0,
                    max: reach,
                });
            }
            let b = [g[0] + dot(&jx, &dev), g[1] + dot(&jz, &dev)];
            let y = [
                (a22 * b[0] - a12 * b[1]) / det,
                (a11 * b[1] - a12 * b[0]) / det,
            ];
            let mut step = 0.0f64;
            for j in 0..n {
                let d = dev[j] - jx[j] * y[0] - jz[j] * y[1];
                step = step.max(d.abs());
                q[j] += d.clamp(-0.3, 0.3);
            }
            if residual < 1e-12 && step < 1e-9 {
                for (j, joint) in self.joints.iter().enumerate() {
                    let t = wrap_into(q[j], joint.lower, joint.upper);
                    if t < joint.lower - 1e-12 || t > joint.upper + 1e-12 {
                        return Err(EnergyError::JointLimit {
                            finger,
                            joint: j,
                            angle: t,
                            lower: joint.lower,
                            upper: joint.upper,
                        });
                    }
                    q[j] = t.clamp(joint.lower, joint.upper);
                }
                return Ok(q);
            }
        }
        let reach: f64 = self.joints.iter().map(|j| j.link_length).sum::<f64>()
            + self.tip_offset[0].hypot(self.tip_offset[1]);
        if rel.norm() > reach {
            return Err(EnergyError::Unreachable {
                finger,
                distance: rel.norm(),
                min: 0.0,
                max: reach,
            });
        }
        Err(EnergyError::NotConverged {
            iterations: ITERATIONS,
            residual,
        })
    }
}

/// The representative of `angle` modulo 2π closest to the interval [lo, hi].
fn wrap_into(angle: f64, lo: f64, hi: f64) -> f64 {
    let mid = 0.5 * (lo + hi);
    let mut a = angle;
    while a - mid > PI {
        a -= 2.0 * PI;
    }
    while a - mid < -PI {
        a += 2.0 * PI;
    }
    a
}

impl HandModel {
    /// The three contacts p1, p2, p3 (the fingertips) in the palm frame at joint angles `q`, m.
    ///
    /// # Errors
    /// [`EnergyError::DimensionMismatch`] or [`EnergyError::NonFinite`] for a bad `q`.
    pub fn contacts(&self, q: &[f64]) -> Result<[Point3<f64>; 3]> {
        self.check_q(q)?;
        Ok([0, 1, 2].map(|i| finger_kin(&self.fingers[i], &q[self.finger_joints(i)]).tip))
    }

    pub(crate) fn check_q(&self, q: &[f64]) -> Result<()> {
        if q.len() != self.joint_count() {
            return Err(EnergyError::DimensionMismatch {
                what: "joint angles",
                expected: self.joint_count(),
                found: q.len(),
            });
        }
        if !q.iter().all(|a| a.is_finite()) {
            return Err(EnergyError::NonFinite {
                what: "joint angle",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fd_jacobian(f: &FingerModel, q: &[f64]) -> Matrix3xX<f64> {
        let h = 1e-6;
        let cols: Vec<Vector3<f64>> = (0..q.len())
            .map(|j| {
                let mut a = q.to_vec();
                let mut b = q.to_vec();
                a[j] += h;
                b[j] -= h;
                (f.fingertip(&a).unwrap() - f.fingertip(&b).unwrap()) / (2.0 * h)
            })
            .collect();
        Matrix3xX::from_columns(&cols)
    }

    #[test]
    fn jacobians_match_finite_differences() {
        for hand in [HandModel::model_o(), HandModel::three_joint_demo()] {
            for (i, f) in hand.fingers().iter().enumerate() {
                let q: Vec<f64> = (0..f.joint_count())
                    .map(|j| 0.3 + 0.4 * j as f64 + 0.1 * i as f64)
                    .collect();
                let j = f.jacobian(&q).unwrap();
                let fd = fd_jacobian(f, &q);
                assert!((j - fd).amax() < 1e-9, "finger {i}");
                // Second derivatives against differences of the Jacobian.
                let k = finger_kin(f, &q);
                for a in 0..q.len() {
                    let mut qa = q.clone();
                    qa[a] += 1e-6;
                    let mut qb = q.clone();
                    qb[a] -= 1e-6;
                    let ja = f.jacobian(&qa).unwrap();
                    let jb = f.jacobian(&qb).unwrap();
                    for b in 0..q.len() {
                        let fd2 = (ja.column(b) - jb.column(b)) / 2e-6;
                        assert!((k.second(&f.axis, a, b) - fd2).amax() < 1e-7);
                    }
                }
            }
        }
    }

    #[test]
    fn model_o_geometry_is_as_specified() {
        let m = HandModel::model_o();
        let thumb = &m.fingers()[0];
        // Straight up at θ_p = π/2, θ_d = 0: the tip arc centre is 21 + 62 + 37.5 mm high.
        let p = thumb.fingertip(&[PI / 2.0, 0.0]).unwrap();
        let s = std::f64::consts::FRAC_1_SQRT_2 * 0.0105;
        assert!((p.z - (0.021 + 0.062 + 0.0375 + s)).abs() < 1e-12);
        // The pad side of a vertical thumb faces the palm centre (−y); the thumb's base is the
        // URDF's (0, +34) mm.
        assert!((p.y - (0.034 - s)).abs() < 1e-12);
        assert!(p.x.abs() < 1e-12);
    }

    #[test]
    fn inverse_kinematics_inverts_forward() {
        let m = HandModel::model_o();
        for (i, f) in m.fingers().iter().enumerate() {
            let q = [1.2, 0.7];
            let p = f.fingertip(&q).unwrap();
            let t = f.inverse_2r(i, &p).unwrap();
            assert!(
                (t[0] - q[0]).abs() < 1e-9 && (t[1] - q[1]).abs() < 1e-9,
                "{t:?}"
            );
        }
        let f = &m.fingers()[0];
        let far = f.base() + Vector3::new(0.0, 0.0, 0.5);
        assert!(matches!(
            f.inverse_2r(0, &far).unwrap_err(),
            EnergyError::Unreachable { finger: 0, distance, .. } if (distance - 0.5).abs() < 1e-12
        ));
        let off = f.base() + Vector3::new(0.01, 0.0, 0.05);
        assert_eq!(
            f.inverse_2r(0, &off).unwrap_err(),
            EnergyError::OutOfPlane {
                finger: 0,
                distance: 0.01,
                tolerance: 1e-9
            }
        );
        // A point only reachable with the proximal joint beyond its limits (below the pivot,
        // outward).
        let below = f.base() + Vector3::new(0.0, 0.09, -0.02);
        assert!(matches!(
            f.inverse_2r(0, &below).unwrap_err(),
            EnergyError::JointLimit { finger: 0, .. }
        ));
    }
}
