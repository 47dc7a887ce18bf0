//! The hand file format: [`HandSpec`], [`FingerSpec`] and [`JointSpec`] (plain data, every field
//! public), and `build()`, which validates a spec into a [`HandModel`].

use std::f64::consts::PI;

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{EnergyError, Result};

use super::finger::{FingerModel, Joint};
use super::hand::HandModel;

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

pub(super) fn build_finger(i: usize, f: &FingerSpec) -> Result<FingerModel> {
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
