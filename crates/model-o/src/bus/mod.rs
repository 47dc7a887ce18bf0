//! The client side of a Dynamixel bus: one transaction at a time over a [`Transport`].
//!
//! One file per family, as the instructions are ([`crate::instruction`]): the transaction and
//! its wait (`transaction`), reply attribution and the resynchronising requests (`attribution`),
//! the EEPROM guard (`eeprom`), then the instruction families: Ping and the scan (`ping`), Read
//! (`read`), Write, Reg Write and Action, Sync and Bulk Write (`write`), the control instructions
//! (`control`), the reads answered one status packet per servo — Sync Read, Bulk Read —
//! (`sync_read`) and those answered by one combined reply — Fast Sync Read, Fast Bulk Read —
//! (`fast_read`).

mod attribution;
mod control;
mod eeprom;
mod fast_read;
mod ping;
mod read;
mod sync_read;
mod transaction;
mod write;

use crate::Decoder;
use crate::fast::Expected;
use crate::instruction::BulkReadEntry;
use crate::packet::{BROADCAST_ID, Packet};
use crate::transport::Transport;
use crate::{Error, Result};

use self::attribution::LateSet;
use self::sync_read::Slot;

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
    /// Servos this bus has not yet heard from in step (see `attribution::FRESH`).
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
