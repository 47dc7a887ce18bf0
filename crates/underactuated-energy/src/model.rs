//! Finger and hand models, their file format and the Model O preset.
//!
//! The `*Spec` types are the serde file format (plain data, every field public); `build()`
//! validates a spec into the model types, whose invariants the solver relies on.

use std::f64::consts::PI;

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{EnergyError, Result};

/// One revolute joint of a planar finger and the link that follows it (file format).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointSpec {
    /// Length of the link after this joint (pivot to next pivot, or to the tip reference point
    /// for the last link), m.
    pub link_length: f64,
    /// Torsion-spring stiffness k, N·m/rad (Eq. 8).
    pub stiffness: f64,
    /// Spring rest angle θ₀, rad.
    #[serde(default)]
    pub rest_angle: f64,
    /// Tendon pulley radius at this joint, m (Eq. 5).
    pub pulley_radius: f64,
    /// Lower joint limit, rad.
    pub lower: f64,
    /// Upper joint limit, rad.
    pub upper: f64,
    /// A well-conditioned grasping angle, rad: the centre of random initial grasps and the start of
    /// the grasp-for-a-triangle search. Defaults to the middle of the limits.
    #[serde(default)]
    pub nominal: Option<f64>,
}

impl JointSpec {
    /// A joint with the given link length, stiffness, pulley radius and limits, rest angle 0.
    #[must_use]
    pub fn new(
        link_length: f64,
        stiffness: f64,
        pulley_radius: f64,
        lower: f64,
        upper: f64,
    ) -> Self {
        Self {
            link_length,
            stiffness,
            rest_angle: 0.0,
            pulley_radius,
            lower,
            upper,
            nominal: None,
        }
    }

    /// Sets the spring rest angle, rad.
    #[must_use]
    pub fn rest_angle(mut self, rest_angle: f64) -> Self {
        self.rest_angle = rest_angle;
        self
    }

    /// Sets the nominal grasping angle, rad.
    #[must_use]
    pub fn nominal(mut self, nominal: f64) -> Self {
        self.nominal = Some(nominal);
        self
    }
}

/// A planar finger (file format).
///
/// The finger frame has its origin at the proximal pivot; its x axis is the horizontal direction
/// *opposite* to `closing_azimuth` (the direction the straight finger points at all-zero joint
/// angles) and its z axis is the palm's z. The chain moves in the finger frame's x–z plane; a
/// positive joint angle turns the following links from +x towards +z and on towards the closing
/// direction (flexion).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FingerSpec {
    /// The proximal pivot in the palm frame, m.
    pub base: [f64; 3],
    /// The azimuth (angle from the palm's +x about +z) of the horizontal direction in which the
    /// finger closes, rad: the finger plane's direction (the ab/adduction setting).
    pub closing_azimuth: f64,
    /// The joints, proximal first (at least one).
    pub joints: Vec<JointSpec>,
    /// The contact point in the last link's frame, m: `[along the link beyond its length,
    /// towards the flexion side]`.
    #[serde(default)]
    pub tip_offset: [f64; 2],
    /// The fingertip's outward surface normal at the contact, as an angle from the last link's
    /// axis towards the flexion side, rad (0 = along the link, π/2 = the pad's normal).
    #[serde(default)]
    pub contact_normal_angle: f64,
    /// The actuator pulley radius r_a, m (Eq. 5).
    pub actuator_radius: f64,
    /// The tendon's series stiffness k_t, N/m: `None` (the default; omitted from files) is a
    /// rigid tendon (Eq. 5 as a constraint); a value makes the tendon a spring of that stiffness,
    /// adding ½ k_t (r_a a − Σ r θ)² to the energy (its tension is k_t times the stretch).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tendon_stiffness: Option<f64>,
}

impl FingerSpec {
    /// A finger at `base` closing towards `closing_azimuth`, with no joints yet.
    #[must_use]
    pub fn new(base: Point3<f64>, closing_azimuth: f64, actuator_radius: f64) -> Self {
        Self {
            base: [base.x, base.y, base.z],
            closing_azimuth,
            joints: Vec::new(),
            tip_offset: [0.0, 0.0],
            contact_normal_angle: 0.0,
            actuator_radius,
            tendon_stiffness: None,
        }
    }

