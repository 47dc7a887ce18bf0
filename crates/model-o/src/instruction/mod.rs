//! Every instruction of Protocol 2.0, typed, with its parameter encoding and parsing.
//!
//! One file per kind of instruction: `control.rs` (Ping, Action, Reboot, Factory Reset, Clear,
//! Control Table Backup), `read.rs` (Read), `write.rs` (Write, Reg Write), `sync.rs` (Sync Read,
//! Fast Sync Read, Sync Write) and `bulk.rs` (Bulk Read, Fast Bulk Read, Bulk Write); the combined reply
//! of the fast reads is [`crate::fast`]. [`Instruction`] is the owned form of all of them, which
//! a servo (or the emulator) parses; the [`Bus`](crate::Bus) encodes its requests from borrowed
//! arguments through the same per-instruction encoders, so the two can never disagree and a
//! control cycle needs no temporary buffer.

mod bulk;
mod control;
mod read;
mod sync;
mod write;

pub use bulk::{BulkReadEntry, BulkWriteEntry};
pub use control::{BACKUP_SIGNATURE, BackupOp, CLEAR_SIGNATURE, ResetScope};
pub use sync::SyncWriteEntry;

pub(crate) use bulk::{put_bulk_read, put_bulk_write};
pub(crate) use read::put_read;
pub(crate) use sync::{put_sync_read, put_sync_write};
pub(crate) use write::put_write;

use crate::packet::{self, BROADCAST_ID, MAX_ID, Packet, Sink};
use crate::{Error, Result};

/// Instruction bytes.
pub mod code {
    /// Ping.
    pub const PING: u8 = 0x01;
    /// Read.
    pub const READ: u8 = 0x02;
    /// Write.
    pub const WRITE: u8 = 0x03;
    /// Reg Write.
    pub const REG_WRITE: u8 = 0x04;
    /// Action.
    pub const ACTION: u8 = 0x05;
    /// Factory Reset.
    pub const FACTORY_RESET: u8 = 0x06;
    /// Reboot.
    pub const REBOOT: u8 = 0x08;
    /// Clear.
    pub const CLEAR: u8 = 0x10;
    /// Control Table Backup.
    pub const CONTROL_TABLE_BACKUP: u8 = 0x20;
    /// Status (reply).
    pub const STATUS: u8 = 0x55;
    /// Sync Read.
    pub const SYNC_READ: u8 = 0x82;
    /// Sync Write.
    pub const SYNC_WRITE: u8 = 0x83;
    /// Fast Sync Read.
    pub const FAST_SYNC_READ: u8 = 0x8A;
    /// Bulk Read.
    pub const BULK_READ: u8 = 0x92;
    /// Bulk Write.
    pub const BULK_WRITE: u8 = 0x93;
    /// Fast Bulk Read.
    pub const FAST_BULK_READ: u8 = 0x9A;
}

/// An instruction with its parameters.
///
/// [`encode`](Self::encode) validates and writes the packet; [`parse`](Self::parse) reads one
/// back (what a servo, or the emulator, does).
///
/// # Example
/// ```
/// use model_o::Instruction;
/// let mut out = Vec::new();
/// Instruction::Read { address: 132, length: 4 }.encode(1, &mut out)?;
/// assert_eq!(out, [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x02, 0x84, 0x00, 0x04, 0x00, 0x1D, 0x15]);
/// # Ok::<(), model_o::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum Instruction {
    /// Is anyone there? Each servo replies with model number and firmware version.
    Ping,
    /// Read `length` bytes from `address`.
    Read {
        /// First address.
        address: u16,
        /// Bytes to read.
        length: u16,
    },
    /// Write `data` at `address`.
    Write {
        /// First address.
        address: u16,
        /// The bytes.
        data: Vec<u8>,
    },
    /// Register a write to be executed by a later Action.
    RegWrite {
        /// First address.
        address: u16,
        /// The bytes.
        data: Vec<u8>,
    },
    /// Execute the registered write.
    Action,
    /// Reset the control table to its factory values.
    FactoryReset(ResetScope),
    /// Restart the servo (clears a hardware alert).
    Reboot,
    /// Reset the multi-turn position to within one turn.
    ClearMultiTurn,
    /// Store or restore the control table.
    ControlTableBackup(BackupOp),
    /// Read the same range from several servos; each replies in turn.
    SyncRead {
        /// First address.
        address: u16,
        /// Bytes to read from each.
        length: u16,
        /// The servos, in reply order.
        ids: Vec<u8>,
    },
    /// Write the same range on several servos, each its own data. No reply.
    SyncWrite {
        /// First address.
        address: u16,
        /// Bytes per servo.
        length: u16,
        /// One entry per servo.
        entries: Vec<SyncWriteEntry>,
    },
    /// Sync Read answered by one combined status packet.
    FastSyncRead {
        /// First address.
        address: u16,
        /// Bytes to read from each.
        length: u16,
        /// The servos, in reply order.
        ids: Vec<u8>,
    },
    /// Read a different range from each servo; each replies in turn.
    BulkRead(Vec<BulkReadEntry>),
    /// Write a different range on each servo. No reply.
    BulkWrite(Vec<BulkWriteEntry>),
    /// Bulk Read answered by one combined status packet.
    FastBulkRead(Vec<BulkReadEntry>),
}

