//! Read: raw bytes, a typed control-table item, the Hardware Error Status of an alerted servo.

use crate::control_table::{self, Item};
use crate::instruction::Instruction;
use crate::transport::Transport;
use crate::{Error, Result};

use super::Bus;

impl<T: Transport> Bus<T> {
    /// Reads `length` bytes from `address` of one servo.
    ///
    /// # Errors
    /// The errors of a transaction ([`Error::Timeout`], [`Error::Crc`], [`Error::Status`], …).
    pub fn read(&mut self, id: u8, address: u16, length: u16) -> Result<Vec<u8>> {
        let data = self.unicast(
            id,
            &Instruction::Read { address, length },
            usize::from(length),
        )?;
        if address <= control_table::TORQUE_ENABLE.address
            && u32::from(address) + u32::from(length)
                > u32::from(control_table::TORQUE_ENABLE.address)
        {
            let torque = data[usize::from(control_table::TORQUE_ENABLE.address - address)];
            self.torque[usize::from(id)] = Some(torque != 0);
        }
        Ok(data)
    }

    /// Reads one control-table item.
    ///
    /// # Errors
    /// As [`read`](Self::read).
    pub fn read_item(&mut self, id: u8, item: &Item) -> Result<i64> {
        let data = self.read(id, item.address, u16::from(item.size))?;
        item.decode(&data)
    }

    /// The decoded Hardware Error Status of a servo whose replies carried the alert bit, as
    /// [`Error::HardwareAlert`]; `Ok(())` when no alert was seen.
    ///
    /// # Errors
    /// [`Error::HardwareAlert`], and the errors of the read of Hardware Error Status.
    pub fn check_alert(&mut self, id: u8) -> Result<()> {
        if !self.alerts.get(usize::from(id)).copied().unwrap_or(false) {
            return Ok(());
        }
        let hardware_error = self.read_item(id, &control_table::HARDWARE_ERROR_STATUS)? as u8;
        Err(Error::HardwareAlert { id, hardware_error })
    }
}
