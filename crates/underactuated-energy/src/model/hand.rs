//! A validated hand: three holding fingers (and any idle ones) with the energy, actuation and
//! limits of the hand's joint vector.

use serde::{Deserialize, Serialize};

use super::finger::FingerModel;
use super::spec::HandSpec;
use crate::error::{EnergyError, Result};

/// How a plant differs from the nominal model, for robustness experiments: every spring
/// stiffness, link length (and tip offset) and pulley radius (joint and actuator) multiplied by
/// its factor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Scale {
    /// Factor on every spring stiffness.
    pub stiffness: f64,
    /// Factor on every link length and tip offset.
    pub length: f64,
    /// Factor on every pulley radius.
    pub pulley: f64,
}

impl Default for Scale {
    fn default() -> Self {
        Self {
            stiffness: 1.0,
            length: 1.0,
            pulley: 1.0,
        }
    }
}

/// A validated hand: three planar fingers holding the object, finger i of [`HandModel::fingers`]
/// holding contact p(i+1) of the grasp frame (Eq. 7) and driven by actuator i through its tendon
/// (Eq. 5), and any number of idle fingers ([`HandModel::idle_fingers`]) that do not touch the
/// object.
///
/// Everything that simulates the hand (joint vectors, actuations, the equilibrium, validity,
/// grasps, transition maps) is about the three holding fingers only.
///
/// Serialises as its [`HandSpec`]; deserialising validates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "HandSpec", into = "HandSpec")]
pub struct HandModel {
    pub(crate) spec: HandSpec,
    /// The holding fingers in contact order: `fingers[i]` is `spec.fingers[holding[i]]`.
    pub(crate) fingers: Vec<FingerModel>,
    /// The other fingers, in spec order.
    pub(crate) idle: Vec<FingerModel>,
    /// The spec indices of the fingers holding p1, p2, p3.
    pub(crate) holding: [usize; 3],
    /// Index of each finger's first joint in the hand's joint vector, and the total.
    pub(crate) offsets: [usize; 4],
}

impl TryFrom<HandSpec> for HandModel {
    type Error = EnergyError;
    fn try_from(spec: HandSpec) -> Result<Self> {
        spec.build()
    }
}

impl From<HandModel> for HandSpec {
    fn from(model: HandModel) -> Self {
        model.spec
    }
}

impl HandModel {
    /// A hand read from a JSON model file (the [`HandSpec`] schema, documented in
    /// `docs/model.md`).
    ///
    /// # Errors
    /// [`EnergyError::ModelFile`] for malformed JSON or a missing, unknown or wrongly typed field
    /// (named by its path), [`EnergyError::InvalidModel`] for a value out of its domain.
    pub fn from_json(text: &str) -> Result<Self> {
        crate::model_file::parse(text)?.build()
    }

