//! The combined reply of Fast Sync Read and Fast Bulk Read.
//!
//! All addressed servos answer in one status packet with ID 0xFE, in the order of the request.
//! Each servo appends a block `ERR ID DATA… CRC_L CRC_H`, where the CRC is that of the whole
//! packet from the header up to the end of the block's data; the last block's CRC is the packet
//! CRC. LEN is 1 (instruction) + Σ (4 + data length). The reply is not byte-stuffed.
//!
//! ```text
//! FF FF FD 00 FE LEN_L LEN_H 55 | ERR₁ ID₁ D₁… CRC₁ | ERR₂ ID₂ D₂… CRC₂ | …
//! ```
//! Because every block carries its own running CRC, a truncated reply (a servo that did not
//! answer, or a reply cut short) still yields the blocks before the break: [`parse`] checks each
//! block on its own.

use crate::crc;
use crate::packet::{BROADCAST_ID, HEADER, PREFIX_LEN, STATUS};
use crate::status::StatusError;
use crate::{Error, Result};

/// One servo's expected part of a fast reply: its ID and how many data bytes it sends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Expected {
    /// The servo.
    pub id: u8,
    /// Data bytes in its block.
    pub length: u16,
}

/// The LEN field of a complete fast reply for these servos.
#[must_use]
pub fn reply_length(expected: &[Expected]) -> usize {
    1 + expected
        .iter()
        .map(|e| 4 + usize::from(e.length))
        .sum::<usize>()
}

/// Starts a fast reply for `expected` (header, ID, LEN of the complete reply, instruction).
pub fn begin(expected: &[Expected], out: &mut Vec<u8>) -> usize {
    let start = out.len();
    out.extend_from_slice(&HEADER);
    out.push(BROADCAST_ID);
    let length = reply_length(expected) as u16;
    out.extend_from_slice(&length.to_le_bytes());
    out.push(STATUS);
    start
}

/// Appends one servo's block to a fast reply started at `start` in `out`.
pub fn push_block(start: usize, id: u8, error: StatusError, data: &[u8], out: &mut Vec<u8>) {
    out.push(error.byte());
    out.push(id);
    out.extend_from_slice(data);
    let crc = crc::crc16(&out[start..]);
    out.extend_from_slice(&crc.to_le_bytes());
}

/// One servo's result from a fast reply: its error byte and data, or why it is missing.
pub type BlockResult<'a> = Result<(StatusError, &'a [u8])>;

/// Parses a fast reply, complete or truncated, as received (from its header).
///
/// Returns one result per expected servo, in order: `Ok((error byte, data))` for a block whose
/// running CRC checks, [`Error::Crc`] for one that does not, [`Error::UnexpectedId`] when another
/// servo's block is in its place, and [`Error::Timeout`] (with `timeout_us` 0, to be filled in by
/// the caller) for blocks past the end of `raw`. Blocks after a bad one are still checked.
/// [`blocks`] gives the same results one by one, without allocating.
///
/// # Errors
/// The outer error is [`Error::Malformed`] when `raw` does not start with a fast-reply header.
pub fn parse<'a>(raw: &'a [u8], expected: &[Expected]) -> Result<Vec<BlockResult<'a>>> {
    Ok(blocks(raw, expected)?.collect())
}

/// The blocks of a fast reply, one [`BlockResult`] per expected servo in order, as [`parse`]
/// gives them, read lazily from `raw` (nothing is allocated).
///
/// # Errors
/// [`Error::Malformed`] when `raw` does not start with a fast-reply header.
pub fn blocks<'a, 'e>(raw: &'a [u8], expected: &'e [Expected]) -> Result<Blocks<'a, 'e>> {
    if raw.len() < PREFIX_LEN + 1
        || raw[..4] != HEADER
        || raw[4] != BROADCAST_ID
        || raw[PREFIX_LEN] != STATUS
    {
        return Err(Error::Malformed {
            instruction: "Status",
            reason: "not a fast reply".into(),
        });
    }
    Ok(Blocks {
        raw,
        expected: expected.iter(),
        offset: PREFIX_LEN + 1,
    })
}