    /// Makes the tendon elastic with series stiffness `k` (N/m), or rigid for `None`.
    #[must_use]
    pub fn tendon_stiffness(mut self, k: Option<f64>) -> Self {
        self.tendon_stiffness = k;
        self
    }

    /// Appends a joint (proximal first).
    #[must_use]
    pub fn joint(mut self, joint: JointSpec) -> Self {
        self.joints.push(joint);
        self
    }

    /// Sets the contact point offset and the contact normal angle.
    #[must_use]
    pub fn tip(mut self, along: f64, towards_flexion: f64, normal_angle: f64) -> Self {
        self.tip_offset = [along, towards_flexion];
        self.contact_normal_angle = normal_angle;
        self
    }
}

/// A hand (file format): three or more fingers, three of which hold the object, the finger
/// `holding[i]` holding contact p(i+1) of Eq. 7; each holding finger is driven by its own tendon
/// and actuator.
///
/// Without `holding` the hand has exactly three fingers and finger i holds contact p(i+1) (the
/// Model O's convention). The other fingers are *idle*: they do not touch the object and do not
/// enter the equilibrium (see [`HandModel::idle_fingers`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandSpec {
    /// A name for reports.
    #[serde(default)]
    pub name: String,
    /// The fingers (at least three).
    pub fingers: Vec<FingerSpec>,
    /// The indices into `fingers` of the fingers holding contacts p1, p2 and p3, in that order
    /// (distinct). `None` (the default; omitted from files) means `[0, 1, 2]` and then the hand
    /// has exactly three fingers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub holding: Option<[usize; 3]>,
    /// Which normals the friction cones and the pressing check use (default `false`; omitted
    /// from files when false). `false`: each contact's normal is the fingertip's outward normal
    /// at its contact point (`contact_normal_angle` on the last link), turning with the finger.
    /// `true`: the object's surface normal, fixed in the object. The soft fingertip conforms to
    /// the object's face, and the faces at the three contacts are taken perpendicular to the
    /// contact plane (a prism held around its sides): when the grasp is formed each normal is the
    /// fingertip's normal projected onto the plane of the three contacts, and from then on it
    /// turns with the grasp frame (Eq. 7). The kinematics are the same either way.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub object_normals: bool,
    /// The validity rule this hand is simulated under when a command names none (`None`, the
    /// default, omitted from files: the command's default). Written as
    /// `{"name": "custom", "force_checks": "at_formation", "joint_stops": true,
    /// "tension_at_steps": true}`; a name that disagrees with its parts, or contradictory parts,
    /// is refused (`docs/fidelity.md`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rule: Option<crate::rule::ValidityRule>,
}

impl HandSpec {
    /// A hand with no fingers yet (and `holding` unset).
    #[must_use]
    pub fn new(name: &str) -> Self {
        Self {
            name: name.to_owned(),
            fingers: Vec::new(),
            holding: None,
            object_normals: false,
            rule: None,
        }
    }

    /// Sets whether the contact normals are the object's ([`HandSpec::object_normals`]).
    #[must_use]
    pub fn object_normals(mut self, object_normals: bool) -> Self {
        self.object_normals = object_normals;
        self
    }

    /// Appends a finger.
    #[must_use]
    pub fn finger(mut self, finger: FingerSpec) -> Self {
        self.fingers.push(finger);
        self
    }

    /// Sets which fingers hold contacts p1, p2 and p3 (indices into the fingers).
    #[must_use]
    pub fn holding(mut self, holding: [usize; 3]) -> Self {
        self.holding = Some(holding);
        self
    }

