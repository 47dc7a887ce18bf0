//! Write (raw, typed, an ID change), Reg Write and Action, Sync Write and Bulk Write.

use crate::control_table::{self, Item};
use crate::instruction::{self, BulkWriteEntry, Instruction, SyncWriteEntry, code};
use crate::packet::BROADCAST_ID;
use crate::transport::Transport;
use crate::{Error, Result};

use super::{Bus, servo_id};

impl<T: Transport> Bus<T> {
    /// Writes `data` at `address` of one servo (or all, with the broadcast ID: then no reply is
    /// awaited). Refused before sending when it touches EEPROM while torque may be on.
    ///
    /// # Errors
    /// [`Error::TorqueOn`], and the errors of a transaction.
    pub fn write(&mut self, id: u8, address: u16, data: &[u8]) -> Result<()> {
        if let Some(item) = Self::eeprom_item_in(address, data.len()) {
            self.ensure_torque_off(id, item)?;
        }
        if id != BROADCAST_ID {
            servo_id(id)?;
        }
        self.encode_request(id, code::WRITE, |s| {
            instruction::put_write(s, address, data);
            Ok(())
        })?;
        if id == BROADCAST_ID {
            self.transmit_request()?;
            self.note_torque_write(id, address, data);
            return Ok(());
        }
        // A write of the ID is answered by the servo under its new ID.
        let id_address = control_table::ID.address;
        let reply_id = if address <= id_address
            && usize::from(address) + data.len() > usize::from(id_address)
        {
            data[usize::from(id_address - address)]
        } else {
            id
        };
        self.unicast_from(id, reply_id, 0)?;
        self.note_torque_write(id, address, data);
        if reply_id != id {
            let (old, new) = (usize::from(id), usize::from(reply_id));
            self.torque[new] = self.torque[old];
            self.alerts[new] = self.alerts[old];
            self.torque[old] = None;
            self.alerts[old] = false;
            self.late[old] = 0;
            self.fresh[old] = true;
        }
        Ok(())
    }

    /// Moves servo `id` to `new_id`, after checking with a ping that no servo answers at
    /// `new_id` (two servos with one ID cannot be told apart, nor separated but by unplugging
    /// one). Torque must be off (ID is an EEPROM item).
    ///
    /// # Errors
    /// [`Error::IdInUse`] when a servo answers at `new_id`; [`Error::InvalidId`]; the errors of
    /// [`write`](Self::write).
    pub fn change_id(&mut self, id: u8, new_id: u8) -> Result<()> {
        if new_id > crate::MAX_ID {
            return Err(Error::InvalidId {
                id: new_id,
                reason: "a servo ID is 0..=252",
            });
        }
        if new_id == id {
            return Ok(());
        }
        match self.ping(new_id) {
            Ok(info) => {
                return Err(Error::IdInUse {
                    id: new_id,
                    model: info.model,
                });
            }
            Err(Error::Timeout { .. }) => {}
            Err(e) => return Err(e),
        }
        self.write(id, control_table::ID.address, &[new_id])
    }

    /// Writes one control-table item, checked against its access and range before sending.
    ///
    /// # Errors
    /// [`Error::ReadOnly`], [`Error::OutOfRange`], [`Error::TorqueOn`], and the errors of a
    /// transaction.
    pub fn write_item(&mut self, id: u8, item: &Item, value: i64) -> Result<()> {
        let bytes = item.encode(value)?;
        self.write(id, item.address, &bytes)
    }

    /// Registers a write to be executed by [`action`](Self::action).
    ///
    /// # Errors
    /// As [`write`](Self::write).
    pub fn reg_write(&mut self, id: u8, address: u16, data: &[u8]) -> Result<()> {
        if let Some(item) = Self::eeprom_item_in(address, data.len()) {
            self.ensure_torque_off(id, item)?;
        }
        if id != BROADCAST_ID {
            servo_id(id)?;
        }
        self.encode_request(id, code::REG_WRITE, |s| {
            instruction::put_write(s, address, data);
            Ok(())
        })?;
        if id == BROADCAST_ID {
            self.transmit_request()
        } else {
            self.unicast_from(id, id, 0).map(drop)
        }
    }

    /// Executes registered writes (broadcast: no reply).
    ///
    /// # Errors
    /// The errors of a transaction.
    pub fn action(&mut self, id: u8) -> Result<()> {
        self.torque = [None; 253];
        if id == BROADCAST_ID {
            self.broadcast(&Instruction::Action)
        } else {
            self.unicast(id, &Instruction::Action, 0).map(drop)
        }
    }

    /// Writes the same range on several servos (no reply).
    ///
    /// The entries' data is any byte container ([`SyncWriteEntry`]'s `D`): arrays such as
    /// `i32::to_le_bytes()` or slices make a Sync Write that allocates nothing.
    ///
    /// # Example
    /// ```
    /// use model_o::{Bus, SyncWriteEntry, control_table as ct, emulator::{Emulator, MemoryTransport}};
    /// let mut bus = Bus::new(MemoryTransport::new(Emulator::new(&[1, 2])));
    /// let goals = [SyncWriteEntry::new(1, 1000i32.to_le_bytes()), SyncWriteEntry::new(2, 3000i32.to_le_bytes())];
    /// bus.sync_write(ct::GOAL_POSITION.address, 4, &goals)?;
    /// assert_eq!(bus.read_item(2, &ct::GOAL_POSITION)?, 3000);
    /// # Ok::<(), model_o::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::Malformed`] for entries of the wrong length; [`Error::TorqueOn`] for an EEPROM
    /// range while some servo's torque may be on; transport errors.
    pub fn sync_write<D: AsRef<[u8]>>(
        &mut self,
        address: u16,
        length: u16,
        entries: &[SyncWriteEntry<D>],
    ) -> Result<()> {
        if let Some(item) = Self::eeprom_item_in(address, usize::from(length)) {
            for e in entries {
                self.ensure_torque_off(e.id, item)?;
            }
        }
        self.encode_request(BROADCAST_ID, code::SYNC_WRITE, |s| {
            instruction::put_sync_write(s, address, length, entries)
        })?;
        self.transmit_request()?;
        for e in entries {
            self.note_torque_write(e.id, address, e.data.as_ref());
        }
        Ok(())
    }

    /// Writes a different range on each servo (no reply).
    ///
    /// # Errors
    /// As [`sync_write`](Self::sync_write).
    pub fn bulk_write<D: AsRef<[u8]>>(&mut self, entries: &[BulkWriteEntry<D>]) -> Result<()> {
        for e in entries {
            if let Some(item) = Self::eeprom_item_in(e.address, e.data.as_ref().len()) {
                self.ensure_torque_off(e.id, item)?;
            }
        }
        self.encode_request(BROADCAST_ID, code::BULK_WRITE, |s| {
            instruction::put_bulk_write(s, entries)
        })?;
        self.transmit_request()?;
        for e in entries {
            self.note_torque_write(e.id, e.address, e.data.as_ref());
        }
        Ok(())
    }
}
