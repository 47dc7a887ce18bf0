//! One emulated XM430-W350: its control table and how it reacts to instructions.

use crate::control_table::{self as ct, Access, Area, ITEMS, Item, TABLE_SIZE};
use crate::instruction::{BackupOp, ResetScope};
use crate::status::ErrorNumber;
use crate::{Error, Result as CrateResult};

/// Which way of the shaft a [`Load`] resists.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LoadDirection {
    /// The load is met past the contact position towards increasing ticks.
    Increasing,
    /// The load is met past the contact position towards decreasing ticks.
    Decreasing,
}

impl LoadDirection {
    /// +1 for [`Increasing`](Self::Increasing), −1 for [`Decreasing`](Self::Decreasing).
    #[must_use]
    pub fn sign(self) -> f64 {
        match self {
            Self::Increasing => 1.0,
            Self::Decreasing => -1.0,
        }
    }
}

/// An external load on a servo's shaft: a linear spring met past a contact position, as a
/// tendon closing a finger on an object meets it.
///
/// With the penetration `d = max(0, s · (position − contact))` (s = ±1 from the
/// [`LoadDirection`]), the current the motor needs to hold the shaft is `stiffness · d` amperes,
/// in the load's direction.
///
/// # Example
/// ```
/// use model_o::emulator::{Load, LoadDirection};
/// let load = Load::new(2500.0, 0.002, LoadDirection::Increasing)?;
/// assert!((load.current_at(2600.0) - 0.2).abs() < 1e-12);
/// assert_eq!(load.current_at(2400.0), 0.0);
/// # Ok::<(), model_o::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Load {
    contact: f64,
    stiffness: f64,
    direction: LoadDirection,
}

impl Load {
    /// A spring met at `contact` ticks, of `stiffness` A per tick, resisting `direction`.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a non-finite contact or a stiffness that is not finite and
    /// positive.
    pub fn new(contact: f64, stiffness: f64, direction: LoadDirection) -> CrateResult<Self> {
        if !contact.is_finite() {
            return Err(Error::InvalidConfig {
                name: "load contact",
                value: contact.to_string(),
                reason: "must be finite (ticks)",
            });
        }
        if !(stiffness.is_finite() && stiffness > 0.0) {
            return Err(Error::InvalidConfig {
                name: "load stiffness",
                value: stiffness.to_string(),
                reason: "must be finite and positive (A per tick)",
            });
        }
        Ok(Self {
            contact,
            stiffness,
            direction,
        })
    }

    /// The contact position, ticks.
    #[must_use]
    pub fn contact(&self) -> f64 {
        self.contact
    }

    /// The stiffness, A per tick.
    #[must_use]
    pub fn stiffness(&self) -> f64 {
        self.stiffness
    }

    /// The direction the load resists.
    #[must_use]
    pub fn direction(&self) -> LoadDirection {
        self.direction
    }

    /// How far past the contact the shaft at `position` ticks is, ticks (≥ 0).
    #[must_use]
    pub fn penetration(&self, position: f64) -> f64 {
        (self.direction.sign() * (position - self.contact)).max(0.0)
    }

    /// The magnitude of the current that holds the shaft at `position` ticks against the
    /// spring, A.
    #[must_use]
    pub fn current_at(&self, position: f64) -> f64 {
        self.stiffness * self.penetration(position)
    }

    /// The position where the spring needs `current` amperes (magnitude): where a servo in
    /// current-based position mode with that Goal Current stalls, ticks.
    #[must_use]
    pub fn stall_position(&self, current: f64) -> f64 {
        self.contact + self.direction.sign() * current.abs() / self.stiffness
    }
}

/// The finite stiffness of the servo's position controller: with the XM430's default Position
/// I Gain of 0 the controller is proportional, so a load holds the shaft off its set point by a
/// steady error.
///
/// The model: the P-term's output is `KPP · e` PWM units for a position error `e` ticks, with
/// `KPP = Position P Gain / 128` (the e-manual's gain conversion); at stall the motor's current is
/// proportional to the PWM, full PWM (885 units = 100 %) driving the stall current. The
/// controller's stiffness is therefore `k_c = KPP · I_stall / 885` amperes per tick, and a load
/// needing `I` amperes holds the shaft `I / k_c` ticks short of its set point. For the
/// XM430-W350 at 12 V (stall 4.1 N·m at 2.3 A) and the default P gain 800:
/// `k_c = 6.25 · 2.3 / 885 = 0.0162` A per tick (≈ 18.9 N·m/rad at the shaft).
///
/// # Example
/// ```
/// use model_o::emulator::Compliance;
/// let c = Compliance::xm430_w350();
/// assert!((c.stiffness(800) - 6.25 * 2.3 / 885.0).abs() < 1e-12);
/// # Ok::<(), model_o::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Compliance {
    stall_current: f64,
}