/// The iterator of [`blocks`].
#[derive(Debug, Clone)]
pub struct Blocks<'a, 'e> {
    raw: &'a [u8],
    expected: std::slice::Iter<'e, Expected>,
    offset: usize,
}

impl<'a> Iterator for Blocks<'a, '_> {
    type Item = BlockResult<'a>;

    fn next(&mut self) -> Option<Self::Item> {
        let e = self.expected.next()?;
        let (raw, offset) = (self.raw, self.offset);
        let data_end = offset + 2 + usize::from(e.length);
        let end = data_end + 2;
        self.offset = end;
        Some(if raw.len() < end {
            Err(Error::Timeout {
                id: e.id,
                timeout_us: 0,
                received: raw.len().saturating_sub(offset),
            })
        } else {
            let computed = crc::crc16(&raw[..data_end]);
            let received = u16::from_le_bytes([raw[data_end], raw[data_end + 1]]);
            if computed != received {
                Err(Error::Crc { computed, received })
            } else if raw[offset + 1] != e.id {
                Err(Error::UnexpectedId {
                    expected: e.id,
                    found: raw[offset + 1],
                })
            } else {
                Ok((
                    StatusError::from_byte(raw[offset]),
                    &raw[offset + 2..data_end],
                ))
            }
        })
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        self.expected.size_hint()
    }
}

impl ExactSizeIterator for Blocks<'_, '_> {}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Decoder;

    fn two() -> [Expected; 2] {
        [Expected { id: 1, length: 4 }, Expected { id: 3, length: 4 }]
    }

    fn reply() -> Vec<u8> {
        let mut out = Vec::new();
        let start = begin(&two(), &mut out);
        push_block(start, 1, StatusError::OK, &[1, 2, 3, 4], &mut out);
        push_block(
            start,
            3,
            StatusError::from_byte(0x80),
            &[5, 6, 7, 8],
            &mut out,
        );
        out
    }

    #[test]
    fn layout_matches_the_e_manual() {
        let r = reply();
        assert_eq!(&r[..8], &[0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0x11, 0x00, 0x55]);
        assert_eq!(r.len(), PREFIX_LEN + 0x11);
        // The complete reply is a valid packet for the decoder, kept unstuffed.
        let mut d = Decoder::new();
        d.push(&r);
        let p = d.next_packet().unwrap().unwrap();
        assert!(p.is_fast_status());
        assert_eq!(p.params.len(), 0x11 - 3);
    }

    #[test]
    fn complete_and_truncated_replies() {
        let r = reply();
        let got = parse(&r, &two()).unwrap();
        assert_eq!(got[0], Ok((StatusError::OK, &[1u8, 2, 3, 4][..])));
        assert_eq!(
            got[1],
            Ok((StatusError::from_byte(0x80), &[5u8, 6, 7, 8][..]))
        );
        let cut = &r[..r.len() - 3];
        let got = parse(cut, &two()).unwrap();
        assert_eq!(got[0], Ok((StatusError::OK, &[1u8, 2, 3, 4][..])));
        assert_eq!(
            got[1],
            Err(Error::Timeout {
                id: 3,
                timeout_us: 0,
                received: 5
            })
        );
        let mut bad = r.clone();
        bad[10] ^= 0x40;
        let got = parse(&bad, &two()).unwrap();
        assert!(matches!(got[0], Err(Error::Crc { .. })));
        assert!(matches!(got[1], Err(Error::Crc { .. })));
        let swapped = [Expected { id: 2, length: 4 }, Expected { id: 3, length: 4 }];
        assert_eq!(
            parse(&r, &swapped).unwrap()[0],
            Err(Error::UnexpectedId {
                expected: 2,
                found: 1
            })
        );
        assert_eq!(
            parse(&r[..5], &two()),
            Err(Error::Malformed {
                instruction: "Status",
                reason: "not a fast reply".into()
            })
        );
    }
}
