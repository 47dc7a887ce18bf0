//! The error byte of a status packet: bit 7 is the hardware alert, bits 0–6 an error number.

use std::fmt;

/// What went wrong with the instruction, from bits 0–6 of the status error byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorNumber {
    /// 0x01: the device failed to process the instruction.
    ResultFail,
    /// 0x02: undefined instruction, or Action without Reg Write.
    Instruction,
    /// 0x03: the instruction packet's CRC did not match.
    Crc,
    /// 0x04: the data to write is outside the item's range.
    DataRange,
    /// 0x05: the data is shorter than the item.
    DataLength,
    /// 0x06: the data is outside the item's limit (e.g. the position limits).
    DataLimit,
    /// 0x07: the item is read-only, write-only, or in EEPROM while torque is on.
    Access,
    /// Any other number (not defined by Protocol 2.0).
    Other(u8),
}

impl ErrorNumber {
    /// The error number from bits 0–6 (0 means no error).
    #[must_use]
    pub fn from_bits(bits: u8) -> Option<Self> {
        Some(match bits & 0x7F {
            0 => return None,
            1 => Self::ResultFail,
            2 => Self::Instruction,
            3 => Self::Crc,
            4 => Self::DataRange,
            5 => Self::DataLength,
            6 => Self::DataLimit,
            7 => Self::Access,
            n => Self::Other(n),
        })
    }

    /// The number as sent.
    #[must_use]
    pub fn bits(self) -> u8 {
        match self {
            Self::ResultFail => 1,
            Self::Instruction => 2,
            Self::Crc => 3,
            Self::DataRange => 4,
            Self::DataLength => 5,
            Self::DataLimit => 6,
            Self::Access => 7,
            Self::Other(n) => n & 0x7F,
        }
    }
}

impl fmt::Display for ErrorNumber {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::ResultFail => f.write_str("result fail"),
            Self::Instruction => f.write_str("instruction error"),
            Self::Crc => f.write_str("CRC error"),
            Self::DataRange => f.write_str("data range error"),
            Self::DataLength => f.write_str("data length error"),
            Self::DataLimit => f.write_str("data limit error"),
            Self::Access => f.write_str("access error"),
            Self::Other(n) => write!(f, "unknown error number {n}"),
        }
    }
}

/// A status packet's error byte, typed: the alert bit and the error number.
///
/// # Example
/// ```
/// use model_o::{ErrorNumber, StatusError};
/// let e = StatusError::from_byte(0x87);
/// assert!(e.alert());
/// assert_eq!(e.number(), Some(ErrorNumber::Access));
/// assert_eq!(e.byte(), 0x87);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct StatusError(u8);

impl StatusError {
    /// No alert, no error.
    pub const OK: StatusError = StatusError(0);

    /// The error byte as received.
    #[must_use]
    pub fn from_byte(byte: u8) -> Self {
        Self(byte)
    }

    /// An error byte from its parts.
    #[must_use]
    pub fn new(alert: bool, number: Option<ErrorNumber>) -> Self {
        Self(u8::from(alert) << 7 | number.map_or(0, ErrorNumber::bits))
    }

    /// The byte as sent.
    #[must_use]
    pub fn byte(self) -> u8 {
        self.0
    }

    /// Bit 7: the device has a hardware problem; read Hardware Error Status (address 70).
    #[must_use]
    pub fn alert(self) -> bool {
        self.0 & 0x80 != 0
    }

    /// Bits 0–6, typed; `None` when the instruction succeeded.
    #[must_use]
    pub fn number(self) -> Option<ErrorNumber> {
        ErrorNumber::from_bits(self.0)
    }

    /// Neither alert nor error.
    #[must_use]
    pub fn is_ok(self) -> bool {
        self.0 == 0
    }
}

impl fmt::Display for StatusError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.number(), self.alert()) {
            (None, false) => f.write_str("no error"),
            (None, true) => f.write_str("hardware alert"),
            (Some(n), false) => write!(f, "{n}"),
            (Some(n), true) => write!(f, "{n} with hardware alert"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_number_round_trips() {
        for bits in 0u8..=0x7F {
            let number = ErrorNumber::from_bits(bits);
            assert_eq!(number.map_or(0, ErrorNumber::bits), bits);
            for alert in [false, true] {
                let e = StatusError::new(alert, number);
                assert_eq!(StatusError::from_byte(e.byte()), e);
                assert_eq!(e.alert(), alert);
                assert_eq!(e.number(), number);
            }
        }
        assert_eq!(ErrorNumber::from_bits(1), Some(ErrorNumber::ResultFail));
        assert_eq!(ErrorNumber::from_bits(7), Some(ErrorNumber::Access));
        assert_eq!(ErrorNumber::from_bits(9), Some(ErrorNumber::Other(9)));
        assert_eq!(StatusError::from_byte(0x80).to_string(), "hardware alert");
        assert!(StatusError::OK.is_ok());
    }
}
