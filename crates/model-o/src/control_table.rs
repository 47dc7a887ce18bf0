//! The control table of the XM430-W350-R (protocol 2.0 firmware), typed.
//!
//! Each [`Item`] has an address, a size (1, 2 or 4 bytes, little-endian), an access (read-only or
//! read-write), an area (EEPROM, kept across power cycles and writable only with torque off, or
//! RAM), a range of raw values and, where it has one, a physical unit per raw step. Values are
//! sent as the raw integers; the conversions to SI live in [`units`].

use crate::{Error, Result};

/// Where an item lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Area {
    /// Non-volatile; written only while Torque Enable is 0.
    Eeprom,
    /// Volatile; reset to the initial values on reboot.
    Ram,
}

/// Whether an item can be written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Access {
    /// Read only.
    R,
    /// Read and write.
    RW,
}

/// One item of the control table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Item {
    /// Name as in the e-manual.
    pub name: &'static str,
    /// First address.
    pub address: u16,
    /// Size in bytes: 1, 2 or 4.
    pub size: u8,
    /// Access.
    pub access: Access,
    /// Area.
    pub area: Area,
    /// Whether the raw value is signed (two's complement).
    pub signed: bool,
    /// Smallest raw value accepted.
    pub min: i64,
    /// Largest raw value accepted.
    pub max: i64,
    /// Value after a factory reset (and, for RAM, after a reboot).
    pub initial: i64,
    /// The physical unit of one raw step, as text (`""` for none).
    pub unit: &'static str,
}

impl Item {
    /// The address range the item occupies.
    #[must_use]
    pub fn range(&self) -> std::ops::Range<u16> {
        self.address..self.address + u16::from(self.size)
    }

    /// Checks that `value` may be written: the item is writable and the value within its range.
    ///
    /// # Errors
    /// [`Error::ReadOnly`] or [`Error::OutOfRange`].
    pub fn check(&self, value: i64) -> Result<()> {
        if self.access == Access::R {
            return Err(Error::ReadOnly { item: self.name });
        }
        if value < self.min || value > self.max {
            return Err(Error::OutOfRange {
                item: self.name,
                value,
                min: self.min,
                max: self.max,
            });
        }
        Ok(())
    }

    /// The little-endian bytes of `value` (checked with [`check`](Self::check)).
    ///
    /// # Errors
    /// As [`check`](Self::check).
    pub fn encode(&self, value: i64) -> Result<Vec<u8>> {
        self.check(value)?;
        Ok(value.to_le_bytes()[..usize::from(self.size)].to_vec())
    }

    /// The value of the item's little-endian bytes (sign-extended when the item is signed).
    ///
    /// # Errors
    /// [`Error::SizeMismatch`] when `bytes` is not the item's size.
    pub fn decode(&self, bytes: &[u8]) -> Result<i64> {
        if bytes.len() != usize::from(self.size) {
            return Err(Error::SizeMismatch {
                what: self.name,
                expected: usize::from(self.size),
                found: bytes.len(),
            });
        }
        let mut raw = [0u8; 8];
        raw[..bytes.len()].copy_from_slice(bytes);
        let unsigned = u64::from_le_bytes(raw);
        let bits = 8 * u32::from(self.size);
        Ok(if self.signed {
            let shift = 64 - bits;
            ((unsigned << shift) as i64) >> shift
        } else {
            unsigned as i64
        })
    }
}

macro_rules! items {
    ($($const:ident = $name:literal, $addr:literal, $size:literal, $access:ident, $area:ident, $signed:literal, $min:expr, $max:expr, $init:expr, $unit:literal;)*) => {
        $(
            #[doc = concat!($name, " (address ", stringify!($addr), ", ", stringify!($size), " byte(s)).")]
            pub const $const: Item = Item {
                name: $name, address: $addr, size: $size, access: Access::$access, area: Area::$area,
                signed: $signed, min: $min, max: $max, initial: $init, unit: $unit,
            };
        )*
        /// Every item, by address.
        pub const ITEMS: &[Item] = &[$($const),*];
    };
}

