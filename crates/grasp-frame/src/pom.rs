//! Points of manipulation: Alg. 1's `calcTrans` and `invTrans`.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::error::{GraspError, Result};
use crate::frame::{GraspFrame, isometry_is_finite};

/// The fixed rigid transform t from the grasp frame X to a point of manipulation (POM) M ∈ SE(3):
/// M = X · t (paper Fig. 3, Alg. 1). t is expressed in grasp-frame coordinates, so it stays constant
/// while the object moves rigidly with the contacts.
///
/// The names of Alg. 1 map as follows:
///
/// | Alg. 1 | here |
/// |---|---|
/// | `t ← calcTrans(T, M)` | [`PomTransform::calc_trans`]`(&X, &M)` |
/// | `X ← invTrans(M, t)` | [`PomTransform::inv_trans`]`(&M)` |
/// | `M` for a grasp frame | [`PomTransform::pom`]`(&X)` |
///
/// # Example
/// ```
/// use grasp_frame::{GraspFrame, PomTransform};
/// use nalgebra::{Isometry3, Point3, Vector3};
///
/// let x = GraspFrame::from_pose(Isometry3::translation(0.0, 0.0, 0.1))?;
/// // The POM 5 cm above the grasp frame along g_z, with the grasp frame's rotation (Sec. V-A).
/// let t = PomTransform::from_translation(Vector3::new(0.0, 0.0, 0.05))?;
/// let m = t.pom(&x);
/// assert!((m.translation.vector - Vector3::new(0.0, 0.0, 0.15)).norm() < 1e-15);
/// // Alg. 1 line 4: the grasp frame that puts the POM at a goal position.
/// let xg = t.inv_trans_position(&Point3::new(0.01, 0.0, 0.15), &x)?;
/// assert!((xg.origin() - Point3::new(0.01, 0.0, 0.1)).norm() < 1e-15);
/// # Ok::<(), grasp_frame::GraspError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PomTransform {
    grasp_to_pom: Isometry3<f64>,
}

impl PomTransform {
    /// t from its isometry (POM coordinates → grasp-frame coordinates).
    ///
    /// # Errors
    /// [`GraspError::NonFinite`] for a NaN or infinite component.
    pub fn new(grasp_to_pom: Isometry3<f64>) -> Result<Self> {
        if !isometry_is_finite(&grasp_to_pom) {
            return Err(GraspError::NonFinite {
                what: "POM transform",
            });
        }
        Ok(Self { grasp_to_pom })
    }

    /// A POM at `offset` (grasp-frame coordinates, m) with the grasp frame's own rotation.
    ///
    /// # Errors
    /// [`GraspError::NonFinite`] for a NaN or infinite component.
    pub fn from_translation(offset: Vector3<f64>) -> Result<Self> {
        Self::new(Isometry3::from_parts(
            Translation3::from(offset),
            UnitQuaternion::identity(),
        ))
    }

    /// Alg. 1 `calcTrans`: t = X⁻¹ · M for an observed grasp frame X and POM pose M (both palm frame).
    ///
    /// # Errors
    /// [`GraspError::NonFinite`] if the POM pose has a NaN or infinite component.
    pub fn calc_trans(grasp: &GraspFrame, pom: &Isometry3<f64>) -> Result<Self> {
        if !isometry_is_finite(pom) {
            return Err(GraspError::NonFinite { what: "POM pose" });
        }
        Self::new(grasp.pose().inv_mul(pom))
    }

    /// t as an isometry (POM coordinates → grasp-frame coordinates).
    #[must_use]
    pub fn isometry(&self) -> &Isometry3<f64> {
        &self.grasp_to_pom
    }

    /// The POM pose M = X · t in the palm frame for a grasp frame X.
    #[must_use]
    pub fn pom(&self, grasp: &GraspFrame) -> Isometry3<f64> {
        grasp.pose() * self.grasp_to_pom
    }

    /// The POM position in the palm frame for a grasp frame X, m.
    #[must_use]
    pub fn pom_position(&self, grasp: &GraspFrame) -> Point3<f64> {
        Point3::from(self.pom(grasp).translation.vector)
    }

