//! The physical Yale OpenHand Model O as a [`pom_control::Hand`].

use std::time::{Duration, Instant};

use pom_control::{ActuatorLimits, Hand};

use crate::calibration::Calibration;
use crate::control_table::{self as ct, OperatingMode};
use crate::servo_status::ServoStatus;
use crate::transport::Transport;
use crate::{Bus, Error, Result, SyncWriteEntry};

/// Time between two position reads while [`ModelOHand::release`] waits for the release pose.
const RELEASE_POLL: Duration = Duration::from_millis(2);

/// Time between two sendings of the release goals while the pose is not reached: a lost Sync
/// Write costs at most this long (the servos take ~100 ms to travel 0.1 rad at the XM430's
/// no-load speed anyway).
const RELEASE_RESEND: Duration = Duration::from_millis(100);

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

/// The outcome of [`ModelOHand::release`]: torque is off on all four servos.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Release {
    /// Whether every tendon came within the release tolerance of its release angle before the
    /// timeout.
    pub reached: bool,
    /// The release angles used: the ones asked, clamped into the actuator limits, rad.
    pub target: [f64; 3],
    /// The tendons' positions last read, rad.
    pub positions: [f64; 3],
    /// The time from sending the release goals to the last read.
    pub elapsed: Duration,
    /// How many times the release goals were sent (again every 100 ms while the pose was not
    /// reached, since a Sync Write has no reply and a noisy bus may lose it).
    pub sends: u32,
}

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
    calibration: Calibration,
    /// Each tendon's (min, max, max_step), rad: checked into [`ActuatorLimits`] by `validate`.
    limits: [(f64, f64, f64); 3],
    abduction: f64,
    fast_read: bool,
    retries: u32,
    max_recoveries: u32,
    profile_velocity: i64,
    /// Goal Current of the tendon servos in current-based position mode, A; `None`: mode 3.
    goal_current: Option<f64>,
    position_limits: PositionLimits,
    temperature_margin: f64,
    release_tolerance: f64,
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
    /// [`PositionLimits::Write`], no temperature margin, a release tolerance of 0.05 rad.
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

    /// The checked limits of the three tendons.
    fn checked_limits(&self) -> Result<[ActuatorLimits; 3]> {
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

    fn validate(&self) -> Result<()> {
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
    fn needed_ticks(&self, limits: &[ActuatorLimits; 3], i: usize) -> (i64, i64) {
        let c = &self.calibration.servos[i];
        if i == 3 {
            let t = c.to_ticks(self.abduction);
            return (t, t);
        }
        let l = &limits[i];
        let (a, b) = (c.to_ticks(l.min()), c.to_ticks(l.max()));
        (a.min(b), a.max(b))
    }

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
    /// Current (mode 5); then Goal Position = Present Position clamped into the limits (the
    /// ab/adduction servo: its set angle) and torque on.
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

    fn configure(&mut self, i: usize) -> Result<()> {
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
    fn restore_ram(&mut self, i: usize) -> Result<()> {
        let id = self.id(i);
        self.bus.write_item(id, &ct::STATUS_RETURN_LEVEL, 2)?;
        self.bus
            .write_item(id, &ct::PROFILE_VELOCITY, self.params.profile_velocity)?;
        if let (Some(g), true) = (self.params.goal_current, i < 3) {
            self.bus.write_item(id, &ct::GOAL_CURRENT, current_raw(g))?;
        }
        Ok(())
    }

    /// The servo's limits in ticks (lo ≤ hi).
    fn tick_limits(&self, i: usize) -> (i64, i64) {
        self.params.needed_ticks(&self.limits, i)
    }

    /// Goal = present clamped into the limits (ab/adduction: its set angle), then torque on.
    fn hold_and_enable(&mut self, i: usize) -> Result<()> {
        let id = self.id(i);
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

    /// Reboot, restore, goal = present, torque on. A servo that alerts again after
    /// `max_recoveries` completed recoveries, with no read between that needed no recovery, is
    /// reported instead.
    fn recover(&mut self, i: usize) -> Result<()> {
        let id = self.id(i);
        if self.consecutive[i] >= self.params.max_recoveries {
            let hardware_error = self
                .bus
                .read_item(id, &ct::HARDWARE_ERROR_STATUS)
                .map_or(0xFF, |v| v as u8);
            return Err(Error::HardwareAlert { id, hardware_error });
        }
        self.bus.reboot(id)?;
        self.restore_ram(i)?;
        self.hold_and_enable(i)?;
        self.bus.clear_alert(id);
        self.consecutive[i] += 1;
        self.stats.recoveries += 1;
        Ok(())
    }

    /// Forgets the recovery history after the user has dealt with a persistent alert, so the
    /// next read recovers the servos again.
    pub fn clear_faults(&mut self) {
        self.consecutive = [0; 4];
    }

    fn recover_alerts(&mut self) -> Result<()> {
        let alerted: Vec<u8> = self.bus.alerts().collect();
        for id in alerted {
            if (0..4).all(|i| self.id(i) != id) {
                self.bus.clear_alert(id);
            }
        }
        for i in 0..4 {
            if self.pending[i] || self.bus.alerts().any(|id| id == self.id(i)) {
                self.pending[i] = true;
                self.recover(i)?;
                self.pending[i] = false;
            }
        }
        Ok(())
    }

    /// One read of `item` from the servos `ids`, allocating nothing: each servo's reply is
    /// decoded as it is handed over; the first servo (in the order of `ids`) without a value
    /// gives the error.
    fn read_once<const N: usize>(&mut self, item: &ct::Item, ids: [u8; N]) -> Result<[i64; N]> {
        let mut results: [Option<Result<i64>>; N] = std::array::from_fn(|_| None);
        let on_reply = |id: u8, r: Result<&[u8]>| {
            if let Some(k) = ids.iter().position(|&i| i == id) {
                results[k] = Some(r.and_then(|d| item.decode(d)));
            }
        };
        let (address, size) = (item.address, u16::from(item.size));
        if self.params.fast_read {
            self.bus.fast_sync_read_cb(address, size, &ids, on_reply)?;
        } else {
            self.bus.sync_read_cb(address, size, &ids, on_reply)?;
        }
        let mut values = [0i64; N];
        for (k, r) in results.into_iter().enumerate() {
            values[k] = r.unwrap_or(Err(Error::Timeout {
                // The bus reports every servo; this is a reply that never came.
                id: ids[k],
                timeout_us: 0,
                received: 0,
            }))?;
        }
        Ok(values)
    }

    fn retryable(e: &Error) -> bool {
        e.is_communication() || matches!(e, Error::Status { .. })
    }

    /// Reads `item` from the servos `ids`; recovers alerted servos first (bounded by
    /// `max_recoveries` per servo), retries communication failures (bounded by `retries`). A
    /// value is returned only from a read that succeeded whole after every recovery: never one
    /// from before a recovery or from another servo.
    fn read_item_all<const N: usize>(&mut self, item: &ct::Item, ids: [u8; N]) -> Result<[i64; N]> {
        let mut attempts = 0;
        let mut recovered = false;
        loop {
            let result = self.read_once(item, ids);
            if self.pending.iter().any(|&p| p) || self.bus.alerts().next().is_some() {
                recovered = true;
                match self.recover_alerts() {
                    Ok(()) => {}
                    Err(e) if !Self::retryable(&e) || attempts >= self.params.retries => {
                        return Err(e);
                    }
                    Err(_) => {
                        attempts += 1;
                        self.stats.retries += 1;
                    }
                }
                // Read again: the data of an alerted read may predate the recovery.
                continue;
            }
            match result {
                Ok(t) => {
                    if !recovered {
                        self.consecutive = [0; 4];
                    }
                    return Ok(t);
                }
                Err(e) if !Self::retryable(&e) || attempts >= self.params.retries => return Err(e),
                Err(_) => {
                    attempts += 1;
                    self.stats.retries += 1;
                }
            }
        }
    }

    /// Reads the four positions (see [`read_item_all`](Self::read_item_all)).
    fn read_positions(&mut self) -> Result<[i64; 4]> {
        let ids = self.params.calibration.ids();
        self.read_item_all(&ct::PRESENT_POSITION, ids)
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

    /// Checks a step and returns the four goals in ticks; sends nothing.
    ///
    /// # Errors
    /// [`Error::SizeMismatch`] and [`Error::ActuatorLimit`].
    pub fn goals_for(&self, step: &[f64]) -> Result<[i64; 4]> {
        if step.len() != 3 {
            return Err(Error::SizeMismatch {
                what: "step",
                expected: 3,
                found: step.len(),
            });
        }
        let mut goals = [0i64; 4];
        for i in 0..3 {
            let l = &self.limits[i];
            let s = step[i];
            if !s.is_finite() || s.abs() > l.max_step() + LIMIT_TOLERANCE {
                return Err(Error::ActuatorLimit {
                    actuator: i,
                    what: "step",
                    value: if s.is_finite() { s } else { f64::NAN },
                    min: -l.max_step(),
                    max: l.max_step(),
                });
            }
            let target = self.present[i] + s;
            if !target.is_finite()
                || target < l.min() - LIMIT_TOLERANCE
                || target > l.max() + LIMIT_TOLERANCE
            {
                return Err(Error::ActuatorLimit {
                    actuator: i,
                    what: "position",
                    value: if target.is_finite() { target } else { f64::NAN },
                    min: l.min(),
                    max: l.max(),
                });
            }
            let (lo, hi) = self.tick_limits(i);
            goals[i] = self.params.calibration.servos[i]
                .to_ticks(target.clamp(l.min(), l.max()))
                .clamp(lo, hi);
        }
        goals[3] = self.tick_limits(3).0;
        Ok(goals)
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

    /// Changes the three tendon servos' Goal Current, A, in one Sync Write, read back from the
    /// servos and sent again (`retries` times at most) until every one holds it.
    ///
    /// # Errors
    /// [`Error::ShutDown`] after [`shutdown`](Self::shutdown) or [`release`](Self::release);
    /// [`Error::InvalidConfig`] when the hand is in position mode or for a negative or
    /// non-finite value; [`Error::GoalCurrent`] above a servo's Current Limit (nothing is
    /// sent); [`Error::GoalNotTaken`] when a servo still holds another value after the retries;
    /// and the errors of the write and the read-back.
    pub fn set_goal_current(&mut self, amperes: f64) -> Result<()> {
        if self.shut_down {
            return Err(Error::ShutDown);
        }
        if self.params.goal_current.is_none() {
            return Err(Error::InvalidConfig {
                name: "goal current",
                value: amperes.to_string(),
                reason: "the hand is in position mode: connect with ModelOParams::current_based",
            });
        }
        check_goal_current(amperes)?;
        let raw = current_raw(amperes);
        for i in 0..3 {
            if raw > self.current_limits[i] {
                return Err(Error::GoalCurrent {
                    id: self.id(i),
                    goal: amperes,
                    limit: ct::units::current_to_ampere(self.current_limits[i]),
                });
            }
        }
        let ids = self.params.calibration.ids();
        // 0 ≤ raw ≤ Current Limit ≤ 1193: the i16 is exact.
        let entries: [SyncWriteEntry<[u8; 2]>; 3] =
            std::array::from_fn(|i| SyncWriteEntry::new(ids[i], (raw as i16).to_le_bytes()));
        // A Sync Write has no reply, and a noisy bus may lose it: read the goal back and send it
        // again until every servo has it, `retries` times at most.
        let tendons = [ids[0], ids[1], ids[2]];
        let mut attempts = 0;
        loop {
            self.bus.sync_write(ct::GOAL_CURRENT.address, 2, &entries)?;
            let held = self.read_item_all(&ct::GOAL_CURRENT, tendons)?;
            if held.iter().all(|&h| h == raw) {
                break;
            }
            if attempts >= self.params.retries {
                let k = held.iter().position(|&h| h != raw).unwrap_or(0);
                return Err(Error::GoalNotTaken {
                    id: tendons[k],
                    what: "Goal Current",
                    sent: raw,
                    held: held[k],
                });
            }
            attempts += 1;
            self.stats.retries += 1;
        }
        self.params.goal_current = Some(amperes);
        Ok(())
    }

    /// The three tendon servos' Present Current, A, in the actuators' sense: the servo's
    /// signed reading times the calibration direction, so a tendon pulling towards closing
    /// reads positive. One Fast Sync Read (or Sync Read, as configured), recovered and retried
    /// as the positions are (`retries`, `max_recoveries`); allocates nothing.
    ///
    /// # Errors
    /// After the retries, the first servo's error (in calibration order) of the last read; the
    /// bus's errors.
    pub fn present_currents(&mut self) -> Result<[f64; 3]> {
        let all = self.params.calibration.ids();
        let raw = self.read_item_all(&ct::PRESENT_CURRENT, [all[0], all[1], all[2]])?;
        Ok(std::array::from_fn(|k| {
            let direction = f64::from(self.params.calibration.servos[k].direction);
            direction * ct::units::current_to_ampere(raw[k])
        }))
    }

    /// Opens the hand and lets go: sends the release angles `open` (rad, clamped into the
    /// actuator limits — never outside them; the ab/adduction servo keeps its angle), polls the
    /// present positions until every tendon is within the release tolerance
    /// ([`ModelOParams::release_tolerance`]) of its angle or `timeout` has passed — sending the
    /// goals again every 100 ms meanwhile, since a lost Sync Write is not reported — then
    /// switches torque off on all four servos — also when the move failed. The hand sends
    /// nothing afterwards. Reads that fail on a noisy bus are retried until the timeout;
    /// [`Release::positions`] are those of the last read that came through.
    ///
    /// # Errors
    /// Before anything is sent: [`Error::ShutDown`] when already shut down, and
    /// [`Error::ActuatorLimit`] for a non-finite angle (value NaN; the hand keeps holding).
    /// Otherwise a device error of the move, or the last communication error when not one
    /// position read came through before the timeout; else the error of switching torque off.
    pub fn release(&mut self, open: [f64; 3], timeout: Duration) -> Result<Release> {
        if self.shut_down {
            return Err(Error::ShutDown);
        }
        let mut target = [0.0; 3];
        let mut goals = [0i64; 4];
        for i in 0..3 {
            let l = &self.limits[i];
            if !open[i].is_finite() {
                return Err(Error::ActuatorLimit {
                    actuator: i,
                    what: "position",
                    value: f64::NAN,
                    min: l.min(),
                    max: l.max(),
                });
            }
            target[i] = open[i].clamp(l.min(), l.max());
            let (lo, hi) = self.tick_limits(i);
            goals[i] = self.params.calibration.servos[i]
                .to_ticks(target[i])
                .clamp(lo, hi);
        }
        goals[3] = self.tick_limits(3).0;
        let moved = self.move_to(target, goals, timeout);
        let off = self.shutdown();
        let release = moved?;
        off?;
        Ok(release)
    }

    fn move_to(&mut self, target: [f64; 3], goals: [i64; 4], timeout: Duration) -> Result<Release> {
        let ids = self.params.calibration.ids();
        // Goals are within 0..=4095 ticks (clamped into the tick limits), so the i32 is exact.
        let entries: [SyncWriteEntry<[u8; 4]>; 4] =
            std::array::from_fn(|i| SyncWriteEntry::new(ids[i], (goals[i] as i32).to_le_bytes()));
        self.fresh = false;
        let start = Instant::now();
        let mut sent_at: Option<Instant> = None;
        let mut sends = 0u32;
        let mut positions: Option<[f64; 3]> = None;
        let mut last_error = None;
        loop {
            // A Sync Write has no reply and a noisy bus may lose it: the goals are sent again
            // every RELEASE_RESEND until the pose is reached or the time is up.
            if sent_at.is_none_or(|t| t.elapsed() >= RELEASE_RESEND) {
                match self.bus.sync_write(ct::GOAL_POSITION.address, 4, &entries) {
                    Ok(()) => sends += 1,
                    Err(e) if e.is_communication() => last_error = Some(e),
                    Err(e) => return Err(e),
                }
                sent_at = Some(Instant::now());
            }
            match self.read_positions() {
                Ok(ticks) => {
                    let p: [f64; 3] =
                        std::array::from_fn(|i| self.params.calibration.servos[i].to_rad(ticks[i]));
                    self.present = p;
                    positions = Some(p);
                }
                Err(e) if Self::retryable(&e) => last_error = Some(e),
                Err(e) => return Err(e),
            }
            let elapsed = start.elapsed();
            let reached = positions.is_some_and(|p| {
                (0..3).all(|i| (p[i] - target[i]).abs() <= self.params.release_tolerance)
            });
            if reached || elapsed >= timeout {
                return match (positions, last_error) {
                    // Not one read came through in the whole time: the pose is unknown.
                    (None, Some(e)) => Err(e),
                    (p, _) => Ok(Release {
                        reached,
                        target,
                        positions: p.unwrap_or(target.map(|_| f64::NAN)),
                        elapsed,
                        sends,
                    }),
                };
            }
            std::thread::sleep(RELEASE_POLL.min(timeout - elapsed));
        }
    }

    /// Switches every servo's torque off, each write retried `retries` times on a communication
    /// failure. The hand sends nothing afterwards (drop included), whether or not the writes
    /// succeeded.
    ///
    /// # Errors
    /// The first error of the four writes (all four are attempted).
    pub fn shutdown(&mut self) -> Result<()> {
        self.shut_down = true;
        let mut first = Ok(());
        for i in 0..4 {
            let id = self.id(i);
            // A noisy bus may eat a torque-off write: each is retried (`retries` times) on a
            // communication failure.
            let mut r = self.bus.write_item(id, &ct::TORQUE_ENABLE, 0);
            let mut tries = 0;
            while r.as_ref().is_err_and(Error::is_communication) && tries < self.params.retries {
                tries += 1;
                r = self.bus.write_item(id, &ct::TORQUE_ENABLE, 0);
            }
            if first.is_ok() {
                first = r;
            }
        }
        first
    }
}

impl<T: Transport> Hand for ModelOHand<T> {
    type Error = Error;

    fn limits(&self) -> &[ActuatorLimits] {
        &self.limits
    }

    fn read_actuators(&mut self, positions: &mut [f64]) -> Result<()> {
        if positions.len() != 3 {
            return Err(Error::SizeMismatch {
                what: "positions",
                expected: 3,
                found: positions.len(),
            });
        }
        let ticks = match self.read_positions() {
            Ok(t) => t,
            Err(e) => {
                self.fresh = false;
                self.stats.reported += 1;
                return Err(e);
            }
        };
        for i in 0..3 {
            self.present[i] = self.params.calibration.servos[i].to_rad(ticks[i]);
            positions[i] = self.present[i];
        }
        self.fresh = true;
        Ok(())
    }

    fn execute(&mut self, step: &[f64]) -> Result<()> {
        if self.shut_down {
            return Err(Error::ShutDown);
        }
        if !self.fresh {
            let mut p = [0.0; 3];
            self.read_actuators(&mut p)?;
        }
        let goals = match self.goals_for(step) {
            Ok(g) => g,
            Err(e) => {
                self.stats.reported += 1;
                return Err(e);
            }
        };
        let ids = self.params.calibration.ids();
        // Goals are within 0..=4095 ticks (checked above), so the i32 is exact.
        let entries: [SyncWriteEntry<[u8; 4]>; 4] =
            std::array::from_fn(|i| SyncWriteEntry::new(ids[i], (goals[i] as i32).to_le_bytes()));
        self.fresh = false;
        self.bus
            .sync_write(ct::GOAL_POSITION.address, 4, &entries)
            .inspect_err(|_| self.stats.reported += 1)?;
        self.stats.cycles += 1;
        Ok(())
    }
}

/// Runs `f`, again after a communication failure (a lost, late or corrupt reply), `retries`
/// times at most; any other error at once.
fn retried<R>(retries: u32, mut f: impl FnMut() -> Result<R>) -> Result<R> {
    let mut attempts = 0;
    loop {
        match f() {
            Err(e) if e.is_communication() && attempts < retries => attempts += 1,
            r => return r,
        }
    }
}

/// Refuses a goal current that is negative or not finite.
fn check_goal_current(amperes: f64) -> Result<()> {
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

/// Amperes → the control table's 2.69 mA steps (rounded; saturating for huge values).
fn current_raw(amperes: f64) -> i64 {
    (amperes / ct::units::AMPERE_PER_UNIT).round() as i64
}

impl<T: Transport> Drop for ModelOHand<T> {
    fn drop(&mut self) {
        if !self.shut_down {
            let _ = self.shutdown();
        }
    }
}