impl Compliance {
    /// The PWM that drives the stall current, units (885 = 100 %).
    pub const FULL_PWM: f64 = ct::units::FULL_PWM;

    /// A controller whose full PWM drives `stall_current` amperes through the stalled motor.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a stall current that is not finite and positive.
    pub fn new(stall_current: f64) -> CrateResult<Self> {
        if !(stall_current.is_finite() && stall_current > 0.0) {
            return Err(Error::InvalidConfig {
                name: "stall current",
                value: stall_current.to_string(),
                reason: "must be finite and positive (A)",
            });
        }
        Ok(Self { stall_current })
    }

    /// The XM430-W350's: 2.3 A stall current at 12 V.
    #[must_use]
    pub fn xm430_w350() -> Self {
        Self {
            stall_current: ct::units::XM430_W350_STALL_CURRENT,
        }
    }

    /// The stall current, A.
    #[must_use]
    pub fn stall_current(&self) -> f64 {
        self.stall_current
    }

    /// The controller's stiffness at Position P Gain `p_gain`, A per tick.
    #[must_use]
    pub fn stiffness(&self, p_gain: i64) -> f64 {
        ct::units::position_stiffness(p_gain, self.stall_current)
    }
}

/// An emulated XM430-W350-R in position control mode (3) or current-based position control mode
/// (5).
///
/// Semantics kept from the e-manual: EEPROM items (addresses < 64) are written only while Torque
/// Enable is 0, read-only items refuse writes ([`ErrorNumber::Access`]); a value outside an
/// item's range is [`ErrorNumber::DataRange`]; a write covering part of an item is
/// [`ErrorNumber::DataLength`]; a goal position outside the position limits (in position mode
/// only: the e-manual uses Min/Max Position Limit in mode 3 alone) and a Goal Current whose
/// magnitude exceeds Current Limit are [`ErrorNumber::DataLimit`]. With torque on, Present
/// Position moves to Goal Position at Profile Velocity (or Velocity Limit when that is 0). A
/// hardware error whose bit is set in Shutdown switches torque off and sets the alert bit of
/// every status packet until a reboot. On reboot and factory reset Goal Position is set to
/// Present Position.
///
/// **Current model.** An optional [`Load`] on the shaft ([`set_load`](Self::set_load)) needs the
/// current `stiffness × penetration`. While torque is on, Present Current reports it, signed as
/// the e-manual signs currents (positive drives towards increasing position: a load met towards
/// increasing ticks reads positive), rounded to 2.69 mA and saturated at ±1193; with torque off
/// it reads 0. In mode 5 the shaft moves towards Goal Position only while the load current is
/// below |Goal Current|: it stalls at [`Load::stall_position`] (contact + |Goal Current| /
/// stiffness), and a shaft already past it (Goal Current lowered) is pushed back to it at the
/// same speed. In mode 3 it moves to the goal regardless of the load. Not modelled: no-load
/// friction (an unloaded shaft moves in mode 5 whatever the Goal Current), the load moving the
/// shaft while torque is off, overload trips from a high load current.
///
/// **Compliance** (opt-in, [`set_compliance`](Self::set_compliance); off by default: the shaft is
/// at its set point whatever the load). With a [`Compliance`] and torque on, the profile's
/// position is the controller's set point and the shaft sits where the controller's current
/// `k_c · (set point − shaft)` equals the load's: a linear spring of stiffness `k_L` past the
/// set point by `d` deflects the shaft `k_L · d / (k_c + k_L)` ticks back. Present Position and
/// Present Current read the deflected shaft. In mode 5 the set point stops where the deflected
/// shaft meets the load at |Goal Current| (the stall position is unchanged).
#[derive(Debug, Clone)]
pub struct VirtualServo {
    table: [u8; TABLE_SIZE],
    backup: Option<[u8; TABLE_SIZE]>,
    registered: Option<(u16, Vec<u8>)>,
    position: f64,
    tick_ms: f64,
    /// Lowest and highest goal positions ever accepted, ticks.
    goal_range: Option<(i64, i64)>,
    load: Option<Load>,
    compliance: Option<Compliance>,
}