fn le16(v: u16) -> [u8; 2] {
    v.to_le_bytes()
}

fn u16_at(p: &[u8], i: usize) -> u16 {
    u16::from_le_bytes([p[i], p[i + 1]])
}

fn check_servo_id(id: u8) -> Result<()> {
    if id <= MAX_ID {
        Ok(())
    } else {
        Err(Error::InvalidId {
            id,
            reason: "a servo ID is 0..=252",
        })
    }
}

fn malformed(instruction: &'static str, reason: impl Into<String>) -> Error {
    Error::Malformed {
        instruction,
        reason: reason.into(),
    }
}

/// Exactly `n` parameter bytes.
fn need(name: &'static str, p: &[u8], n: usize) -> Result<()> {
    if p.len() == n {
        Ok(())
    } else {
        Err(malformed(
            name,
            format!("{} parameter bytes, expected {n}", p.len()),
        ))
    }
}

/// At least `n` parameter bytes.
fn at_least(name: &'static str, p: &[u8], n: usize) -> Result<()> {
    if p.len() >= n {
        Ok(())
    } else {
        Err(malformed(
            name,
            format!("{} parameter bytes, expected at least {n}", p.len()),
        ))
    }
}

impl Instruction {
    /// The instruction byte.
    #[must_use]
    pub fn code(&self) -> u8 {
        match self {
            Self::Ping => code::PING,
            Self::Read { .. } => code::READ,
            Self::Write { .. } => code::WRITE,
            Self::RegWrite { .. } => code::REG_WRITE,
            Self::Action => code::ACTION,
            Self::FactoryReset(_) => code::FACTORY_RESET,
            Self::Reboot => code::REBOOT,
            Self::ClearMultiTurn => code::CLEAR,
            Self::ControlTableBackup(_) => code::CONTROL_TABLE_BACKUP,
            Self::SyncRead { .. } => code::SYNC_READ,
            Self::SyncWrite { .. } => code::SYNC_WRITE,
            Self::FastSyncRead { .. } => code::FAST_SYNC_READ,
            Self::BulkRead(_) => code::BULK_READ,
            Self::BulkWrite(_) => code::BULK_WRITE,
            Self::FastBulkRead(_) => code::FAST_BULK_READ,
        }
    }