    /// Validates the spec into a [`HandModel`].
    ///
    /// The finger count is checked first (at least three; exactly three without `holding`), then
    /// `holding` (every index in range, no index repeated), then every finger, holding or idle.
    ///
    /// # Errors
    /// [`EnergyError::InvalidModel`] naming the first bad field: `fingers` for a wrong finger
    /// count, `holding[k]` for an index out of range or repeated, `fingers[i]…` for a bad finger.
    pub fn build(&self) -> Result<HandModel> {
        let n = self.fingers.len();
        if n < 3 {
            return Err(invalid(
                "fingers".into(),
                n as f64,
                "a hand needs at least three fingers (one per contact of the grasp frame)",
            ));
        }
        let holding = match self.holding {
            None if n == 3 => [0, 1, 2],
            None => {
                return Err(invalid(
                    "fingers".into(),
                    n as f64,
                    "a hand with more than three fingers must name the three holding the object in `holding`",
                ));
            }
            Some(h) => {
                for (k, &i) in h.iter().enumerate() {
                    if i >= n {
                        return Err(invalid(
                            format!("holding[{k}]"),
                            i as f64,
                            "must be the index of a finger (less than the number of fingers)",
                        ));
                    }
                    if h[..k].contains(&i) {
                        return Err(invalid(
                            format!("holding[{k}]"),
                            i as f64,
                            "must differ from the other holding fingers (one finger per contact)",
                        ));
                    }
                }
                h
            }
        };
        let mut all = Vec::with_capacity(n);
        for (i, f) in self.fingers.iter().enumerate() {
            all.push(Some(build_finger(i, f)?));
        }
        // The holding fingers in contact order; the rest, in spec order, are idle.
        let fingers: Vec<FingerModel> = holding
            .iter()
            .filter_map(|&i| all.get_mut(i).and_then(Option::take))
            .collect();
        let idle: Vec<FingerModel> = all.into_iter().flatten().collect();
        let mut offsets = [0usize; 4];
        for (i, f) in fingers.iter().enumerate() {
            offsets[i + 1] = offsets[i] + f.joints.len();
        }
        Ok(HandModel {
            spec: self.clone(),
            fingers,
            idle,
            holding,
            offsets,
        })
    }
}

fn invalid(field: String, value: f64, reason: &'static str) -> EnergyError {
    EnergyError::InvalidModel {
        field,
        value,
        reason,
    }
}

fn positive(field: String, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, value, "must be finite and positive"))
    }
}

fn finite(field: String, value: f64) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(invalid(field, value, "must be finite"))
    }
}

fn build_finger(i: usize, f: &FingerSpec) -> Result<FingerModel> {
    let p = format!("fingers[{i}]");
    for (k, c) in f.base.iter().enumerate() {
        finite(format!("{p}.base[{k}]"), *c)?;
    }
    finite(format!("{p}.closing_azimuth"), f.closing_azimuth)?;
    if f.joints.is_empty() {
        return Err(invalid(
            format!("{p}.joints"),
            0.0,
            "a finger needs at least one joint",
        ));
    }
    if f.joints.len() > 8 {
        return Err(invalid(
            format!("{p}.joints"),
            f.joints.len() as f64,
            "at most 8 joints per finger",
        ));
    }
    let mut joints = Vec::with_capacity(f.joints.len());
    for (j, s) in f.joints.iter().enumerate() {
        let q = format!("{p}.joints[{j}]");
        positive(format!("{q}.link_length"), s.link_length)?;
        positive(format!("{q}.stiffness"), s.stiffness)?;
        finite(format!("{q}.rest_angle"), s.rest_angle)?;
        positive(format!("{q}.pulley_radius"), s.pulley_radius)?;
        finite(format!("{q}.lower"), s.lower)?;
        finite(format!("{q}.upper"), s.upper)?;
        if s.upper <= s.lower {
            return Err(invalid(
                format!("{q}.upper"),
                s.upper,
                "must be greater than lower",
            ));
        }
        let nominal = s.nominal.unwrap_or(0.5 * (s.lower + s.upper));
        if !(nominal >= s.lower && nominal <= s.upper) {
            return Err(invalid(
                format!("{q}.nominal"),
                nominal,
                "must lie within [lower, upper]",
            ));
        }
        joints.push(Joint {
            link_length: s.link_length,
            stiffness: s.stiffness,
            rest_angle: s.rest_angle,
            pulley_radius: s.pulley_radius,
            lower: s.lower,
            upper: s.upper,
            nominal,
        });
    }
    finite(format!("{p}.tip_offset[0]"), f.tip_offset[0])?;
    finite(format!("{p}.tip_offset[1]"), f.tip_offset[1])?;
    finite(format!("{p}.contact_normal_angle"), f.contact_normal_angle)?;
    if f.contact_normal_angle.abs() > PI {
        return Err(invalid(
            format!("{p}.contact_normal_angle"),
            f.contact_normal_angle,
            "must lie within [-π, π]",
        ));
    }
    positive(format!("{p}.actuator_radius"), f.actuator_radius)?;
    if let Some(k) = f.tendon_stiffness {
        positive(format!("{p}.tendon_stiffness"), k)?;
    }
    let (s, c) = f.closing_azimuth.sin_cos();
    let x_axis = Vector3::new(-c, -s, 0.0);
    let z_axis = Vector3::z();
    let y_axis = z_axis.cross(&x_axis);
    Ok(FingerModel {
        base: Point3::new(f.base[0], f.base[1], f.base[2]),
        x_axis,
        z_axis,
        axis: -y_axis,
        joints,
        tip_offset: f.tip_offset,
        contact_normal_angle: f.contact_normal_angle,
        actuator_radius: f.actuator_radius,
        tendon_stiffness: f.tendon_stiffness,
    })
}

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
/// See [`FingerSpec`] for the frame conventions.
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
    #[must_use]
    pub fn elastic_tension(&self, angles: &[f64], a: f64) -> Option<f64> {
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
    #[must_use]
    pub fn actuation_for(&self, angles: &[f64]) -> f64 {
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
        (self.actuation_for(&lo), self.actuation_for(&hi))
    }

    /// The elastic energy ½ Σ k (θ − θ₀)² of the finger, J (Eq. 8).
    #[must_use]
    pub fn energy(&self, angles: &[f64]) -> f64 {
        self.joints
            .iter()
            .zip(angles)
            .map(|(j, t)| 0.5 * j.stiffness * (t - j.rest_angle).powi(2))
            .sum()
    }
}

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

