//! Packets of Protocol 2.0 and their encoding.
//!
//! ```text
//! instruction: FF FF FD 00 | ID | LEN_L LEN_H | INST | PARAM… | CRC_L CRC_H
//! status:      FF FF FD 00 | ID | LEN_L LEN_H | 0x55 | ERR | PARAM… | CRC_L CRC_H
//! ```
//! LEN counts the bytes after it: instruction, (stuffed) parameters and the two CRC bytes. The CRC
//! ([`crate::crc`]) covers everything from the header to the last parameter. Multi-byte values are
//! little-endian.

use crate::crc;
use crate::status::StatusError;
use crate::{Error, Result};

/// The header that starts every packet. The 00 is the reserved byte.
pub const HEADER: [u8; 4] = [0xFF, 0xFF, 0xFD, 0x00];
/// The broadcast ID: every servo executes the instruction.
pub const BROADCAST_ID: u8 = 0xFE;
/// The largest ID of a single servo.
pub const MAX_ID: u8 = 0xFC;
/// The instruction byte of a status (reply) packet.
pub const STATUS: u8 = 0x55;
/// The largest LEN field accepted by default (the ROBOTIS SDK's 1 KiB packet buffer, less the
/// seven bytes before LEN's end).
pub const DEFAULT_MAX_LENGTH: usize = 1024 - 7;
/// Bytes of a packet that LEN does not count: header (4), ID (1), LEN (2).
pub const PREFIX_LEN: usize = 7;

/// A decoded packet: ID, instruction byte and the parameters with byte stuffing removed.
///
/// For a status packet the first parameter is the error byte. The combined reply of a Fast Sync
/// Read or Fast Bulk Read (ID 0xFE, instruction 0x55) is not stuffed by the servos and its
/// parameters are kept exactly as received (see [`crate::fast`]).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Packet {
    /// The ID (the addressed servo, or the replying one).
    pub id: u8,
    /// The instruction byte ([`STATUS`] for a reply).
    pub instruction: u8,
    /// The parameters, unstuffed (for a status packet: error byte, then data).
    pub params: Vec<u8>,
}

impl Packet {
    /// Whether this is a status packet.
    #[must_use]
    pub fn is_status(&self) -> bool {
        self.instruction == STATUS
    }

    /// Whether this is the combined reply of a fast sync or fast bulk read.
    #[must_use]
    pub fn is_fast_status(&self) -> bool {
        self.instruction == STATUS && self.id == BROADCAST_ID
    }

    /// The error byte of a status packet (`None` for an instruction packet or an empty status).
    #[must_use]
    pub fn status_error(&self) -> Option<StatusError> {
        if self.is_status() {
            self.params.first().copied().map(StatusError::from_byte)
        } else {
            None
        }
    }

    /// The data of a status packet (the parameters after the error byte).
    #[must_use]
    pub fn status_data(&self) -> &[u8] {
        if self.is_status() && !self.params.is_empty() {
            &self.params[1..]
        } else {
            &[]
        }
    }

    /// Encodes the packet (stuffed, except a fast status), appending to `out`.
    ///
    /// # Errors
    /// [`Error::InvalidId`] for ID 253 or 255; [`Error::TooLong`] past [`DEFAULT_MAX_LENGTH`].
    pub fn encode(&self, out: &mut Vec<u8>) -> Result<()> {
        if self.is_fast_status() {
            check_id(self.id)?;
            encode_unstuffed(self.id, self.instruction, &[&self.params], out)
        } else {
            encode_parts(self.id, self.instruction, &[&self.params], out)
        }
    }
}

/// Refuses IDs no packet may carry (253, 255).
///
/// # Errors
/// [`Error::InvalidId`].
pub fn check_id(id: u8) -> Result<()> {
    if id <= MAX_ID || id == BROADCAST_ID {
        Ok(())
    } else {
        Err(Error::InvalidId {
            id,
            reason: "IDs 253 and 255 are reserved",
        })
    }
}

/// Where an encoder writes bytes: a plain buffer (unstuffed parameters) or a packet being
/// stuffed ([`Stuffed`]). Lets one parameter encoder serve both without a temporary buffer.
pub(crate) trait Sink {
    /// Appends one byte.
    fn put(&mut self, byte: u8);
    /// Appends bytes.
    fn put_all(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.put(b);
        }
    }
}

impl Sink for Vec<u8> {
    fn put(&mut self, byte: u8) {
        self.push(byte);
    }
    fn put_all(&mut self, bytes: &[u8]) {
        self.extend_from_slice(bytes);
    }
}

/// A packet's instruction and parameter bytes, stuffed as they are appended.
pub(crate) struct Stuffed<'a> {
    out: &'a mut Vec<u8>,
    ff_run: usize,
}

impl Sink for Stuffed<'_> {
    fn put(&mut self, byte: u8) {
        self.out.push(byte);
        if byte == 0xFD && self.ff_run >= 2 {
            self.out.push(0xFD);
        }
        self.ff_run = if byte == 0xFF { self.ff_run + 1 } else { 0 };
    }
}

