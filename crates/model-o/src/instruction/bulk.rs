//! Bulk Read, Fast Bulk Read and Bulk Write: a different address range on each servo.
//!
//! A Bulk Read is answered by one status packet per servo, in turn; a Fast Bulk Read by one
//! combined packet ([`crate::fast`]); a Bulk Write by nothing.

use super::{Instruction, check_ids, code, le16, malformed};
use crate::Result;
use crate::packet::Sink;

/// One servo's part of a Bulk Read: its ID and its own address range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct BulkReadEntry {
    /// The servo.
    pub id: u8,
    /// First address.
    pub address: u16,
    /// Bytes to read.
    pub length: u16,
}

/// One servo's part of a Bulk Write: its ID, address and data.
///
/// As for [`SyncWriteEntry`](crate::SyncWriteEntry), the data is any byte container: an owned
/// `Vec<u8>` by default, a slice or an array where nothing may be allocated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct BulkWriteEntry<D = Vec<u8>> {
    /// The servo.
    pub id: u8,
    /// First address.
    pub address: u16,
    /// The bytes to write there.
    pub data: D,
}

/// Bulk Read's and Fast Bulk Read's parameters: each servo's ID, address and length.
///
/// # Errors
/// [`Error::Malformed`](crate::Error::Malformed) for no or duplicate IDs,
/// [`Error::InvalidId`](crate::Error::InvalidId) for one above 252.
pub(crate) fn put_bulk_read(
    out: &mut impl Sink,
    name: &'static str,
    entries: &[BulkReadEntry],
) -> Result<()> {
    check_ids(name, entries.iter().map(|e| e.id))?;
    for e in entries {
        out.put(e.id);
        out.put_all(&le16(e.address));
        out.put_all(&le16(e.length));
    }
    Ok(())
}

/// Bulk Write's parameters: each servo's ID, address, length and data.
///
/// # Errors
/// As [`put_bulk_read`], and [`Error::Malformed`](crate::Error::Malformed) for data longer than
/// 65535 bytes.
pub(crate) fn put_bulk_write<D: AsRef<[u8]>>(
    out: &mut impl Sink,
    entries: &[BulkWriteEntry<D>],
) -> Result<()> {
    let name = super::name_of(code::BULK_WRITE);
    check_ids(name, entries.iter().map(|e| e.id))?;
    for e in entries {
        let data = e.data.as_ref();
        let len = u16::try_from(data.len())
            .map_err(|_| malformed(name, format!("id {} data too long", e.id)))?;
        out.put(e.id);
        out.put_all(&le16(e.address));
        out.put_all(&le16(len));
        out.put_all(data);
    }
    Ok(())
}

/// Parses Bulk Read's or Fast Bulk Read's parameters (`instruction` says which).
pub(super) fn parse_read(instruction: u8, p: &[u8], name: &'static str) -> Result<Instruction> {
    if p.is_empty() || p.len() % 5 != 0 {
        return Err(malformed(name, format!("{} bytes of entries", p.len())));
    }
    let entries: Vec<BulkReadEntry> = p
        .chunks(5)
        .map(|c| BulkReadEntry {
            id: c[0],
            address: u16::from_le_bytes([c[1], c[2]]),
            length: u16::from_le_bytes([c[3], c[4]]),
        })
        .collect();
    check_ids(name, entries.iter().map(|e| e.id))?;
    Ok(if instruction == code::BULK_READ {
        Instruction::BulkRead(entries)
    } else {
        Instruction::FastBulkRead(entries)
    })
}

/// Parses Bulk Write's parameters.
pub(super) fn parse_write(p: &[u8], name: &'static str) -> Result<Instruction> {
    let mut entries = Vec::new();
    let mut i = 0;
    while i < p.len() {
        if p.len() - i < 5 {
            return Err(malformed(name, "truncated entry header"));
        }
        let len = usize::from(u16::from_le_bytes([p[i + 3], p[i + 4]]));
        if p.len() - i - 5 < len {
            return Err(malformed(name, "truncated entry data"));
        }
        entries.push(BulkWriteEntry {
            id: p[i],
            address: u16::from_le_bytes([p[i + 1], p[i + 2]]),
            data: p[i + 5..i + 5 + len].to_vec(),
        });
        i += 5 + len;
    }
    if entries.is_empty() {
        return Err(malformed(name, "no entries"));
    }
    check_ids(name, entries.iter().map(|e| e.id))?;
    Ok(Instruction::BulkWrite(entries))
}