/// The Model O's numbers (DESIGN.md; each cited with its source in `docs/model.md` and
/// `docs/fidelity.md`). Geometry and joint ranges are the GRAB Lab's Model O URDF
/// (`openhand_simulation`, `model_o/model_o.urdf`) where it gives them; the tip from the OpenHand
/// CAD; pulleys and springs estimated, as the paper estimates them.
pub mod model_o {
    /// Proximal link, pivot to pivot, m (URDF: 62 mm).
    pub const PROXIMAL_LINK: f64 = 0.062;
    /// Distal pivot to the centre of the fingertip arc, m (OpenHand CAD).
    pub const DISTAL_TO_ARC_CENTRE: f64 = 0.0375;
    /// Radius of the fingertip arc, m (tip ≈ 48 mm from the distal pivot; OpenHand CAD).
    pub const TIP_ARC_RADIUS: f64 = 0.0105;
    /// Height of the proximal pivots above the palm, m (OpenHand CAD).
    pub const PIVOT_HEIGHT: f64 = 0.021;
    /// Finger bases (x, y) in the palm frame, m: thumb, then the fingers at +x and −x (URDF:
    /// thumb at (0, +34) mm, fingers at (±27, −34) mm).
    pub const BASES_XY: [[f64; 2]; 3] = [[0.0, 0.034], [0.027, -0.034], [-0.027, -0.034]];
    /// Proximal joint range, rad (URDF: 0–3.0).
    pub const PROXIMAL_RANGE: (f64, f64) = (0.0, 3.0);
    /// Distal joint range, rad (URDF: 0–1.24; whether the URDF's distal zero is the straight
    /// finger is not settled by the file).
    pub const DISTAL_RANGE: (f64, f64) = (0.0, 1.24);
    /// Actuator pulley radius r_a, m (estimated).
    pub const R_A: f64 = 0.0105;
    /// Proximal pulley radius r_p, m (estimated).
    pub const R_P: f64 = 0.00635;
    /// Distal pulley radius r_d, m (estimated).
    pub const R_D: f64 = 0.008;
    /// Proximal spring stiffness k_p, N·m/rad (estimated).
    pub const K_P: f64 = 0.178;
    /// Distal spring stiffness k_d, N·m/rad (estimated).
    pub const K_D: f64 = 0.49;
    /// Spring rest angles (proximal, distal), rad: a convention (θ = 0, the finger lying open
    /// outward), since no source gives the open hand's pose; `docs/fidelity.md` shows the effect
    /// of an upright proximal rest.
    pub const REST: (f64, f64) = (0.0, 0.0);
    /// The contact's position on the tip arc and the contact normal: this angle from the distal
    /// link's axis towards the pad (estimated: half-way between the tip's end and its pad).
    pub const CONTACT_ARC_ANGLE: f64 = std::f64::consts::FRAC_PI_4;
    /// Nominal proximal angle for grasps, rad (estimated: a well-conditioned pose, Table I sizes).
    pub const NOMINAL_PROXIMAL: f64 = 1.25;
    /// Nominal distal angle for grasps, rad (estimated, as above).
    pub const NOMINAL_DISTAL: f64 = 0.82;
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
    spec: HandSpec,
    /// The holding fingers in contact order: `fingers[i]` is `spec.fingers[holding[i]]`.
    pub(crate) fingers: Vec<FingerModel>,
    /// The other fingers, in spec order.
    idle: Vec<FingerModel>,
    /// The spec indices of the fingers holding p1, p2, p3.
    holding: [usize; 3],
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
    /// The Yale OpenHand Model O with the finger planes aimed at the palm centre (the
    /// well-conditioned ab/adduction setting).
    #[must_use]
    pub fn model_o() -> Self {
        let azimuths = model_o::BASES_XY.map(|[x, y]| (-y).atan2(-x));
        Self::model_o_with_planes(azimuths).expect("the Model O's constants are a valid model")
    }

