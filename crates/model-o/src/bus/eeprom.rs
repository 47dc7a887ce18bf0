//! The EEPROM guard: writes that touch the EEPROM area are refused unless the servo's torque is
//! known to be off, and the torque state is tracked from the bus's own writes and reads.

use crate::control_table::{self, Area};
use crate::packet::BROADCAST_ID;
use crate::transport::Transport;
use crate::{Error, Result};

use super::Bus;

impl<T: Transport> Bus<T> {
    pub(super) fn ensure_torque_off(&mut self, id: u8, item: &'static str) -> Result<()> {
        if id == BROADCAST_ID {
            return Err(Error::TorqueOn { id, item });
        }
        let known = match self.torque_known(id) {
            Some(t) => t,
            None => self.read_item(id, &control_table::TORQUE_ENABLE)? != 0,
        };
        if known {
            Err(Error::TorqueOn { id, item })
        } else {
            Ok(())
        }
    }

    pub(super) fn eeprom_item_in(address: u16, len: usize) -> Option<&'static str> {
        let end = usize::from(address) + len;
        control_table::ITEMS
            .iter()
            .find(|i| {
                i.area == Area::Eeprom && usize::from(i.address) < end && i.range().end > address
            })
            .map(|i| i.name)
    }

    pub(super) fn note_torque_write(&mut self, id: u8, address: u16, data: &[u8]) {
        let t = control_table::TORQUE_ENABLE.address;
        if address <= t && usize::from(address) + data.len() > usize::from(t) {
            let on = data[usize::from(t - address)] != 0;
            if id == BROADCAST_ID {
                self.torque = [Some(on); 253];
            } else if let Some(slot) = self.torque.get_mut(usize::from(id)) {
                *slot = Some(on);
            }
        }
    }
}
