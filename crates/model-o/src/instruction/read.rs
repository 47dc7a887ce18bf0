//! Read: `length` bytes from `address` of one servo.

use super::{Instruction, le16};
use crate::Result;
use crate::packet::Sink;

/// Read's parameters: address and length, little-endian.
pub(crate) fn put_read(out: &mut impl Sink, address: u16, length: u16) {
    out.put_all(&le16(address));
    out.put_all(&le16(length));
}

/// Parses Read's parameters.
pub(super) fn parse(p: &[u8], name: &'static str) -> Result<Instruction> {
    super::need(name, p, 4)?;
    Ok(Instruction::Read {
        address: super::u16_at(p, 0),
        length: super::u16_at(p, 2),
    })
}
