//! The grasp frame X ∈ SE(3) of three contacts (paper Eq. 7).

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::error::{GraspError, Result};

/// Two contacts closer than this (1 nm) are treated as one point.
pub const COINCIDENT_TOLERANCE: f64 = 1e-9;

/// Three contacts whose flatness ratio 2·area / (longest side)² is below this are collinear.
///
/// The ratio is the sine of the triangle's angles scaled to its longest side: √3/2 for an
/// equilateral triangle, 0 for a line. At 1e-9 the direction of g_z (Eq. 7) is still computed to
/// about seven significant digits in double precision; below it the frame is numerically arbitrary.
pub const COLLINEAR_TOLERANCE: f64 = 1e-9;

/// The grasp frame X = [g_x, g_y, g_z | g_o] ∈ SE(3) of three contacts p1, p2, p3 (paper Eq. 7),
/// expressed in the palm frame:
///
/// ```text
/// g_o = (p1 + p2 + p3) / 3
/// g_x = (p2 − p1) / ‖p2 − p1‖
/// g_z = ((p3 − p2) × g_x) / ‖(p3 − p2) × g_x‖
/// g_y = g_z × g_x
/// ```
///
/// Internally an [`Isometry3`] mapping grasp-frame coordinates to palm-frame coordinates.
///
/// # Example
/// ```
/// use grasp_frame::GraspFrame;
/// use nalgebra::{Point3, Vector3};
///
/// let x = GraspFrame::from_contacts(
///     Point3::new(0.0, 0.0, 0.1),
///     Point3::new(0.06, 0.0, 0.1),
///     Point3::new(0.03, -0.05, 0.1),
/// )?;
/// assert!((x.origin() - Point3::new(0.03, -0.05 / 3.0, 0.1)).norm() < 1e-15);
/// assert!((x.x_axis() - Vector3::x()).norm() < 1e-15);
/// // p3 lies on the −y side of p1p2, so (p3 − p2) × g_x points along +z.
/// assert!((x.z_axis() - Vector3::z()).norm() < 1e-15);
/// # Ok::<(), grasp_frame::GraspError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct GraspFrame {
    pose: Isometry3<f64>,
}

/// The largest contact coordinate accepted, m: the norm of the cross product of two sides sums
/// squares of terms up to 8·X², which overflows f64 (≈ 1.8e308) once X passes ≈ 1.7e76; beyond
/// that the frame's axes would be NaN (and the collinearity ratio was reported as NaN).
pub const MAX_COORDINATE: f64 = 1e75;

/// Checks that each contact is finite and within [`MAX_COORDINATE`], that no two coincide and
/// that they are not collinear.
pub(crate) fn validate_contacts(p: [&Point3<f64>; 3]) -> Result<()> {
    for (i, q) in p.iter().enumerate() {
        if !q.coords.iter().all(|c| c.is_finite()) {
            return Err(GraspError::NonFiniteContact {
                index: i + 1,
                x: q.x,
                y: q.y,
                z: q.z,
            });
        }
        if q.coords.iter().any(|c| c.abs() > MAX_COORDINATE) {
            return Err(GraspError::ContactOutOfRange {
                index: i + 1,
                x: q.x,
                y: q.y,
                z: q.z,
                max: MAX_COORDINATE,
            });
        }
    }
    let pairs = [(0usize, 1usize), (1, 2), (2, 0)];
    let mut longest: f64 = 0.0;
    for (i, j) in pairs {
        let distance = (p[j] - p[i]).norm();
        if distance < COINCIDENT_TOLERANCE {
            return Err(GraspError::CoincidentContacts {
                first: i.min(j) + 1,
                second: i.max(j) + 1,
                distance,
                tolerance: COINCIDENT_TOLERANCE,
            });
        }
        longest = longest.max(distance);
    }
    let twice_area = (p[1] - p[0]).cross(&(p[2] - p[1])).norm();
    let ratio = twice_area / (longest * longest);
    if ratio.is_nan() || ratio < COLLINEAR_TOLERANCE {
        return Err(GraspError::CollinearContacts {
            ratio,
            tolerance: COLLINEAR_TOLERANCE,
        });
    }
    Ok(())
}

impl GraspFrame {
    /// The grasp frame of contacts `p1`, `p2`, `p3` given in the palm frame, exactly as Eq. 7.
    ///
    /// # Errors
    /// [`GraspError::NonFiniteContact`] for a NaN or infinite coordinate,
    /// [`GraspError::CoincidentContacts`] for two contacts within [`COINCIDENT_TOLERANCE`],
    /// [`GraspError::CollinearContacts`] below [`COLLINEAR_TOLERANCE`].
    pub fn from_contacts(p1: Point3<f64>, p2: Point3<f64>, p3: Point3<f64>) -> Result<Self> {
        validate_contacts([&p1, &p2, &p3])?;
        let origin = Point3::from((p1.coords + p2.coords + p3.coords) / 3.0);
        let gx = (p2 - p1).normalize();
        let gz = (p3 - p2).cross(&gx).normalize();
        let gy = gz.cross(&gx);
        let m = Matrix3::from_columns(&[gx, gy, gz]);
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
        Ok(Self {
            pose: Isometry3::from_parts(Translation3::from(origin.coords), rotation),
        })
    }

