//! The twin's reality: what a real Model O adds to the energy model — a compliant servo, backlash
//! and friction in the tendon drive, soft fingertips that roll and slip, and a camera that is
//! late and sometimes drops a frame.
//!
//! A [`TwinReality`] is a checked [`RealitySpec`] (serde JSON, `deny_unknown_fields`, every field
//! defaulting to "off"). Two presets: [`TwinReality::nominal`] — every effect off, the twin as it
//! was before these effects existed — and [`TwinReality::realistic`], whose figures are argued in
//! `docs/twin.md`. Each effect is switched on by its own field:
//!
//! | effect | fields | where it acts |
//! |---|---|---|
//! | servo compliance | `servo_compliance`, `stall_current` | the emulator ([`model_o::emulator::Compliance`]): the load holds the shaft off its goal, Present Position reads the deflected shaft |
//! | backlash | `backlash` | a play operator between the servo shaft and the tendon, in `World::sync` |
//! | tendon friction | `friction_band`, `friction_per_newton` | a second play operator, its width growing with the tendon's tension |
//! | camera latency | `latency_frames` | each observation is the one captured that many frames earlier |
//! | dropped frames | `drop_rate`, `drop_seed` | a dropped frame is no observation: [`TwinError::FrameDropped`](super::twin::TwinError::FrameDropped) |
//! | rolling fingertips | `rolling`, `tip_radius` | after each plant sub-step the contacts roll over the tip arcs ([`roll`]) |
//! | bounded slip | `slip_bound` | a sub-step past a friction cone slides the contact at most this far and re-forms the grasp ([`slip`]) |
//!
//! # Example
//! ```
//! use dexmanip::run::reality::{RealitySpec, TwinReality};
//! let r = TwinReality::new(RealitySpec { backlash: 0.004, ..RealitySpec::default() })?;
//! assert!((r.spec().backlash - 0.004).abs() < 1e-15);
//! assert!(TwinReality::nominal().is_nominal());
//! # Ok::<(), dexmanip::run::reality::RealityError>(())
//! ```

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use grasp_frame::{ContactTriangle, GraspFrame, Twist};
use nalgebra::Vector3;
use underactuated_energy::{EnergyError, FingerSpec, Grasp, Invalidity, Solver};

/// The most frames of camera latency a reality may have (1 s at 30 Hz).
pub const MAX_LATENCY_FRAMES: u32 = 30;

/// The largest fraction of frames a reality may drop.
pub const MAX_DROP_RATE: f64 = 0.5;

/// The largest slip bound a reality may have, m (a third of the smallest Table I triangle's
/// side, 60 mm).
pub const MAX_SLIP: f64 = 0.02;

/// The largest dead band (backlash, or the friction band at any tension) a reality may have,
/// rad at the actuator (0.1 rad ≈ 65 ticks, a loose horn, not a worn gear).
pub const MAX_BAND: f64 = 0.1;

/// The effects of a reality as they are written: every field defaults to "off".
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RealitySpec {
    /// Whether the tendon servos' position controllers are compliant: a load current `I` holds
    /// the shaft `I / k_c` ticks short of its goal, `k_c = (Position P Gain / 128) ·
    /// stall_current / 885` A per tick (the servos' own P gain; the XM430's default 800 gives
    /// 0.0162 A per tick). Default `false`.
    pub servo_compliance: bool,
    /// The motor's stall current at full PWM, A, for the compliance (the XM430-W350's at 12 V:
    /// 2.3). Default 2.3; used only with `servo_compliance`.
    pub stall_current: f64,
    /// Backlash: the dead band between the servo shaft and the tendon, rad of actuator rotation
    /// (full width; the tendon moves only once the shaft has taken up the band). Default 0.
    pub backlash: f64,
    /// Tendon friction: the dead band (full width) of the tendon's delivered displacement behind
    /// the shaft at zero tension, rad of actuator rotation. Default 0.
    pub friction_band: f64,
    /// Tendon friction: how much the band widens per newton of tendon tension, rad/N (Coulomb
    /// friction along the tendon path proportional to the tension, overcome by the tendon's
    /// stretch). Default 0.
    pub friction_per_newton: f64,
    /// Camera latency: each observation is the one captured this many frames earlier. Default 0.
    pub latency_frames: u32,
    /// The fraction of camera frames dropped, 0 to 0.5 (seeded; a dropped frame is no
    /// observation). Default 0.
    pub drop_rate: f64,
    /// The seed of the dropped frames. Default 0.
    pub drop_seed: u64,
    /// Soft rolling fingertips: after every plant sub-step each contact rolls over its tip arc
    /// by the distal link's rotation relative to the object ([`roll`]). Default `false`.
    pub rolling: bool,
    /// The tip arc's radius for rolling, m, in (0, 0.05] (the Model O's: 0.0105). The arc's
    /// centre is the contact minus this radius along the contact normal. Default 0.0105.
    pub tip_radius: f64,
    /// Bounded slip: the farthest a contact may slide, m, when a sub-step would leave its
    /// friction cone, before it sticks again ([`slip`]); past it the object falls. It acts where
    /// the plant's rule reports a cone exit at a step (`physical`, not `paper`). 0 (the
    /// default) is off: the object falls at once, as the energy model says. At most
    /// [`MAX_SLIP`].
    pub slip_bound: f64,
}

