//! The physical Yale OpenHand Model O as a [`pom_control::Hand`].

use pom_control::{ActuatorLimits, Hand};

use crate::calibration::Calibration;
use crate::control_table::{self as ct, OperatingMode};
use crate::transport::Transport;
use crate::{Bus, Error, Result, SyncWriteEntry};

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
}

impl Default for ModelOParams {
    fn default() -> Self {
        Self::new()
    }
}

impl ModelOParams {
    /// Defaults: [`Calibration::default`] (IDs 1–4, zero 2048), finger limits 0..=3 rad with
    /// 0.1 rad steps, ab/adduction at 0 rad, fast sync read, 2 retries, 3 consecutive recoveries
    /// per servo at most, Profile Velocity 0 (the Velocity Limit caps speed).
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
        ct::PROFILE_VELOCITY.check(self.profile_velocity)
    }

    /// Validates the settings and starts the hand on `bus`.
    ///
    /// Start-up, for each servo: ping (model 1020 required), torque off, Return Delay Time 0,
    /// Operating Mode 3 (position), Min/Max Position Limit from the actuator limits (a second,
    /// in-servo line of defence), Status Return Level 2, Profile Velocity; then Goal Position =
    /// Present Position clamped into the limits (the ab/adduction servo: its set angle) and torque
    /// on.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for bad settings, [`Error::WrongModel`], and the errors of the
    /// bus transactions.
    pub fn connect<T: Transport>(self, bus: Bus<T>) -> Result<ModelOHand<T>> {
        self.validate()?;
        let mut hand = ModelOHand {
            bus,
            limits: self.checked_limits()?,
            params: self,
            present: [f64::NAN; 3],
            fresh: false,
            consecutive: [0; 4],
            pending: [false; 4],
            stats: HandStats::default(),
            shut_down: false,
        };
        for i in 0..4 {
            hand.configure(i)?;
        }
        for i in 0..4 {
            hand.hold_and_enable(i)?;
        }
        Ok(hand)
    }
}

/// The Model O: three tendon servos (the actuators) and an ab/adduction servo held at its set
/// angle, all XM430-W350-R in position mode.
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
/// Torque is switched off on [`shutdown`](Self::shutdown) and, best effort, on drop.
#[derive(Debug)]
pub struct ModelOHand<T: Transport> {
    bus: Bus<T>,
    params: ModelOParams,
    /// The checked limits of the three tendons.
    limits: [ActuatorLimits; 3],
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

    fn configure(&mut self, i: usize) -> Result<()> {
        let id = self.id(i);
        let info = self.bus.ping(id)?;
        if info.model != ct::XM430_W350_MODEL {
            return Err(Error::WrongModel {
                id,
                expected: ct::XM430_W350_MODEL,
                found: info.model,
            });
        }
        self.bus.write_item(id, &ct::TORQUE_ENABLE, 0)?;
        self.bus.write_item(id, &ct::RETURN_DELAY_TIME, 0)?;
        self.bus.write_item(
            id,
            &ct::OPERATING_MODE,
            i64::from(OperatingMode::Position.raw()),
        )?;
        let (lo, hi) = self.tick_limits(i);
        self.bus.write_item(id, &ct::MAX_POSITION_LIMIT, hi)?;
        self.bus.write_item(id, &ct::MIN_POSITION_LIMIT, lo)?;
        self.restore_ram(id)
    }

    fn restore_ram(&mut self, id: u8) -> Result<()> {
        self.bus.write_item(id, &ct::STATUS_RETURN_LEVEL, 2)?;
        self.bus
            .write_item(id, &ct::PROFILE_VELOCITY, self.params.profile_velocity)
    }

    /// The servo's limits in ticks (lo ≤ hi).
    fn tick_limits(&self, i: usize) -> (i64, i64) {
        let c = &self.params.calibration.servos[i];
        if i == 3 {
            let t = c.to_ticks(self.params.abduction);
            return (t, t);
        }
        let l = &self.limits[i];
        let (a, b) = (c.to_ticks(l.min()), c.to_ticks(l.max()));
        (a.min(b), a.max(b))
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
        self.restore_ram(id)?;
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

    /// One read of the four present positions, allocating nothing: each servo's reply is
    /// decoded as it is handed over; the first servo (in calibration order) without a position
    /// gives the error.
    fn read_once(&mut self) -> Result<[i64; 4]> {
        let ids = self.params.calibration.ids();
        let mut results: [Option<Result<i64>>; 4] = [None, None, None, None];
        let on_reply = |id: u8, r: Result<&[u8]>| {
            if let Some(k) = ids.iter().position(|&i| i == id) {
                results[k] = Some(r.and_then(|d| ct::PRESENT_POSITION.decode(d)));
            }
        };
        let address = ct::PRESENT_POSITION.address;
        if self.params.fast_read {
            self.bus.fast_sync_read_cb(address, 4, &ids, on_reply)?;
        } else {
            self.bus.sync_read_cb(address, 4, &ids, on_reply)?;
        }
        let mut ticks = [0i64; 4];
        for (k, r) in results.into_iter().enumerate() {
            ticks[k] = r.unwrap_or(Err(Error::Timeout {
                // The bus reports every servo; this is a reply that never came.
                id: ids[k],
                timeout_us: 0,
                received: 0,
            }))?;
        }
        Ok(ticks)
    }

    fn retryable(e: &Error) -> bool {
        e.is_communication() || matches!(e, Error::Status { .. })
    }

    /// Reads the four positions; recovers alerted servos first (bounded by `max_recoveries`
    /// per servo), retries communication failures (bounded by `retries`).
    fn read_positions(&mut self) -> Result<[i64; 4]> {
        let mut attempts = 0;
        let mut recovered = false;
        loop {
            let result = self.read_once();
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

    /// Switches every servo's torque off.
    ///
    /// # Errors
    /// The first error of the four writes (all four are attempted).
    pub fn shutdown(&mut self) -> Result<()> {
        self.shut_down = true;
        let mut first = Ok(());
        for i in 0..4 {
            let id = self.id(i);
            let r = self.bus.write_item(id, &ct::TORQUE_ENABLE, 0);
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

impl<T: Transport> Drop for ModelOHand<T> {
    fn drop(&mut self) {
        if !self.shut_down {
            let _ = self.shutdown();
        }
    }
}
