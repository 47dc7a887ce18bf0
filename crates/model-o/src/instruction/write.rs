//! Write and Reg Write: bytes at `address` of one servo (or all, broadcast), at once or when
//! an Action follows.

use super::{Instruction, code, le16};
use crate::Result;
use crate::packet::Sink;

/// Write's (and Reg Write's) parameters: the address, then the data.
pub(crate) fn put_write(out: &mut impl Sink, address: u16, data: &[u8]) {
    out.put_all(&le16(address));
    out.put_all(data);
}

/// Parses Write's or Reg Write's parameters (`instruction` says which).
pub(super) fn parse(instruction: u8, p: &[u8], name: &'static str) -> Result<Instruction> {
    super::at_least(name, p, 3)?;
    let (address, data) = (super::u16_at(p, 0), p[2..].to_vec());
    Ok(if instruction == code::WRITE {
        Instruction::Write { address, data }
    } else {
        Instruction::RegWrite { address, data }
    })
}
