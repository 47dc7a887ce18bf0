//! The feature encoding of (X, Ẋ, T): the one definition of the learned map's inputs.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::error::{GraspError, Result};
use crate::frame::GraspFrame;
use crate::triangle::ContactTriangle;
use crate::twist::Twist;

/// The number of features in an encoded (X, Ẋ, T).
pub const FEATURE_COUNT: usize = 18;

/// The feature names, in order. All lengths are metres, rotations radians, the palm frame
/// throughout.
///
/// | features | meaning |
/// |---|---|
/// | `x_ox`, `x_oy`, `x_oz` | the grasp-frame origin g_o |
/// | `x_gx_x`, `x_gx_y`, `x_gx_z` | the axis g_x (first column of the rotation) |
/// | `x_gy_x`, `x_gy_y`, `x_gy_z` | the axis g_y (second column of the rotation) |
/// | `dx_px`, `dx_py`, `dx_pz` | the step's displacement Δp |
/// | `dx_rx`, `dx_ry`, `dx_rz` | the step's rotation vector Δφ |
/// | `t_12`, `t_23`, `t_31` | the contact triangle T |
pub const FEATURE_NAMES: [&str; FEATURE_COUNT] = [
    "x_ox", "x_oy", "x_oz", "x_gx_x", "x_gx_y", "x_gx_z", "x_gy_x", "x_gy_y", "x_gy_z", "dx_px",
    "dx_py", "dx_pz", "dx_rx", "dx_ry", "dx_rz", "t_12", "t_23", "t_31",
];

/// Encodes (X, Ẋ, T) as the fixed-length input of the learned map h: (X, Ẋ, T) → ȧ.
///
/// The orientation of X is encoded by **the first two columns of its rotation matrix** (g_x and
/// g_y in the palm frame). This encoding is continuous everywhere on SO(3) — unlike a rotation
/// vector, which jumps where the angle passes π, or Euler angles, which wrap — so that grasps that
/// are close in space are close in feature space, which is what a tree ensemble needs to
/// generalise. The third column is g_x × g_y and would be redundant. The step Ẋ is small, so its
/// rotation vector is continuous where it is used.
///
/// # Example
/// ```
/// use grasp_frame::{features, ContactTriangle, GraspFrame, Twist, FEATURE_NAMES};
/// use nalgebra::{Isometry3, Vector3};
///
/// let x = GraspFrame::from_pose(Isometry3::translation(0.0, 0.0, 0.1))?;
/// let step = Twist::new(Vector3::new(0.001, 0.0, 0.0), Vector3::zeros());
/// let t = ContactTriangle::from_sides(0.07, 0.08, 0.075)?;
/// let f = features::encode(&x, &step, &t);
/// assert_eq!(FEATURE_NAMES[9], "dx_px");
/// assert_eq!(f[9], 0.001);
/// let (x2, step2, t2) = features::decode(&f)?;
/// assert_eq!(t2, t);
/// # Ok::<(), grasp_frame::GraspError>(())
/// ```
#[must_use]
pub fn encode(
    grasp: &GraspFrame,
    step: &Twist,
    triangle: &ContactTriangle,
) -> [f64; FEATURE_COUNT] {
    let o = grasp.origin();
    let gx = grasp.x_axis();
    let gy = grasp.y_axis();
    let s = step.to_array();
    let t = triangle.sides();
    [
        o.x, o.y, o.z, gx.x, gx.y, gx.z, gy.x, gy.y, gy.z, s[0], s[1], s[2], s[3], s[4], s[5],
        t[0], t[1], t[2],
    ]
}

/// Decodes a feature vector into (X, Ẋ, T). The rotation is rebuilt from its two encoded columns by
/// Gram–Schmidt, so a slightly perturbed vector still decodes to a proper rotation.
///
/// # Errors
/// [`GraspError::FeatureLength`] for a slice of the wrong length, [`GraspError::NonFinite`] for
/// NaN or infinite values or axes that cannot span a frame, and the triangle errors of
/// [`ContactTriangle::from_sides`].
pub fn decode(features: &[f64]) -> Result<(GraspFrame, Twist, ContactTriangle)> {
    if features.len() != FEATURE_COUNT {
        return Err(GraspError::FeatureLength {
            expected: FEATURE_COUNT,
            found: features.len(),
        });
    }
    if !features.iter().all(|v| v.is_finite()) {
        return Err(GraspError::NonFinite {
            what: "feature vector",
        });
    }
    let f = features;
    let origin = Vector3::new(f[0], f[1], f[2]);
    let gx = Vector3::new(f[3], f[4], f[5]);
    let gy_raw = Vector3::new(f[6], f[7], f[8]);
    let gx = gx.try_normalize(1e-12).ok_or(GraspError::NonFinite {
        what: "encoded g_x axis",
    })?;
    let gy = (gy_raw - gx * gx.dot(&gy_raw))
        .try_normalize(1e-12)
        .ok_or(GraspError::NonFinite {
            what: "encoded g_y axis",
        })?;
    let gz = gx.cross(&gy);
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
        Matrix3::from_columns(&[gx, gy, gz]),
    ));
    let grasp = GraspFrame::from_pose(Isometry3::from_parts(Translation3::from(origin), rotation))?;
    let step = Twist::new(
        Vector3::new(f[9], f[10], f[11]),
        Vector3::new(f[12], f[13], f[14]),
    );
    let triangle = ContactTriangle::from_sides(f[15], f[16], f[17])?;
    Ok((grasp, step, triangle))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrong_length_and_non_finite_are_rejected() {
        assert_eq!(
            decode(&[0.0; 17]).unwrap_err(),
            GraspError::FeatureLength {
                expected: FEATURE_COUNT,
                found: 17
            }
        );
        let mut f = [0.0; FEATURE_COUNT];
        f[4] = f64::NAN;
        assert_eq!(
            decode(&f).unwrap_err(),
            GraspError::NonFinite {
                what: "feature vector"
            }
        );
        // Zero axes cannot span a frame.
        let f = [0.0; FEATURE_COUNT];
        assert_eq!(
            decode(&f).unwrap_err(),
            GraspError::NonFinite {
                what: "encoded g_x axis"
            }
        );
        let mut f = [0.0; FEATURE_COUNT];
        f[3] = 1.0;
        f[6] = 2.0; // parallel to g_x
        assert_eq!(
            decode(&f).unwrap_err(),
            GraspError::NonFinite {
                what: "encoded g_y axis"
            }
        );
        let mut f = [0.0; FEATURE_COUNT];
        f[3] = 1.0;
        f[7] = 1.0;
        f[15] = 1.0;
        f[16] = 1.0;
        f[17] = 5.0;
        assert_eq!(
            decode(&f).unwrap_err(),
            GraspError::TriangleInequality {
                t_12: 1.0,
                t_23: 1.0,
                t_31: 5.0
            }
        );
    }

    #[test]
    fn names_are_unique() {
        let mut names = FEATURE_NAMES.to_vec();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), FEATURE_COUNT);
    }
}