impl VirtualServo {
    /// A servo with factory settings, the given ID, and its shaft at `position` ticks.
    #[must_use]
    pub fn new(id: u8, position: i64) -> Self {
        let mut s = Self {
            table: [0; TABLE_SIZE],
            backup: None,
            registered: None,
            position: position as f64,
            tick_ms: 0.0,
            goal_range: None,
            load: None,
            compliance: None,
        };
        for item in ITEMS {
            s.set(item, item.initial);
        }
        s.set(&ct::ID, i64::from(id));
        s.set(&ct::GOAL_POSITION, position);
        s.sync_present();
        s
    }

    /// The value of an item.
    #[must_use]
    pub fn get(&self, item: &Item) -> i64 {
        let r = item.range();
        item.decode(&self.table[usize::from(r.start)..usize::from(r.end)])
            .unwrap_or_default()
    }

    /// Sets an item directly, bypassing access rules and ranges (to emulate another model, a hot
    /// servo, a calibration offset, …).
    pub fn set_item(&mut self, item: &Item, value: i64) {
        self.set(item, value);
    }

    fn set(&mut self, item: &Item, value: i64) {
        let r = item.range();
        let bytes = value.to_le_bytes();
        self.table[usize::from(r.start)..usize::from(r.end)]
            .copy_from_slice(&bytes[..usize::from(item.size)]);
    }

    /// The servo's ID.
    #[must_use]
    pub fn id(&self) -> u8 {
        self.get(&ct::ID) as u8
    }

    /// The Status Return Level.
    #[must_use]
    pub fn status_return_level(&self) -> u8 {
        self.get(&ct::STATUS_RETURN_LEVEL) as u8
    }

    /// The Return Delay Time, s.
    #[must_use]
    pub fn return_delay(&self) -> f64 {
        self.get(&ct::RETURN_DELAY_TIME) as f64 * ct::units::RETURN_DELAY_UNIT_S
    }

    /// Whether the alert bit is set (a hardware error is latched).
    #[must_use]
    pub fn alert(&self) -> bool {
        self.get(&ct::HARDWARE_ERROR_STATUS) != 0
    }

    /// The lowest and highest goal positions ever accepted, ticks.
    #[must_use]
    pub fn goal_range(&self) -> Option<(i64, i64)> {
        self.goal_range
    }

    /// The shaft position, ticks (fractional): the set point, deflected by the load when the
    /// servo is compliant.
    #[must_use]
    pub fn position(&self) -> f64 {
        match (self.compliance, self.load) {
            (Some(c), Some(load)) if self.get(&ct::TORQUE_ENABLE) == 1 => {
                let kc = c.stiffness(self.get(&ct::POSITION_P_GAIN));
                let d = load.penetration(self.position);
                if d == 0.0 {
                    self.position
                } else if kc > 0.0 {
                    self.position
                        - load.direction.sign() * load.stiffness * d / (kc + load.stiffness)
                } else {
                    // No P gain: nothing holds the shaft against the spring.
                    load.contact
                }
            }
            _ => self.position,
        }
    }

    /// The controller's set point (the profile's position), ticks: the shaft itself unless the
    /// servo is compliant and loaded.
    #[must_use]
    pub fn set_point(&self) -> f64 {
        self.position
    }

    /// Makes the position controller compliant (`None`: infinitely stiff, the default).
    pub fn set_compliance(&mut self, compliance: Option<Compliance>) {
        self.compliance = compliance;
        self.sync_present();
    }

    /// The position controller's compliance.
    #[must_use]
    pub fn compliance(&self) -> Option<Compliance> {
        self.compliance
    }

    /// Moves the shaft by hand (torque off) or by an external load.
    pub fn set_position(&mut self, ticks: f64) {
        self.position = ticks;
        self.sync_present();
    }

    /// Puts a load on the shaft (`None` takes it off). Present Current follows at once.
    pub fn set_load(&mut self, load: Option<Load>) {
        self.load = load;
        self.sync_present();
    }