items! {
    MODEL_NUMBER = "Model Number", 0, 2, R, Eeprom, false, 0, 65535, 1020, "";
    MODEL_INFORMATION = "Model Information", 2, 4, R, Eeprom, false, 0, 4_294_967_295, 0, "";
    FIRMWARE_VERSION = "Firmware Version", 6, 1, R, Eeprom, false, 0, 255, 45, "";
    ID = "ID", 7, 1, RW, Eeprom, false, 0, 252, 1, "";
    BAUD_RATE = "Baud Rate", 8, 1, RW, Eeprom, false, 0, 7, 1, "";
    RETURN_DELAY_TIME = "Return Delay Time", 9, 1, RW, Eeprom, false, 0, 254, 250, "2 µs";
    DRIVE_MODE = "Drive Mode", 10, 1, RW, Eeprom, false, 0, 13, 0, "";
    OPERATING_MODE = "Operating Mode", 11, 1, RW, Eeprom, false, 0, 16, 3, "";
    SECONDARY_ID = "Secondary(Shadow) ID", 12, 1, RW, Eeprom, false, 0, 255, 255, "";
    PROTOCOL_TYPE = "Protocol Type", 13, 1, RW, Eeprom, false, 1, 2, 2, "";
    HOMING_OFFSET = "Homing Offset", 20, 4, RW, Eeprom, true, -1_044_479, 1_044_479, 0, "0.088°";
    MOVING_THRESHOLD = "Moving Threshold", 24, 4, RW, Eeprom, false, 0, 1023, 10, "0.229 rpm";
    TEMPERATURE_LIMIT = "Temperature Limit", 31, 1, RW, Eeprom, false, 0, 100, 80, "1 °C";
    MAX_VOLTAGE_LIMIT = "Max Voltage Limit", 32, 2, RW, Eeprom, false, 95, 160, 160, "0.1 V";
    MIN_VOLTAGE_LIMIT = "Min Voltage Limit", 34, 2, RW, Eeprom, false, 95, 160, 95, "0.1 V";
    PWM_LIMIT = "PWM Limit", 36, 2, RW, Eeprom, false, 0, 885, 885, "0.113 %";
    CURRENT_LIMIT = "Current Limit", 38, 2, RW, Eeprom, false, 0, 1193, 1193, "2.69 mA";
    VELOCITY_LIMIT = "Velocity Limit", 44, 4, RW, Eeprom, false, 0, 1023, 200, "0.229 rpm";
    MAX_POSITION_LIMIT = "Max Position Limit", 48, 4, RW, Eeprom, false, 0, 4095, 4095, "0.088°";
    MIN_POSITION_LIMIT = "Min Position Limit", 52, 4, RW, Eeprom, false, 0, 4095, 0, "0.088°";
    SHUTDOWN = "Shutdown", 63, 1, RW, Eeprom, false, 0, 255, 52, "";
    TORQUE_ENABLE = "Torque Enable", 64, 1, RW, Ram, false, 0, 1, 0, "";
    LED = "LED", 65, 1, RW, Ram, false, 0, 1, 0, "";
    STATUS_RETURN_LEVEL = "Status Return Level", 68, 1, RW, Ram, false, 0, 2, 2, "";
    REGISTERED_INSTRUCTION = "Registered Instruction", 69, 1, R, Ram, false, 0, 1, 0, "";
    HARDWARE_ERROR_STATUS = "Hardware Error Status", 70, 1, R, Ram, false, 0, 255, 0, "";
    VELOCITY_I_GAIN = "Velocity I Gain", 76, 2, RW, Ram, false, 0, 16383, 1920, "";
    VELOCITY_P_GAIN = "Velocity P Gain", 78, 2, RW, Ram, false, 0, 16383, 100, "";
    POSITION_D_GAIN = "Position D Gain", 80, 2, RW, Ram, false, 0, 16383, 0, "";
    POSITION_I_GAIN = "Position I Gain", 82, 2, RW, Ram, false, 0, 16383, 0, "";
    POSITION_P_GAIN = "Position P Gain", 84, 2, RW, Ram, false, 0, 16383, 800, "";
    FEEDFORWARD_2ND_GAIN = "Feedforward 2nd Gain", 88, 2, RW, Ram, false, 0, 16383, 0, "";
    FEEDFORWARD_1ST_GAIN = "Feedforward 1st Gain", 90, 2, RW, Ram, false, 0, 16383, 0, "";
    BUS_WATCHDOG = "Bus Watchdog", 98, 1, RW, Ram, true, -1, 127, 0, "20 ms";
    GOAL_PWM = "Goal PWM", 100, 2, RW, Ram, true, -885, 885, 0, "0.113 %";
    GOAL_CURRENT = "Goal Current", 102, 2, RW, Ram, true, -1193, 1193, 0, "2.69 mA";
    GOAL_VELOCITY = "Goal Velocity", 104, 4, RW, Ram, true, -1023, 1023, 0, "0.229 rpm";
    PROFILE_ACCELERATION = "Profile Acceleration", 108, 4, RW, Ram, false, 0, 32767, 0, "214.577 rev/min²";
    PROFILE_VELOCITY = "Profile Velocity", 112, 4, RW, Ram, false, 0, 32767, 0, "0.229 rpm";
    GOAL_POSITION = "Goal Position", 116, 4, RW, Ram, true, -1_048_575, 1_048_575, 0, "0.088°";
    REALTIME_TICK = "Realtime Tick", 120, 2, R, Ram, false, 0, 32767, 0, "1 ms";
    MOVING = "Moving", 122, 1, R, Ram, false, 0, 1, 0, "";
    MOVING_STATUS = "Moving Status", 123, 1, R, Ram, false, 0, 255, 0, "";
    PRESENT_PWM = "Present PWM", 124, 2, R, Ram, true, -885, 885, 0, "0.113 %";
    PRESENT_CURRENT = "Present Current", 126, 2, R, Ram, true, -1193, 1193, 0, "2.69 mA";
    PRESENT_VELOCITY = "Present Velocity", 128, 4, R, Ram, true, -1023, 1023, 0, "0.229 rpm";
    PRESENT_POSITION = "Present Position", 132, 4, R, Ram, true, -2_147_483_648, 2_147_483_647, 0, "0.088°";
    VELOCITY_TRAJECTORY = "Velocity Trajectory", 136, 4, R, Ram, true, -2_147_483_648, 2_147_483_647, 0, "0.229 rpm";
    POSITION_TRAJECTORY = "Position Trajectory", 140, 4, R, Ram, true, -2_147_483_648, 2_147_483_647, 0, "0.088°";
    PRESENT_INPUT_VOLTAGE = "Present Input Voltage", 144, 2, R, Ram, false, 0, 65535, 120, "0.1 V";
    PRESENT_TEMPERATURE = "Present Temperature", 146, 1, R, Ram, false, 0, 255, 30, "1 °C";
}

