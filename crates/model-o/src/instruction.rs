//! Every instruction of Protocol 2.0, typed, with its parameter encoding and parsing.

use crate::packet::{self, BROADCAST_ID, MAX_ID, Packet};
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

/// What Factory Reset keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ResetScope {
    /// 0xFF: reset everything, ID included.
    All,
    /// 0x01: everything but the ID.
    ExceptId,
    /// 0x02: everything but the ID and the baud rate.
    ExceptIdAndBaud,
}

impl ResetScope {
    fn byte(self) -> u8 {
        match self {
            Self::All => 0xFF,
            Self::ExceptId => 0x01,
            Self::ExceptIdAndBaud => 0x02,
        }
    }
}

/// The direction of a Control Table Backup.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BackupOp {
    /// 0x01: store the control table in the backup area.
    Store,
    /// 0x02: restore the control table from the backup area.
    Restore,
}

/// The signature that must follow the Clear option byte ("DXL\"").
pub const CLEAR_SIGNATURE: [u8; 4] = [0x44, 0x58, 0x4C, 0x22];
/// The signature that must follow the Control Table Backup option byte ("CTRL").
pub const BACKUP_SIGNATURE: [u8; 4] = [0x43, 0x54, 0x52, 0x4C];

/// One servo's part of a Sync Write: its ID and the bytes for the shared address range.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SyncWriteEntry {
    /// The servo.
    pub id: u8,
    /// Exactly the Sync Write's `length` bytes.
    pub data: Vec<u8>,
}

/// One servo's part of a Bulk Read: its ID and its own address range.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BulkReadEntry {
    /// The servo.
    pub id: u8,
    /// First address.
    pub address: u16,
    /// Bytes to read.
    pub length: u16,
}