    /// The load on the shaft.
    #[must_use]
    pub fn load(&self) -> Option<Load> {
        self.load
    }

    /// The signed current the load needs at the present shaft position, A (0 without a load;
    /// not saturated, whatever the torque).
    #[must_use]
    pub fn load_current(&self) -> f64 {
        self.load
            .map_or(0.0, |l| l.direction.sign() * l.current_at(self.position()))
    }

    /// Latches a hardware error (e.g. [`ct::hardware_error::OVERLOAD`]); torque goes off when
    /// the bit is in Shutdown.
    pub fn trip(&mut self, bits: u8) {
        let status = self.get(&ct::HARDWARE_ERROR_STATUS) as u8 | bits;
        self.set(&ct::HARDWARE_ERROR_STATUS, i64::from(status));
        if self.get(&ct::SHUTDOWN) as u8 & bits != 0 {
            self.set(&ct::TORQUE_ENABLE, 0);
        }
    }

    fn sync_present(&mut self) {
        self.set(&ct::PRESENT_POSITION, self.position().round() as i64);
        let current = if self.get(&ct::TORQUE_ENABLE) == 1 {
            let raw = (self.load_current() / ct::units::AMPERE_PER_UNIT).round();
            raw.clamp(
                ct::PRESENT_CURRENT.min as f64,
                ct::PRESENT_CURRENT.max as f64,
            ) as i64
        } else {
            0
        };
        self.set(&ct::PRESENT_CURRENT, current);
        self.set(&ct::POSITION_TRAJECTORY, self.get(&ct::GOAL_POSITION));
        self.set(&ct::REALTIME_TICK, (self.tick_ms as i64) % 32768);
    }