/// The XM430-W350's model number.
pub const XM430_W350_MODEL: u16 = 1020;

/// The bytes of the control table modelled here (addresses 0..=146; the indirect area is not).
pub const TABLE_SIZE: usize = 147;

/// The item at `address` exactly.
#[must_use]
pub fn item_at(address: u16) -> Option<&'static Item> {
    ITEMS.iter().find(|i| i.address == address)
}

/// The item named `name` (case-insensitive; spaces, `_` and `-` are equivalent).
#[must_use]
pub fn item_named(name: &str) -> Option<&'static Item> {
    let norm = |s: &str| {
        s.chars()
            .filter(|c| c.is_ascii_alphanumeric())
            .map(|c| c.to_ascii_lowercase())
            .collect::<String>()
    };
    let want = norm(name);
    ITEMS.iter().find(|i| norm(i.name) == want)
}

/// Operating Mode values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum OperatingMode {
    /// 0: current control.
    Current,
    /// 1: velocity control.
    Velocity,
    /// 3: position control (0–4095, one turn). The Model O uses this.
    Position,
    /// 4: extended (multi-turn) position control.
    ExtendedPosition,
    /// 5: current-based position control.
    CurrentBasedPosition,
    /// 16: PWM (voltage) control.
    Pwm,
}

impl OperatingMode {
    /// The raw value.
    #[must_use]
    pub fn raw(self) -> u8 {
        match self {
            Self::Current => 0,
            Self::Velocity => 1,
            Self::Position => 3,
            Self::ExtendedPosition => 4,
            Self::CurrentBasedPosition => 5,
            Self::Pwm => 16,
        }
    }

