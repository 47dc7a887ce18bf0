//! The step twist Ẋ = (Δp, Δφ) between two poses (DESIGN.md's convention).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// The motion Ẋ of one step from pose A to pose B, both in the palm frame: Δp = p_B − p_A (the
/// origin's displacement, m) and Δφ = the rotation vector of R_B·R_Aᵀ (axis × angle, rad, palm
/// frame). This is the one definition of a step's grasp-frame motion in the project.
///
/// [`Twist::between`] and [`Twist::apply`] are inverse: `Twist::between(a, b).apply(a) == b` up to
/// rounding, for any rotation of angle below π.
///
/// # Example
/// ```
/// use grasp_frame::Twist;
/// use nalgebra::{Isometry3, Vector3};
///
/// let a = Isometry3::new(Vector3::new(0.0, 0.0, 0.1), Vector3::new(0.0, 0.0, 0.2));
/// let b = Isometry3::new(Vector3::new(0.001, 0.0, 0.1), Vector3::new(0.0, 0.0, 0.25));
/// let step = Twist::between(&a, &b);
/// assert!((step.translation - Vector3::new(0.001, 0.0, 0.0)).norm() < 1e-15);
/// assert!((step.rotation - Vector3::new(0.0, 0.0, 0.05)).norm() < 1e-12);
/// assert!((step.apply(&a).to_homogeneous() - b.to_homogeneous()).norm() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Twist {
    /// Δp: displacement of the origin, palm frame, m.
    pub translation: Vector3<f64>,
    /// Δφ: rotation vector of R_new·R_oldᵀ, palm frame, rad.
    pub rotation: Vector3<f64>,
}

impl Twist {
    /// A twist from its parts.
    #[must_use]
    pub fn new(translation: Vector3<f64>, rotation: Vector3<f64>) -> Self {
        Self {
            translation,
            rotation,
        }
    }

    /// The zero motion.
    #[must_use]
    pub fn zero() -> Self {
        Self::default()
    }

    /// The step from `from` to `to`.
    #[must_use]
    pub fn between(from: &Isometry3<f64>, to: &Isometry3<f64>) -> Self {
        let translation = to.translation.vector - from.translation.vector;
        let rotation = (to.rotation * from.rotation.inverse()).scaled_axis();
        Self {
            translation,
            rotation,
        }
    }

    /// The pose reached by applying this step to `pose`: p + Δp, exp(Δφ)·R.
    #[must_use]
    pub fn apply(&self, pose: &Isometry3<f64>) -> Isometry3<f64> {
        let translation = Translation3::from(pose.translation.vector + self.translation);
        let rotation = UnitQuaternion::from_scaled_axis(self.rotation) * pose.rotation;
        Isometry3::from_parts(translation, rotation)
    }

    /// `[Δp_x, Δp_y, Δp_z, Δφ_x, Δφ_y, Δφ_z]`.
    #[must_use]
    pub fn to_array(&self) -> [f64; 6] {
        let (p, r) = (self.translation, self.rotation);
        [p.x, p.y, p.z, r.x, r.y, r.z]
    }

    /// The twist scaled by `factor` (both parts).
    #[must_use]
    pub fn scaled(&self, factor: f64) -> Self {
        Self {
            translation: self.translation * factor,
            rotation: self.rotation * factor,
        }
    }

    /// True when every component is finite.
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.to_array().iter().all(|c| c.is_finite())
    }
}