    /// Advances the servo's time by `dt` seconds.
    pub fn advance(&mut self, dt: f64) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        self.tick_ms += dt * 1e3;
        let mut moving = false;
        if self.get(&ct::TORQUE_ENABLE) == 1 {
            let mut goal = self.get(&ct::GOAL_POSITION) as f64;
            if let (Some(load), 5) = (self.load, self.get(&ct::OPERATING_MODE)) {
                // The shaft cannot press further than where the load needs the goal current.
                let goal_current = ct::units::current_to_ampere(self.get(&ct::GOAL_CURRENT)).abs();
                let mut stall = load.stall_position(goal_current);
                if let Some(c) = self.compliance {
                    // The set point at which the deflected shaft is at the stall position.
                    let kc = c.stiffness(self.get(&ct::POSITION_P_GAIN));
                    if kc > 0.0 {
                        stall += load.direction.sign() * goal_current / kc;
                    }
                }
                if load.penetration(goal) > load.penetration(stall) {
                    goal = stall;
                }
            }
            let profile = self.get(&ct::PROFILE_VELOCITY);
            let limit = self.get(&ct::VELOCITY_LIMIT);
            let v_units = if profile > 0 { profile } else { limit };
            let error = goal - self.position;
            let step = if v_units == 0 {
                error
            } else {
                let ticks_per_s =
                    v_units as f64 * ct::units::RPM_PER_UNIT / 60.0 * ct::units::TICKS_PER_REV;
                error.clamp(-ticks_per_s * dt, ticks_per_s * dt)
            };
            self.position += step;
            moving = step.abs() > 1e-9;
            let vel = if dt > 0.0 { step / dt } else { 0.0 };
            let vel_units = vel * 60.0 / ct::units::TICKS_PER_REV / ct::units::RPM_PER_UNIT;
            self.set(&ct::PRESENT_VELOCITY, vel_units.round() as i64);
        } else {
            self.set(&ct::PRESENT_VELOCITY, 0);
        }
        self.set(&ct::MOVING, i64::from(moving));
        self.sync_present();
    }

    /// Executes Read.
    ///
    /// # Errors
    /// [`ErrorNumber::Access`] past the end of the table.
    pub fn read(&self, address: u16, length: u16) -> Result<Vec<u8>, ErrorNumber> {
        let (a, n) = (usize::from(address), usize::from(length));
        if n == 0 || a + n > TABLE_SIZE {
            return Err(ErrorNumber::Access);
        }
        Ok(self.table[a..a + n].to_vec())
    }

    /// Checks a write without applying it.
    ///
    /// # Errors
    /// The error number the servo would reply with.
    pub fn check_write(&self, address: u16, data: &[u8]) -> Result<(), ErrorNumber> {
        let start = usize::from(address);
        let end = start + data.len();
        if data.is_empty() || end > TABLE_SIZE {
            return Err(ErrorNumber::Access);
        }
        let torque_on = self.get(&ct::TORQUE_ENABLE) == 1;
        let mut new_table = self.table;
        new_table[start..end].copy_from_slice(data);
        for item in ITEMS {
            let (is, ie) = (usize::from(item.address), usize::from(item.range().end));
            if ie <= start || is >= end {
                continue;
            }
            if is < start || ie > end {
                return Err(ErrorNumber::DataLength);
            }
            if item.access == Access::R {
                return Err(ErrorNumber::Access);
            }
            // Torque Enable may be cleared in the same write as the EEPROM bytes only when it
            // comes first; the e-manual requires torque off beforehand.
            if item.area == Area::Eeprom && torque_on {
                return Err(ErrorNumber::Access);
            }
            let value = item
                .decode(&new_table[is..ie])
                .map_err(|_| ErrorNumber::DataLength)?;
            if value < item.min || value > item.max {
                return Err(ErrorNumber::DataRange);
            }
            if item.address == ct::TORQUE_ENABLE.address && value == 1 && self.alert() {
                return Err(ErrorNumber::ResultFail);
            }
            if item.address == ct::GOAL_POSITION.address
                && self.get(&ct::OPERATING_MODE) == 3
                && (value < self.get(&ct::MIN_POSITION_LIMIT)
                    || value > self.get(&ct::MAX_POSITION_LIMIT))
            {
                return Err(ErrorNumber::DataLimit);
            }
            let r = ct::CURRENT_LIMIT.range();
            let current_limit = ct::CURRENT_LIMIT
                .decode(&new_table[usize::from(r.start)..usize::from(r.end)])
                .map_err(|_| ErrorNumber::DataLength)?;
            if item.address == ct::GOAL_CURRENT.address && value.abs() > current_limit {
                return Err(ErrorNumber::DataLimit);
            }
        }
        Ok(())
    }

    /// Executes Write (checked first: nothing changes on error).
    ///
    /// # Errors
    /// As [`check_write`](Self::check_write).
    pub fn write(&mut self, address: u16, data: &[u8]) -> Result<(), ErrorNumber> {
        self.check_write(address, data)?;
        let start = usize::from(address);
        self.table[start..start + data.len()].copy_from_slice(data);
        let touches = |item: &Item| {
            usize::from(item.range().start) < usize::from(address) + data.len()
                && item.range().end > address
        };
        if touches(&ct::GOAL_POSITION) {
            let g = self.get(&ct::GOAL_POSITION);
            self.goal_range = Some(match self.goal_range {
                None => (g, g),
                Some((lo, hi)) => (lo.min(g), hi.max(g)),
            });
        }
        self.sync_present();
        Ok(())
    }

    /// Executes Reg Write (checked now, applied by [`action`](Self::action)).
    ///
    /// # Errors
    /// As [`check_write`](Self::check_write).
    pub fn reg_write(&mut self, address: u16, data: &[u8]) -> Result<(), ErrorNumber> {
        self.check_write(address, data)?;
        self.registered = Some((address, data.to_vec()));
        self.table[usize::from(ct::REGISTERED_INSTRUCTION.address)] = 1;
        Ok(())
    }

    /// Executes Action.
    ///
    /// # Errors
    /// [`ErrorNumber::Instruction`] when nothing is registered, or the write's error.
    pub fn action(&mut self) -> Result<(), ErrorNumber> {
        let (address, data) = self.registered.take().ok_or(ErrorNumber::Instruction)?;
        self.table[usize::from(ct::REGISTERED_INSTRUCTION.address)] = 0;
        self.write(address, &data)
    }

    /// Executes Reboot: RAM back to its initial values, hardware error cleared, torque off.
    pub fn reboot(&mut self) {
        for item in ITEMS.iter().filter(|i| i.area == Area::Ram) {
            self.set(item, item.initial);
        }
        self.registered = None;
        self.set(&ct::GOAL_POSITION, self.position.round() as i64);
        self.sync_present();
    }

    /// Executes Factory Reset.
    pub fn factory_reset(&mut self, scope: ResetScope) {
        let (id, baud) = (self.get(&ct::ID), self.get(&ct::BAUD_RATE));
        for item in ITEMS {
            self.set(item, item.initial);
        }
        match scope {
            ResetScope::All => {}
            ResetScope::ExceptId => self.set(&ct::ID, id),
            ResetScope::ExceptIdAndBaud => {
                self.set(&ct::ID, id);
                self.set(&ct::BAUD_RATE, baud);
            }
        }
        self.set(&ct::GOAL_POSITION, self.position.round() as i64);
        self.sync_present();
    }

    /// Executes Clear (multi-turn): the position is brought within one turn.
    pub fn clear_multi_turn(&mut self) {
        self.position = self.position.rem_euclid(ct::units::TICKS_PER_REV);
        self.sync_present();
    }

    /// Executes Control Table Backup.
    ///
    /// # Errors
    /// [`ErrorNumber::Access`] while torque is on; [`ErrorNumber::ResultFail`] when restoring
    /// without a backup.
    pub fn backup(&mut self, op: BackupOp) -> Result<(), ErrorNumber> {
        if self.get(&ct::TORQUE_ENABLE) == 1 {
            return Err(ErrorNumber::Access);
        }
        match op {
            BackupOp::Store => self.backup = Some(self.table),
            BackupOp::Restore => {
                let saved = self.backup.ok_or(ErrorNumber::ResultFail)?;
                for item in ITEMS.iter().filter(|i| i.access == Access::RW) {
                    let r = item.range();
                    let (a, b) = (usize::from(r.start), usize::from(r.end));
                    self.table[a..b].copy_from_slice(&saved[a..b]);
                }
                self.set(&ct::TORQUE_ENABLE, 0);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bytes(item: &Item, v: i64) -> Vec<u8> {
        item.encode(v).unwrap()
    }

    #[test]
    fn eeprom_needs_torque_off_and_ranges_are_checked() {
        let mut s = VirtualServo::new(1, 2048);
        assert_eq!(s.write(9, &[0]), Ok(()));
        assert_eq!(s.write(64, &[1]), Ok(()));
        assert_eq!(s.write(9, &[10]), Err(ErrorNumber::Access));
        assert_eq!(s.write(0, &[1, 2]), Err(ErrorNumber::Access));
        assert_eq!(s.write(64, &[2]), Err(ErrorNumber::DataRange));
        assert_eq!(s.write(117, &[0]), Err(ErrorNumber::DataLength));
        assert_eq!(
            s.write(116, &bytes(&ct::GOAL_POSITION, 5000)),
            Err(ErrorNumber::DataLimit)
        );
        assert_eq!(s.write(146, &[0, 0]), Err(ErrorNumber::Access));
        assert_eq!(s.read(140, 10), Err(ErrorNumber::Access));
        assert_eq!(s.get(&ct::RETURN_DELAY_TIME), 0);
    }

    #[test]
    fn moves_at_the_velocity_limit_and_trips() {
        let mut s = VirtualServo::new(1, 2048);
        s.write(64, &[1]).unwrap();
        s.write(116, &bytes(&ct::GOAL_POSITION, 3048)).unwrap();
        // 200 × 0.229 rpm = 45.8 rpm = 3126.6 ticks/s.
        s.advance(0.1);
        assert!(
            (s.position() - 2048.0 - 312.66).abs() < 0.1,
            "{}",
            s.position()
        );
        assert_eq!(s.get(&ct::MOVING), 1);
        s.advance(1.0);
        assert_eq!(s.get(&ct::PRESENT_POSITION), 3048);
        s.trip(ct::hardware_error::OVERLOAD);
        assert!(s.alert());
        assert_eq!(s.get(&ct::TORQUE_ENABLE), 0);
        assert_eq!(s.write(64, &[1]), Err(ErrorNumber::ResultFail));
        s.reboot();
        assert!(!s.alert());
        assert_eq!(s.write(64, &[1]), Ok(()));
        assert_eq!(s.goal_range(), Some((3048, 3048)));
    }

    /// A servo at 2048 with torque on in `mode`, goal current `raw` units, a spring met at
    /// 2300 towards increasing ticks, 0.002 A per tick.
    fn loaded(mode: u8, goal_current: i64) -> VirtualServo {
        let mut s = VirtualServo::new(1, 2048);
        s.write(11, &[mode]).unwrap();
        s.write(102, &bytes(&ct::GOAL_CURRENT, goal_current))
            .unwrap();
        s.set_load(Some(
            Load::new(2300.0, 0.002, LoadDirection::Increasing).unwrap(),
        ));
        s.write(64, &[1]).unwrap();
        s
    }

    #[test]
    fn current_based_position_mode_stalls_where_the_load_needs_the_goal_current() {
        // 200 units × 2.69 mA = 0.538 A; 0.538 / 0.002 = 269 ticks past the contact.
        let mut s = loaded(5, 200);
        assert_eq!(s.get(&ct::PRESENT_CURRENT), 0, "not yet in contact");
        s.write(116, &bytes(&ct::GOAL_POSITION, 3500)).unwrap();
        s.advance(2.0);
        assert!((s.position() - 2569.0).abs() < 1e-9, "{}", s.position());
        assert_eq!(s.get(&ct::PRESENT_CURRENT), 200);
        assert!((s.load_current() - 0.538).abs() < 1e-9);
        // A lower goal current: the spring pushes the shaft back to the new stall position.
        s.write(102, &bytes(&ct::GOAL_CURRENT, 100)).unwrap();
        s.advance(2.0);
        assert!((s.position() - 2434.5).abs() < 1e-9, "{}", s.position());
        assert_eq!(s.get(&ct::PRESENT_CURRENT), 100);
        // A goal short of the contact is reached whatever the goal current.
        s.write(116, &bytes(&ct::GOAL_POSITION, 2200)).unwrap();
        s.advance(2.0);
        assert_eq!(
            (s.get(&ct::PRESENT_POSITION), s.get(&ct::PRESENT_CURRENT)),
            (2200, 0)
        );
        // The sign follows the e-manual's: a load met towards decreasing ticks reads negative.
        s.set_load(Some(
            Load::new(2250.0, 0.002, LoadDirection::Decreasing).unwrap(),
        ));
        s.write(116, &bytes(&ct::GOAL_POSITION, 1000)).unwrap();
        s.advance(2.0);
        assert!((s.position() - 2115.5).abs() < 1e-9, "{}", s.position());
        assert_eq!(s.get(&ct::PRESENT_CURRENT), -100);
        // Torque off: no current.
        s.write(64, &[0]).unwrap();
        assert_eq!(s.get(&ct::PRESENT_CURRENT), 0);
    }

    #[test]
    fn position_mode_goes_to_the_goal_through_the_load() {
        let mut s = loaded(3, 200);
        s.write(116, &bytes(&ct::GOAL_POSITION, 2400)).unwrap();
        s.advance(2.0);
        assert_eq!(s.get(&ct::PRESENT_POSITION), 2400);
        // 100 ticks × 0.002 A = 0.2 A = 74.3 units.
        assert_eq!(s.get(&ct::PRESENT_CURRENT), 74);
        // 1700 ticks × 0.002 A = 3.4 A, beyond the 1193 × 2.69 mA = 3.21 A Present Current holds.
        s.write(116, &bytes(&ct::GOAL_POSITION, 4000)).unwrap();
        s.advance(2.0);
        assert_eq!(s.get(&ct::PRESENT_POSITION), 4000);
        assert_eq!(
            s.get(&ct::PRESENT_CURRENT),
            1193,
            "saturated at the item's range"
        );
        s.set_load(None);
        assert_eq!(s.get(&ct::PRESENT_CURRENT), 0);
    }

    #[test]
    fn a_compliant_servo_lags_its_goal_by_the_load_over_the_controller_stiffness() {
        // Position mode, goal 100 ticks past a 0.002 A/tick spring, P gain 800.
        let mut s = loaded(3, 200);
        s.set_compliance(Some(Compliance::xm430_w350()));
        let kc = 800.0 / 128.0 * 2.3 / 885.0;
        s.write(116, &bytes(&ct::GOAL_POSITION, 2400)).unwrap();
        s.advance(2.0);
        let lag = 2400.0 - s.position();
        // The controller's current k_c · lag holds the spring's k_L · (100 − lag).
        assert!((lag - 0.002 * 100.0 / (kc + 0.002)).abs() < 1e-9, "{lag}");
        assert!((kc * lag - s.load_current()).abs() < 1e-12);
        assert!(lag > 10.0, "a visible lag: {lag} ticks");
        assert_eq!(s.get(&ct::PRESENT_POSITION), s.position().round() as i64);
        assert!((s.set_point() - 2400.0).abs() < 1e-9);
        // A stiffer controller (P gain 1600) lags less.
        s.write(84, &bytes(&ct::POSITION_P_GAIN, 1600)).unwrap();
        s.advance(0.1);
        assert!(2400.0 - s.position() < lag);
        // No load: no lag.
        s.set_load(None);
        assert!((s.position() - 2400.0).abs() < 1e-9);
        // Current-based position mode: the shaft still stalls where the load needs the goal
        // current (200 units = 0.538 A: 269 ticks past the contact).
        let mut s = loaded(5, 200);
        s.set_compliance(Some(Compliance::xm430_w350()));
        s.write(116, &bytes(&ct::GOAL_POSITION, 3500)).unwrap();
        s.advance(2.0);
        assert!((s.position() - 2569.0).abs() < 1e-6, "{}", s.position());
        assert_eq!(s.get(&ct::PRESENT_CURRENT), 200);
        assert!(matches!(
            Compliance::new(0.0),
            Err(Error::InvalidConfig {
                name: "stall current",
                ..
            })
        ));
    }

    #[test]
    fn goal_current_is_capped_by_the_current_limit() {
        let mut s = VirtualServo::new(1, 2048);
        s.write(38, &bytes(&ct::CURRENT_LIMIT, 500)).unwrap();
        assert_eq!(s.write(102, &bytes(&ct::GOAL_CURRENT, 500)), Ok(()));
        assert_eq!(s.write(102, &bytes(&ct::GOAL_CURRENT, -500)), Ok(()));
        assert_eq!(
            s.write(102, &bytes(&ct::GOAL_CURRENT, 501)),
            Err(ErrorNumber::DataLimit)
        );
        assert_eq!(
            s.write(102, &bytes(&ct::GOAL_CURRENT, -501)),
            Err(ErrorNumber::DataLimit)
        );
        assert_eq!(s.get(&ct::GOAL_CURRENT), -500);
        // Mode 5 does not use the position limits.
        s.write(11, &[5]).unwrap();
        s.write(48, &bytes(&ct::MAX_POSITION_LIMIT, 3000)).unwrap();
        assert_eq!(s.write(116, &bytes(&ct::GOAL_POSITION, 3500)), Ok(()));
        s.write(11, &[3]).unwrap();
        assert_eq!(
            s.write(116, &bytes(&ct::GOAL_POSITION, 3500)),
            Err(ErrorNumber::DataLimit)
        );
        assert!(matches!(
            Load::new(0.0, 0.0, LoadDirection::Increasing),
            Err(Error::InvalidConfig {
                name: "load stiffness",
                ..
            })
        ));
        assert!(matches!(
            Load::new(f64::NAN, 1.0, LoadDirection::Increasing),
            Err(Error::InvalidConfig {
                name: "load contact",
                ..
            })
        ));
    }

    #[test]
    fn reg_write_action_backup_reset() {
        let mut s = VirtualServo::new(3, 100);
        s.reg_write(65, &[1]).unwrap();
        assert_eq!(s.get(&ct::REGISTERED_INSTRUCTION), 1);
        assert_eq!(s.get(&ct::LED), 0);
        s.action().unwrap();
        assert_eq!(s.get(&ct::LED), 1);
        assert_eq!(s.action(), Err(ErrorNumber::Instruction));
        assert_eq!(s.backup(BackupOp::Restore), Err(ErrorNumber::ResultFail));
        s.write(9, &[7]).unwrap();
        s.backup(BackupOp::Store).unwrap();
        s.write(9, &[9]).unwrap();
        s.backup(BackupOp::Restore).unwrap();
        assert_eq!(s.get(&ct::RETURN_DELAY_TIME), 7);
        s.factory_reset(ResetScope::ExceptId);
        assert_eq!((s.id(), s.get(&ct::RETURN_DELAY_TIME)), (3, 250));
        s.factory_reset(ResetScope::All);
        assert_eq!(s.id(), 1);
    }
}
