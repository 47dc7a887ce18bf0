//! What the runner needs of the hand, the tracker and whoever changes the contacts, beyond
//! Alg. 1's [`Hand`] and [`Tracker`].

use std::time::Duration;

use pom_control::{Hand, Tracker};
use serde::Serialize;

use crate::error::OperatorError;
use crate::signal::StopFlag;

/// A hand the runner can drive: Alg. 1's [`Hand`], plus what start-up and stop need. Its
/// actuator count is `limits().len()`, and every slice the runner passes or asks for has that
/// length (as [`Hand`]'s do).
pub trait RunHand: Hand {
    /// Writes the tendon servos' present currents into `amperes` (one per actuator), A,
    /// positive when closing (contact detection).
    ///
    /// # Errors
    /// The hand's error.
    fn tendon_currents(&mut self, amperes: &mut [f64]) -> Result<(), Self::Error>;

    /// Sets the tendon servos' goal current, A (current-based position mode).
    ///
    /// # Errors
    /// The hand's error (a current above the servos' limit, a bus failure).
    fn set_goal_current(&mut self, amperes: f64) -> Result<(), Self::Error>;

    /// Moves to `pose` (one angle per actuator, rad, clamped into the limits), waits until it is
    /// reached or `timeout` passes, then switches torque off on every servo — torque off is
    /// attempted whatever happened before.
    fn release(&mut self, pose: &[f64], timeout: Duration) -> Release;
}

/// How a [`RunHand::release`] went.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct Release {
    /// Whether the release pose was reached.
    pub reached: bool,
    /// Whether torque went off on every servo.
    pub torque_off: bool,
    /// What failed.
    pub errors: Vec<String>,
}

/// A tracker the runner can log and re-arm.
pub trait RunTracker: Tracker {
    /// Quality figures of the last observation (the tags' reprojection RMS, px), if it has any.
    fn quality(&self) -> Option<Vec<f64>> {
        None
    }
    /// Time the observations since the last call spent simulating the world (the twin's plant
    /// and rendering), which the deadline does not count; zero for a real rig.
    fn take_sim_time(&mut self) -> Duration {
        Duration::ZERO
    }
    /// The object was moved in the grasp (a contact change): forget the last state, so that the
    /// jump is not refused as an outlier.
    fn regrasped(&mut self) {}
}

/// Whoever moves the object at a contact change: a person at the keyboard, or the twin.
pub trait Operator {
    /// Asks for contact change `k` (0: the first) and returns once it is done.
    ///
    /// # Errors
    /// [`OperatorError::Interrupted`] when `stop` is requested while waiting, or the operator's
    /// own failure.
    fn contact_change(&mut self, k: usize, stop: &StopFlag) -> Result<(), OperatorError>;
}

impl<H: RunHand + ?Sized> RunHand for &mut H {
    fn tendon_currents(&mut self, amperes: &mut [f64]) -> Result<(), Self::Error> {
        (**self).tendon_currents(amperes)
    }
    fn set_goal_current(&mut self, amperes: f64) -> Result<(), Self::Error> {
        (**self).set_goal_current(amperes)
    }
    fn release(&mut self, pose: &[f64], timeout: Duration) -> Release {
        (**self).release(pose, timeout)
    }
}

impl<T: RunTracker + ?Sized> RunTracker for &mut T {
    fn quality(&self) -> Option<Vec<f64>> {
        (**self).quality()
    }
    fn take_sim_time(&mut self) -> Duration {
        (**self).take_sim_time()
    }
    fn regrasped(&mut self) {
        (**self).regrasped();
    }
}