impl Default for RealitySpec {
    fn default() -> Self {
        Self {
            servo_compliance: false,
            stall_current: 2.3,
            backlash: 0.0,
            friction_band: 0.0,
            friction_per_newton: 0.0,
            latency_frames: 0,
            drop_rate: 0.0,
            drop_seed: 0,
            rolling: false,
            tip_radius: 0.0105,
            slip_bound: 0.0,
        }
    }
}

/// Why a reality was refused, or could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RealityError {
    /// A value is out of its range.
    #[error("{name} = {value} {reason}")]
    OutOfRange {
        /// The field.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The range it must be in.
        reason: &'static str,
    },
    /// The file could not be read.
    #[error("{path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not a reality.
    #[error("{path}: {source}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// Why.
        source: serde_json::Error,
    },
}

/// A checked [`RealitySpec`], with the name it was given (a preset's, or the file it came from).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TwinReality {
    name: String,
    #[serde(flatten)]
    spec: RealitySpec,
}

impl TwinReality {
    /// Checks `spec`: every figure finite and in range (bands in 0–[`MAX_BAND`] rad, the friction
    /// band at 100 N too; the stall current in (0, 10] A; latency at most [`MAX_LATENCY_FRAMES`];
    /// the drop rate in 0–[`MAX_DROP_RATE`]). Named `custom`.
    ///
    /// # Errors
    /// [`RealityError::OutOfRange`] naming the first bad field.
    pub fn new(spec: RealitySpec) -> Result<Self, RealityError> {
        let bad = |name, value: f64, reason| {
            Err(RealityError::OutOfRange {
                name,
                value,
                reason,
            })
        };
        if !(spec.stall_current.is_finite()
            && spec.stall_current > 0.0
            && spec.stall_current <= 10.0)
        {
            return bad("stall_current", spec.stall_current, "must be in (0, 10] A");
        }
        for (name, v) in [
            ("backlash", spec.backlash),
            ("friction_band", spec.friction_band),
        ] {
            if !(v.is_finite() && (0.0..=MAX_BAND).contains(&v)) {
                return bad(name, v, "must be in [0, 0.1] rad");
            }
        }
        let p = spec.friction_per_newton;
        if !(p.is_finite() && p >= 0.0 && spec.friction_band + 100.0 * p <= MAX_BAND) {
            return bad(
                "friction_per_newton",
                p,
                "must be ≥ 0 rad/N with friction_band + 100 N × it ≤ 0.1 rad",
            );
        }
        if spec.latency_frames > MAX_LATENCY_FRAMES {
            return bad(
                "latency_frames",
                f64::from(spec.latency_frames),
                "must be at most 30 frames",
            );
        }
        if !(spec.drop_rate.is_finite() && (0.0..=MAX_DROP_RATE).contains(&spec.drop_rate)) {
            return bad("drop_rate", spec.drop_rate, "must be in [0, 0.5]");
        }
        if !(spec.tip_radius.is_finite() && spec.tip_radius > 0.0 && spec.tip_radius <= 0.05) {
            return bad("tip_radius", spec.tip_radius, "must be in (0, 0.05] m");
        }
        if !(spec.slip_bound.is_finite() && (0.0..=MAX_SLIP).contains(&spec.slip_bound)) {
            return bad("slip_bound", spec.slip_bound, "must be in [0, 0.02] m");
        }
        Ok(Self {
            name: "custom".to_owned(),
            spec,
        })
    }

