//! The physical Yale OpenHand Model O as a [`pom_control::Hand`].
//!
//! One file per concern: the settings (`params`), start-up (`startup`), the control cycle
//! (`cycle`), how goals are formed (`goals`), retries and recovery (`retry`), and letting go
//! (`release`).

mod cycle;
mod goals;
mod params;
mod release;
mod retry;
mod startup;

use pom_control::ActuatorLimits;
#[cfg(doc)]
use pom_control::Hand;

use crate::Bus;
#[cfg(doc)]
use crate::Error;
use crate::control_table as ct;
use crate::servo_status::ServoStatus;
use crate::transport::Transport;

pub use params::{ModelOParams, PositionLimits};
pub use release::Release;

/// Tolerance on limit checks, rad (well below one tick, 1.5e-3 rad).
const LIMIT_TOLERANCE: f64 = 1e-9;

/// Counters of a [`ModelOHand`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct HandStats {
    /// Goals written (sync writes).
    pub cycles: u64,
    /// Position reads retried after a communication failure.
    pub retries: u64,
    /// Servos recovered from a hardware alert.
    pub recoveries: u64,
    /// Errors returned to the caller.
    pub reported: u64,
    /// Tendon goals cut to their lead bound ([`ModelOHand::goal_leads`]): a stalled or blocked
    /// tendon, or a loop outpacing the servo.
    pub bounded: u64,
}

/// The Model O: three tendon servos (the actuators) and an ab/adduction servo held at its set
/// angle, all XM430-W350-R in position mode (the tendons optionally in current-based position
/// mode, [`ModelOParams::current_based`]).
///
/// One control cycle is [`execute`](Hand::execute) (a Sync Write of the four goals, checked
/// against the limits before anything is sent) followed by
/// [`read_actuators`](Hand::read_actuators) (a Fast Sync Read — or Sync Read — of the four
/// present positions). A step moves each actuator from its present position as last read, as
/// the `Hand` trait specifies.
///
/// **How goals are formed.** A servo's position controller is a spring of finite stiffness: under
/// a steady tendon load the shaft sits short of its goal by load / stiffness. So the next goal of
/// a tendon is *its last goal sent + the step* (a zero step holds the shaft where it is, the
/// deflection kept), not *present + step* (which would give the deflection back every cycle and
/// unwind a loaded tendon). The goal never leads the present position by more than the step plus
/// the tendon's lead bound ([`goal_leads`](Self::goal_leads): the controller's deflection at the
/// largest current the tendon can draw, plus one tick), so a stalled tendon's goal does not run
/// away; where the last goal is unknown or stale it is *present + step* again (see
/// [`last_goals`](Self::last_goals) for the events). The step and present + step are checked
/// against the limits as before, and every goal is inside them.
///
/// **Overload policy.** When a reply carries the alert bit, the servo is recovered at once:
/// reboot, restore its RAM settings (Status Return Level, Profile Velocity), Goal Position =
/// Present Position clamped into the limits, torque on. A servo that alerts again after
/// `max_recoveries` completed recoveries without a read needing no recovery between is reported as
/// [`Error::HardwareAlert`] and left with torque off (every later read reports it again until
/// [`clear_faults`](ModelOHand::clear_faults)). Communication failures, in reads and in
/// recoveries, are retried `retries` times per read, then reported; an unfinished recovery is
/// resumed at the next read.
///
/// Torque is switched off on [`shutdown`](Self::shutdown) or [`release`](Self::release) and,
/// best effort, on drop when neither was called; after either, the hand sends nothing more
/// (`execute`, `set_goal_current` and `release` return [`Error::ShutDown`]) and drop writes
/// nothing.
#[derive(Debug)]
pub struct ModelOHand<T: Transport> {
    bus: Bus<T>,
    params: ModelOParams,
    /// The checked limits of the three tendons.
    limits: [ActuatorLimits; 3],
    /// The servos' status read at start-up.
    status: [ServoStatus; 4],
    /// The tendon servos' Current Limit, raw (2.69 mA).
    current_limits: [i64; 3],
    present: [f64; 3],
    /// The last goal sent per tendon, rad (`None`: unknown or stale, see `goals`).
    last_goal: [Option<f64>; 3],
    /// The tendon servos' Position P Gain, read at start-up and after a recovery.
    p_gain: [i64; 3],
    fresh: bool,
    consecutive: [u32; 4],
    /// Servos whose recovery started and has not completed.
    pending: [bool; 4],
    stats: HandStats,
    shut_down: bool,
}

impl<T: Transport> ModelOHand<T> {
    fn id(&self, i: usize) -> u8 {
        self.params.calibration.servos[i].id
    }

    /// Whether servo `i` runs in current-based position mode.
    fn current_based(&self, i: usize) -> bool {
        i < 3 && self.params.goal_current.is_some()
    }

    /// The servo's limits in ticks (lo ≤ hi).
    fn tick_limits(&self, i: usize) -> (i64, i64) {
        self.params.needed_ticks(&self.limits, i)
    }

    /// Counters.
    #[must_use]
    pub fn stats(&self) -> HandStats {
        self.stats
    }

    /// The bus (to inspect it, or its transport).
    pub fn bus(&self) -> &Bus<T> {
        &self.bus
    }

    /// The bus, mutably.
    pub fn bus_mut(&mut self) -> &mut Bus<T> {
        &mut self.bus
    }

    /// The servos' status as read at start-up, in calibration order.
    #[must_use]
    pub fn startup_status(&self) -> &[ServoStatus; 4] {
        &self.status
    }

    /// The tendon servos' Goal Current in current-based position mode, A (`None` in position
    /// mode).
    #[must_use]
    pub fn goal_current(&self) -> Option<f64> {
        self.params.goal_current
    }
}

/// Amperes → the control table's 2.69 mA steps (rounded; saturating for huge values).
fn current_raw(amperes: f64) -> i64 {
    (amperes / ct::units::AMPERE_PER_UNIT).round() as i64
}
