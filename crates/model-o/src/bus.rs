//! The client side of a Dynamixel bus: one transaction at a time over a [`Transport`].

use std::time::{Duration, Instant};

use crate::control_table::{self, Area, Item};
use crate::fast::{self, Expected};
use crate::instruction::{
    self, BackupOp, BulkReadEntry, BulkWriteEntry, Instruction, ResetScope, SyncWriteEntry, code,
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
    /// Packets ignored: echoes of our instructions, replies from other IDs, late replies.
    pub ignored: u64,
    /// Resynchronising requests sent (see [`Bus`], *Reply attribution*).
    pub fences: u64,
}

/// What a broadcast ping found, and how many replies could not be read.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Scan {
    /// The servos that answered with a readable reply, by ID.
    pub found: Vec<PingInfo>,
    /// Replies that came but could not be read (bad CRC, cut short, malformed): each may be a
    /// servo missing from `found`.
    pub unreadable: usize,
}

/// Lengths of replies that may still arrive late from one servo, as a bit set: bit `n` for a
/// status packet with `n` data bytes (`n` < 63), bit 63 for any longer one. 0: none.
type LateSet = u64;

fn bit(len: usize) -> LateSet {
    if len < 63 { 1 << len } else { 1 << 63 }
}

/// What may still come from a servo this bus has not talked to yet: any reply from an earlier
/// process, except one of 3 data bytes (no control-table item is 3 bytes long; a ping reply is)
/// — the one assumption the attribution makes about other processes.
const FRESH: LateSet = !(1 << 3);

/// The data lengths tried, in order, for a resynchronising request: a ping (3 bytes) first, then
/// reads of `k` bytes from address 0.
const FENCE_LENGTHS: [usize; 62] = {
    let mut out = [0usize; 62];
    out[0] = 3;
    let mut i = 1;
    let mut k = 1;
    while i < 62 {
        if k != 3 {
            out[i] = k;
            i += 1;
        }
        k += 1;
    }
    out
};

/// Resynchronising requests tried before a transaction is refused as unattributable.
const MAX_FENCES: usize = 2;

/// A servo's place in a multi-servo read.
#[derive(Debug)]
enum Slot {
    /// Its reply is awaited.
    Pending,
    /// Its result has been given to the caller.
    Reported,
    /// Refused before sending (it could not be resynchronised); reported once the request is out.
    Refused(Error),
}

/// How a transaction's wait ended, and whether anything but the awaited reply came.
struct Wait {
    result: Result<StatusError>,
    /// A status packet that was not the reply, a corrupt packet, or a reply cut short came.
    noisy: bool,
}

/// A Dynamixel Protocol 2.0 bus master.
///
/// Every method is one transaction: it sends one instruction packet and waits for the replies it
/// implies, each until its own deadline ([`Transport::reply_timeout`]). A reply carrying an error
/// number is [`Error::Status`]; a reply with only the alert bit set is accepted and the servo is
/// remembered in [`alerts`](Self::alerts) so the caller can read its Hardware Error Status and
/// recover. Multi-servo reads give one result per servo, so one silent servo does not lose the
/// others' data: to a callback ([`sync_read_cb`](Self::sync_read_cb) and its siblings), which
/// allocates nothing once the bus's buffers have grown to the read, or collected into a `Vec`
/// ([`sync_read`](Self::sync_read), …).
///
/// **Reply attribution.** A Protocol 2.0 status packet does not say which request it answers, so
/// a late reply to one request would look like the reply to the next. The bus makes that
/// impossible by construction: for every servo it keeps the set of reply shapes (data lengths)
/// that may still be on their way — after a timeout, a corrupt or cut reply, and for every servo
/// a fresh bus has not talked to yet. A request is sent only when its reply's length is not in
/// that set; otherwise the bus first sends a resynchronising request (a ping, or a read of a
/// length not in the set) and waits, several reply timeouts, for its reply, dropping everything
/// before it: a servo answers in order, so once that reply is in nothing older can follow.
/// Replies of a length in the set are dropped as late; a reply of a length nobody asked for is
/// [`Error::ReplyLength`]; when the line cannot be resynchronised the request is refused with
/// [`Error::Unattributed`] and nothing is taken as data. After a failed unicast transaction the
/// bus resynchronises at once, so a late reply is drained before the call returns. Fast Sync
/// Read and Fast Bulk Read replies (ID 254) are handled alike: after a failed one, the next is
/// preceded by a resynchronising request to the last servo of the failed one. The transport
/// discards pending input before each send.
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
    /// A request encoded (and so validated) before the resynchronising requests it may need,
    /// which go through `tx`.
    request: Vec<u8>,
    rx: Vec<u8>,
    packet: Packet,
    /// Scratch of the multi-servo reads: what each servo's reply holds, where each servo stands,
    /// the combined reply of a fast read. Their capacity is kept, so a control loop that repeats
    /// the same reads allocates nothing after its first cycle.
    expected: Vec<Expected>,
    slots: Vec<Slot>,
    raw: Vec<u8>,
    torque: [Option<bool>; 253],
    alerts: [bool; 253],
    late: [LateSet; 253],
    /// Servos this bus has not yet heard from in step (see [`FRESH`]).
    fresh: [bool; 253],
    /// The last servo of a fast read whose combined reply may still come (`Some(BROADCAST_ID)`:
    /// unknown, on a fresh bus).
    fast_late: Option<u8>,
    stats: BusStats,
}