/// One servo's part of a Bulk Write: its ID, address and data.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BulkWriteEntry {
    /// The servo.
    pub id: u8,
    /// First address.
    pub address: u16,
    /// The bytes to write there.
    pub data: Vec<u8>,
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
        matches!(
            self,
            Self::SyncRead { .. }
                | Self::SyncWrite { .. }
                | Self::FastSyncRead { .. }
                | Self::BulkRead(_)
                | Self::BulkWrite(_)
                | Self::FastBulkRead(_)
        )
    }

    /// Appends the (unstuffed) parameters to `out`, validating them.
    ///
    /// # Errors
    /// [`Error::Malformed`] for an empty servo list, duplicate IDs or data of the wrong length;
    /// [`Error::InvalidId`] for a servo ID above 252.
    pub fn write_params(&self, out: &mut Vec<u8>) -> Result<()> {
        let name = self.name();
        match self {
            Self::Ping | Self::Action | Self::Reboot => {}
            Self::Read { address, length } => {
                out.extend_from_slice(&le16(*address));
                out.extend_from_slice(&le16(*length));
            }
            Self::Write { address, data } | Self::RegWrite { address, data } => {
                out.extend_from_slice(&le16(*address));
                out.extend_from_slice(data);
            }
            Self::FactoryReset(scope) => out.push(scope.byte()),
            Self::ClearMultiTurn => {
                out.push(0x01);
                out.extend_from_slice(&CLEAR_SIGNATURE);
            }
            Self::ControlTableBackup(op) => {
                out.push(match op {
                    BackupOp::Store => 0x01,
                    BackupOp::Restore => 0x02,
                });
                out.extend_from_slice(&BACKUP_SIGNATURE);
            }
            Self::SyncRead {
                address,
                length,
                ids,
            }
            | Self::FastSyncRead {
                address,
                length,
                ids,
            } => {
                check_ids(name, ids.iter().copied())?;
                out.extend_from_slice(&le16(*address));
                out.extend_from_slice(&le16(*length));
                out.extend_from_slice(ids);
            }
            Self::SyncWrite {
                address,
                length,
                entries,
            } => {
                check_ids(name, entries.iter().map(|e| e.id))?;
                out.extend_from_slice(&le16(*address));
                out.extend_from_slice(&le16(*length));
                for e in entries {
                    if e.data.len() != usize::from(*length) {
                        return Err(malformed(
                            name,
                            format!("id {} has {} bytes, expected {length}", e.id, e.data.len()),
                        ));
                    }
                    out.push(e.id);
                    out.extend_from_slice(&e.data);
                }
            }
            Self::BulkRead(entries) | Self::FastBulkRead(entries) => {
                check_ids(name, entries.iter().map(|e| e.id))?;
                for e in entries {
                    out.push(e.id);
                    out.extend_from_slice(&le16(e.address));
                    out.extend_from_slice(&le16(e.length));
                }
            }
            Self::BulkWrite(entries) => {
                check_ids(name, entries.iter().map(|e| e.id))?;
                for e in entries {
                    let len = u16::try_from(e.data.len())
                        .map_err(|_| malformed(name, format!("id {} data too long", e.id)))?;
                    out.push(e.id);
                    out.extend_from_slice(&le16(e.address));
                    out.extend_from_slice(&le16(len));
                    out.extend_from_slice(&e.data);
                }
            }
        }
        Ok(())
    }

    /// Encodes the instruction packet for `id`, appending it to `out` (stuffed).
    ///
    /// # Errors
    /// [`Error::InvalidId`] when a multi-servo instruction is not sent to the broadcast ID or `id`
    /// is reserved, and the errors of [`write_params`](Self::write_params) and
    /// [`packet::encode_parts`].
    pub fn encode(&self, id: u8, out: &mut Vec<u8>) -> Result<()> {
        if self.is_multi() && id != BROADCAST_ID {
            return Err(Error::InvalidId {
                id,
                reason: "sync and bulk instructions go to the broadcast ID 254",
            });
        }
        let mut params = Vec::with_capacity(16);
        self.write_params(&mut params)?;
        packet::encode_parts(id, self.code(), &[&params], out)
    }

    /// Parses a decoded instruction packet.
    ///
    /// # Errors
    /// [`Error::UnknownInstruction`] for an unknown byte (or a status packet) and
    /// [`Error::Malformed`] for parameters that do not fit the instruction.
    pub fn parse(packet: &Packet) -> Result<Self> {
        let p = &packet.params;
        let name = name_of(packet.instruction);
        let u16_at = |i: usize| u16::from_le_bytes([p[i], p[i + 1]]);
        let need = |n: usize| {
            if p.len() == n {
                Ok(())
            } else {
                Err(malformed(
                    name,
                    format!("{} parameter bytes, expected {n}", p.len()),
                ))
            }
        };
        let at_least = |n: usize| {
            if p.len() >= n {
                Ok(())
            } else {
                Err(malformed(
                    name,
                    format!("{} parameter bytes, expected at least {n}", p.len()),
                ))
            }
        };
        Ok(match packet.instruction {
            code::PING => Self::Ping,
            code::ACTION => Self::Action,
            code::REBOOT => Self::Reboot,
            code::READ => {
                need(4)?;
                Self::Read {
                    address: u16_at(0),
                    length: u16_at(2),
                }
            }
            code::WRITE | code::REG_WRITE => {
                at_least(3)?;
                let (address, data) = (u16_at(0), p[2..].to_vec());
                if packet.instruction == code::WRITE {
                    Self::Write { address, data }
                } else {
                    Self::RegWrite { address, data }
                }
            }
            code::FACTORY_RESET => {
                need(1)?;
                Self::FactoryReset(match p[0] {
                    0xFF => ResetScope::All,
                    0x01 => ResetScope::ExceptId,
                    0x02 => ResetScope::ExceptIdAndBaud,
                    other => return Err(malformed(name, format!("option {other:#04x}"))),
                })
            }
            code::CLEAR => {
                need(5)?;
                if p[0] != 0x01 || p[1..] != CLEAR_SIGNATURE {
                    return Err(malformed(name, "option or signature"));
                }
                Self::ClearMultiTurn
            }
            code::CONTROL_TABLE_BACKUP => {
                need(5)?;
                if p[1..] != BACKUP_SIGNATURE {
                    return Err(malformed(name, "signature"));
                }
                Self::ControlTableBackup(match p[0] {
                    0x01 => BackupOp::Store,
                    0x02 => BackupOp::Restore,
                    other => return Err(malformed(name, format!("option {other:#04x}"))),
                })
            }
            code::SYNC_READ | code::FAST_SYNC_READ => {
                at_least(5)?;
                let (address, length, ids) = (u16_at(0), u16_at(2), p[4..].to_vec());
                check_ids(name, ids.iter().copied())?;
                if packet.instruction == code::SYNC_READ {
                    Self::SyncRead {
                        address,
                        length,
                        ids,
                    }
                } else {
                    Self::FastSyncRead {
                        address,
                        length,
                        ids,
                    }
                }
            }
            code::SYNC_WRITE => {
                at_least(4)?;
                let (address, length) = (u16_at(0), u16_at(2));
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
                Self::SyncWrite {
                    address,
                    length,
                    entries,
                }
            }
            code::BULK_READ | code::FAST_BULK_READ => {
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
                if packet.instruction == code::BULK_READ {
                    Self::BulkRead(entries)
                } else {
                    Self::FastBulkRead(entries)
                }
            }
            code::BULK_WRITE => {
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
                Self::BulkWrite(entries)
            }
            byte => return Err(Error::UnknownInstruction { byte }),
        })
    }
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
mod tests {
    use super::*;
    use crate::Decoder;
    use proptest::prelude::*;

    fn round_trip(inst: &Instruction, id: u8) -> Instruction {
        let mut out = Vec::new();
        inst.encode(id, &mut out).unwrap();
        let mut d = Decoder::new();
        d.push(&out);
        let p = d.next_packet().unwrap().unwrap();
        assert_eq!(p.id, id);
        Instruction::parse(&p).unwrap()
    }

