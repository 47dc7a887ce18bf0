//! Sync Read, Fast Sync Read and Sync Write: the same address range on several servos.
//!
//! A Sync Read is answered by one status packet per servo, in turn; a Fast Sync Read by one
//! combined packet ([`crate::fast`]); a Sync Write by nothing.

use super::{Instruction, check_ids, code, le16, malformed};
use crate::Result;
use crate::packet::Sink;

/// One servo's part of a Sync Write: its ID and the bytes for the shared address range.
///
/// The data is any byte container: the owned `Vec<u8>` by default (what
/// [`Instruction::parse`] gives), or a borrowed slice or an array such as
/// `i32::to_le_bytes()` on a control path that allocates nothing
/// ([`Bus::sync_write`](crate::Bus::sync_write) takes any of them).
///
/// # Example
/// ```
/// use model_o::SyncWriteEntry;
/// let goals = [SyncWriteEntry::new(1, 2048i32.to_le_bytes()), SyncWriteEntry::new(2, 1024i32.to_le_bytes())];
/// assert_eq!(goals[1].data, [0x00, 0x04, 0, 0]);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SyncWriteEntry<D = Vec<u8>> {
    /// The servo.
    pub id: u8,
    /// Exactly the Sync Write's `length` bytes.
    pub data: D,
}

impl<D> SyncWriteEntry<D> {
    /// The entry for servo `id`.
    pub const fn new(id: u8, data: D) -> Self {
        Self { id, data }
    }
}

/// Sync Read's and Fast Sync Read's parameters: address, length, the IDs.
///
/// # Errors
/// [`Error::Malformed`](crate::Error::Malformed) for no or duplicate IDs,
/// [`Error::InvalidId`](crate::Error::InvalidId) for one above 252.
pub(crate) fn put_sync_read(
    out: &mut impl Sink,
    name: &'static str,
    address: u16,
    length: u16,
    ids: &[u8],
) -> Result<()> {
    check_ids(name, ids.iter().copied())?;
    out.put_all(&le16(address));
    out.put_all(&le16(length));
    out.put_all(ids);
    Ok(())
}

/// Sync Write's parameters: address, length, then each servo's ID and data.
///
/// # Errors
/// As [`put_sync_read`], and [`Error::Malformed`](crate::Error::Malformed) for data that is not
/// `length` bytes long.
pub(crate) fn put_sync_write<D: AsRef<[u8]>>(
    out: &mut impl Sink,
    address: u16,
    length: u16,
    entries: &[SyncWriteEntry<D>],
) -> Result<()> {
    let name = super::name_of(code::SYNC_WRITE);
    check_ids(name, entries.iter().map(|e| e.id))?;
    out.put_all(&le16(address));
    out.put_all(&le16(length));
    for e in entries {
        let data = e.data.as_ref();
        if data.len() != usize::from(length) {
            return Err(malformed(
                name,
                format!("id {} has {} bytes, expected {length}", e.id, data.len()),
            ));
        }
        out.put(e.id);
        out.put_all(data);
    }
    Ok(())
}

/// Parses Sync Read's or Fast Sync Read's parameters (`instruction` says which).
pub(super) fn parse_read(instruction: u8, p: &[u8], name: &'static str) -> Result<Instruction> {
    super::at_least(name, p, 5)?;
    let (address, length, ids) = (super::u16_at(p, 0), super::u16_at(p, 2), p[4..].to_vec());
    check_ids(name, ids.iter().copied())?;
    Ok(if instruction == code::SYNC_READ {
        Instruction::SyncRead {
            address,
            length,
            ids,
        }
    } else {
        Instruction::FastSyncRead {
            address,
            length,
            ids,
        }
    })
}

/// Parses Sync Write's parameters.
pub(super) fn parse_write(p: &[u8], name: &'static str) -> Result<Instruction> {
    super::at_least(name, p, 4)?;
    let (address, length) = (super::u16_at(p, 0), super::u16_at(p, 2));
    let stride = usize::from(length) + 1;
    let rest = &p[4..];
    if length == 0 || rest.is_empty() || rest.len() % stride != 0 {
        return Err(malformed(
            name,
            format!("{} bytes of entries for length {length}", rest.len()),
        ));
    }
    let entries: Vec<SyncWriteEntry> = rest
        .chunks(stride)
        .map(|c| SyncWriteEntry {
            id: c[0],
            data: c[1..].to_vec(),
        })
        .collect();
    check_ids(name, entries.iter().map(|e| e.id))?;
    Ok(Instruction::SyncWrite {
        address,
        length,
        entries,
    })
}