    /// Alg. 1 `invTrans`: the grasp frame X = M · t⁻¹ that puts the POM at pose `pom` (palm frame).
    ///
    /// # Errors
    /// [`GraspError::NonFinite`] if the POM pose has a NaN or infinite component.
    pub fn inv_trans(&self, pom: &Isometry3<f64>) -> Result<GraspFrame> {
        if !isometry_is_finite(pom) {
            return Err(GraspError::NonFinite { what: "POM pose" });
        }
        GraspFrame::from_pose(pom * self.grasp_to_pom.inverse())
    }

    /// `invTrans` for a goal given as a position only (the paper's waypoints): the goal grasp frame
    /// **keeps the orientation of `current`** and is translated so that the POM lands on `goal`.
    /// Because t is rigid, the POM also keeps its current orientation. The control loop then asks
    /// for pure translation of the grasp frame, which is what the paper's Cartesian velocity
    /// reference does.
    ///
    /// # Errors
    /// [`GraspError::NonFinite`] if the goal has a NaN or infinite coordinate.
    pub fn inv_trans_position(
        &self,
        goal: &Point3<f64>,
        current: &GraspFrame,
    ) -> Result<GraspFrame> {
        check_goal(goal)?;
        let rotation = current.rotation();
        let origin = goal.coords - rotation * self.grasp_to_pom.translation.vector;
        GraspFrame::from_pose(Isometry3::from_parts(Translation3::from(origin), rotation))
    }
}

impl PomTransform {
    /// `invTrans` for a goal given as a position only, reached the way an underactuated hand moves
    /// a point far from its contacts: **by pivoting the object about the grasp-frame origin**. The
    /// lever l from the grasp origin to the POM is turned (by the smallest rotation) to point at
    /// the goal's lateral offset, and the grasp origin moves along it for the rest:
    /// R_g = Rot(l → l + Δm⊥)·R, g_o' = goal − R_g·t. The POM lands on `goal` exactly; for a
    /// POM at the grasp origin (no lever) this is [`PomTransform::inv_trans_position`].
    ///
    /// # Errors
    /// [`GraspError::NonFinite`] if the goal has a NaN or infinite coordinate.
    pub fn inv_trans_position_pivoting(
        &self,
        goal: &Point3<f64>,
        current: &GraspFrame,
    ) -> Result<GraspFrame> {
        check_goal(goal)?;
        let rotation = current.rotation();
        let lever = rotation * self.grasp_to_pom.translation.vector;
        let length = lever.norm();
        if length < 1e-9 {
            return self.inv_trans_position(goal, current);
        }
        let delta = goal - self.pom_position(current);
        let across = delta - lever * (lever.dot(&delta) / (length * length));
        let turn = UnitQuaternion::rotation_between(&lever, &(lever + across))
            .unwrap_or_else(UnitQuaternion::identity);
        let goal_rotation = turn * rotation;
        let origin = goal.coords - goal_rotation * self.grasp_to_pom.translation.vector;
        GraspFrame::from_pose(Isometry3::from_parts(
            Translation3::from(origin),
            goal_rotation,
        ))
    }
}

fn check_goal(goal: &Point3<f64>) -> Result<()> {
    if goal.coords.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(GraspError::NonFinite {
            what: "POM goal position",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_inputs_are_rejected() {
        assert_eq!(
            PomTransform::from_translation(Vector3::new(0.0, f64::NAN, 0.0)).unwrap_err(),
            GraspError::NonFinite {
                what: "POM transform"
            }
        );
        let t = PomTransform::from_translation(Vector3::z()).expect("finite");
        let x = GraspFrame::from_pose(Isometry3::identity()).expect("finite");
        assert_eq!(
            t.inv_trans_position(&Point3::new(f64::INFINITY, 0.0, 0.0), &x)
                .unwrap_err(),
            GraspError::NonFinite {
                what: "POM goal position"
            }
        );
        let bad = Isometry3::translation(f64::NAN, 0.0, 0.0);
        assert_eq!(
            t.inv_trans(&bad).unwrap_err(),
            GraspError::NonFinite { what: "POM pose" }
        );
        assert_eq!(
            PomTransform::calc_trans(&x, &bad).unwrap_err(),
            GraspError::NonFinite { what: "POM pose" }
        );
    }
}