    /// Today's twin: every effect off.
    #[must_use]
    pub fn nominal() -> Self {
        Self {
            name: "nominal".to_owned(),
            spec: RealitySpec::default(),
        }
    }

    /// A real Model O's faults, as `docs/twin.md` argues them: compliant XM430-W350 servos (P
    /// gain 800, 2.3 A stall), 3 ticks of backlash (0.0046 rad), a tendon friction band of
    /// 0.002 rad plus 3·10⁻⁴ rad/N, two frames of latency, 1.5 % dropped frames (seed 0), and
    /// soft fingertips rolling on the Model O's 10.5 mm tip arcs that slip at most 2 mm.
    #[must_use]
    pub fn realistic() -> Self {
        Self {
            name: "realistic".to_owned(),
            spec: RealitySpec {
                servo_compliance: true,
                stall_current: 2.3,
                backlash: 3.0 * std::f64::consts::TAU / 4096.0,
                friction_band: 0.002,
                friction_per_newton: 3e-4,
                latency_frames: 2,
                drop_rate: 0.015,
                drop_seed: 0,
                rolling: true,
                tip_radius: 0.0105,
                slip_bound: 0.002,
            },
        }
    }

    /// A preset by name (`nominal`, `realistic`).
    #[must_use]
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "nominal" => Some(Self::nominal()),
            "realistic" => Some(Self::realistic()),
            _ => None,
        }
    }

    /// A reality from a JSON file ([`RealitySpec`]'s fields; missing ones are off), named by the
    /// file's path.
    ///
    /// # Errors
    /// [`RealityError::Read`], [`RealityError::Parse`], or the checks of [`TwinReality::new`].
    pub fn from_file(path: &Path) -> Result<Self, RealityError> {
        let text = std::fs::read_to_string(path).map_err(|source| RealityError::Read {
            path: path.to_owned(),
            source,
        })?;
        let spec: RealitySpec =
            serde_json::from_str(&text).map_err(|source| RealityError::Parse {
                path: path.to_owned(),
                source,
            })?;
        let mut r = Self::new(spec)?;
        r.name = path.display().to_string();
        Ok(r)
    }

    /// A preset's name, or else a file's path.
    ///
    /// # Errors
    /// As [`TwinReality::from_file`].
    pub fn parse(arg: &str) -> Result<Self, RealityError> {
        Self::preset(arg).map_or_else(|| Self::from_file(Path::new(arg)), Ok)
    }

    /// Its name: the preset's, the file's path, or `custom`.
    #[must_use]
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Its effects.
    #[must_use]
    pub fn spec(&self) -> &RealitySpec {
        &self.spec
    }

    /// Whether every effect is off.
    #[must_use]
    pub fn is_nominal(&self) -> bool {
        let s = &self.spec;
        !s.servo_compliance
            && s.backlash == 0.0
            && s.friction_band == 0.0
            && s.friction_per_newton == 0.0
            && s.latency_frames == 0
            && s.drop_rate == 0.0
            && !s.rolling
            && s.slip_bound == 0.0
    }

    /// The tip arc's radius, m, if the fingertips roll.
    #[must_use]
    pub fn rolling_radius(&self) -> Option<f64> {
        self.spec.rolling.then_some(self.spec.tip_radius)
    }

    /// The slip bound, m, if contacts slip.
    #[must_use]
    pub fn slip_bound(&self) -> Option<f64> {
        (self.spec.slip_bound > 0.0).then_some(self.spec.slip_bound)
    }

    /// The servo compliance, if on.
    #[must_use]
    pub fn compliance(&self) -> Option<model_o::emulator::Compliance> {
        self.spec
            .servo_compliance
            .then(|| model_o::emulator::Compliance::new(self.spec.stall_current).ok())
            .flatten()
    }

    /// The friction band's full width at `tension` N (negative tensions count as 0), rad.
    #[must_use]
    pub fn friction_width(&self, tension: f64) -> f64 {
        self.spec.friction_band + self.spec.friction_per_newton * tension.max(0.0)
    }
}

