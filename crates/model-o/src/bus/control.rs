//! The control instructions: Reboot, Factory Reset, Clear, Control Table Backup.

use crate::Result;
use crate::instruction::{BackupOp, Instruction, ResetScope};
use crate::transport::Transport;

use super::Bus;

impl<T: Transport> Bus<T> {
    /// Reboots a servo: clears a hardware alert; RAM (torque included) returns to its initial
    /// values.
    ///
    /// # Errors
    /// The errors of a transaction.
    pub fn reboot(&mut self, id: u8) -> Result<()> {
        self.unicast(id, &Instruction::Reboot, 0)?;
        self.torque[usize::from(id)] = Some(false);
        self.alerts[usize::from(id)] = false;
        Ok(())
    }

    /// Resets a servo's control table to its factory values.
    ///
    /// # Errors
    /// The errors of a transaction.
    pub fn factory_reset(&mut self, id: u8, scope: ResetScope) -> Result<()> {
        self.unicast(id, &Instruction::FactoryReset(scope), 0)?;
        self.torque[usize::from(id)] = Some(false);
        Ok(())
    }

    /// Resets the multi-turn position of a servo to within one turn.
    ///
    /// # Errors
    /// The errors of a transaction.
    pub fn clear_multi_turn(&mut self, id: u8) -> Result<()> {
        self.unicast(id, &Instruction::ClearMultiTurn, 0).map(drop)
    }

    /// Stores or restores a servo's control table.
    ///
    /// # Errors
    /// The errors of a transaction.
    pub fn control_table_backup(&mut self, id: u8, op: BackupOp) -> Result<()> {
        self.unicast(id, &Instruction::ControlTableBackup(op), 0)?;
        if op == BackupOp::Restore {
            self.torque[usize::from(id)] = None;
        }
        Ok(())
    }
}
