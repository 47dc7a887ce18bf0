//! The crate's one error type.

use std::path::PathBuf;

use checked_file::SharedIoError;

use crate::status::StatusError;

/// Everything that can go wrong talking to Dynamixel servos, from a bad byte to a refused goal.
///
/// Every variant carries the values involved, so a caller can report them or recover. I/O
/// failures keep the `std::io::Error` whole as their [`source`](std::error::Error::source)
/// (`kind()`, `raw_os_error()`), shared in a [`SharedIoError`] so that the type stays
/// `Clone + PartialEq` (two are equal when kind and message are) and tests can assert errors
/// exactly.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An ID that cannot be used here (0–252 address one servo, 254 is broadcast).
    #[error("invalid servo id {id}: {reason}")]
    InvalidId {
        /// The ID given.
        id: u8,
        /// Why it is refused.
        reason: &'static str,
    },
    /// A packet whose LEN field would exceed the limit.
    #[error("packet too long: LEN {length} > maximum {max}")]
    TooLong {
        /// The LEN field (instruction, parameters and CRC, after stuffing).
        length: usize,
        /// The limit.
        max: usize,
    },
    /// A received LEN field smaller than the minimum for the packet kind.
    #[error("packet LEN {length} is shorter than the minimum {min}")]
    TooShort {
        /// The LEN field received.
        length: usize,
        /// The minimum.
        min: usize,
    },
    /// The CRC of a received packet does not match its bytes.
    #[error("CRC mismatch: computed {computed:#06x}, received {received:#06x}")]
    Crc {
        /// CRC computed over the received bytes.
        computed: u16,
        /// CRC carried by the packet.
        received: u16,
    },
    /// A received packet breaks the byte-stuffing rule (FF FF FD not followed by FD).
    #[error("byte stuffing violated at parameter offset {offset}")]
    Stuffing {
        /// Offset, in the stuffed instruction + parameter bytes, of the byte that should be FD.
        offset: usize,
    },
    /// A packet's parameters do not fit the instruction.
    #[error("malformed {instruction} packet: {reason}")]
    Malformed {
        /// The instruction's name.
        instruction: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// An instruction byte no instruction has.
    #[error("unknown instruction byte {byte:#04x}")]
    UnknownInstruction {
        /// The byte.
        byte: u8,
    },
    /// A reply came from another servo than the one asked.
    #[error("reply from id {found}, expected id {expected}")]
    UnexpectedId {
        /// The ID asked.
        expected: u8,
        /// The ID that answered.
        found: u8,
    },
    /// A reply carried another amount of data than asked.
    #[error("id {id} replied with {found} data bytes, expected {expected}")]
    ReplyLength {
        /// The servo.
        id: u8,
        /// Bytes asked.
        expected: usize,
        /// Bytes received.
        found: usize,
    },
    /// No (complete) reply before the deadline.
    #[error("id {id}: no reply within {timeout_us} µs ({received} bytes received)")]
    Timeout {
        /// The servo waited for (254 for a broadcast transaction).
        id: u8,
        /// The time waited, µs.
        timeout_us: u64,
        /// Bytes received (and not decoded into the reply) meanwhile.
        received: usize,
    },
    /// The servo answered with an error in its status byte.
    #[error("id {id} reported {error}")]
    Status {
        /// The servo.
        id: u8,
        /// Its error byte, typed.
        error: StatusError,
    },
    /// A file (a calibration) could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: SharedIoError,
    },
    /// The transport's device (a serial port, a pseudo-terminal) failed: it could not be opened
    /// or configured, or a read or write failed.
    #[error("{device}: {source}")]
    Device {
        /// The device: its path (`/dev/ttyUSB0`), or what it is when it has none.
        device: String,
        /// The I/O error (a `serialport` error as the `io::Error` it converts to).
        source: SharedIoError,
    },
    /// The serial port went away while in use: a USB adapter unplugged, a pseudo-terminal whose
    /// emulator stopped (the poll reported a hang-up, or a read or write failed with EIO, ENXIO,
    /// ENODEV or a broken pipe).
    #[error(
        "serial port {device} is gone (unplugged, or the emulator serving it stopped): {source}"
    )]
    PortGone {
        /// The port's path.
        device: String,
        /// The I/O error that said so.
        source: SharedIoError,
    },
    /// A value outside the range of a control-table item; nothing was sent.
    #[error("{item} = {value} is outside {min}..={max}")]
    OutOfRange {
        /// The item's name.
        item: &'static str,
        /// The value refused.
        value: i64,
        /// The smallest value allowed.
        min: i64,
        /// The largest value allowed.
        max: i64,
    },
    /// A write to a read-only item; nothing was sent.
    #[error("{item} is read-only")]
    ReadOnly {
        /// The item's name.
        item: &'static str,
    },
    /// An EEPROM write while torque is (or may be) on; nothing was sent.
    #[error("id {id}: {item} is in EEPROM and torque is on (or unknown): turn torque off first")]
    TorqueOn {
        /// The servo.
        id: u8,
        /// The item's name.
        item: &'static str,
    },
    /// A servo of another model than the one expected.
    #[error("id {id} is model {found}, expected {expected}")]
    WrongModel {
        /// The servo.
        id: u8,
        /// Model number expected.
        expected: u16,
        /// Model number reported.
        found: u16,
    },
    /// A configuration value (builder argument, CLI argument, fault spec) is invalid.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidConfig {
        /// What was configured.
        name: &'static str,
        /// The value, as text.
        value: String,
        /// Why it is refused.
        reason: &'static str,
    },
    /// A command for a hand actuator outside its limits; nothing was sent.
    #[error("actuator {actuator}: {what} {value} outside {min}..={max}")]
    ActuatorLimit {
        /// Index of the actuator.
        actuator: usize,
        /// `"position"` (rad) or `"step"` (rad).
        what: &'static str,
        /// The refused value, rad (NaN when the command was not finite).
        value: f64,
        /// Lower limit, rad.
        min: f64,
        /// Upper limit, rad.
        max: f64,
    },
    /// A slice of the wrong length.
    #[error("{what}: expected {expected} values, found {found}")]
    SizeMismatch {
        /// What the slice is.
        what: &'static str,
        /// Length expected.
        expected: usize,
        /// Length given.
        found: usize,
    },
    /// A servo raised its hardware alert (overload, overheating, …) and recovery failed or was
    /// not allowed.
    #[error("id {id}: hardware error status {hardware_error:#04x} ({})", crate::control_table::describe_hardware_error(*hardware_error))]
    HardwareAlert {
        /// The servo.
        id: u8,
        /// Its Hardware Error Status (address 70) bits.
        hardware_error: u8,
    },
    /// The bus cannot tell this request's reply from a late reply to an earlier request (a
    /// status packet does not say which request it answers) and could not resynchronise the
    /// line: nothing was taken as data.
    #[error("id {id}: reply cannot be attributed to this request: {reason}")]
    Unattributed {
        /// The servo.
        id: u8,
        /// Why.
        reason: &'static str,
    },
    /// A servo already answers at the ID another servo was to be moved to; nothing was written.
    #[error(
        "id {id} is already taken by a servo (model {model}) on this bus: two servos with one ID cannot be told apart"
    )]
    IdInUse {
        /// The ID asked for.
        id: u8,
        /// The model number of the servo answering there.
        model: u16,
    },
    /// Servos that did not answer a ping at start-up, while others did.
    #[error("servos {missing:?} did not answer (servos {found:?} did)")]
    MissingServos {
        /// The IDs that did not answer.
        missing: Vec<u8>,
        /// The IDs that did.
        found: Vec<u8>,
    },
    /// No servo answered at all: no powered servo bus on this port (wrong port, baud rate or
    /// power), or every ID is wrong.
    #[error(
        "no servo answered on this port (tried ids {tried:?}): check power, baud rate and port"
    )]
    NoServos {
        /// The IDs pinged.
        tried: Vec<u8>,
    },
    /// A servo at or above its Temperature Limit less the margin asked.
    #[error("id {id}: temperature {temperature} °C is within {margin} °C of its limit {limit} °C")]
    Overheated {
        /// The servo.
        id: u8,
        /// Present Temperature, °C.
        temperature: f64,
        /// Temperature Limit, °C.
        limit: f64,
        /// The margin required below the limit, °C.
        margin: f64,
    },
    /// A servo's input voltage outside its Min/Max Voltage Limit.
    #[error("id {id}: input voltage {voltage} V outside its limits {min}..={max} V")]
    Voltage {
        /// The servo.
        id: u8,
        /// Present Input Voltage, V.
        voltage: f64,
        /// Min Voltage Limit, V.
        min: f64,
        /// Max Voltage Limit, V.
        max: f64,
    },
    /// The tick range the calibration and actuator limits need is not inside the range the
    /// servo's Min/Max Position Limit allow; nothing was written.
    #[error(
        "id {id}: needs positions {needed_min}..={needed_max} ticks but its position limits allow {allowed_min}..={allowed_max}"
    )]
    PositionLimits {
        /// The servo.
        id: u8,
        /// Lowest tick the calibration and actuator limits need.
        needed_min: i64,
        /// Highest tick they need.
        needed_max: i64,
        /// The servo's Min Position Limit, ticks.
        allowed_min: i64,
        /// Its Max Position Limit, ticks.
        allowed_max: i64,
    },
    /// A Goal Current above a servo's Current Limit; nothing was sent.
    #[error("id {id}: goal current {goal} A is above its Current Limit {limit} A")]
    GoalCurrent {
        /// The servo.
        id: u8,
        /// The goal current asked, A.
        goal: f64,
        /// The servo's Current Limit, A.
        limit: f64,
    },
    /// The hand was shut down or released: it sends nothing more.
    #[error("the hand is shut down (torque off): connect again to use it")]
    ShutDown,
    /// A value sent by an unacknowledged Sync Write was not taken by a servo, read back after
    /// every retry.
    #[error(
        "servo {id}: {what} {sent} was sent but the servo holds {held} (read back after the retries)"
    )]
    GoalNotTaken {
        /// The servo.
        id: u8,
        /// The control-table item.
        what: &'static str,
        /// The raw value sent.
        sent: i64,
        /// The raw value the servo holds.
        held: i64,
    },
}