    #[test]
    fn every_instruction_round_trips() {
        let all = [
            (Instruction::Ping, 1),
            (Instruction::Ping, BROADCAST_ID),
            (
                Instruction::Read {
                    address: 132,
                    length: 4,
                },
                2,
            ),
            (
                Instruction::Write {
                    address: 116,
                    data: vec![0xFF, 0xFF, 0xFD, 0x00],
                },
                3,
            ),
            (
                Instruction::RegWrite {
                    address: 65,
                    data: vec![1],
                },
                3,
            ),
            (Instruction::Action, BROADCAST_ID),
            (Instruction::FactoryReset(ResetScope::All), 1),
            (Instruction::FactoryReset(ResetScope::ExceptId), 1),
            (Instruction::FactoryReset(ResetScope::ExceptIdAndBaud), 1),
            (Instruction::Reboot, 1),
            (Instruction::ClearMultiTurn, 1),
            (Instruction::ControlTableBackup(BackupOp::Store), 1),
            (Instruction::ControlTableBackup(BackupOp::Restore), 1),
            (
                Instruction::SyncRead {
                    address: 132,
                    length: 4,
                    ids: vec![1, 2, 3],
                },
                BROADCAST_ID,
            ),
            (
                Instruction::FastSyncRead {
                    address: 132,
                    length: 4,
                    ids: vec![4, 1],
                },
                BROADCAST_ID,
            ),
            (
                Instruction::SyncWrite {
                    address: 116,
                    length: 2,
                    entries: vec![
                        SyncWriteEntry {
                            id: 1,
                            data: vec![1, 2],
                        },
                        SyncWriteEntry {
                            id: 2,
                            data: vec![0xFF, 0xFF],
                        },
                    ],
                },
                BROADCAST_ID,
            ),
            (
                Instruction::BulkRead(vec![
                    BulkReadEntry {
                        id: 1,
                        address: 132,
                        length: 4,
                    },
                    BulkReadEntry {
                        id: 2,
                        address: 70,
                        length: 1,
                    },
                ]),
                BROADCAST_ID,
            ),
            (
                Instruction::FastBulkRead(vec![BulkReadEntry {
                    id: 7,
                    address: 0,
                    length: 147,
                }]),
                BROADCAST_ID,
            ),
            (
                Instruction::BulkWrite(vec![
                    BulkWriteEntry {
                        id: 1,
                        address: 116,
                        data: vec![0, 8, 0, 0],
                    },
                    BulkWriteEntry {
                        id: 2,
                        address: 65,
                        data: vec![1],
                    },
                ]),
                BROADCAST_ID,
            ),
        ];
        for (inst, id) in &all {
            assert_eq!(&round_trip(inst, *id), inst, "{}", inst.name());
        }
    }

    #[test]
    fn validation_errors_are_typed() {
        let mut out = Vec::new();
        assert_eq!(
            Instruction::SyncRead {
                address: 0,
                length: 1,
                ids: vec![1]
            }
            .encode(1, &mut out),
            Err(Error::InvalidId {
                id: 1,
                reason: "sync and bulk instructions go to the broadcast ID 254"
            })
        );
        assert_eq!(
            Instruction::SyncRead {
                address: 0,
                length: 1,
                ids: vec![]
            }
            .encode(BROADCAST_ID, &mut out),
            Err(Error::Malformed {
                instruction: "Sync Read",
                reason: "no servos".into()
            })
        );
        assert_eq!(
            Instruction::SyncRead {
                address: 0,
                length: 1,
                ids: vec![3, 3]
            }
            .encode(BROADCAST_ID, &mut out),
            Err(Error::Malformed {
                instruction: "Sync Read",
                reason: "id 3 appears twice".into()
            })
        );
        assert_eq!(
            Instruction::FastSyncRead {
                address: 0,
                length: 1,
                ids: vec![253]
            }
            .encode(BROADCAST_ID, &mut out),
            Err(Error::InvalidId {
                id: 253,
                reason: "a servo ID is 0..=252"
            })
        );
        assert_eq!(
            Instruction::SyncWrite {
                address: 116,
                length: 4,
                entries: vec![SyncWriteEntry {
                    id: 1,
                    data: vec![1]
                }]
            }
            .encode(BROADCAST_ID, &mut out),
            Err(Error::Malformed {
                instruction: "Sync Write",
                reason: "id 1 has 1 bytes, expected 4".into()
            })
        );
        assert!(out.is_empty());
        let bad = Packet {
            id: 1,
            instruction: 0x77,
            params: vec![],
        };
        assert_eq!(
            Instruction::parse(&bad),
            Err(Error::UnknownInstruction { byte: 0x77 })
        );
        let bad = Packet {
            id: 1,
            instruction: code::READ,
            params: vec![1, 2],
        };
        assert_eq!(
            Instruction::parse(&bad),
            Err(Error::Malformed {
                instruction: "Read",
                reason: "2 parameter bytes, expected 4".into()
            })
        );
    }

    proptest! {
        #[test]
        fn parse_never_panics(inst in any::<u8>(), params in proptest::collection::vec(any::<u8>(), 0..40)) {
            let _ = Instruction::parse(&Packet { id: 1, instruction: inst, params });
        }

        #[test]
        fn write_round_trips(id in 0u8..=252, address in any::<u16>(), data in proptest::collection::vec(any::<u8>(), 1..40)) {
            let inst = Instruction::Write { address, data };
            prop_assert_eq!(round_trip(&inst, id), inst);
        }
    }
}
