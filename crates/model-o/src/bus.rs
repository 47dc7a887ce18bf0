//! The client side of a Dynamixel bus: one transaction at a time over a [`Transport`].

use std::time::Instant;

use crate::control_table::{self, Area, Item};
use crate::fast::{self, Expected};
use crate::instruction::{
    BackupOp, BulkReadEntry, BulkWriteEntry, Instruction, ResetScope, SyncWriteEntry,
};
use crate::packet::{BROADCAST_ID, PREFIX_LEN, Packet, wire_len};
use crate::transport::Transport;
use crate::{Decoder, Error, Result, StatusError};

/// What a Ping reply says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PingInfo {
    /// The servo's ID.
    pub id: u8,
    /// Its model number (1020 for the XM430-W350).
    pub model: u16,
    /// Its firmware version.
    pub firmware: u8,
}

/// Counters of a bus's transactions.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BusStats {
    /// Instruction packets sent.
    pub sent: u64,
    /// Status packets accepted.
    pub replies: u64,
    /// Replies that never came (or came incomplete).
    pub timeouts: u64,
    /// Corrupt packets seen (bad CRC, bad stuffing, invalid fields).
    pub corrupt: u64,
    /// Packets ignored: echoes of our instructions, replies from other IDs.
    pub ignored: u64,
}

/// A Dynamixel Protocol 2.0 bus master.
///
/// Every method is one transaction: it sends one instruction packet and waits for the replies it
/// implies, each until its own deadline ([`Transport::reply_timeout`]). A reply carrying an error
/// number is [`Error::Status`]; a reply with only the alert bit set is accepted and the servo is
/// remembered in [`alerts`](Self::alerts) so the caller can read its Hardware Error Status and
/// recover. Multi-servo reads return one result per servo, so one silent servo does not lose the
/// others' data.
///
/// Writes that touch the EEPROM area (addresses below 64) are refused with [`Error::TorqueOn`]
/// unless the servo's torque is known to be off: the bus remembers the torque state from its own
/// writes and reads of Torque Enable, and reads it first when it does not know.
///
/// # Example
/// ```
/// use model_o::{Bus, control_table as ct, emulator::{Emulator, MemoryTransport}};
/// let mut bus = Bus::new(MemoryTransport::new(Emulator::new(&[1, 2, 3, 4])));
/// assert_eq!(bus.ping(1)?.model, 1020);
/// bus.write_item(1, &ct::RETURN_DELAY_TIME, 0)?; // EEPROM: torque is off
/// bus.write_item(1, &ct::TORQUE_ENABLE, 1)?;
/// let present = bus.fast_sync_read(ct::PRESENT_POSITION.address, 4, &[1, 2, 3, 4])?;
/// assert!(present.iter().all(|r| r.is_ok()));
/// # Ok::<(), model_o::Error>(())
/// ```
#[derive(Debug)]
pub struct Bus<T: Transport> {
    transport: T,
    decoder: Decoder,
    tx: Vec<u8>,
    rx: Vec<u8>,
    packet: Packet,
    torque: [Option<bool>; 253],
    alerts: [bool; 253],
    stats: BusStats,
}

impl<T: Transport> Bus<T> {
    /// A bus over `transport`.
    pub fn new(transport: T) -> Self {
        Self {
            transport,
            decoder: Decoder::new(),
            tx: Vec::with_capacity(64),
            rx: vec![0; 1024],
            packet: Packet::default(),
            torque: [None; 253],
            alerts: [false; 253],
            stats: BusStats::default(),
        }
    }

    /// The transport.
    pub fn transport(&self) -> &T {
        &self.transport
    }

    /// The transport, mutably.
    pub fn transport_mut(&mut self) -> &mut T {
        &mut self.transport
    }

    /// Gives the transport back.
    pub fn into_transport(self) -> T {
        self.transport
    }

    /// Transaction counters.
    #[must_use]
    pub fn stats(&self) -> BusStats {
        self.stats
    }

