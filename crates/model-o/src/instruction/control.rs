//! The instructions without data: Ping, Action, Reboot, Factory Reset, Clear (multi-turn) and
//! Control Table Backup, with their option bytes and signatures.

use super::{Instruction, code, malformed};
use crate::Result;
use crate::packet::Sink;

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

    fn from_byte(byte: u8) -> Option<Self> {
        match byte {
            0xFF => Some(Self::All),
            0x01 => Some(Self::ExceptId),
            0x02 => Some(Self::ExceptIdAndBaud),
            _ => None,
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

impl BackupOp {
    fn byte(self) -> u8 {
        match self {
            Self::Store => 0x01,
            Self::Restore => 0x02,
        }
    }

    fn from_byte(byte: u8) -> Option<Self> {
        match byte {
            0x01 => Some(Self::Store),
            0x02 => Some(Self::Restore),
            _ => None,
        }
    }
}

/// The signature that must follow the Clear option byte ("DXL\"").
pub const CLEAR_SIGNATURE: [u8; 4] = [0x44, 0x58, 0x4C, 0x22];
/// The signature that must follow the Control Table Backup option byte ("CTRL").
pub const BACKUP_SIGNATURE: [u8; 4] = [0x43, 0x54, 0x52, 0x4C];

/// Factory Reset's parameter: the scope byte.
pub(crate) fn put_factory_reset(out: &mut impl Sink, scope: ResetScope) {
    out.put(scope.byte());
}

/// Clear's parameters: option 0x01 (multi-turn) and the signature.
pub(crate) fn put_clear(out: &mut impl Sink) {
    out.put(0x01);
    out.put_all(&CLEAR_SIGNATURE);
}

/// Control Table Backup's parameters: the direction and the signature.
pub(crate) fn put_backup(out: &mut impl Sink, op: BackupOp) {
    out.put(op.byte());
    out.put_all(&BACKUP_SIGNATURE);
}

/// Parses the parameters of an instruction of this file (`instruction` is its byte).
pub(super) fn parse(instruction: u8, p: &[u8], name: &'static str) -> Result<Instruction> {
    let need = |n: usize| super::need(name, p, n);
    Ok(match instruction {
        code::PING => Instruction::Ping,
        code::ACTION => Instruction::Action,
        code::REBOOT => Instruction::Reboot,
        code::FACTORY_RESET => {
            need(1)?;
            Instruction::FactoryReset(
                ResetScope::from_byte(p[0])
                    .ok_or_else(|| malformed(name, format!("option {:#04x}", p[0])))?,
            )
        }
        code::CLEAR => {
            need(5)?;
            if p[0] != 0x01 || p[1..] != CLEAR_SIGNATURE {
                return Err(malformed(name, "option or signature"));
            }
            Instruction::ClearMultiTurn
        }
        _ => {
            // code::CONTROL_TABLE_BACKUP, the only other instruction of this file.
            need(5)?;
            if p[1..] != BACKUP_SIGNATURE {
                return Err(malformed(name, "signature"));
            }
            Instruction::ControlTableBackup(
                BackupOp::from_byte(p[0])
                    .ok_or_else(|| malformed(name, format!("option {:#04x}", p[0])))?,
            )
        }
    })
}
