//! The hand's settings: a builder checked once, when the hand connects.

use pom_control::ActuatorLimits;

use crate::calibration::Calibration;
use crate::control_table as ct;
use crate::{Error, Result};

#[cfg(doc)]
use super::ModelOHand;

/// What [`ModelOParams::connect`] does with the servos' Min/Max Position Limit (EEPROM).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum PositionLimits {
    /// Write them from the calibration and actuator limits (the tick range the hand may use),
    /// a second, in-servo line of defence in position mode.
    #[default]
    Write,
    /// Leave the servos' limits alone and refuse to start ([`Error::PositionLimits`]) when the
    /// tick range the calibration and actuator limits need is not inside a servo's.
    Check,
}

/// Settings of a [`ModelOHand`], validated by [`connect`](Self::connect).
///
/// # Example
/// ```
/// use model_o::{Bus, ModelOParams, emulator::{Emulator, MemoryTransport}};
/// use pom_control::Hand;
/// let bus = Bus::new(MemoryTransport::new(Emulator::new(&[1, 2, 3, 4])));
/// let mut hand = ModelOParams::new().finger_limits(0.0, 2.5, 0.05).connect(bus)?;
/// let mut a = [0.0; 3];
/// hand.read_actuators(&mut a)?;
/// hand.execute(&[0.05, 0.0, -0.0])?;
/// assert!(hand.execute(&[0.5, 0.0, 0.0]).is_err()); // step beyond max_step: nothing sent
/// # Ok::<(), model_o::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
#[must_use]
pub struct ModelOParams {
    pub(super) calibration: Calibration,
    /// Each tendon's (min, max, max_step), rad: checked into [`ActuatorLimits`] by `validate`.
    pub(super) limits: [(f64, f64, f64); 3],
    pub(super) abduction: f64,
    pub(super) fast_read: bool,
    pub(super) retries: u32,
    pub(super) max_recoveries: u32,
    pub(super) profile_velocity: i64,
    /// Goal Current of the tendon servos in current-based position mode, A; `None`: mode 3.
    pub(super) goal_current: Option<f64>,
    pub(super) position_limits: PositionLimits,
    pub(super) temperature_margin: f64,
    pub(super) release_tolerance: f64,
    /// A cap on each tendon's lead bound, rad (`None`: the derived bound alone).
    pub(super) max_goal_lead: Option<f64>,
}

impl Default for ModelOParams {
    fn default() -> Self {
        Self::new()
    }
}

impl ModelOParams {
    /// Defaults: [`Calibration::default`] (IDs 1–4, zero 2048), finger limits 0..=3 rad with
    /// 0.1 rad steps, ab/adduction at 0 rad, fast sync read, 2 retries, 3 consecutive recoveries
    /// per servo at most, Profile Velocity 0 (the Velocity Limit caps speed), position mode (3),
    /// [`PositionLimits::Write`], no temperature margin, a release tolerance of 0.05 rad, goals
    /// led by the derived bound alone ([`max_goal_lead`](Self::max_goal_lead)).
    pub fn new() -> Self {
        let l = (0.0, 3.0, 0.1);
        Self {
            calibration: Calibration::default(),
            limits: [l; 3],
            abduction: 0.0,
            fast_read: true,
            retries: 2,
            max_recoveries: 3,
            profile_velocity: 0,
            goal_current: None,
            position_limits: PositionLimits::Write,
            temperature_margin: 0.0,
            release_tolerance: 0.05,
            max_goal_lead: None,
        }
    }

    /// The servos' IDs and zero offsets.
    pub fn calibration(mut self, calibration: Calibration) -> Self {
        self.calibration = calibration;
        self
    }

    /// The same limits for the three tendons, rad.
    pub fn finger_limits(mut self, min: f64, max: f64, max_step: f64) -> Self {
        self.limits = [(min, max, max_step); 3];
        self
    }

    /// Each tendon's limits, rad.
    pub fn limits(mut self, limits: [ActuatorLimits; 3]) -> Self {
        self.limits = limits.map(|l| (l.min(), l.max(), l.max_step()));
        self
    }

    /// The ab/adduction angle held, rad from its zero.
    pub fn abduction(mut self, rad: f64) -> Self {
        self.abduction = rad;
        self
    }

    /// Fast Sync Read (one combined reply) or Sync Read (one reply per servo).
    pub fn fast_read(mut self, on: bool) -> Self {
        self.fast_read = on;
        self
    }

    /// Retries of a failed position read before the error is reported.
    pub fn retries(mut self, n: u32) -> Self {
        self.retries = n;
        self
    }

    /// Consecutive recoveries of one servo allowed before its alert is reported.
    pub fn max_recoveries(mut self, n: u32) -> Self {
        self.max_recoveries = n;
        self
    }

    /// Profile Velocity (0.229 rpm units, 0 = none) written at start-up.
    pub fn profile_velocity(mut self, raw: i64) -> Self {
        self.profile_velocity = raw;
        self
    }