impl<T: Transport> Bus<T> {
    /// A bus over `transport`.
    pub fn new(transport: T) -> Self {
        Self {
            transport,
            decoder: Decoder::new(),
            tx: Vec::with_capacity(64),
            request: Vec::with_capacity(64),
            rx: vec![0; 1024],
            packet: Packet::default(),
            expected: Vec::new(),
            slots: Vec::new(),
            raw: Vec::new(),
            torque: [None; 253],
            alerts: [false; 253],
            late: [0; 253],
            fresh: [true; 253],
            fast_late: Some(BROADCAST_ID),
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
        self.transmit()
    }

    /// Sends the packet in `tx`.
    fn transmit(&mut self) -> Result<()> {
        self.decoder.clear();
        self.transport.send(&self.tx)?;
        self.stats.sent += 1;
        Ok(())
    }

    /// Sends the packet in `request` (encoded before any resynchronising request).
    fn transmit_request(&mut self) -> Result<()> {
        std::mem::swap(&mut self.tx, &mut self.request);
        self.transmit()
    }

    /// Encodes the request `code` for `id` into `request`, validating it before anything is
    /// sent.
    fn encode_request(
        &mut self,
        id: u8,
        code: u8,
        body: impl FnOnce(&mut crate::packet::Stuffed<'_>) -> Result<()>,
    ) -> Result<()> {
        self.request.clear();
        instruction::encode_with(id, code, &mut self.request, body)
    }

    /// Waits for the status packet of `id` answering a request whose successful reply carries
    /// `data_len` bytes; returns its error byte (data in `self.packet`). Replies of a length
    /// that may still come late are dropped; a fence accepts only its exact reply.
    fn await_status(&mut self, id: u8, data_len: usize, fence: bool) -> Wait {
        let late = self.late_set(id);
        let timeout = self.transport.reply_timeout(wire_len(1 + data_len));
        let window = if fence {
            (timeout * 4).max(Duration::from_millis(50))
        } else {
            timeout
        };
        let deadline = Instant::now() + window;
        let mut first_error = None;
        let mut noisy = false;
        loop {
            while let Some(result) = self.decoder.next_into(&mut self.packet) {
                match result {
                    Err(e) => {
                        self.stats.corrupt += 1;
                        noisy = true;
                        first_error.get_or_insert(e);
                    }
                    Ok(()) if self.packet.is_status() && self.packet.id == id => {
                        let len = self.packet.status_data().len();
                        let error = self.packet.status_error().unwrap_or_default();
                        let refused = error.number().is_some();
                        let ours = if fence {
                            len == data_len && !refused
                        } else {
                            (len == data_len && (!refused || data_len == 0))
                                || (len == 0 && refused && late & bit(0) == 0)
                        };
                        if ours {
                            self.stats.replies += 1;
                            self.note_alert(id, error);
                            return Wait {
                                result: Ok(error),
                                noisy,
                            };
                        }
                        noisy = true;
                        if fence || late & bit(len) != 0 {
                            // A late reply to an earlier request: dropped.
                            self.stats.ignored += 1;
                            continue;
                        }
                        self.stats.replies += 1;
                        return Wait {
                            result: Err(Error::ReplyLength {
                                id,
                                expected: data_len,
                                found: len,
                            }),
                            noisy,
                        };
                    }
                    Ok(()) => {
                        if self.packet.is_status() {
                            noisy = true;
                        }
                        self.stats.ignored += 1;
                    }
                }
            }
            let n = match self.transport.receive(&mut self.rx, deadline) {
                Ok(n) => n,
                Err(e) => {
                    return Wait {
                        result: Err(e),
                        noisy: true,
                    };
                }
            };
            if n == 0 {
                self.stats.timeouts += 1;
                let received = self.decoder.pending().len();
                noisy |= received > 0;
                return Wait {
                    result: Err(first_error.unwrap_or(Error::Timeout {
                        id,
                        timeout_us: window.as_micros() as u64,
                        received,
                    })),
                    noisy,
                };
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

    /// The replies that may still come late from `id`: its own requests' and, on a fresh bus,
    /// an earlier process's.
    fn late_set(&self, id: u8) -> LateSet {
        let i = usize::from(id);
        match (self.late.get(i), self.fresh.get(i)) {
            (Some(&l), Some(&fresh)) => l | if fresh { FRESH } else { 0 },
            _ => 0,
        }
    }

    /// The servo's reply is in: nothing older can follow it.
    fn synced(&mut self, id: u8) {
        if let Some(l) = self.late.get_mut(usize::from(id)) {
            *l = 0;
            self.fresh[usize::from(id)] = false;
        }
        if self.fast_late == Some(id) {
            self.fast_late = None;
        }
    }

    /// A request's reply (of `data_len` bytes, or an error reply) did not come as expected: it
    /// may still come.
    fn unsynced(&mut self, id: u8, data_len: usize) {
        if let Some(l) = self.late.get_mut(usize::from(id)) {
            *l |= bit(data_len) | bit(0);
        }
    }

    /// Sends one resynchronising request to `id` and waits for its reply, dropping everything
    /// before it. `Ok(true)` when the reply came (the servo is in step again) or nothing at all
    /// came for the whole window (the line is quiet: nothing older is on its way).
    fn fence(&mut self, id: u8) -> Result<bool> {
        // Our own outstanding replies only: a ping (3 bytes) is tried first, which a fresh bus
        // can tell from an earlier process's replies (see `FRESH`).
        let late = self.late[usize::from(id)];
        let Some(&k) = FENCE_LENGTHS.iter().find(|&&k| late & bit(k) == 0) else {
            return Ok(false);
        };
        let instruction = if k == 3 {
            Instruction::Ping
        } else {
            Instruction::Read {
                address: 0,
                length: k as u16,
            }
        };
        self.send(id, &instruction)?;
        self.stats.fences += 1;
        let wait = self.await_status(id, k, true);
        match wait.result {
            Ok(_) => {
                self.synced(id);
                Ok(true)
            }
            Err(e @ Error::Io { .. }) => Err(e),
            Err(_) => {
                let l = &mut self.late[usize::from(id)];
                if wait.noisy {
                    *l |= bit(k);
                } else {
                    // Nothing at all came for several reply timeouts: whatever was on its way has
                    // been dropped; only this request's own reply may still come.
                    *l = bit(k);
                    self.fresh[usize::from(id)] = false;
                }
                Ok(!wait.noisy)
            }
        }
    }

    /// Makes sure a reply of `data_len` bytes from `id` can be told from any late one,
    /// resynchronising first when it cannot.
    fn prepare(&mut self, id: u8, data_len: usize) -> Result<()> {
        if id > crate::MAX_ID {
            return Err(Error::InvalidId {
                id,
                reason: "a servo ID is 0..=252",
            });
        }
        let blocks = |late: LateSet| late & bit(data_len) != 0;
        for _ in 0..MAX_FENCES {
            if !blocks(self.late_set(id)) {
                return Ok(());
            }
            self.fence(id)?;
        }
        if blocks(self.late_set(id)) {
            return Err(Error::Unattributed {
                id,
                reason: "a late reply of the same length may still come and the line did not resynchronise",
            });
        }
        Ok(())
    }

    /// One unicast transaction expecting `data_len` bytes of data back.
    fn unicast(&mut self, id: u8, instruction: &Instruction, data_len: usize) -> Result<Vec<u8>> {
        servo_id(id)?;
        self.request.clear();
        instruction.encode(id, &mut self.request)?;
        self.unicast_from(id, id, data_len)
    }

    /// One unicast transaction, the request in `request`, to `id` whose reply comes from
    /// `reply_id` (another ID only when the request changes the servo's ID).
    fn unicast_from(&mut self, id: u8, reply_id: u8, data_len: usize) -> Result<Vec<u8>> {
        for i in [id, reply_id] {
            if i > crate::MAX_ID {
                return Err(Error::InvalidId {
                    id: i,
                    reason: "a servo ID is 0..=252",
                });
            }
        }
        self.prepare(id, data_len)?;
        if reply_id != id {
            self.prepare(reply_id, data_len)?;
        }
        self.transmit_request()?;
        let wait = self.await_status(reply_id, data_len, false);
        let error = match wait.result {
            Ok(error) => {
                self.synced(reply_id);
                error
            }
            Err(e) => {
                self.unsynced(reply_id, data_len);
                if !matches!(e, Error::Io { .. }) {
                    // Drain now, so a late reply is not left for the next request (or process).
                    self.fence(reply_id)?;
                }
                return Err(e);
            }
        };
        if error.number().is_some() {
            return Err(Error::Status {
                id: reply_id,
                error,
            });
        }
        Ok(self.packet.status_data().to_vec())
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
        self.scan().map(|s| s.found)
    }

    /// Like [`broadcast_ping`](Self::broadcast_ping), and counts the replies that came but could
    /// not be read (bad CRC, cut short), so a caller can say that servos may be missing.
    ///
    /// # Errors
    /// [`Error::Io`] from the transport.
    pub fn scan(&mut self) -> Result<Scan> {
        self.send(BROADCAST_ID, &Instruction::Ping)?;
        let timeout = self.transport.reply_timeout(253 * wire_len(4));
        let deadline = Instant::now() + timeout;
        let mut scan = Scan::default();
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
                        let error = self.packet.status_error().unwrap_or_default();
                        self.note_alert(info.id, error);
                        if !scan.found.iter().any(|f: &PingInfo| f.id == info.id) {
                            scan.found.push(info);
                        }
                    }
                    Ok(()) if self.packet.is_status() => {
                        self.stats.ignored += 1;
                        scan.unreadable += 1;
                    }
                    Ok(()) => self.stats.ignored += 1,
                    Err(_) => {
                        self.stats.corrupt += 1;
                        scan.unreadable += 1;
                    }
                }
            }
            let n = self.transport.receive(&mut self.rx, deadline)?;
            if n == 0 {
                if !self.decoder.pending().is_empty() {
                    // A reply cut short at the end.
                    scan.unreadable += 1;
                }
                break;
            }
            let (decoder, rx) = (&mut self.decoder, &self.rx);
            decoder.push(&rx[..n]);
        }
        scan.found.sort_by_key(|f| f.id);
        Ok(scan)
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

    /// Reads the same range from several servos, each replying in turn, and calls `on_reply`
    /// once per servo with its ID and its data or why it has none. Nothing is allocated once
    /// the bus has served a read of this size (the data is lent from the bus's buffers).
    ///
    /// `on_reply` is called in the order the replies are taken in (servos refused before
    /// sending first, then the replies as they come, then the servos that never answered, in
    /// request order), exactly once per servo when the call returns `Ok`. A reply is attributed
    /// to its request as for every transaction (see [`Bus`], *Reply attribution*).
    ///
    /// # Example
    /// ```
    /// use model_o::{Bus, Error, control_table as ct, emulator::{Emulator, MemoryTransport}};
    /// let mut bus = Bus::new(MemoryTransport::new(Emulator::new(&[1, 2])));
    /// let mut ticks = [0i64; 3];
    /// let ids = [1, 2, 9];
    /// bus.sync_read_cb(ct::PRESENT_POSITION.address, 4, &ids, |id, data| {
    ///     let k = ids.iter().position(|&i| i == id).unwrap_or(0);
    ///     ticks[k] = match data {
    ///         Ok(d) => ct::PRESENT_POSITION.decode(d).unwrap_or(-1),
    ///         Err(Error::Timeout { .. }) => -2,
    ///         Err(_) => -3,
    ///     };
    /// })?;
    /// assert_eq!(ticks, [2048, 2048, -2]);
    /// # Ok::<(), model_o::Error>(())
    /// ```
    ///
    /// # Errors
    /// The outer error: the request is malformed ([`Error::Malformed`], [`Error::InvalidId`]:
    /// nothing is sent and `on_reply` is not called) or the transport failed ([`Error::Io`]:
    /// `on_reply` may have been called for some servos).
    pub fn sync_read_cb<F>(
        &mut self,
        address: u16,
        length: u16,
        ids: &[u8],
        mut on_reply: F,
    ) -> Result<()>
    where
        F: FnMut(u8, Result<&[u8]>),
    {
        self.encode_request(BROADCAST_ID, code::SYNC_READ, |s| {
            instruction::put_sync_read(s, "Sync Read", address, length, ids)
        })?;
        self.expect_same(ids, length);
        self.read_each(&mut on_reply)
    }

    /// Reads a different range from each servo, each replying in turn, calling `on_reply` once
    /// per servo as [`sync_read_cb`](Self::sync_read_cb) does.
    ///
    /// # Errors
    /// As [`sync_read_cb`](Self::sync_read_cb).
    pub fn bulk_read_cb<F>(&mut self, entries: &[BulkReadEntry], mut on_reply: F) -> Result<()>
    where
        F: FnMut(u8, Result<&[u8]>),
    {
        self.encode_request(BROADCAST_ID, code::BULK_READ, |s| {
            instruction::put_bulk_read(s, "Bulk Read", entries)
        })?;
        self.expect_each(entries);
        self.read_each(&mut on_reply)
    }

    /// Reads the same range from several servos in one combined reply, calling `on_reply` once
    /// per servo, in request order; a truncated reply still gives the servos before the break.
    /// Nothing is allocated once the bus has served a read of this size.
    ///
    /// # Errors
    /// As [`sync_read_cb`](Self::sync_read_cb).
    pub fn fast_sync_read_cb<F>(
        &mut self,
        address: u16,
        length: u16,
        ids: &[u8],
        mut on_reply: F,
    ) -> Result<()>
    where
        F: FnMut(u8, Result<&[u8]>),
    {
        self.encode_request(BROADCAST_ID, code::FAST_SYNC_READ, |s| {
            instruction::put_sync_read(s, "Fast Sync Read", address, length, ids)
        })?;
        self.expect_same(ids, length);
        self.read_fast(&mut on_reply)
    }

    /// Reads a different range from each servo in one combined reply, calling `on_reply` once
    /// per servo as [`fast_sync_read_cb`](Self::fast_sync_read_cb) does.
    ///
    /// # Errors
    /// As [`sync_read_cb`](Self::sync_read_cb).
    pub fn fast_bulk_read_cb<F>(&mut self, entries: &[BulkReadEntry], mut on_reply: F) -> Result<()>
    where
        F: FnMut(u8, Result<&[u8]>),
    {
        self.encode_request(BROADCAST_ID, code::FAST_BULK_READ, |s| {
            instruction::put_bulk_read(s, "Fast Bulk Read", entries)
        })?;
        self.expect_each(entries);
        self.read_fast(&mut on_reply)
    }

    /// Reads the same range from several servos, each replying in turn. One result per servo,
    /// in the order of `ids`: [`sync_read_cb`](Self::sync_read_cb) collected into owned
    /// buffers (a convenience; a control loop should use the callback).
    ///
    /// # Errors
    /// The outer error: the request could not be encoded or sent.
    pub fn sync_read(
        &mut self,
        address: u16,
        length: u16,
        ids: &[u8],
    ) -> Result<Vec<Result<Vec<u8>>>> {
        let mut out = Collected::new(ids.iter().copied());
        self.sync_read_cb(address, length, ids, |id, r| out.put(id, r))?;
        Ok(out.finish())
    }

    /// Reads a different range from each servo, each replying in turn. One result per servo,
    /// in the order of `entries` ([`bulk_read_cb`](Self::bulk_read_cb) collected).
    ///
    /// # Errors
    /// As [`sync_read`](Self::sync_read).
    pub fn bulk_read(&mut self, entries: &[BulkReadEntry]) -> Result<Vec<Result<Vec<u8>>>> {
        let mut out = Collected::new(entries.iter().map(|e| e.id));
        self.bulk_read_cb(entries, |id, r| out.put(id, r))?;
        Ok(out.finish())
    }

    /// Reads the same range from several servos in one combined reply. One result per servo,
    /// in the order of `ids`; a truncated reply still gives the servos before the break
    /// ([`fast_sync_read_cb`](Self::fast_sync_read_cb) collected).
    ///
    /// # Errors
    /// As [`sync_read`](Self::sync_read).
    pub fn fast_sync_read(
        &mut self,
        address: u16,
        length: u16,
        ids: &[u8],
    ) -> Result<Vec<Result<Vec<u8>>>> {
        let mut out = Collected::new(ids.iter().copied());
        self.fast_sync_read_cb(address, length, ids, |id, r| out.put(id, r))?;
        Ok(out.finish())
    }

    /// Reads a different range from each servo in one combined reply. One result per servo,
    /// in the order of `entries` ([`fast_bulk_read_cb`](Self::fast_bulk_read_cb) collected).
    ///
    /// # Errors
    /// As [`sync_read`](Self::sync_read).
    pub fn fast_bulk_read(&mut self, entries: &[BulkReadEntry]) -> Result<Vec<Result<Vec<u8>>>> {
        let mut out = Collected::new(entries.iter().map(|e| e.id));
        self.fast_bulk_read_cb(entries, |id, r| out.put(id, r))?;
        Ok(out.finish())
    }

    /// The replies of a sync read: `length` bytes from each of `ids`.
    fn expect_same(&mut self, ids: &[u8], length: u16) {
        self.expected.clear();
        self.expected
            .extend(ids.iter().map(|&id| Expected { id, length }));
    }

    /// The replies of a bulk read: one per entry, of its length.
    fn expect_each(&mut self, entries: &[BulkReadEntry]) {
        self.expected.clear();
        self.expected.extend(entries.iter().map(|e| Expected {
            id: e.id,
            length: e.length,
        }));
    }

    /// A read answered by one status packet per servo, the request in `request`, the replies
    /// in `expected`.
    fn read_each(&mut self, on_reply: &mut dyn FnMut(u8, Result<&[u8]>)) -> Result<()> {
        let expected = std::mem::take(&mut self.expected);
        let result = self.read_each_of(&expected, on_reply);
        self.expected = expected;
        result
    }

    fn read_each_of(
        &mut self,
        expected: &[Expected],
        on_reply: &mut dyn FnMut(u8, Result<&[u8]>),
    ) -> Result<()> {
        // Resynchronise each servo whose reply could be taken for a late one; the servos that
        // cannot be are refused (and told so once the request is out).
        self.slots.clear();
        for e in expected {
            let slot = match self.prepare(e.id, usize::from(e.length)) {
                Ok(()) => Slot::Pending,
                Err(err @ Error::Unattributed { .. }) => Slot::Refused(err),
                Err(err) => return Err(err),
            };
            self.slots.push(slot);
        }
        self.transmit_request()?;
        for (slot, e) in self.slots.iter_mut().zip(expected) {
            if matches!(slot, Slot::Refused(_)) {
                if let Slot::Refused(err) = std::mem::replace(slot, Slot::Reported) {
                    on_reply(e.id, Err(err));
                }
            }
        }
        self.collect_each(expected, on_reply)
    }

    /// Collects one status packet per expected servo, in whatever order they come, until all
    /// have come or the deadline for all of them has passed.
    fn collect_each(
        &mut self,
        expected: &[Expected],
        on_reply: &mut dyn FnMut(u8, Result<&[u8]>),
    ) -> Result<()> {
        let total: usize = expected
            .iter()
            .map(|e| wire_len(1 + usize::from(e.length)))
            .sum();
        let timeout = self.transport.reply_timeout(total);
        let deadline = Instant::now() + timeout;
        let mut first_error = None;
        let mut missing = self
            .slots
            .iter()
            .filter(|s| matches!(s, Slot::Pending))
            .count();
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
                        if !matches!(self.slots[k], Slot::Pending) {
                            self.stats.ignored += 1;
                            continue;
                        }
                        let late = self.late_set(id);
                        let error = self.packet.status_error().unwrap_or_default();
                        let refused = error.number().is_some();
                        let found = self.packet.status_data().len();
                        let want = usize::from(expected[k].length);
                        let ours = (found == want && !refused)
                            || (found == 0 && refused && late & bit(0) == 0);
                        if !ours && late & bit(found) != 0 {
                            // A late reply to an earlier request: dropped.
                            self.stats.ignored += 1;
                            continue;
                        }
                        self.stats.replies += 1;
                        self.note_alert(id, error);
                        if ours {
                            self.synced(id);
                        } else {
                            self.unsynced(id, want);
                        }
                        self.slots[k] = Slot::Reported;
                        missing -= 1;
                        if !ours {
                            on_reply(
                                id,
                                Err(Error::ReplyLength {
                                    id,
                                    expected: want,
                                    found,
                                }),
                            );
                        } else if refused {
                            on_reply(id, Err(Error::Status { id, error }));
                        } else {
                            on_reply(id, Ok(self.packet.status_data()));
                        }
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
        for (k, e) in expected.iter().enumerate() {
            if matches!(self.slots[k], Slot::Pending) {
                self.slots[k] = Slot::Reported;
                self.unsynced(e.id, usize::from(e.length));
                on_reply(
                    e.id,
                    Err(first_error.clone().unwrap_or(Error::Timeout {
                        id: e.id,
                        timeout_us,
                        received,
                    })),
                );
            }
        }
        Ok(())
    }

    /// A read answered by one combined reply, the request in `request`, the blocks in
    /// `expected`.
    fn read_fast(&mut self, on_reply: &mut dyn FnMut(u8, Result<&[u8]>)) -> Result<()> {
        let expected = std::mem::take(&mut self.expected);
        let mut raw = std::mem::take(&mut self.raw);
        let result = self.read_fast_of(&expected, &mut raw, on_reply);
        self.expected = expected;
        self.raw = raw;
        result
    }

    fn read_fast_of(
        &mut self,
        expected: &[Expected],
        raw: &mut Vec<u8>,
        on_reply: &mut dyn FnMut(u8, Result<&[u8]>),
    ) -> Result<()> {
        if let Some(reason) = self.prepare_fast(expected)? {
            for e in expected {
                on_reply(e.id, Err(Error::Unattributed { id: e.id, reason }));
            }
            return Ok(());
        }
        self.transmit_request()?;
        self.collect_fast(expected, raw, on_reply)
    }

    /// Before a fast read: when an earlier combined reply may still come, resynchronise with
    /// the servo that sent its last block (everything before its reply is then in). Returns
    /// why every servo is refused when that fails.
    fn prepare_fast(&mut self, expected: &[Expected]) -> Result<Option<&'static str>> {
        let Some(last) = self.fast_late else {
            return Ok(None);
        };
        let target = if last == BROADCAST_ID {
            match expected.last() {
                Some(e) => e.id,
                None => return Ok(None),
            }
        } else {
            last
        };
        if target > crate::MAX_ID {
            return Ok(Some("the last servo of the read is not a servo ID"));
        }
        for _ in 0..MAX_FENCES {
            if self.fence(target)? {
                self.fast_late = None;
                return Ok(None);
            }
        }
        Ok(Some(
            "an earlier combined reply may still come and the line did not resynchronise",
        ))
    }

    fn collect_fast(
        &mut self,
        expected: &[Expected],
        raw: &mut Vec<u8>,
        on_reply: &mut dyn FnMut(u8, Result<&[u8]>),
    ) -> Result<()> {
        let total = PREFIX_LEN + fast::reply_length(expected);
        let timeout = self.transport.reply_timeout(total);
        let deadline = Instant::now() + timeout;
        let mut first_error = None;
        raw.clear();
        loop {
            let mut done = false;
            while let Some(result) = self.decoder.next_into(&mut self.packet) {
                match result {
                    Ok(()) if self.packet.is_fast_status() => {
                        raw.clear();
                        self.packet.encode(raw)?;
                        if raw.len() == total {
                            done = true;
                            break;
                        }
                        // A combined reply of another shape: not ours.
                        raw.clear();
                        self.stats.ignored += 1;
                    }
                    Ok(()) => self.stats.ignored += 1,
                    Err(e) => {
                        self.stats.corrupt += 1;
                        first_error.get_or_insert(e);
                    }
                }
            }
            if done {
                self.stats.replies += 1;
                break;
            }
            let n = self.transport.receive(&mut self.rx, deadline)?;
            if n == 0 {
                self.stats.timeouts += 1;
                // Salvage the blocks of a truncated reply.
                raw.clear();
                raw.extend_from_slice(self.decoder.pending());
                break;
            }
            let (decoder, rx) = (&mut self.decoder, &self.rx);
            decoder.push(&rx[..n]);
        }
        let timeout_us = timeout.as_micros() as u64;
        let mut incomplete = false;
        match fast::blocks(raw, expected) {
            Ok(blocks) => {
                for (e, r) in expected.iter().zip(blocks) {
                    match r {
                        Ok((error, data)) => {
                            self.note_alert(e.id, error);
                            if error.number().is_some() {
                                on_reply(e.id, Err(Error::Status { id: e.id, error }));
                            } else {
                                on_reply(e.id, Ok(data));
                            }
                        }
                        Err(Error::Timeout { id, received, .. }) => {
                            incomplete = true;
                            on_reply(
                                e.id,
                                Err(Error::Timeout {
                                    id,
                                    timeout_us,
                                    received,
                                }),
                            );
                        }
                        Err(other) => {
                            incomplete = true;
                            on_reply(e.id, Err(other));
                        }
                    }
                }
            }
            Err(_) => {
                for e in expected {
                    incomplete = true;
                    on_reply(
                        e.id,
                        Err(first_error.clone().unwrap_or(Error::Timeout {
                            id: e.id,
                            timeout_us,
                            received: raw.len(),
                        })),
                    );
                }
            }
        }
        if incomplete {
            // The rest of the combined reply may still come.
            self.fast_late = expected.last().map(|e| e.id);
        }
        Ok(())
    }
}

/// The results of a multi-servo read collected into owned buffers, in request order (the
/// Vec-returning conveniences).
struct Collected {
    ids: Vec<u8>,
    results: Vec<Option<Result<Vec<u8>>>>,
}

impl Collected {
    fn new(ids: impl Iterator<Item = u8>) -> Self {
        let ids: Vec<u8> = ids.collect();
        let mut results = Vec::with_capacity(ids.len());
        results.resize_with(ids.len(), || None);
        Self { ids, results }
    }

    fn put(&mut self, id: u8, result: Result<&[u8]>) {
        // The IDs of a request are distinct (checked when it is encoded).
        if let Some(k) = self.ids.iter().position(|&i| i == id) {
            self.results[k] = Some(result.map(<[u8]>::to_vec));
        }
    }

    fn finish(self) -> Vec<Result<Vec<u8>>> {
        self.results
            .into_iter()
            .zip(self.ids)
            .map(|(r, id)| {
                // Every servo is reported once (see `sync_read_cb`); should one not be, it
                // reads as a reply that never came rather than as data.
                r.unwrap_or(Err(Error::Timeout {
                    id,
                    timeout_us: 0,
                    received: 0,
                }))
            })
            .collect()
    }
}

/// Refuses an ID that is no single servo's before anything is encoded.
fn servo_id(id: u8) -> Result<()> {
    if id > crate::MAX_ID {
        return Err(Error::InvalidId {
            id,
            reason: "a servo ID is 0..=252",
        });
    }
    Ok(())
}
