//! Hands with numbers from their sources: the Yale OpenHand Model O ([`model_o`],
//! [`HandModel::model_o`]) and a three-joint demonstration hand.

use std::f64::consts::PI;

use nalgebra::Point3;

use super::hand::HandModel;
use super::spec::{FingerSpec, HandSpec, JointSpec};
use crate::error::Result;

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
    /// [`EnergyError::InvalidModel`](crate::EnergyError::InvalidModel) for a non-finite azimuth.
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