impl Error {
    /// A failure of the transport's `device` ([`Error::Device`]): an `io::Error`, or a
    /// `serialport::Error` (converted to the `io::Error` of its kind and description).
    #[must_use]
    pub fn device(device: impl Into<String>, source: impl Into<std::io::Error>) -> Self {
        Error::Device {
            device: device.into(),
            source: SharedIoError::from(source.into()),
        }
    }

    /// Whether the transport's device failed ([`Error::Device`], [`Error::PortGone`]): nothing a
    /// retry on the same bus cures, as opposed to a lost or corrupt reply.
    #[must_use]
    pub fn is_device_failure(&self) -> bool {
        matches!(self, Error::Device { .. } | Error::PortGone { .. })
    }

    /// Whether the error is a communication failure (timeout, corrupt or unexpected reply)
    /// that a retry may cure, as opposed to a refusal or a device-reported error.
    #[must_use]
    pub fn is_communication(&self) -> bool {
        matches!(
            self,
            Error::Crc { .. }
                | Error::Stuffing { .. }
                | Error::Timeout { .. }
                | Error::UnexpectedId { .. }
                | Error::ReplyLength { .. }
                | Error::TooLong { .. }
                | Error::TooShort { .. }
                | Error::Malformed { .. }
                | Error::Unattributed { .. }
        )
    }
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;