    /// The servos whose last replies carried the alert bit.
    pub fn alerts(&self) -> impl Iterator<Item = u8> + '_ {
        (0u8..=252).filter(|&id| self.alerts[usize::from(id)])
    }

    /// Forgets an alert (after recovering the servo).
    pub fn clear_alert(&mut self, id: u8) {
        if let Some(a) = self.alerts.get_mut(usize::from(id)) {
            *a = false;
        }
    }

    /// What the bus believes of a servo's torque (`None`: unknown).
    #[must_use]
    pub fn torque_known(&self, id: u8) -> Option<bool> {
        self.torque.get(usize::from(id)).copied().flatten()
    }

    fn send(&mut self, id: u8, instruction: &Instruction) -> Result<()> {
        self.tx.clear();
        instruction.encode(id, &mut self.tx)?;
        self.decoder.clear();
        self.transport.send(&self.tx)?;
        self.stats.sent += 1;
        Ok(())
    }

    /// Waits for the status packet of `id`; returns its error byte (data in `self.packet`).
    fn receive_status(&mut self, id: u8, data_len: usize) -> Result<StatusError> {
        let timeout = self.transport.reply_timeout(wire_len(1 + data_len));
        let deadline = Instant::now() + timeout;
        let mut first_error = None;
        loop {
            while let Some(result) = self.decoder.next_into(&mut self.packet) {
                match result {
                    Err(e) => {
                        self.stats.corrupt += 1;
                        first_error.get_or_insert(e);
                    }
                    Ok(()) if self.packet.is_status() && self.packet.id == id => {
                        self.stats.replies += 1;
                        let error = self.packet.status_error().unwrap_or_default();
                        self.note_alert(id, error);
                        return Ok(error);
                    }
                    Ok(()) => self.stats.ignored += 1,
                }
            }
            let n = self.transport.receive(&mut self.rx, deadline)?;
            if n == 0 {
                self.stats.timeouts += 1;
                return Err(first_error.unwrap_or(Error::Timeout {
                    id,
                    timeout_us: timeout.as_micros() as u64,
                    received: self.decoder.pending().len(),
                }));
            }
            let (decoder, rx) = (&mut self.decoder, &self.rx);
            decoder.push(&rx[..n]);
        }
    }

    fn note_alert(&mut self, id: u8, error: StatusError) {
        if let Some(a) = self.alerts.get_mut(usize::from(id)) {
            if error.alert() {
                *a = true;
                // A hardware alert may have switched torque off.
                self.torque[usize::from(id)] = None;
            }
        }
    }

    /// One unicast transaction expecting `data_len` bytes of data back.
    fn unicast(&mut self, id: u8, instruction: &Instruction, data_len: usize) -> Result<Vec<u8>> {
        if id > crate::MAX_ID {
            return Err(Error::InvalidId {
                id,
                reason: "a servo ID is 0..=252",
            });
        }
        self.send(id, instruction)?;
        let error = self.receive_status(id, data_len)?;
        if error.number().is_some() {
            return Err(Error::Status { id, error });
        }
        let data = self.packet.status_data();
        if data.len() != data_len {
            return Err(Error::ReplyLength {
                id,
                expected: data_len,
                found: data.len(),
            });
        }
        Ok(data.to_vec())
    }

    /// Sends a broadcast instruction that has no reply.
    fn broadcast(&mut self, instruction: &Instruction) -> Result<()> {
        self.send(BROADCAST_ID, instruction)
    }

    /// Pings one servo.
    ///
    /// # Errors
    /// [`Error::Timeout`] when nobody answers, and the other errors of a transaction.
    pub fn ping(&mut self, id: u8) -> Result<PingInfo> {
        let data = self.unicast(id, &Instruction::Ping, 3)?;
        Ok(PingInfo {
            id,
            model: u16::from_le_bytes([data[0], data[1]]),
            firmware: data[2],
        })
    }

    /// Pings every servo at once and collects the replies that arrive before the deadline
    /// (sized for all 253 IDs).
    ///
    /// # Errors
    /// [`Error::Io`] from the transport.
    pub fn broadcast_ping(&mut self) -> Result<Vec<PingInfo>> {
        self.send(BROADCAST_ID, &Instruction::Ping)?;
        let timeout = self.transport.reply_timeout(253 * wire_len(4));
        let deadline = Instant::now() + timeout;
        let mut found = Vec::new();
        loop {
            while let Some(result) = self.decoder.next_into(&mut self.packet) {
                match result {
                    Ok(()) if self.packet.is_status() && self.packet.status_data().len() == 3 => {
                        let d = self.packet.status_data();
                        let info = PingInfo {
                            id: self.packet.id,
                            model: u16::from_le_bytes([d[0], d[1]]),
                            firmware: d[2],
                        };
                        if !found.iter().any(|f: &PingInfo| f.id == info.id) {
                            found.push(info);
                        }
                    }
                    Ok(()) => self.stats.ignored += 1,
                    Err(_) => self.stats.corrupt += 1,
                }
            }
            let n = self.transport.receive(&mut self.rx, deadline)?;
            if n == 0 {
                break;
            }
            let (decoder, rx) = (&mut self.decoder, &self.rx);
            decoder.push(&rx[..n]);
        }
        found.sort_by_key(|f| f.id);
        Ok(found)
    }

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

    fn ensure_torque_off(&mut self, id: u8, item: &'static str) -> Result<()> {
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

    fn eeprom_item_in(address: u16, len: usize) -> Option<&'static str> {
        let end = usize::from(address) + len;
        control_table::ITEMS
            .iter()
            .find(|i| {
                i.area == Area::Eeprom && usize::from(i.address) < end && i.range().end > address
            })
            .map(|i| i.name)
    }

    fn note_torque_write(&mut self, id: u8, address: u16, data: &[u8]) {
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

    /// Writes `data` at `address` of one servo (or all, with the broadcast ID: then no reply is
    /// awaited). Refused before sending when it touches EEPROM while torque may be on.
    ///
    /// # Errors
    /// [`Error::TorqueOn`], and the errors of a transaction.
    pub fn write(&mut self, id: u8, address: u16, data: &[u8]) -> Result<()> {
        if let Some(item) = Self::eeprom_item_in(address, data.len()) {
            self.ensure_torque_off(id, item)?;
        }
        let instruction = Instruction::Write {
            address,
            data: data.to_vec(),
        };
        if id == BROADCAST_ID {
            self.broadcast(&instruction)?;
        } else {
            self.unicast(id, &instruction, 0)?;
        }
        self.note_torque_write(id, address, data);
        Ok(())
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
        let instruction = Instruction::RegWrite {
            address,
            data: data.to_vec(),
        };
        if id == BROADCAST_ID {
            self.broadcast(&instruction)
        } else {
            self.unicast(id, &instruction, 0).map(drop)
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

    /// Writes the same range on several servos (no reply).
    ///
    /// # Errors
    /// [`Error::Malformed`] for entries of the wrong length; [`Error::TorqueOn`] for an EEPROM
    /// range while some servo's torque may be on; transport errors.
    pub fn sync_write(&mut self, address: u16, length: u16, entries: &[(u8, &[u8])]) -> Result<()> {
        if let Some(item) = Self::eeprom_item_in(address, usize::from(length)) {
            for (id, _) in entries {
                self.ensure_torque_off(*id, item)?;
            }
        }
        let instruction = Instruction::SyncWrite {
            address,
            length,
            entries: entries
                .iter()
                .map(|(id, data)| SyncWriteEntry {
                    id: *id,
                    data: data.to_vec(),
                })
                .collect(),
        };
        self.broadcast(&instruction)?;
        for (id, data) in entries {
            self.note_torque_write(*id, address, data);
        }
        Ok(())
    }

    /// Writes a different range on each servo (no reply).
    ///
    /// # Errors
    /// As [`sync_write`](Self::sync_write).
    pub fn bulk_write(&mut self, entries: &[BulkWriteEntry]) -> Result<()> {
        for e in entries {
            if let Some(item) = Self::eeprom_item_in(e.address, e.data.len()) {
                self.ensure_torque_off(e.id, item)?;
            }
        }
        self.broadcast(&Instruction::BulkWrite(entries.to_vec()))?;
        for e in entries {
            self.note_torque_write(e.id, e.address, &e.data);
        }
        Ok(())
    }

    /// Collects one status packet per expected servo, in whatever order they come, until all
    /// have come or the deadline for all of them has passed.
    fn collect_each(&mut self, expected: &[Expected]) -> Result<Vec<Result<Vec<u8>>>> {
        let total: usize = expected
            .iter()
            .map(|e| wire_len(1 + usize::from(e.length)))
            .sum();
        let timeout = self.transport.reply_timeout(total);
        let deadline = Instant::now() + timeout;
        let mut slots: Vec<Option<Result<Vec<u8>>>> = vec![None; expected.len()];
        let mut first_error = None;
        let mut missing = expected.len();
        while missing > 0 {
            while let Some(result) = self.decoder.next_into(&mut self.packet) {
                match result {
                    Err(e) => {
                        self.stats.corrupt += 1;
                        first_error.get_or_insert(e);
                    }
                    Ok(()) if self.packet.is_status() => {
                        let id = self.packet.id;
                        let Some(k) = expected.iter().position(|e| e.id == id) else {
                            self.stats.ignored += 1;
                            continue;
                        };
                        if slots[k].is_some() {
                            self.stats.ignored += 1;
                            continue;
                        }
                        self.stats.replies += 1;
                        let error = self.packet.status_error().unwrap_or_default();
                        self.note_alert(id, error);
                        let data = self.packet.status_data();
                        let want = usize::from(expected[k].length);
                        slots[k] = Some(if error.number().is_some() {
                            Err(Error::Status { id, error })
                        } else if data.len() != want {
                            Err(Error::ReplyLength {
                                id,
                                expected: want,
                                found: data.len(),
                            })
                        } else {
                            Ok(data.to_vec())
                        });
                        missing -= 1;
                    }
                    Ok(()) => self.stats.ignored += 1,
                }
            }
            if missing == 0 {
                break;
            }
            let n = self.transport.receive(&mut self.rx, deadline)?;
            if n == 0 {
                self.stats.timeouts += 1;
                break;
            }
            let (decoder, rx) = (&mut self.decoder, &self.rx);
            decoder.push(&rx[..n]);
        }
        let timeout_us = timeout.as_micros() as u64;
        let received = self.decoder.pending().len();
        Ok(slots
            .into_iter()
            .zip(expected)
            .map(|(slot, e)| {
                slot.unwrap_or_else(|| {
                    Err(first_error.clone().unwrap_or(Error::Timeout {
                        id: e.id,
                        timeout_us,
                        received,
                    }))
                })
            })
            .collect())
    }

    /// Reads the same range from several servos, each replying in turn. One result per servo.
    ///
    /// # Errors
    /// The outer error: the request could not be encoded or sent.
    pub fn sync_read(
        &mut self,
        address: u16,
        length: u16,
        ids: &[u8],
    ) -> Result<Vec<Result<Vec<u8>>>> {
        self.send(
            BROADCAST_ID,
            &Instruction::SyncRead {
                address,
                length,
                ids: ids.to_vec(),
            },
        )?;
        let expected = expected_same(ids, length);
        self.collect_each(&expected)
    }

    /// Reads a different range from each servo, each replying in turn. One result per servo.
    ///
    /// # Errors
    /// As [`sync_read`](Self::sync_read).
    pub fn bulk_read(&mut self, entries: &[BulkReadEntry]) -> Result<Vec<Result<Vec<u8>>>> {
        self.send(BROADCAST_ID, &Instruction::BulkRead(entries.to_vec()))?;
        let expected = expected_of(entries);
        self.collect_each(&expected)
    }

    /// Reads the same range from several servos in one combined reply. One result per servo;
    /// a truncated reply still gives the servos before the break.
    ///
    /// # Errors
    /// As [`sync_read`](Self::sync_read).
    pub fn fast_sync_read(
        &mut self,
        address: u16,
        length: u16,
        ids: &[u8],
    ) -> Result<Vec<Result<Vec<u8>>>> {
        self.send(
            BROADCAST_ID,
            &Instruction::FastSyncRead {
                address,
                length,
                ids: ids.to_vec(),
            },
        )?;
        let expected = expected_same(ids, length);
        self.collect_fast(&expected)
    }

    /// Reads a different range from each servo in one combined reply. One result per servo.
    ///
    /// # Errors
    /// As [`sync_read`](Self::sync_read).
    pub fn fast_bulk_read(&mut self, entries: &[BulkReadEntry]) -> Result<Vec<Result<Vec<u8>>>> {
        self.send(BROADCAST_ID, &Instruction::FastBulkRead(entries.to_vec()))?;
        let expected = expected_of(entries);
        self.collect_fast(&expected)
    }

    fn collect_fast(&mut self, expected: &[Expected]) -> Result<Vec<Result<Vec<u8>>>> {
        let total = PREFIX_LEN + fast::reply_length(expected);
        let timeout = self.transport.reply_timeout(total);
        let deadline = Instant::now() + timeout;
        let mut first_error = None;
        let raw: Vec<u8> = loop {
            let mut done = None;
            while let Some(result) = self.decoder.next_into(&mut self.packet) {
                match result {
                    Ok(()) if self.packet.is_fast_status() => {
                        let mut raw = Vec::with_capacity(total);
                        self.packet.encode(&mut raw)?;
                        done = Some(raw);
                        break;
                    }
                    Ok(()) => self.stats.ignored += 1,
                    Err(e) => {
                        self.stats.corrupt += 1;
                        first_error.get_or_insert(e);
                    }
                }
            }
            if let Some(raw) = done {
                self.stats.replies += 1;
                break raw;
            }
            let n = self.transport.receive(&mut self.rx, deadline)?;
            if n == 0 {
                self.stats.timeouts += 1;
                // Salvage the blocks of a truncated reply.
                break self.decoder.pending().to_vec();
            }
            let (decoder, rx) = (&mut self.decoder, &self.rx);
            decoder.push(&rx[..n]);
        };
        let timeout_us = timeout.as_micros() as u64;
        let parsed = match fast::parse(&raw, expected) {
            Ok(p) => p,
            Err(_) => {
                let e = first_error.unwrap_or(Error::Timeout {
                    id: BROADCAST_ID,
                    timeout_us,
                    received: raw.len(),
                });
                return Ok(expected.iter().map(|_| Err(e.clone())).collect());
            }
        };
        let mut out = Vec::with_capacity(expected.len());
        for (e, r) in expected.iter().zip(parsed) {
            out.push(match r {
                Ok((error, data)) => {
                    self.note_alert(e.id, error);
                    if error.number().is_some() {
                        Err(Error::Status { id: e.id, error })
                    } else {
                        Ok(data.to_vec())
                    }
                }
                Err(Error::Timeout { id, received, .. }) => Err(Error::Timeout {
                    id,
                    timeout_us,
                    received,
                }),
                Err(other) => Err(other),
            });
        }
        Ok(out)
    }
}

/// The replies a sync read expects: `length` bytes from each of `ids`.
fn expected_same(ids: &[u8], length: u16) -> Vec<Expected> {
    ids.iter().map(|&id| Expected { id, length }).collect()
}

/// The replies a bulk read expects: one per entry, of its length.
fn expected_of(entries: &[BulkReadEntry]) -> Vec<Expected> {
    entries
        .iter()
        .map(|e| Expected {
            id: e.id,
            length: e.length,
        })
        .collect()
}