    /// The model as a JSON model file.
    #[must_use]
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(&self.spec).expect("a HandSpec always serialises")
    }

    /// The model's spec (its file form): every finger, holding and idle, and `holding`.
    #[must_use]
    pub fn spec(&self) -> &HandSpec {
        &self.spec
    }

    /// A plant that differs from this model by `scale` (springs, lengths, pulleys).
    ///
    /// # Errors
    /// [`EnergyError::InvalidParameter`] for a factor that is not finite and positive.
    pub fn scaled(&self, scale: Scale) -> Result<Self> {
        for (name, v) in [
            ("scale.stiffness", scale.stiffness),
            ("scale.length", scale.length),
            ("scale.pulley", scale.pulley),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(EnergyError::InvalidParameter {
                    name,
                    value: v,
                    reason: "a scale factor must be finite and positive",
                });
            }
        }
        let mut spec = self.spec.clone();
        for f in &mut spec.fingers {
            f.actuator_radius *= scale.pulley;
            f.tip_offset = f.tip_offset.map(|o| o * scale.length);
            for j in &mut f.joints {
                j.stiffness *= scale.stiffness;
                j.link_length *= scale.length;
                j.pulley_radius *= scale.pulley;
            }
        }
        spec.build()
    }

    /// The same hand with every tendon's series stiffness set to `k` (N/m; `None`: rigid
    /// tendons), idle fingers included.
    ///
    /// # Errors
    /// [`EnergyError::InvalidModel`] for a stiffness that is not finite and positive.
    pub fn with_tendon_stiffness(&self, k: Option<f64>) -> Result<Self> {
        let mut spec = self.spec.clone();
        for f in &mut spec.fingers {
            f.tendon_stiffness = k;
        }
        spec.build()
    }

    /// The validity rule the model file asks for ([`HandSpec::rule`]), if any.
    #[must_use]
    pub fn rule(&self) -> Option<crate::rule::ValidityRule> {
        self.spec.rule
    }

    /// Whether the contact normals are the object's, fixed in the object, rather than the
    /// fingertips' ([`HandSpec::object_normals`]).
    #[must_use]
    pub fn object_normals(&self) -> bool {
        self.spec.object_normals
    }

    /// The same hand with object or fingertip contact normals ([`HandSpec::object_normals`]).
    #[must_use]
    pub fn with_object_normals(&self, object_normals: bool) -> Self {
        let mut out = self.clone();
        out.spec.object_normals = object_normals;
        out
    }

    /// Whether any holding finger has an elastic tendon.
    #[must_use]
    pub fn has_elastic_tendons(&self) -> bool {
        self.fingers.iter().any(|f| f.tendon_stiffness.is_some())
    }

    /// The total elastic energy at joint angles `q` and actuation `a`: the joint springs (Eq. 8)
    /// and the elastic tendons' ½ k_t (r_a a − Σ r θ)², J.
    ///
    /// # Errors
    /// [`EnergyError::DimensionMismatch`] unless `q` has [`HandModel::joint_count`] angles,
    /// [`EnergyError::NonFinite`] for an angle that is not finite.
    pub fn energy_at(&self, q: &[f64], a: &[f64; 3]) -> Result<f64> {
        self.check_q(q)?;
        Ok(self.energy_at_unchecked(q, a))
    }

    /// [`HandModel::energy_at`] for a joint vector known to have the hand's length.
    pub(crate) fn energy_at_unchecked(&self, q: &[f64], a: &[f64; 3]) -> f64 {
        self.energy_unchecked(q)
            + (0..3)
                .filter_map(|i| {
                    let f = &self.fingers[i];
                    f.tendon_stiffness
                        .map(|k| 0.5 * k * f.tendon_gap(&q[self.finger_joints(i)], a[i]).powi(2))
                })
                .sum::<f64>()
    }

    /// The three fingers holding the object, in contact order: finger i holds contact p(i+1)
    /// and is driven by actuator i, and `fingers()[i]` is the spec's finger `holding()[i]`. Joint
    /// vectors, actuations and the "finger" of errors index these fingers.
    #[must_use]
    pub fn fingers(&self) -> &[FingerModel] {
        &self.fingers
    }

    /// The fingers that do not hold the object, in the spec's order (empty for a three-finger
    /// hand).
    ///
    /// An idle finger is not simulated: it does not touch the object, has no joints in the
    /// hand's joint vector and no actuator in its actuation, its springs are not in the energy
    /// and it does not enter the equilibrium or the validity checks. Its configuration is left
    /// to the caller (e.g. held open, out of the way); the model does not check that it stays
    /// clear of the object or of the holding fingers.
    #[must_use]
    pub fn idle_fingers(&self) -> &[FingerModel] {
        &self.idle
    }

    /// The indices into the spec's fingers of the fingers holding contacts p1, p2 and p3 (the
    /// spec's `holding`, `[0, 1, 2]` when it is unset).
    #[must_use]
    pub fn holding(&self) -> [usize; 3] {
        self.holding
    }

    /// The total number of joints (the length of a joint-angle vector).
    #[must_use]
    pub fn joint_count(&self) -> usize {
        self.offsets[3]
    }

    /// The joints of finger `i` as a range of the hand's joint vector.
    #[must_use]
    pub fn finger_joints(&self, i: usize) -> std::ops::Range<usize> {
        self.offsets[i]..self.offsets[i + 1]
    }

    /// The actuator ranges `[(min, max); 3]` that the joint limits allow, rad.
    #[must_use]
    pub fn actuator_limits(&self) -> [(f64, f64); 3] {
        [0, 1, 2].map(|i| self.fingers[i].actuator_range())
    }

    /// The actuator positions that keep every tendon taut at joint angles `q`, rad.
    ///
    /// # Errors
    /// [`EnergyError::DimensionMismatch`] unless `q` has [`HandModel::joint_count`] angles,
    /// [`EnergyError::NonFinite`] for an angle that is not finite.
    pub fn actuation_for(&self, q: &[f64]) -> Result<[f64; 3]> {
        self.check_q(q)?;
        Ok([0, 1, 2].map(|i| self.fingers[i].actuation_unchecked(&q[self.finger_joints(i)])))
    }

    /// The lower and upper joint limits of the hand's joint vector.
    #[must_use]
    pub fn joint_limits(&self) -> (Vec<f64>, Vec<f64>) {
        let lo = self
            .fingers
            .iter()
            .flat_map(|f| f.joints.iter().map(|j| j.lower))
            .collect();
        let hi = self
            .fingers
            .iter()
            .flat_map(|f| f.joints.iter().map(|j| j.upper))
            .collect();
        (lo, hi)
    }

    /// The nominal grasping pose (every joint's `nominal` angle), rad.
    #[must_use]
    pub fn nominal_pose(&self) -> Vec<f64> {
        self.fingers
            .iter()
            .flat_map(|f| f.joints.iter().map(|j| j.nominal))
            .collect()
    }

    /// The total elastic energy Σ_i E^i(θ^i) at joint angles `q`, J (Eq. 8).
    ///
    /// # Errors
    /// [`EnergyError::DimensionMismatch`] unless `q` has [`HandModel::joint_count`] angles,
    /// [`EnergyError::NonFinite`] for an angle that is not finite.
    pub fn energy(&self, q: &[f64]) -> Result<f64> {
        self.check_q(q)?;
        Ok(self.energy_unchecked(q))
    }

    /// [`HandModel::energy`] for a joint vector known to have the hand's length.
    pub(crate) fn energy_unchecked(&self, q: &[f64]) -> f64 {
        (0..3)
            .map(|i| self.fingers[i].energy_unchecked(&q[self.finger_joints(i)]))
            .sum()
    }
}