    /// Current-based position mode (Operating Mode 5) for the three tendon servos, with this
    /// Goal Current, A (the control table's unit is 2.69 mA; the value is rounded to it). Each
    /// tendon then moves to its goal position only while its current is below the goal
    /// current, so a finger closing on an object stops pressing harder. The ab/adduction servo
    /// stays in position mode (3).
    ///
    /// In mode 5 a servo does not use its Min/Max Position Limit (the e-manual uses them in
    /// mode 3 only): the hand's own check of every goal against the actuator limits remains.
    /// `connect` checks the value against each tendon servo's Current Limit, read from the
    /// servo ([`Error::GoalCurrent`]), and refuses a negative or non-finite one
    /// ([`Error::InvalidConfig`]).
    pub fn current_based(mut self, goal_current: f64) -> Self {
        self.goal_current = Some(goal_current);
        self
    }

    /// Whether `connect` writes the servos' Min/Max Position Limit or checks them.
    pub fn position_limits(mut self, policy: PositionLimits) -> Self {
        self.position_limits = policy;
        self
    }

    /// How far below its Temperature Limit a servo must be for `connect` to start it, °C.
    pub fn temperature_margin(mut self, celsius: f64) -> Self {
        self.temperature_margin = celsius;
        self
    }

    /// How close to its release angle each tendon must come for
    /// [`release`](ModelOHand::release) to count the pose as reached, rad.
    pub fn release_tolerance(mut self, rad: f64) -> Self {
        self.release_tolerance = rad;
        self
    }

    /// Caps how far a tendon's goal may lead its present position beyond the step, rad (the
    /// bound is otherwise the controller's deflection at the largest current the tendon can
    /// draw, plus one tick: [`ModelOHand::goal_leads`]). 0 makes every goal present + step:
    /// a loaded tendon then gives its deflection back every cycle. `connect` refuses a negative
    /// or non-finite value ([`Error::InvalidConfig`]).
    pub fn max_goal_lead(mut self, rad: f64) -> Self {
        self.max_goal_lead = Some(rad);
        self
    }

    /// The checked limits of the three tendons.
    pub(super) fn checked_limits(&self) -> Result<[ActuatorLimits; 3]> {
        let mut out = [ActuatorLimits::new(0.0, 1.0, 1.0).expect("constant limits are valid"); 3];
        for (i, &(min, max, max_step)) in self.limits.iter().enumerate() {
            out[i] = ActuatorLimits::new(min, max, max_step).map_err(|_| Error::InvalidConfig {
                name: "actuator limits",
                value: format!("actuator {i}: min {min}, max {max}, max_step {max_step}"),
                reason: "need finite min < max and max_step > 0",
            })?;
        }
        Ok(out)
    }

    pub(super) fn validate(&self) -> Result<()> {
        for (i, l) in self.checked_limits()?.iter().enumerate() {
            for v in [l.min(), l.max()] {
                let t = self.calibration.servos[i].to_ticks(v);
                if !(0..=4095).contains(&t) {
                    return Err(Error::InvalidConfig {
                        name: "actuator limits",
                        value: format!("actuator {i}: {v} rad = {t} ticks"),
                        reason: "outside one turn (0..=4095 ticks) for this calibration",
                    });
                }
            }
        }
        let t = self.calibration.servos[3].to_ticks(self.abduction);
        if !self.abduction.is_finite() || !(0..=4095).contains(&t) {
            return Err(Error::InvalidConfig {
                name: "abduction",
                value: self.abduction.to_string(),
                reason: "outside one turn (0..=4095 ticks) for this calibration",
            });
        }
        if let Some(g) = self.goal_current {
            check_goal_current(g)?;
        }
        if !(self.temperature_margin.is_finite() && self.temperature_margin >= 0.0) {
            return Err(Error::InvalidConfig {
                name: "temperature margin",
                value: self.temperature_margin.to_string(),
                reason: "must be finite and non-negative (°C)",
            });
        }
        if let Some(lead) = self.max_goal_lead {
            if !(lead.is_finite() && lead >= 0.0) {
                return Err(Error::InvalidConfig {
                    name: "max goal lead",
                    value: lead.to_string(),
                    reason: "must be finite and non-negative (rad)",
                });
            }
        }
        if !(self.release_tolerance.is_finite() && self.release_tolerance > 0.0) {
            return Err(Error::InvalidConfig {
                name: "release tolerance",
                value: self.release_tolerance.to_string(),
                reason: "must be finite and positive (rad)",
            });
        }
        ct::PROFILE_VELOCITY.check(self.profile_velocity)
    }

    /// The servo's limits in ticks (lo ≤ hi) that the calibration and actuator limits need.
    pub(super) fn needed_ticks(&self, limits: &[ActuatorLimits; 3], i: usize) -> (i64, i64) {
        let c = &self.calibration.servos[i];
        if i == 3 {
            let t = c.to_ticks(self.abduction);
            return (t, t);
        }
        let l = &limits[i];
        let (a, b) = (c.to_ticks(l.min()), c.to_ticks(l.max()));
        (a.min(b), a.max(b))
    }
}

/// Refuses a goal current that is negative or not finite.
pub(super) fn check_goal_current(amperes: f64) -> Result<()> {
    if amperes.is_finite() && amperes >= 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidConfig {
            name: "goal current",
            value: amperes.to_string(),
            reason: "must be finite and non-negative (A)",
        })
    }
}