    /// The Model O with each finger plane's closing direction given as an azimuth in the palm's
    /// xy-plane, rad (thumb, +x finger, −x finger). `model_o()` aims them at the palm centre;
    /// two fingers parallel facing the thumb is `[-π/2, π/2, π/2]`.
    ///
    /// # Errors
    /// [`EnergyError::InvalidModel`] for a non-finite azimuth.
    pub fn model_o_with_planes(closing_azimuths: [f64; 3]) -> Result<Self> {
        use model_o::*;
        let mut spec = HandSpec::new("Yale OpenHand Model O");
        for (i, [x, y]) in BASES_XY.into_iter().enumerate() {
            let (s, c) = CONTACT_ARC_ANGLE.sin_cos();
            let finger = FingerSpec::new(Point3::new(x, y, PIVOT_HEIGHT), closing_azimuths[i], R_A)
                .joint(
                    JointSpec::new(PROXIMAL_LINK, K_P, R_P, PROXIMAL_RANGE.0, PROXIMAL_RANGE.1)
                        .rest_angle(REST.0)
                        .nominal(NOMINAL_PROXIMAL),
                )
                .joint(
                    JointSpec::new(
                        DISTAL_TO_ARC_CENTRE,
                        K_D,
                        R_D,
                        DISTAL_RANGE.0,
                        DISTAL_RANGE.1,
                    )
                    .rest_angle(REST.1)
                    .nominal(NOMINAL_DISTAL),
                )
                .tip(TIP_ARC_RADIUS * c, TIP_ARC_RADIUS * s, CONTACT_ARC_ANGLE);
            spec = spec.finger(finger);
        }
        // Soft fingertips conform to the object's faces: the friction cones are the object's.
        spec.object_normals(true).build()
    }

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
    #[must_use]
    pub fn energy_at(&self, q: &[f64], a: &[f64; 3]) -> f64 {
        self.energy(q)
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
    #[must_use]
    pub fn actuation_for(&self, q: &[f64]) -> [f64; 3] {
        [0, 1, 2].map(|i| self.fingers[i].actuation_for(&q[self.finger_joints(i)]))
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
    #[must_use]
    pub fn energy(&self, q: &[f64]) -> f64 {
        (0..3)
            .map(|i| self.fingers[i].energy(&q[self.finger_joints(i)]))
            .sum()
    }

    /// A hand with three joints per finger whose constraints leave three degrees of freedom for
    /// the energy to decide (the solver's "freedom" demonstration): the Model O's bases and
    /// pulleys with the distal link split into a middle and a distal link.
    #[must_use]
    pub fn three_joint_demo() -> Self {
        use model_o::*;
        let mut spec = HandSpec::new("three-joint demonstration hand");
        for [x, y] in BASES_XY {
            let (s, c) = CONTACT_ARC_ANGLE.sin_cos();
            let finger = FingerSpec::new(Point3::new(x, y, PIVOT_HEIGHT), (-y).atan2(-x), R_A)
                .joint(JointSpec::new(0.045, K_P, R_P, 0.0, PI).nominal(0.9))
                .joint(JointSpec::new(0.035, 0.3, 0.007, 0.0, PI / 2.0).nominal(0.9))
                .joint(JointSpec::new(0.03, K_D, R_D, 0.0, PI / 2.0).nominal(0.9))
                .tip(TIP_ARC_RADIUS * c, TIP_ARC_RADIUS * s, CONTACT_ARC_ANGLE);
            spec = spec.finger(finger);
        }
        spec.build()
            .expect("the demonstration constants are a valid model")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn model_o_round_trips_through_json() {
        let m = HandModel::model_o();
        let text = m.to_json();
        let back = HandModel::from_json(&text).expect("own output parses");
        assert_eq!(back, m);
        assert_eq!(m.joint_count(), 6);
        let (lo, hi) = m.actuator_limits()[0];
        assert!(lo.abs() < 1e-15);
        // The URDF's ranges: proximal 0–3.0 rad, distal 0–1.24 rad.
        assert!((hi - (0.00635 * 3.0 + 0.008 * 1.24) / 0.0105).abs() < 1e-12);
    }

    #[test]
    fn model_files_may_name_their_rule_and_refuse_contradictory_parts() {
        let mut spec = HandModel::model_o().spec().clone();
        spec.rule = Some(crate::rule::ValidityRule::paper());
        let m = spec.build().expect("valid");
        let back = HandModel::from_json(&m.to_json()).expect("round trip");
        assert_eq!(back.rule(), Some(crate::rule::ValidityRule::paper()));
        let contradictory = m.to_json().replace(
            r#""tension_at_steps": false"#,
            r#""tension_at_steps": true"#,
        );
        assert_ne!(contradictory, m.to_json());
        match HandModel::from_json(&contradictory) {
            Err(EnergyError::ModelFile { field, message }) => {
                assert_eq!(field.as_deref(), Some("rule"));
                assert!(message.contains("contradictory"), "{message}");
            }
            other => panic!("expected a model file error, got {other:?}"),
        }
        let unknown = m
            .to_json()
            .replace(r#""name": "paper""#, r#""name": "strict""#);
        assert!(matches!(
            HandModel::from_json(&unknown),
            Err(EnergyError::ModelFile { field: Some(f), .. }) if f == "rule"
        ));
        assert_eq!(HandModel::model_o().rule(), None);
    }

    #[test]
    fn bad_fields_are_named() {
        let mut spec = HandModel::model_o().spec().clone();
        spec.fingers[1].joints[0].stiffness = -1.0;
        assert_eq!(
            spec.build().unwrap_err(),
            EnergyError::InvalidModel {
                field: "fingers[1].joints[0].stiffness".into(),
                value: -1.0,
                reason: "must be finite and positive"
            }
        );
        let mut spec = HandModel::model_o().spec().clone();
        spec.fingers[2].joints[1].upper = -1.0;
        assert_eq!(
            spec.build().unwrap_err(),
            EnergyError::InvalidModel {
                field: "fingers[2].joints[1].upper".into(),
                value: -1.0,
                reason: "must be greater than lower"
            }
        );
        let mut spec = HandModel::model_o().spec().clone();
        spec.fingers.pop();
        assert_eq!(
            spec.build().unwrap_err(),
            EnergyError::InvalidModel {
                field: "fingers".into(),
                value: 2.0,
                reason: "a hand needs at least three fingers (one per contact of the grasp frame)"
            }
        );
        let mut spec = HandModel::model_o().spec().clone();
        spec.fingers[0].joints.clear();
        assert_eq!(
            spec.build().unwrap_err(),
            EnergyError::InvalidModel {
                field: "fingers[0].joints".into(),
                value: 0.0,
                reason: "a finger needs at least one joint"
            }
        );
    }

    /// The Model O's fingers and a fourth (a copy of the thumb moved to the palm's −y edge),
    /// reordered as [+x finger, thumb, extra, −x finger] so that `holding = [1, 0, 3]` is
    /// still physically the Model O.
    fn four_fingers() -> HandSpec {
        let o = HandModel::model_o().spec().clone();
        let mut extra = o.fingers[0].clone();
        extra.base = [0.0, -0.045, 0.021];
        extra.closing_azimuth = std::f64::consts::FRAC_PI_2;
        HandSpec::new("Model O with an idle fourth finger")
            .finger(o.fingers[1].clone())
            .finger(o.fingers[0].clone())
            .finger(extra)
            .finger(o.fingers[2].clone())
            .holding([1, 0, 3])
    }

    #[test]
    fn holding_fingers_are_the_solver_fingers() {
        let o = HandModel::model_o();
        assert_eq!(o.holding(), [0, 1, 2]);
        assert!(o.idle_fingers().is_empty());
        assert_eq!(o.spec().holding, None);
        let spec = four_fingers();
        let m = spec.build().expect("valid four-finger hand");
        assert_eq!(m.holding(), [1, 0, 3]);
        assert_eq!(m.fingers(), o.fingers());
        assert_eq!(m.idle_fingers().len(), 1);
        assert_eq!(
            m.idle_fingers()[0],
            build_finger(2, &spec.fingers[2]).expect("valid")
        );
        assert_eq!(m.offsets, o.offsets);
        assert_eq!(m.joint_count(), 6);
        assert_eq!(m.spec(), &spec);
        // The file form keeps every finger and `holding`; a three-finger file has no `holding`.
        let text = m.to_json();
        assert!(text.contains("\"holding\""), "{text}");
        assert!(!o.to_json().contains("holding"));
        let back = HandModel::from_json(&text).expect("own output parses");
        assert_eq!(back, m);
        let via_serde: HandModel = serde_json::from_str(&serde_json::to_string(&m).expect("ser"))
            .expect("serde round trip");
        assert_eq!(via_serde, m);
        // Scaling keeps the holding fingers.
        let s = m.scaled(Scale::default()).expect("unit scale");
        assert_eq!(s, m);
        // Any three of four fingers, in any order.
        let m = four_fingers().holding([3, 2, 0]).build().expect("valid");
        assert_eq!(m.holding(), [3, 2, 0]);
        assert_eq!(m.idle_fingers(), &[o.fingers()[0].clone()][..]);
    }

    #[test]
    fn holding_errors_are_named() {
        let err = |spec: HandSpec| spec.build().unwrap_err();
        assert_eq!(
            err(four_fingers().holding([1, 4, 3])),
            EnergyError::InvalidModel {
                field: "holding[1]".into(),
                value: 4.0,
                reason: "must be the index of a finger (less than the number of fingers)"
            }
        );
        assert_eq!(
            err(four_fingers().holding([1, 0, 1])),
            EnergyError::InvalidModel {
                field: "holding[2]".into(),
                value: 1.0,
                reason: "must differ from the other holding fingers (one finger per contact)"
            }
        );
        // Four fingers need `holding`.
        let mut spec = four_fingers();
        spec.holding = None;
        assert_eq!(
            err(spec),
            EnergyError::InvalidModel {
                field: "fingers".into(),
                value: 4.0,
                reason: "a hand with more than three fingers must name the three holding the object in `holding`"
            }
        );
        // Two fingers with `holding` (which cannot name three of them): too few fingers first.
        let mut spec = HandModel::model_o().spec().clone().holding([0, 1, 2]);
        spec.fingers.pop();
        assert_eq!(
            err(spec),
            EnergyError::InvalidModel {
                field: "fingers".into(),
                value: 2.0,
                reason: "a hand needs at least three fingers (one per contact of the grasp frame)"
            }
        );
        // Idle fingers are validated too, named by their index in the spec.
        let mut spec = four_fingers();
        spec.fingers[2].joints[1].stiffness = f64::INFINITY;
        assert_eq!(
            err(spec),
            EnergyError::InvalidModel {
                field: "fingers[2].joints[1].stiffness".into(),
                value: f64::INFINITY,
                reason: "must be finite and positive"
            }
        );
        // An explicit `holding` on three fingers may reorder them.
        let m = HandModel::model_o()
            .spec()
            .clone()
            .holding([2, 0, 1])
            .build()
            .expect("valid");
        assert_eq!(m.fingers()[0], HandModel::model_o().fingers()[2]);
        assert!(m.idle_fingers().is_empty());
    }

    #[test]
    fn three_finger_files_without_holding_still_load() {
        // A model file written before `holding` existed (the Model O, compact).
        let joints = r#"[{"link_length": 0.062, "stiffness": 0.178, "pulley_radius": 0.00635,
            "lower": 0.0, "upper": 3.0, "nominal": 1.25},
            {"link_length": 0.0375, "stiffness": 0.49, "pulley_radius": 0.008,
            "lower": 0.0, "upper": 1.24, "nominal": 0.82}]"#;
        let o = HandModel::model_o();
        let tip = o.spec().fingers[0].tip_offset;
        let finger = |i: usize| {
            let f = &o.spec().fingers[i];
            format!(
                r#"{{"base": {:?}, "closing_azimuth": {:?}, "joints": {joints},
                "tip_offset": {:?}, "contact_normal_angle": {:?}, "actuator_radius": 0.0105}}"#,
                f.base, f.closing_azimuth, tip, f.contact_normal_angle
            )
        };
        let text = format!(
            r#"{{"name": "Yale OpenHand Model O", "fingers": [{}, {}, {}]}}"#,
            finger(0),
            finger(1),
            finger(2)
        );
        let m = HandModel::from_json(&text).expect("an old file loads");
        // Files written before `object_normals` existed keep the fingertip normals.
        let o = o.with_object_normals(false);
        assert_eq!(m, o);
        assert_eq!(m.holding(), [0, 1, 2]);
        assert_eq!(m.to_json(), o.to_json());
    }