/// The play (backlash) operator: an output that follows its input only once the input has moved
/// more than half the band's width away from it, and stays put inside the band.
///
/// With input u, output y and width w: y ← u − w/2 when u − y > w/2, y ← u + w/2 when
/// u − y < −w/2, else y stays. Width 0 is the identity. A driven input reversing moves the
/// output only after travelling the full width w — the hysteresis loop of a dead band.
///
/// # Example
/// ```
/// use dexmanip::run::reality::Play;
/// let mut p = Play::new(0.0);
/// assert_eq!(p.update(1.0, 0.2), 0.9);
/// assert_eq!(p.update(0.85, 0.2), 0.9); // reversed, still in the band
/// assert!((p.update(0.6, 0.2) - 0.7).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Play {
    output: f64,
}

impl Play {
    /// A play operator whose output is `output`.
    #[must_use]
    pub fn new(output: f64) -> Self {
        Self { output }
    }

    /// The output.
    #[must_use]
    pub fn output(&self) -> f64 {
        self.output
    }

    /// Moves the input to `input` with the band `width` (full width, ≥ 0) and returns the
    /// output.
    pub fn update(&mut self, input: f64, width: f64) -> f64 {
        let h = 0.5 * width.max(0.0);
        if input - self.output > h {
            self.output = input - h;
        } else if input - self.output < -h {
            self.output = input + h;
        }
        self.output
    }
}

/// What a late, lossy camera delivers for one frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Delivered<T> {
    /// The frame captured `latency` frames ago.
    Frame(T),
    /// The frame captured `latency` frames ago was dropped: there is no observation.
    Dropped {
        /// The dropped frame's number (0: the first captured).
        frame: u64,
    },
    /// Fewer than `latency` frames have been captured: nothing has arrived yet.
    NotYet,
}

/// A camera pipeline `latency` frames long that drops a seeded fraction of its frames.
///
/// Every call of [`CameraLag::capture`] is one frame: it takes what the camera sees now and
/// delivers what it saw `latency` frames ago — or that that frame was dropped. A dropped frame
/// is never replaced by an older one.
#[derive(Debug, Clone)]
pub struct CameraLag<T> {
    frames: VecDeque<(u64, Option<T>)>,
    latency: usize,
    drop_rate: f64,
    rng: ChaCha8Rng,
    captured: u64,
    dropped: u64,
}

impl<T> CameraLag<T> {
    /// A pipeline with `reality`'s latency and drops.
    #[must_use]
    pub fn new(reality: &TwinReality) -> Self {
        let s = reality.spec();
        Self {
            frames: VecDeque::new(),
            latency: s.latency_frames as usize,
            drop_rate: s.drop_rate,
            rng: ChaCha8Rng::seed_from_u64(s.drop_seed),
            captured: 0,
            dropped: 0,
        }
    }

    /// Whether the pipeline is the identity (no latency, no drops).
    #[must_use]
    pub fn is_identity(&self) -> bool {
        self.latency == 0 && self.drop_rate == 0.0
    }

    /// One frame: `seen` is captured, and the frame `latency` frames old is delivered.
    pub fn capture(&mut self, seen: T) -> Delivered<T> {
        let n = self.captured;
        self.captured += 1;
        let lost = self.drop_rate > 0.0 && self.rng.random::<f64>() < self.drop_rate;
        if lost {
            self.dropped += 1;
        }
        self.frames.push_back((n, (!lost).then_some(seen)));
        if self.frames.len() <= self.latency {
            return Delivered::NotYet;
        }
        match self.frames.pop_front() {
            Some((_, Some(t))) => Delivered::Frame(t),
            Some((frame, None)) => Delivered::Dropped { frame },
            None => Delivered::NotYet,
        }
    }

    /// Frames captured so far.
    #[must_use]
    pub fn captured(&self) -> u64 {
        self.captured
    }