    /// The mode of a raw value.
    #[must_use]
    pub fn from_raw(raw: u8) -> Option<Self> {
        Some(match raw {
            0 => Self::Current,
            1 => Self::Velocity,
            3 => Self::Position,
            4 => Self::ExtendedPosition,
            5 => Self::CurrentBasedPosition,
            16 => Self::Pwm,
            _ => return None,
        })
    }
}

/// The baud rate of a Baud Rate (address 8) value, bit/s.
#[must_use]
pub fn baud_of(raw: u8) -> Option<u32> {
    Some(match raw {
        0 => 9_600,
        1 => 57_600,
        2 => 115_200,
        3 => 1_000_000,
        4 => 2_000_000,
        5 => 3_000_000,
        6 => 4_000_000,
        7 => 4_500_000,
        _ => return None,
    })
}

/// The Baud Rate (address 8) value of a baud rate, bit/s.
#[must_use]
pub fn raw_of_baud(baud: u32) -> Option<u8> {
    (0..=7).find(|&r| baud_of(r) == Some(baud))
}

/// Hardware Error Status (address 70) and Shutdown (63) bits.
pub mod hardware_error {
    /// Bit 0: input voltage out of the voltage limits.
    pub const INPUT_VOLTAGE: u8 = 1 << 0;
    /// Bit 2: internal temperature above the temperature limit.
    pub const OVERHEATING: u8 = 1 << 2;
    /// Bit 3: encoder malfunction.
    pub const MOTOR_ENCODER: u8 = 1 << 3;
    /// Bit 4: electrical shock on the circuit or insufficient power.
    pub const ELECTRICAL_SHOCK: u8 = 1 << 4;
    /// Bit 5: persistent load beyond the maximum output.
    pub const OVERLOAD: u8 = 1 << 5;
}

/// The names of the bits set in a Hardware Error Status value, comma-separated.
#[must_use]
pub fn describe_hardware_error(bits: u8) -> String {
    let names = [
        (hardware_error::INPUT_VOLTAGE, "input voltage"),
        (hardware_error::OVERHEATING, "overheating"),
        (hardware_error::MOTOR_ENCODER, "motor encoder"),
        (hardware_error::ELECTRICAL_SHOCK, "electrical shock"),
        (hardware_error::OVERLOAD, "overload"),
    ];
    let set: Vec<&str> = names
        .iter()
        .filter(|(bit, _)| bits & bit != 0)
        .map(|(_, n)| *n)
        .collect();
    if set.is_empty() {
        "none".to_owned()
    } else {
        set.join(", ")
    }
}

/// Conversions between raw values and SI units.
pub mod units {
    /// Position ticks per revolution (12-bit absolute encoder).
    pub const TICKS_PER_REV: f64 = 4096.0;
    /// Radians per position tick (0.088°).
    pub const RAD_PER_TICK: f64 = std::f64::consts::TAU / TICKS_PER_REV;
    /// Velocity unit, rev/min per raw step.
    pub const RPM_PER_UNIT: f64 = 0.229;
    /// Current unit, A per raw step.
    pub const AMPERE_PER_UNIT: f64 = 2.69e-3;
    /// Return Delay Time unit, s per raw step.
    pub const RETURN_DELAY_UNIT_S: f64 = 2e-6;
    /// The PWM output that drives the motor at 100 %, raw (the default PWM Limit).
    pub const FULL_PWM: f64 = 885.0;
    /// The XM430-W350's stall current at 12 V, A (datasheet: 4.1 N·m at 2.3 A).
    pub const XM430_W350_STALL_CURRENT: f64 = 2.3;

