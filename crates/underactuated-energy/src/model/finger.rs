//! A validated planar finger.

use nalgebra::{Point3, Vector3};

use crate::error::Result;

/// A validated joint.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Joint {
    pub(crate) link_length: f64,
    pub(crate) stiffness: f64,
    pub(crate) rest_angle: f64,
    pub(crate) pulley_radius: f64,
    pub(crate) lower: f64,
    pub(crate) upper: f64,
    pub(crate) nominal: f64,
}

/// A validated planar finger: a serial chain of revolute joints in a vertical plane through its
/// base, with a torsion spring, a tendon pulley and limits per joint, and an actuator pulley.
/// See [`FingerSpec`](crate::FingerSpec) for the frame conventions.
#[derive(Debug, Clone, PartialEq)]
pub struct FingerModel {
    pub(crate) base: Point3<f64>,
    pub(crate) x_axis: Vector3<f64>,
    pub(crate) z_axis: Vector3<f64>,
    /// The joint axis in the palm frame (positive rotation = flexion): −y of the finger frame.
    pub(crate) axis: Vector3<f64>,
    pub(crate) joints: Vec<Joint>,
    pub(crate) tip_offset: [f64; 2],
    pub(crate) contact_normal_angle: f64,
    pub(crate) actuator_radius: f64,
    /// k_t, N/m, for an elastic tendon; `None` for a rigid one.
    pub(crate) tendon_stiffness: Option<f64>,
}

impl FingerModel {
    /// The number of joints.
    #[must_use]
    pub fn joint_count(&self) -> usize {
        self.joints.len()
    }

    /// The proximal pivot in the palm frame, m.
    #[must_use]
    pub fn base(&self) -> Point3<f64> {
        self.base
    }

    /// The joint axis in the palm frame (the finger plane's normal; positive rotation flexes).
    #[must_use]
    pub fn joint_axis(&self) -> Vector3<f64> {
        self.axis
    }

    /// The actuator pulley radius r_a, m.
    #[must_use]
    pub fn actuator_radius(&self) -> f64 {
        self.actuator_radius
    }

    /// The tendon's series stiffness k_t, N/m (`None`: a rigid tendon).
    #[must_use]
    pub fn tendon_stiffness(&self) -> Option<f64> {
        self.tendon_stiffness
    }

    /// The tendon's constraint value c = Σ r_j θ_j − r_a a, m: zero for a taut rigid tendon; for
    /// an elastic one −c is its stretch.
    pub(crate) fn tendon_gap(&self, angles: &[f64], a: f64) -> f64 {
        self.joints
            .iter()
            .zip(angles)
            .map(|(j, t)| j.pulley_radius * t)
            .sum::<f64>()
            - self.actuator_radius * a
    }

    /// The tension k_t·(r_a a − Σ r θ) of an elastic tendon at joint angles `angles` and actuation
    /// `a`, N (negative: the tendon would have to push); `None` for a rigid tendon, whose tension
    /// is a multiplier of the equilibrium.
    ///
    /// # Errors
    /// [`EnergyError::DimensionMismatch`](crate::EnergyError::DimensionMismatch) unless `angles` has one angle per joint,
    /// [`EnergyError::NonFinite`](crate::EnergyError::NonFinite) for an angle that is not finite.
    pub fn elastic_tension(&self, angles: &[f64], a: f64) -> Result<Option<f64>> {
        self.check_angles(angles)?;
        Ok(self.tension_unchecked(angles, a))
    }

    /// [`FingerModel::elastic_tension`] for angles known to have the finger's length.
    pub(crate) fn tension_unchecked(&self, angles: &[f64], a: f64) -> Option<f64> {
        self.tendon_stiffness
            .map(|k| -k * self.tendon_gap(angles, a))
    }

    /// The joint limits `(lower, upper)`, rad.
    #[must_use]
    pub fn limits(&self) -> Vec<(f64, f64)> {
        self.joints.iter().map(|j| (j.lower, j.upper)).collect()
    }

    /// The actuator position a = Σ r_j θ_j / r_a that keeps the tendon taut at joint angles
    /// `angles` (Eq. 5 integrated from the all-zero pose), rad.
    ///
    /// # Errors
    /// [`EnergyError::DimensionMismatch`](crate::EnergyError::DimensionMismatch) unless `angles` has one angle per joint,
    /// [`EnergyError::NonFinite`](crate::EnergyError::NonFinite) for an angle that is not finite.
    pub fn actuation_for(&self, angles: &[f64]) -> Result<f64> {
        self.check_angles(angles)?;
        Ok(self.actuation_unchecked(angles))
    }

    /// [`FingerModel::actuation_for`] for angles known to have the finger's length.
    pub(crate) fn actuation_unchecked(&self, angles: &[f64]) -> f64 {
        self.joints
            .iter()
            .zip(angles)
            .map(|(j, t)| j.pulley_radius * t)
            .sum::<f64>()
            / self.actuator_radius
    }

    /// The actuator range `(min, max)` that the joint limits allow, rad.
    #[must_use]
    pub fn actuator_range(&self) -> (f64, f64) {
        let lo: Vec<f64> = self.joints.iter().map(|j| j.lower).collect();
        let hi: Vec<f64> = self.joints.iter().map(|j| j.upper).collect();
        (self.actuation_unchecked(&lo), self.actuation_unchecked(&hi))
    }

    /// The elastic energy ½ Σ k (θ − θ₀)² of the finger, J (Eq. 8).
    ///
    /// # Errors
    /// [`EnergyError::DimensionMismatch`](crate::EnergyError::DimensionMismatch) unless `angles` has one angle per joint,
    /// [`EnergyError::NonFinite`](crate::EnergyError::NonFinite) for an angle that is not finite.
    pub fn energy(&self, angles: &[f64]) -> Result<f64> {
        self.check_angles(angles)?;
        Ok(self.energy_unchecked(angles))
    }

    /// [`FingerModel::energy`] for angles known to have the finger's length.
    pub(crate) fn energy_unchecked(&self, angles: &[f64]) -> f64 {
        self.joints
            .iter()
            .zip(angles)
            .map(|(j, t)| 0.5 * j.stiffness * (t - j.rest_angle).powi(2))
            .sum()
    }
}