    /// Frames dropped so far.
    #[must_use]
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

/// The extent of a tip arc a contact rolls on: from the tip's end (ψ = 0, along the distal link)
/// to its pad (ψ = π/2), in the contact angle ψ of the hand model's `contact_normal_angle`.
pub const TIP_ARC: (f64, f64) = (0.0, std::f64::consts::FRAC_PI_2);

/// A finger's tip after its contact rolled: the contact angle ψ turned by `turn` rad (clamped to
/// [`TIP_ARC`], widened to hold the finger's own ψ), on the arc of radius `radius` m whose centre,
/// fixed in the distal link, is the contact minus `radius` along the contact normal. Returns the
/// turn made, rad.
///
/// The contact is `c + R·(cos ψ, sin ψ)` in the distal link's `[along, towards flexion]`
/// coordinates and its normal is at ψ, so the point moves R·|turn| along the arc.
///
/// # Example
/// ```
/// use dexmanip::run::reality::roll_tip;
/// use underactuated_energy::HandModel;
/// let mut tip = HandModel::model_o().spec().fingers[0].clone();
/// let psi = tip.contact_normal_angle;
/// assert!((roll_tip(&mut tip, -0.1, 0.0105) + 0.1).abs() < 1e-12);
/// assert!((tip.contact_normal_angle - (psi - 0.1)).abs() < 1e-12);
/// ```
pub fn roll_tip(finger: &mut FingerSpec, turn: f64, radius: f64) -> f64 {
    let psi = finger.contact_normal_angle;
    let to = (psi + turn).clamp(TIP_ARC.0.min(psi), TIP_ARC.1.max(psi));
    let [along, flex] = finger.tip_offset;
    let centre = [along - radius * psi.cos(), flex - radius * psi.sin()];
    finger.tip_offset = [centre[0] + radius * to.cos(), centre[1] + radius * to.sin()];
    finger.contact_normal_angle = to;
    to - psi
}

/// A grasp whose contacts rolled ([`roll`]).
#[derive(Debug, Clone)]
pub struct Rolled {
    /// The grasp re-formed on the rolled hand at the same joint angles and actuation.
    pub grasp: Grasp,
    /// How far each contact's angle ψ turned, rad (contact order).
    pub turned: [f64; 3],
}

/// Soft rolling fingertips: rolls the contacts of `after`, a step of `before`, over their tip
/// arcs (radius `radius`, m) by the distal links' rotation relative to the object, and re-forms
/// the grasp there.
///
/// Rolling without slip keeps each fingertip's normal on the object's: finger i's distal link
/// turned by Δφᵢ (the sum of its joint angles' changes) while the object turned by ω (the grasp
/// frame's rotation vector, [`Twist::between`]), so relative to the object it turned by
/// Δφᵢ − ω·axisᵢ about its joint axis, and ψᵢ turns by the opposite ([`roll_tip`]); the contact
/// moves R·|Δψᵢ| along the arc. The hand is rebuilt with the new tip offsets and contact angles
/// and the grasp re-formed at `after`'s joint angles and actuation, on the triangle of the rolled
/// fingertips (the object-side contacts moved by the same arc lengths, to first order), keeping
/// the object's contact normals and checked as the rule checks a step ([`Grasp::reform`]).
/// `None` when no contact turned.
///
/// # Errors
/// The energy model's, when the rolled hand or its grasp is invalid.
pub fn roll(
    before: &Grasp,
    after: &Grasp,
    radius: f64,
    solver: &mut Solver,
) -> Result<Option<Rolled>, EnergyError> {
    let model = after.model();
    let (q0, q1) = (before.joint_angles(), after.joint_angles());
    let object = Twist::between(before.frame().pose(), after.frame().pose()).rotation;
    let holding = model.holding();
    let mut spec = model.spec().clone();
    let mut turned = [0.0; 3];
    for (i, t) in turned.iter_mut().enumerate() {
        let joints = model.finger_joints(i);
        let link: f64 = q1[joints.clone()].iter().sum::<f64>() - q0[joints].iter().sum::<f64>();
        let relative = link - object.dot(&model.fingers()[i].joint_axis());
        *t = roll_tip(&mut spec.fingers[holding[i]], -relative, radius);
    }
    if turned.iter().all(|t| t.abs() < 1e-12) {
        return Ok(None);
    }
    let rolled = spec.build()?;
    let p = rolled.contacts(q1)?;
    let triangle = ContactTriangle::from_contacts(p[0], p[1], p[2])?;
    let grasp = after.reform(rolled, triangle, after.actuation(), solver)?;
    Ok(Some(Rolled { grasp, turned }))
}

/// The first contact of `grasp` whose force is outside its friction cone (atan μ of the grasp's
/// validity thresholds), whatever its rule checks.
#[must_use]
pub fn outside_cone(grasp: &Grasp) -> Option<usize> {
    let max = grasp.settings().validity.friction_coefficient().atan();
    grasp
        .validity()
        .cone_angles
        .iter()
        .position(|a| a.is_nan() || *a > max)
}

/// The contact an energy-model error says left its friction cone.
#[must_use]
pub fn cone_exit(error: &EnergyError) -> Option<usize> {
    match error {
        EnergyError::InvalidGrasp {
            reason: Invalidity::OutsideFrictionCone { contact, .. },
        } => Some(*contact),
        _ => None,
    }
}

/// A grasp whose contact slipped and stuck again ([`slip`]).
#[derive(Debug, Clone)]
pub struct Slipped {
    /// The re-formed grasp at the step's actuation.
    pub grasp: Grasp,
    /// The contact that slid (0-based).
    pub contact: usize,
    /// How far it slid, m.
    pub distance: f64,
    /// The grasp frame of the object-side contacts after the slide, with the object where it
    /// was before the step: the POM's transform from the new grasp is taken from it.
    pub object_frame: GraspFrame,
}

/// The fractions of the bound [`slip`] tries, smallest first.
const SLIP_TRIES: [f64; 4] = [0.25, 0.5, 0.75, 1.0];

/// Bounded slip: the step `delta_a` from `before` would take contact `contact` out of its
/// friction cone; instead the contact slides over the object by at most `bound` m and sticks.
///
/// The contact slides in the contact plane (the grasp frame's x–y plane) along the tangential
/// part of its force in `before` (the way the fingertip pushes the object's surface), or
/// against it: by ¼, ½, ¾ and all of `bound`, each way in turn, the grasp is re-formed at the
/// step's actuation from `before`'s joint angles on the triangle with that vertex moved (each of
/// its two sides changes by at most the slide), keeping the object's normals
/// ([`Grasp::reform`]); it sticks if the rule's step checks pass and every contact is inside
/// its cone again. The first that sticks wins. `None` when none is (the object falls),
/// or for a contact that is not 0–2.
///
/// # Errors
/// A grasp-frame error for degenerate contacts (the energy model's form).
pub fn slip(
    before: &Grasp,
    delta_a: &[f64; 3],
    contact: usize,
    bound: f64,
    solver: &mut Solver,
) -> Result<Option<Slipped>, EnergyError> {
    if contact >= 3 || bound.is_nan() || bound <= 0.0 {
        return Ok(None);
    }
    let p = before.contacts();
    let plane = before.frame().rotation() * Vector3::z();
    let (f, n) = (
        before.validity().contact_forces[contact],
        before.contact_normals()[contact],
    );
    let mut t = f - n * f.dot(&n);
    t -= plane * t.dot(&plane);
    if t.norm() < 1e-12 {
        t = plane.cross(&n);
    }
    let Some(u) = t.try_normalize(1e-12) else {
        return Ok(None);
    };
    let a: [f64; 3] = std::array::from_fn(|i| before.actuation()[i] + delta_a[i]);
    for k in SLIP_TRIES {
        for sign in [1.0, -1.0] {
            let distance = k * bound;
            let mut moved = p;
            moved[contact] += u * (sign * distance);
            let Ok(triangle) = ContactTriangle::from_contacts(moved[0], moved[1], moved[2]) else {
                continue;
            };
            if let Ok(grasp) = before.reform(Arc::clone(before.model_arc()), triangle, a, solver)
                && outside_cone(&grasp).is_none()
            {
                let object_frame = GraspFrame::from_contacts(moved[0], moved[1], moved[2])?;
                return Ok(Some(Slipped {
                    grasp,
                    contact,
                    distance,
                    object_frame,
                }));
            }
        }
    }
    Ok(None)
}

#[cfg(test)]
#[path = "reality_tests.rs"]
mod tests;
