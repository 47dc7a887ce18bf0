//! Start-up: the checks that change nothing (`preflight`), then each servo configured and
//! holding its position with torque on (`connect`).

use crate::control_table::{self as ct, OperatingMode};
use crate::servo_status::ServoStatus;
use crate::transport::Transport;
use crate::{Bus, Error, Result};

use super::retry::retried;
use super::{HandStats, ModelOHand, ModelOParams, PositionLimits, current_raw};

impl ModelOParams {
    /// The start-up checks, without changing anything on the servos: validates the settings,
    /// pings the four servos (each ping retried `retries` times), reads each one's
    /// [`ServoStatus`] (retried likewise) and checks it ([`ServoStatus::check`] with the temperature margin), then
    /// — with [`PositionLimits::Check`] — that each servo's position limits contain the tick
    /// range the calibration and actuator limits need, and — in current-based mode — that the
    /// goal current is within each tendon servo's Current Limit. Returns the four reports, in
    /// calibration order. [`connect`](Self::connect) runs it first.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for bad settings; [`Error::NoServos`] when no servo answers,
    /// [`Error::MissingServos`] when some do not; the errors of [`ServoStatus::check`];
    /// [`Error::PositionLimits`]; [`Error::GoalCurrent`]; and the errors of the bus
    /// transactions.
    pub fn preflight<T: Transport>(&self, bus: &mut Bus<T>) -> Result<[ServoStatus; 4]> {
        self.validate()?;
        let limits = self.checked_limits()?;
        let ids = self.calibration.ids();
        let (mut missing, mut found) = (Vec::new(), Vec::new());
        for &id in &ids {
            let mut attempts = 0;
            loop {
                match bus.ping(id) {
                    Ok(_) => {
                        found.push(id);
                        break;
                    }
                    Err(e) if e.is_communication() && attempts < self.retries => attempts += 1,
                    Err(Error::Timeout { .. }) => {
                        missing.push(id);
                        break;
                    }
                    Err(e) => return Err(e),
                }
            }
        }
        if found.is_empty() {
            return Err(Error::NoServos {
                tried: ids.to_vec(),
            });
        }
        if !missing.is_empty() {
            return Err(Error::MissingServos { missing, found });
        }
        let mut report = Vec::with_capacity(4);
        for &id in &ids {
            let status = retried(self.retries, || ServoStatus::read(bus, id))?;
            status.check(self.temperature_margin)?;
            report.push(status);
        }
        let report: [ServoStatus; 4] = report
            .try_into()
            .expect("four statuses were pushed, one per calibrated servo");
        for (i, s) in report.iter().enumerate() {
            let (lo, hi) = self.needed_ticks(&limits, i);
            if self.position_limits == PositionLimits::Check
                && (lo < s.min_position || hi > s.max_position)
            {
                return Err(Error::PositionLimits {
                    id: s.id,
                    needed_min: lo,
                    needed_max: hi,
                    allowed_min: s.min_position,
                    allowed_max: s.max_position,
                });
            }
            if let (Some(g), true) = (self.goal_current, i < 3) {
                if current_raw(g) > current_raw(s.current_limit) {
                    return Err(Error::GoalCurrent {
                        id: s.id,
                        goal: g,
                        limit: s.current_limit,
                    });
                }
            }
        }
        Ok(report)
    }

    /// Validates the settings, runs the start-up checks ([`preflight`](Self::preflight)) and
    /// starts the hand on `bus`.
    ///
    /// Start-up, for each servo: torque off, Return Delay Time 0, Operating Mode 3 (position;
    /// 5, current-based position, for the tendons with [`current_based`](Self::current_based)),
    /// Min/Max Position Limit from the actuator limits with [`PositionLimits::Write`] (a second,
    /// in-servo line of defence in mode 3), Status Return Level 2, Profile Velocity, Goal
    /// Current (mode 5); then (tendons) Position P Gain read, for the goals' lead bound
    /// ([`ModelOHand::goal_leads`]), Goal Position = Present Position clamped into the limits
    /// (the ab/adduction servo: its set angle) and torque on.
    ///
    /// # Errors
    /// The errors of [`preflight`](Self::preflight), and those of the bus transactions.
    pub fn connect<T: Transport>(self, mut bus: Bus<T>) -> Result<ModelOHand<T>> {
        let status = self.preflight(&mut bus)?;
        let current_limits = [0, 1, 2].map(|i| current_raw(status[i].current_limit));
        let mut hand = ModelOHand {
            bus,
            limits: self.checked_limits()?,
            status,
            current_limits,
            params: self,
            present: [f64::NAN; 3],
            last_goal: [None; 3],
            p_gain: [ct::POSITION_P_GAIN.initial; 3],
            fresh: false,
            consecutive: [0; 4],
            pending: [false; 4],
            stats: HandStats::default(),
            shut_down: false,
        };
        // Each servo's start-up transactions are idempotent writes and reads: on a communication
        // failure they are run again, `retries` times at most.
        let retries = hand.params.retries;
        for i in 0..4 {
            retried(retries, || hand.configure(i))?;
        }
        for i in 0..4 {
            retried(retries, || hand.hold_and_enable(i))?;
        }
        Ok(hand)
    }
}

impl<T: Transport> ModelOHand<T> {
    pub(super) fn configure(&mut self, i: usize) -> Result<()> {
        let id = self.id(i);
        self.bus.write_item(id, &ct::TORQUE_ENABLE, 0)?;
        self.bus.write_item(id, &ct::RETURN_DELAY_TIME, 0)?;
        let mode = if self.current_based(i) {
            OperatingMode::CurrentBasedPosition
        } else {
            OperatingMode::Position
        };
        self.bus
            .write_item(id, &ct::OPERATING_MODE, i64::from(mode.raw()))?;
        if self.params.position_limits == PositionLimits::Write {
            let (lo, hi) = self.tick_limits(i);
            self.bus.write_item(id, &ct::MAX_POSITION_LIMIT, hi)?;
            self.bus.write_item(id, &ct::MIN_POSITION_LIMIT, lo)?;
        }
        self.restore_ram(i)
    }

    /// The RAM settings a reboot resets: Status Return Level, Profile Velocity, Goal Current.
    pub(super) fn restore_ram(&mut self, i: usize) -> Result<()> {
        let id = self.id(i);
        self.bus.write_item(id, &ct::STATUS_RETURN_LEVEL, 2)?;
        self.bus
            .write_item(id, &ct::PROFILE_VELOCITY, self.params.profile_velocity)?;
        if let (Some(g), true) = (self.params.goal_current, i < 3) {
            self.bus.write_item(id, &ct::GOAL_CURRENT, current_raw(g))?;
        }
        Ok(())
    }

    /// Goal = present clamped into the limits (ab/adduction: its set angle), then torque on; a
    /// tendon's Position P Gain is read first (its lead bound), and its last goal forgotten (the
    /// next step starts from the present position).
    pub(super) fn hold_and_enable(&mut self, i: usize) -> Result<()> {
        let id = self.id(i);
        if i < 3 {
            self.last_goal[i] = None;
            self.p_gain[i] = self.bus.read_item(id, &ct::POSITION_P_GAIN)?;
        }
        let present = self.bus.read_item(id, &ct::PRESENT_POSITION)?;
        let (lo, hi) = self.tick_limits(i);
        let goal = present.clamp(lo, hi);
        self.bus.write_item(id, &ct::GOAL_POSITION, goal)?;
        self.bus.write_item(id, &ct::TORQUE_ENABLE, 1)?;
        if i < 3 {
            self.present[i] = self.params.calibration.servos[i].to_rad(present);
        }
        Ok(())
    }
}