/// Encodes one packet whose parameters `body` writes, with byte stuffing, appending it to `out`
/// without any temporary buffer. On error (of `body`, or of the packet) `out` is left as it was.
///
/// # Errors
/// The error of `body`; [`Error::InvalidId`] for a reserved ID; [`Error::TooLong`] when LEN
/// would exceed [`DEFAULT_MAX_LENGTH`].
pub(crate) fn encode_with(
    id: u8,
    instruction: u8,
    out: &mut Vec<u8>,
    body: impl FnOnce(&mut Stuffed<'_>) -> Result<()>,
) -> Result<()> {
    check_id(id)?;
    let start = out.len();
    out.extend_from_slice(&HEADER);
    out.extend_from_slice(&[id, 0, 0]);
    let mut stuffed = Stuffed { out, ff_run: 0 };
    stuffed.put(instruction);
    if let Err(e) = body(&mut stuffed) {
        out.truncate(start);
        return Err(e);
    }
    finish(start, out)
}

/// Encodes one packet whose parameters are the concatenation of `parts`, with byte stuffing,
/// appending it to `out`. On error `out` is left as it was.
///
/// # Errors
/// [`Error::InvalidId`] for a reserved ID; [`Error::TooLong`] when LEN would exceed
/// [`DEFAULT_MAX_LENGTH`].
pub fn encode_parts(id: u8, instruction: u8, parts: &[&[u8]], out: &mut Vec<u8>) -> Result<()> {
    encode_with(id, instruction, out, |s| {
        for part in parts {
            s.put_all(part);
        }
        Ok(())
    })
}

/// Like [`encode_parts`] but without byte stuffing: the form of a fast-read status packet and of
/// the instruction packets of SDKs that do not stuff.
///
/// # Errors
/// As [`encode_parts`].
pub fn encode_unstuffed(id: u8, instruction: u8, parts: &[&[u8]], out: &mut Vec<u8>) -> Result<()> {
    check_id(id)?;
    let start = out.len();
    out.extend_from_slice(&HEADER);
    out.extend_from_slice(&[id, 0, 0, instruction]);
    for part in parts {
        out.extend_from_slice(part);
    }
    finish(start, out)
}

fn finish(start: usize, out: &mut Vec<u8>) -> Result<()> {
    let length = out.len() - start - PREFIX_LEN + 2;
    if length > DEFAULT_MAX_LENGTH {
        out.truncate(start);
        return Err(Error::TooLong {
            length,
            max: DEFAULT_MAX_LENGTH,
        });
    }
    let [lo, hi] = (length as u16).to_le_bytes();
    out[start + 5] = lo;
    out[start + 6] = hi;
    let crc = crc::crc16(&out[start..]);
    out.extend_from_slice(&crc.to_le_bytes());
    Ok(())
}

/// Encodes an instruction packet with raw parameters, appending to `out`.
///
/// # Example
/// ```
/// let mut out = Vec::new();
/// model_o::packet::encode_instruction(1, 0x01, &[], &mut out)?; // Ping ID 1
/// assert_eq!(out, [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E]);
/// # Ok::<(), model_o::Error>(())
/// ```
///
/// # Errors
/// As [`encode_parts`].
pub fn encode_instruction(id: u8, instruction: u8, params: &[u8], out: &mut Vec<u8>) -> Result<()> {
    encode_parts(id, instruction, &[params], out)
}

/// Encodes a status packet (error byte, then data), appending to `out`.
///
/// # Errors
/// As [`encode_parts`].
pub fn encode_status(id: u8, error: StatusError, data: &[u8], out: &mut Vec<u8>) -> Result<()> {
    encode_parts(id, STATUS, &[&[error.byte()], data], out)
}

/// The number of bytes a packet with `param_len` unstuffed parameters takes on the wire
/// (assuming no stuffing is needed).
#[must_use]
pub fn wire_len(param_len: usize) -> usize {
    PREFIX_LEN + 1 + param_len + 2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ping_vector_from_the_e_manual() {
        let mut out = Vec::new();
        encode_instruction(1, 0x01, &[], &mut out).unwrap();
        assert_eq!(
            out,
            [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E]
        );
    }

    #[test]
    fn ping_reply_vector_from_the_e_manual() {
        // The e-manual's example reply: model number 0x0406 (1030, an XM430-W210), firmware 38.
        let mut out = Vec::new();
        encode_status(1, StatusError::OK, &[0x06, 0x04, 0x26], &mut out).unwrap();
        assert_eq!(
            out,
            [
                0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x55, 0x00, 0x06, 0x04, 0x26, 0x65, 0x5D
            ]
        );
    }

    #[test]
    fn stuffing_changes_len_and_crc() {
        let mut out = Vec::new();
        encode_instruction(1, 0x03, &[0x74, 0x00, 0xFF, 0xFF, 0xFD, 0x00], &mut out).unwrap();
        assert_eq!(&out[5..7], &[10, 0]); // 1 + 6 + 1 stuffing + 2
        assert_eq!(&out[8..15], &[0x74, 0x00, 0xFF, 0xFF, 0xFD, 0xFD, 0x00]);
        let crc = crate::crc::crc16(&out[..out.len() - 2]);
        assert_eq!(&out[out.len() - 2..], &crc.to_le_bytes());
    }

    #[test]
    fn reserved_ids_and_long_packets_are_refused() {
        let mut out = vec![1, 2, 3];
        assert_eq!(
            encode_instruction(253, 1, &[], &mut out),
            Err(Error::InvalidId {
                id: 253,
                reason: "IDs 253 and 255 are reserved"
            })
        );
        assert_eq!(
            encode_instruction(1, 3, &[0; DEFAULT_MAX_LENGTH], &mut out),
            Err(Error::TooLong {
                length: DEFAULT_MAX_LENGTH + 3,
                max: DEFAULT_MAX_LENGTH
            })
        );
        assert_eq!(out, [1, 2, 3]);
    }
}