    /// Position ticks → rad.
    #[must_use]
    pub fn ticks_to_rad(ticks: i64) -> f64 {
        ticks as f64 * RAD_PER_TICK
    }

    /// rad → the nearest position tick.
    #[must_use]
    pub fn rad_to_ticks(rad: f64) -> i64 {
        (rad / RAD_PER_TICK).round() as i64
    }

    /// Velocity raw value → rad/s.
    #[must_use]
    pub fn velocity_to_rad_s(raw: i64) -> f64 {
        raw as f64 * RPM_PER_UNIT * std::f64::consts::TAU / 60.0
    }

    /// Current raw value → A.
    #[must_use]
    pub fn current_to_ampere(raw: i64) -> f64 {
        raw as f64 * AMPERE_PER_UNIT
    }

    /// The stiffness of the position controller with Position P Gain `p_gain` and Position I
    /// Gain 0 (the default), A per tick: the P-term outputs `p_gain / 128` PWM units per tick of
    /// position error, and full PWM drives `stall_current` through the stalled motor, so a
    /// load needing I amperes holds the shaft I / stiffness ticks short of its set point
    /// (0.0162 A per tick at the default gain 800 and the XM430-W350's 2.3 A).
    #[must_use]
    pub fn position_stiffness(p_gain: i64, stall_current: f64) -> f64 {
        p_gain.max(0) as f64 / 128.0 * stall_current / FULL_PWM
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn items_do_not_overlap_and_fit() {
        for pair in ITEMS.windows(2) {
            assert!(
                pair[0].range().end <= pair[1].address,
                "{} overlaps {}",
                pair[0].name,
                pair[1].name
            );
        }
        let last = ITEMS.last().unwrap();
        assert_eq!(usize::from(last.range().end), TABLE_SIZE);
        for item in ITEMS {
            assert!(matches!(item.size, 1 | 2 | 4));
            assert!(
                item.min <= item.initial && item.initial <= item.max,
                "{}",
                item.name
            );
            assert_eq!(
                item.area == Area::Eeprom,
                item.address < 64,
                "{}",
                item.name
            );
        }
    }

    #[test]
    fn encode_decode_and_checks() {
        assert_eq!(
            GOAL_POSITION.encode(2048).unwrap(),
            [0x00, 0x08, 0x00, 0x00]
        );
        assert_eq!(GOAL_POSITION.decode(&[0xFF, 0xFF, 0xFF, 0xFF]).unwrap(), -1);
        assert_eq!(MODEL_NUMBER.decode(&[0xFC, 0x03]).unwrap(), 1020);
        assert_eq!(
            MODEL_NUMBER.check(1),
            Err(Error::ReadOnly {
                item: "Model Number"
            })
        );
        assert_eq!(
            RETURN_DELAY_TIME.encode(255),
            Err(Error::OutOfRange {
                item: "Return Delay Time",
                value: 255,
                min: 0,
                max: 254
            })
        );
        assert_eq!(
            ID.decode(&[1, 2]),
            Err(Error::SizeMismatch {
                what: "ID",
                expected: 1,
                found: 2
            })
        );
        assert_eq!(item_named("goal_position"), Some(&GOAL_POSITION));
        assert_eq!(item_at(132), Some(&PRESENT_POSITION));
        assert_eq!(raw_of_baud(4_000_000), Some(6));
        assert_eq!(baud_of(8), None);
        assert_eq!(describe_hardware_error(0x24), "overheating, overload");
        assert_eq!(
            OperatingMode::from_raw(OperatingMode::Position.raw()),
            Some(OperatingMode::Position)
        );
    }

    #[test]
    fn units() {
        assert!((units::ticks_to_rad(4096) - std::f64::consts::TAU).abs() < 1e-12);
        assert_eq!(units::rad_to_ticks(std::f64::consts::PI), 2048);
        assert!((units::RAD_PER_TICK.to_degrees() - 0.088).abs() < 1e-3);
    }
}