    /// A grasp frame at a given pose (grasp-frame → palm-frame coordinates).
    ///
    /// # Errors
    /// [`GraspError::NonFinite`] if any component of the pose is NaN or infinite.
    pub fn from_pose(pose: Isometry3<f64>) -> Result<Self> {
        if !isometry_is_finite(&pose) {
            return Err(GraspError::NonFinite {
                what: "grasp-frame pose",
            });
        }
        Ok(Self { pose })
    }

    /// The pose X in the palm frame: maps grasp-frame coordinates to palm-frame coordinates.
    #[must_use]
    pub fn pose(&self) -> &Isometry3<f64> {
        &self.pose
    }

    /// The origin g_o (centroid of the contacts) in the palm frame, m.
    #[must_use]
    pub fn origin(&self) -> Point3<f64> {
        Point3::from(self.pose.translation.vector)
    }

    /// The rotation [g_x g_y g_z] as a unit quaternion (grasp → palm).
    #[must_use]
    pub fn rotation(&self) -> UnitQuaternion<f64> {
        self.pose.rotation
    }

    /// g_x in the palm frame (unit).
    #[must_use]
    pub fn x_axis(&self) -> Vector3<f64> {
        self.pose.rotation * Vector3::x()
    }

    /// g_y in the palm frame (unit).
    #[must_use]
    pub fn y_axis(&self) -> Vector3<f64> {
        self.pose.rotation * Vector3::y()
    }

    /// g_z in the palm frame (unit).
    #[must_use]
    pub fn z_axis(&self) -> Vector3<f64> {
        self.pose.rotation * Vector3::z()
    }

    /// A point given in grasp-frame coordinates, expressed in the palm frame.
    #[must_use]
    pub fn to_palm(&self, point_in_grasp: &Point3<f64>) -> Point3<f64> {
        self.pose * point_in_grasp
    }
}

impl From<GraspFrame> for Isometry3<f64> {
    fn from(frame: GraspFrame) -> Self {
        frame.pose
    }
}

pub(crate) fn isometry_is_finite(pose: &Isometry3<f64>) -> bool {
    pose.translation.vector.iter().all(|c| c.is_finite())
        && pose.rotation.coords.iter().all(|c| c.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
        Point3::new(x, y, z)
    }

    #[test]
    fn non_finite_contact_is_named() {
        let err = GraspFrame::from_contacts(
            p(0.0, 0.0, 0.0),
            p(1.0, f64::INFINITY, 0.0),
            p(0.0, 1.0, 0.0),
        )
        .unwrap_err();
        assert_eq!(
            err,
            GraspError::NonFiniteContact {
                index: 2,
                x: 1.0,
                y: f64::INFINITY,
                z: 0.0
            }
        );
        let err =
            GraspFrame::from_contacts(p(0.0, 0.0, 0.0), p(1.0, 0.0, 0.0), p(0.0, 1.0, f64::NAN))
                .unwrap_err();
        assert!(
            matches!(err, GraspError::NonFiniteContact { index: 3, x, y, z }
            if x.to_bits() == 0.0f64.to_bits() && y.to_bits() == 1.0f64.to_bits() && z.is_nan())
        );
    }

    #[test]
    fn coincident_contacts_are_rejected() {
        let err = GraspFrame::from_contacts(p(0.0, 0.0, 0.0), p(1.0, 0.0, 0.0), p(1.0, 0.0, 1e-10))
            .unwrap_err();
        assert_eq!(
            err,
            GraspError::CoincidentContacts {
                first: 2,
                second: 3,
                distance: 1e-10,
                tolerance: COINCIDENT_TOLERANCE
            }
        );
    }

    #[test]
    fn collinear_contacts_are_rejected() {
        let err = GraspFrame::from_contacts(p(0.0, 0.0, 0.0), p(1.0, 0.0, 0.0), p(2.0, 0.0, 0.0))
            .unwrap_err();
        assert_eq!(
            err,
            GraspError::CollinearContacts {
                ratio: 0.0,
                tolerance: COLLINEAR_TOLERANCE
            }
        );
        // Just above the tolerance the frame is still built.
        assert!(
            GraspFrame::from_contacts(p(0.0, 0.0, 0.0), p(1.0, 0.0, 0.0), p(2.0, 1e-8, 0.0))
                .is_ok()
        );
    }

    #[test]
    fn huge_contacts_are_out_of_range_not_collinear() {
        let big = 1e200;
        assert_eq!(
            GraspFrame::from_contacts(p(big, 0.0, 0.0), p(0.0, big, 0.0), p(0.0, 0.0, big))
                .unwrap_err(),
            GraspError::ContactOutOfRange {
                index: 1,
                x: big,
                y: 0.0,
                z: 0.0,
                max: MAX_COORDINATE
            }
        );
        // At the bound the frame is still finite.
        let m = MAX_COORDINATE;
        let f = GraspFrame::from_contacts(p(m, 0.0, 0.0), p(0.0, m, 0.0), p(-m, -m, 0.0)).unwrap();
        assert!(f.pose().rotation.coords.iter().all(|c| c.is_finite()));
    }

    #[test]
    fn non_finite_pose_is_rejected() {
        let mut pose = Isometry3::identity();
        pose.translation.vector.x = f64::NAN;
        assert_eq!(
            GraspFrame::from_pose(pose).unwrap_err(),
            GraspError::NonFinite {
                what: "grasp-frame pose"
            }
        );
    }
}