    #[test]
    fn malformed_files_name_the_field() {
        let text = HandModel::model_o()
            .to_json()
            .replace("\"actuator_radius\"", "\"actuator_radios\"");
        let err = HandModel::from_json(&text).unwrap_err();
        assert!(
            matches!(&err, EnergyError::ModelFile { field: Some(f), message } if f == "fingers[0].actuator_radios" && message.contains("unknown field")),
            "{err}"
        );
        let text = HandModel::model_o()
            .to_json()
            .replacen("0.178", "\"soft\"", 1);
        let err = HandModel::from_json(&text).unwrap_err();
        assert!(
            matches!(&err, EnergyError::ModelFile { field: Some(f), message } if f == "fingers[0].joints[0].stiffness" && message.contains("line")),
            "{err}"
        );
        // Values are validated on deserialisation through serde too.
        let text = HandModel::model_o().to_json().replacen("0.178", "0.0", 1);
        let err = serde_json::from_str::<HandModel>(&text).unwrap_err();
        assert!(
            err.to_string().contains("fingers[0].joints[0].stiffness"),
            "{err}"
        );
    }

    #[test]
    fn finger_planes_are_a_parameter() {
        let aimed = HandModel::model_o();
        // The thumb at (0, 40) mm closes towards −y, i.e. the palm centre.
        let x = aimed.fingers()[0].x_axis;
        assert!((x - Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-15);
        let half = std::f64::consts::FRAC_PI_2;
        let parallel = HandModel::model_o_with_planes([-half, half, half]).expect("finite");
        assert!((parallel.fingers()[1].x_axis - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-15);
        assert!(matches!(
            HandModel::model_o_with_planes([0.0, f64::NAN, 0.0]).unwrap_err(),
            EnergyError::InvalidModel { field, reason: "must be finite", .. } if field == "fingers[1].closing_azimuth"
        ));
    }

    #[test]
    fn scaling_changes_the_plant() {
        let m = HandModel::model_o();
        let s = m
            .scaled(Scale {
                stiffness: 2.0,
                length: 1.1,
                pulley: 0.9,
            })
            .expect("valid factors");
        assert!((s.fingers[0].joints[0].stiffness - 0.356).abs() < 1e-15);
        assert!((s.fingers[0].joints[0].link_length - 0.062 * 1.1).abs() < 1e-15);
        assert_eq!(
            m.scaled(Scale {
                stiffness: 0.0,
                ..Scale::default()
            })
            .unwrap_err(),
            EnergyError::InvalidParameter {
                name: "scale.stiffness",
                value: 0.0,
                reason: "a scale factor must be finite and positive"
            }
        );
    }
}
