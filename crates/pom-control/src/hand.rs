//! The `Hand` seam: what Alg. 1 commands (`Hand.execute(ȧ)`).

use crate::error::{ControlError, Result};

/// Limits of one actuator, in radians of actuator rotation.
///
/// `min ≤ position ≤ max` always, and no single command moves the actuator by more than `max_step`.
/// The fields are private: [`ActuatorLimits::new`] (and deserialising, which calls it) is the
/// only way in, so a `Hand` cannot hand Alg. 1 limits with `min > max` or a NaN.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "RawLimits", into = "RawLimits")]
pub struct ActuatorLimits {
    min: f64,
    max: f64,
    max_step: f64,
}

/// The file form of [`ActuatorLimits`].
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLimits {
    min: f64,
    max: f64,
    max_step: f64,
}

impl From<ActuatorLimits> for RawLimits {
    fn from(l: ActuatorLimits) -> Self {
        Self {
            min: l.min,
            max: l.max,
            max_step: l.max_step,
        }
    }
}

impl TryFrom<RawLimits> for ActuatorLimits {
    type Error = ControlError;
    fn try_from(r: RawLimits) -> Result<Self> {
        Self::new(r.min, r.max, r.max_step)
    }
}

impl ActuatorLimits {
    /// Validated limits: finite, `min < max`, `max_step > 0`.
    ///
    /// # Errors
    /// [`ControlError::InvalidLimits`] otherwise.
    pub fn new(min: f64, max: f64, max_step: f64) -> Result<Self> {
        let ok = min.is_finite()
            && max.is_finite()
            && max_step.is_finite()
            && min < max
            && max_step > 0.0;
        if !ok {
            return Err(ControlError::InvalidLimits { min, max, max_step });
        }
        Ok(Self { min, max, max_step })
    }

    /// Lowest position, rad.
    #[must_use]
    pub fn min(&self) -> f64 {
        self.min
    }

    /// Highest position, rad.
    #[must_use]
    pub fn max(&self) -> f64 {
        self.max
    }

    /// Largest step of one command, rad (the servo speed cap times one control period).
    #[must_use]
    pub fn max_step(&self) -> f64 {
        self.max_step
    }

    /// The step actually allowed from `position` for a requested `step`: cut to ±`max_step`, then
    /// so that `position + step` stays within `[min, max]`. A NaN request gives 0.
    #[must_use]
    pub fn clamp_step(&self, position: f64, step: f64) -> f64 {
        if !step.is_finite() || !position.is_finite() {
            return 0.0;
        }
        let step = step.clamp(-self.max_step, self.max_step);
        let target = (position + step).clamp(self.min, self.max);
        target - position
    }

    /// Whether `position` lies within `[min, max]`.
    #[must_use]
    pub fn contains(&self, position: f64) -> bool {
        position >= self.min && position <= self.max
    }
}

/// A hand that Alg. 1 can drive: the simulated hand, the physical Model O over Dynamixel servos,
/// or your own.
///
/// The controller calls [`Hand::read_actuators`] then [`Hand::execute`] once per iteration, with a
/// step it has already clamped so that each actuator moves by at most `max_step` and stays within
/// `[min, max]`. A hand must still refuse anything outside its limits with an error and move
/// nothing.
pub trait Hand {
    /// Why reading or commanding failed.
    type Error: std::error::Error + Send + Sync + 'static;

    /// Per-actuator limits; the length is the number of actuators the map commands.
    fn limits(&self) -> &[ActuatorLimits];

    /// Present actuator positions, rad, written into `positions` (length = `limits().len()`).
    ///
    /// # Errors
    /// The hand's error when the positions cannot be read.
    fn read_actuators(&mut self, positions: &mut [f64]) -> std::result::Result<(), Self::Error>;

    /// Moves each actuator by `step[i]` rad from its present position.
    ///
    /// # Errors
    /// The hand's error when the step is refused or the hand faults.
    fn execute(&mut self, step: &[f64]) -> std::result::Result<(), Self::Error>;

    /// Whether an error means the grasp was lost (rather than a hand fault). Default: `false`.
    fn grasp_lost(_error: &Self::Error) -> bool {
        false
    }
}

/// A hand borrowed mutably is a hand (the caller keeps it after the run).
impl<H: Hand + ?Sized> Hand for &mut H {
    type Error = H::Error;
    fn limits(&self) -> &[ActuatorLimits] {
        (**self).limits()
    }
    fn read_actuators(&mut self, positions: &mut [f64]) -> std::result::Result<(), Self::Error> {
        (**self).read_actuators(positions)
    }
    fn execute(&mut self, step: &[f64]) -> std::result::Result<(), Self::Error> {
        (**self).execute(step)
    }
    fn grasp_lost(error: &Self::Error) -> bool {
        H::grasp_lost(error)
    }
}

/// A boxed hand is a hand.
impl<H: Hand + ?Sized> Hand for Box<H> {
    type Error = H::Error;
    fn limits(&self) -> &[ActuatorLimits] {
        (**self).limits()
    }
    fn read_actuators(&mut self, positions: &mut [f64]) -> std::result::Result<(), Self::Error> {
        (**self).read_actuators(positions)
    }
    fn execute(&mut self, step: &[f64]) -> std::result::Result<(), Self::Error> {
        (**self).execute(step)
    }
    fn grasp_lost(error: &Self::Error) -> bool {
        H::grasp_lost(error)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_are_validated() {
        assert_eq!(
            ActuatorLimits::new(1.0, 0.0, 0.1).unwrap_err(),
            ControlError::InvalidLimits {
                min: 1.0,
                max: 0.0,
                max_step: 0.1
            }
        );
        assert_eq!(
            ActuatorLimits::new(0.0, 1.0, 0.0).unwrap_err(),
            ControlError::InvalidLimits {
                min: 0.0,
                max: 1.0,
                max_step: 0.0
            }
        );
        assert!(matches!(
            ActuatorLimits::new(f64::NAN, 1.0, 0.1).unwrap_err(),
            ControlError::InvalidLimits { min, .. } if min.is_nan()
        ));
    }

    #[test]
    fn deserialising_validates() {
        let ok: ActuatorLimits =
            serde_json::from_str(r#"{"min": 0.0, "max": 1.0, "max_step": 0.1}"#).expect("valid");
        assert!((ok.max() - 1.0).abs() < 1e-15);
        let bad =
            serde_json::from_str::<ActuatorLimits>(r#"{"min": 1.0, "max": 0.0, "max_step": 0.1}"#);
        assert!(bad.is_err());
        let back: ActuatorLimits =
            serde_json::from_str(&serde_json::to_string(&ok).expect("encodes")).expect("decodes");
        assert_eq!(back, ok);
    }

    #[test]
    fn steps_are_clamped_to_speed_and_range() {
        let l = ActuatorLimits::new(0.0, 1.0, 0.1).expect("valid");
        assert!((l.clamp_step(0.5, 0.3) - 0.1).abs() < 1e-15);
        assert!((l.clamp_step(0.5, -0.3) + 0.1).abs() < 1e-15);
        assert!((l.clamp_step(0.95, 0.1) - 0.05).abs() < 1e-15);
        assert!((l.clamp_step(0.02, -0.1) + 0.02).abs() < 1e-15);
        assert!(l.clamp_step(0.5, f64::NAN).abs() < 1e-300);
    }
}