    /// The instruction's name.
    #[must_use]
    pub fn name(&self) -> &'static str {
        name_of(self.code())
    }

    /// Whether the instruction addresses several servos and must go to the broadcast ID.
    #[must_use]
    pub fn is_multi(&self) -> bool {
        is_multi(self.code())
    }

    /// Writes the (unstuffed, or stuffed by the sink) parameters, validating them.
    fn put_params(&self, out: &mut impl Sink) -> Result<()> {
        let name = self.name();
        match self {
            Self::Ping | Self::Action | Self::Reboot => {}
            Self::Read { address, length } => put_read(out, *address, *length),
            Self::Write { address, data } | Self::RegWrite { address, data } => {
                put_write(out, *address, data);
            }
            Self::FactoryReset(scope) => control::put_factory_reset(out, *scope),
            Self::ClearMultiTurn => control::put_clear(out),
            Self::ControlTableBackup(op) => control::put_backup(out, *op),
            Self::SyncRead {
                address,
                length,
                ids,
            }
            | Self::FastSyncRead {
                address,
                length,
                ids,
            } => put_sync_read(out, name, *address, *length, ids)?,
            Self::SyncWrite {
                address,
                length,
                entries,
            } => put_sync_write(out, *address, *length, entries)?,
            Self::BulkRead(entries) | Self::FastBulkRead(entries) => {
                put_bulk_read(out, name, entries)?;
            }
            Self::BulkWrite(entries) => put_bulk_write(out, entries)?,
        }
        Ok(())
    }

    /// Appends the (unstuffed) parameters to `out`, validating them. On error `out` is left as
    /// it was.
    ///
    /// # Errors
    /// [`Error::Malformed`] for an empty servo list, duplicate IDs or data of the wrong length;
    /// [`Error::InvalidId`] for a servo ID above 252.
    pub fn write_params(&self, out: &mut Vec<u8>) -> Result<()> {
        let start = out.len();
        self.put_params(out).inspect_err(|_| out.truncate(start))
    }

    /// Encodes the instruction packet for `id`, appending it to `out` (stuffed). No temporary
    /// buffer is allocated; on error `out` is left as it was.
    ///
    /// # Errors
    /// [`Error::InvalidId`] when a multi-servo instruction is not sent to the broadcast ID or `id`
    /// is reserved, and the errors of [`write_params`](Self::write_params) and
    /// [`packet::encode_parts`].
    pub fn encode(&self, id: u8, out: &mut Vec<u8>) -> Result<()> {
        encode_with(id, self.code(), out, |s| self.put_params(s))
    }

    /// Parses a decoded instruction packet.
    ///
    /// # Errors
    /// [`Error::UnknownInstruction`] for an unknown byte (or a status packet) and
    /// [`Error::Malformed`] for parameters that do not fit the instruction.
    pub fn parse(packet: &Packet) -> Result<Self> {
        let p = &packet.params;
        let name = name_of(packet.instruction);
        match packet.instruction {
            code::PING
            | code::ACTION
            | code::REBOOT
            | code::FACTORY_RESET
            | code::CLEAR
            | code::CONTROL_TABLE_BACKUP => control::parse(packet.instruction, p, name),
            code::READ => read::parse(p, name),
            code::WRITE | code::REG_WRITE => write::parse(packet.instruction, p, name),
            code::SYNC_READ | code::FAST_SYNC_READ => sync::parse_read(packet.instruction, p, name),
            code::SYNC_WRITE => sync::parse_write(p, name),
            code::BULK_READ | code::FAST_BULK_READ => bulk::parse_read(packet.instruction, p, name),
            code::BULK_WRITE => bulk::parse_write(p, name),
            byte => Err(Error::UnknownInstruction { byte }),
        }
    }
}

fn is_multi(code: u8) -> bool {
    matches!(
        code,
        code::SYNC_READ
            | code::SYNC_WRITE
            | code::FAST_SYNC_READ
            | code::BULK_READ
            | code::BULK_WRITE
            | code::FAST_BULK_READ
    )
}

/// Encodes the instruction packet `code` for `id` whose parameters `body` writes (stuffed as
/// they go), appending it to `out`: the one encoder behind [`Instruction::encode`] and the
/// [`Bus`](crate::Bus)'s borrowed requests.
pub(crate) fn encode_with(
    id: u8,
    code: u8,
    out: &mut Vec<u8>,
    body: impl FnOnce(&mut packet::Stuffed<'_>) -> Result<()>,
) -> Result<()> {
    if is_multi(code) && id != BROADCAST_ID {
        return Err(Error::InvalidId {
            id,
            reason: "sync and bulk instructions go to the broadcast ID 254",
        });
    }
    packet::encode_with(id, code, out, body)
}

fn check_ids(name: &'static str, ids: impl Iterator<Item = u8>) -> Result<()> {
    let mut seen = [false; 256];
    let mut any = false;
    for id in ids {
        check_servo_id(id)?;
        if seen[usize::from(id)] {
            return Err(malformed(name, format!("id {id} appears twice")));
        }
        seen[usize::from(id)] = true;
        any = true;
    }
    if any {
        Ok(())
    } else {
        Err(malformed(name, "no servos"))
    }
}

/// The name of an instruction byte (`"unknown"` for none).
#[must_use]
pub fn name_of(code: u8) -> &'static str {
    match code {
        code::PING => "Ping",
        code::READ => "Read",
        code::WRITE => "Write",
        code::REG_WRITE => "Reg Write",
        code::ACTION => "Action",
        code::FACTORY_RESET => "Factory Reset",
        code::REBOOT => "Reboot",
        code::CLEAR => "Clear",
        code::CONTROL_TABLE_BACKUP => "Control Table Backup",
        code::STATUS => "Status",
        code::SYNC_READ => "Sync Read",
        code::SYNC_WRITE => "Sync Write",
        code::FAST_SYNC_READ => "Fast Sync Read",
        code::BULK_READ => "Bulk Read",
        code::BULK_WRITE => "Bulk Write",
        code::FAST_BULK_READ => "Fast Bulk Read",
        _ => "unknown",
    }
}

#[cfg(test)]
mod tests;
