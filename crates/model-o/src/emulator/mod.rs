//! A virtual Dynamixel bus of XM430-W350s, in memory or behind a pseudo-terminal.
//!
//! [`Emulator`] is sans-IO like the codec: instruction bytes in, reply bytes out, with a clock
//! advanced by the caller. [`MemoryTransport`] puts it behind the [`Transport`](crate::Transport)
//! trait with virtual time (deterministic, no sleeping: tests run thousands of cycles in
//! milliseconds); [`PtyEmulator`] serves it on a pseudo-terminal so any client — the ROBOTIS SDK,
//! `dexmanip servo`, a serial terminal — can talk to it as to a real U2D2.

mod faults;
mod memory;
mod pty;
mod servo;

pub use faults::{FaultCounts, FaultKind, Faults};
pub use memory::MemoryTransport;
pub use pty::{PTY_STALL_LIMIT, PtyEmulator, PtyTransport};
pub use servo::{Compliance, Load, LoadDirection, VirtualServo};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::Decoder;
use crate::control_table::{self as ct, hardware_error};
use crate::fast::{self, Expected};
use crate::instruction::Instruction;
use crate::packet::{self, BROADCAST_ID, Packet};
use crate::status::{ErrorNumber, StatusError};

/// What [`Emulator::process`] produced for one instruction packet.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Response {
    /// Reply bytes to put on the wire (possibly faulted).
    pub bytes: Vec<u8>,
    /// How long after the instruction the reply starts, s (return delays, injected delay).
    pub delay_s: f64,
    /// The fault injected, if any.
    pub fault: Option<FaultKind>,
}

/// N emulated XM430-W350s on one bus.
///
/// # Example
/// ```
/// use model_o::emulator::Emulator;
/// let mut emu = Emulator::new(&[1]);
/// // The e-manual's Ping ID 1.
/// let r = emu.process(&[0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E]);
/// assert_eq!(r.len(), 1);
/// // Model 1020 = 0x03FC, firmware 45.
/// assert_eq!(&r[0].bytes[7..12], &[0x55, 0x00, 0xFC, 0x03, 45]);
/// ```
#[derive(Debug, Clone)]
pub struct Emulator {
    servos: Vec<VirtualServo>,
    decoder: Decoder,
    faults: Faults,
    rng: ChaCha8Rng,
    counts: FaultCounts,
}

impl Emulator {
    /// Servos with these IDs (duplicates and IDs above 252 are ignored), shafts at 2048 ticks.
    #[must_use]
    pub fn new(ids: &[u8]) -> Self {
        let mut servos: Vec<VirtualServo> = Vec::new();
        for &id in ids {
            if id <= crate::MAX_ID && !servos.iter().any(|s| s.id() == id) {
                servos.push(VirtualServo::new(id, 2048));
            }
        }
        Self {
            servos,
            decoder: Decoder::new(),
            faults: Faults::none(),
            rng: ChaCha8Rng::seed_from_u64(0),
            counts: FaultCounts::default(),
        }
    }

    /// Injects `faults`, drawn from a generator seeded with `seed`.
    #[must_use]
    pub fn with_faults(mut self, faults: Faults, seed: u64) -> Self {
        self.set_faults(faults, seed);
        self
    }

    /// Injects `faults` from now on (a running emulator, e.g. through
    /// [`PtyEmulator::with`](crate::emulator::PtyEmulator::with)), drawn from a generator seeded
    /// with `seed`.
    pub fn set_faults(&mut self, faults: Faults, seed: u64) {
        self.faults = faults;
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    /// The servos.
    #[must_use]
    pub fn servos(&self) -> &[VirtualServo] {
        &self.servos
    }

    /// The servo with this ID.
    #[must_use]
    pub fn servo(&self, id: u8) -> Option<&VirtualServo> {
        self.servos.iter().find(|s| s.id() == id)
    }

    /// The servo with this ID, mutably (to move its shaft or trip it).
    pub fn servo_mut(&mut self, id: u8) -> Option<&mut VirtualServo> {
        self.servos.iter_mut().find(|s| s.id() == id)
    }

    /// The faults injected so far.
    #[must_use]
    pub fn fault_counts(&self) -> FaultCounts {
        self.counts
    }

    /// Advances every servo's time by `dt` seconds.
    pub fn advance(&mut self, dt: f64) {
        for s in &mut self.servos {
            s.advance(dt);
        }
    }

    /// Feeds received bytes; returns one [`Response`] per complete instruction packet (packets
    /// that fail their CRC are ignored, as a servo does).
    pub fn process(&mut self, bytes: &[u8]) -> Vec<Response> {
        self.decoder.push(bytes);
        let mut out = Vec::new();
        let mut packet = Packet::default();
        while let Some(r) = self.decoder.next_into(&mut packet) {
            if r.is_ok() && !packet.is_status() {
                let mut raw = Vec::new();
                if packet.encode(&mut raw).is_ok() {
                    out.push(self.transact(&packet, &raw));
                }
            }
        }
        out
    }

    fn transact(&mut self, packet: &Packet, raw: &[u8]) -> Response {
        self.counts.transactions += 1;
        let fault = if self.faults.total() > 0.0 {
            let u: f64 = self.rng.random();
            self.faults.pick(u)
        } else {
            None
        };
        if let Some(kind) = fault {
            self.counts.count[FaultKind::ALL.iter().position(|k| *k == kind).unwrap_or(0)] += 1;
        }
        if fault == Some(FaultKind::Overload) && !self.servos.is_empty() {
            let i = self.rng.random_range(0..self.servos.len());
            self.servos[i].trip(hardware_error::OVERLOAD);
        }
        let lost = matches!(
            fault,
            Some(FaultKind::Drop | FaultKind::Crc | FaultKind::Partial)
        );
        let (mut bytes, mut delay_s) = match Instruction::parse(packet) {
            Ok(inst) => {
                let has_reply_or_lost = self.expects_reply(&inst, packet.id);
                if lost && !has_reply_or_lost {
                    // A no-reply instruction corrupted on the wire: nobody executes it.
                    (Vec::new(), 0.0)
                } else {
                    self.execute(packet.id, &inst)
                }
            }
            Err(_) => self.reply_invalid(packet.id),
        };
        match fault {
            Some(FaultKind::Drop) => bytes.clear(),
            Some(FaultKind::Crc) => {
                if let Some(last) = bytes.last_mut() {
                    *last ^= 1 << self.rng.random_range(0..8);
                }
            }
            Some(FaultKind::Garbage) => {
                let n = self.rng.random_range(1..16);
                let mut g: Vec<u8> = (0..n).map(|_| self.rng.random_range(0..0xFF)).collect();
                g.extend_from_slice(&bytes);
                bytes = g;
            }
            Some(FaultKind::Partial) if !bytes.is_empty() => {
                let keep = self.rng.random_range(0..bytes.len());
                bytes.truncate(keep);
            }
            Some(FaultKind::Delay) => delay_s += self.faults.delay_s,
            Some(FaultKind::Echo) => {
                let mut e = raw.to_vec();
                e.extend_from_slice(&bytes);
                bytes = e;
            }
            _ => {}
        }
        Response {
            bytes,
            delay_s,
            fault,
        }
    }

    fn expects_reply(&self, inst: &Instruction, id: u8) -> bool {
        match inst {
            Instruction::Ping
            | Instruction::SyncRead { .. }
            | Instruction::FastSyncRead { .. }
            | Instruction::BulkRead(_)
            | Instruction::FastBulkRead(_) => true,
            Instruction::SyncWrite { .. } | Instruction::BulkWrite(_) => false,
            _ => id != BROADCAST_ID,
        }
    }

    fn index_of(&self, id: u8) -> Option<usize> {
        self.servos.iter().position(|s| s.id() == id)
    }

    fn status_byte(&self, i: usize, error: Option<ErrorNumber>) -> StatusError {
        StatusError::new(self.servos[i].alert(), error)
    }

    fn reply_invalid(&self, id: u8) -> (Vec<u8>, f64) {
        let mut out = Vec::new();
        if let Some(i) = self.index_of(id) {
            let err = self.status_byte(i, Some(ErrorNumber::Instruction));
            let _ = packet::encode_status(id, err, &[], &mut out);
            return (out, self.servos[i].return_delay());
        }
        (out, 0.0)
    }

    /// Status of servo `i` for a unicast instruction, honouring Status Return Level.
    fn unicast_reply(
        &self,
        i: usize,
        level_needed: u8,
        result: Result<Vec<u8>, ErrorNumber>,
        out: &mut Vec<u8>,
    ) -> f64 {
        let s = &self.servos[i];
        if s.status_return_level() < level_needed {
            return 0.0;
        }
        let (err, data) = match result {
            Ok(d) => (self.status_byte(i, None), d),
            Err(e) => (self.status_byte(i, Some(e)), Vec::new()),
        };
        let _ = packet::encode_status(s.id(), err, &data, out);
        s.return_delay()
    }

    fn ping_data(s: &VirtualServo) -> Vec<u8> {
        let model = s.get(&ct::MODEL_NUMBER) as u16;
        let [lo, hi] = model.to_le_bytes();
        vec![lo, hi, s.get(&ct::FIRMWARE_VERSION) as u8]
    }

    fn execute(&mut self, id: u8, inst: &Instruction) -> (Vec<u8>, f64) {
        let mut out = Vec::new();
        let mut delay = 0.0;
        let targets: Vec<usize> = if id == BROADCAST_ID {
            (0..self.servos.len()).collect()
        } else {
            self.index_of(id).into_iter().collect()
        };
        let unicast = id != BROADCAST_ID;
        match inst {
            Instruction::Ping => {
                for &i in &targets {
                    let s = &self.servos[i];
                    let err = self.status_byte(i, None);
                    let _ = packet::encode_status(s.id(), err, &Self::ping_data(s), &mut out);
                    delay += s.return_delay();
                }
            }
            Instruction::Read { address, length } => {
                if unicast {
                    for &i in &targets {
                        let r = self.servos[i].read(*address, *length);
                        delay += self.unicast_reply(i, 1, r, &mut out);
                    }
                }
            }
            Instruction::Write { address, data } | Instruction::RegWrite { address, data } => {
                let reg = matches!(inst, Instruction::RegWrite { .. });
                for &i in &targets {
                    let r = if reg {
                        self.servos[i].reg_write(*address, data)
                    } else {
                        self.servos[i].write(*address, data)
                    };
                    if unicast {
                        delay += self.unicast_reply(i, 2, r.map(|()| Vec::new()), &mut out);
                    }
                }
            }
            Instruction::Action => {
                for &i in &targets {
                    let r = self.servos[i].action();
                    if unicast {
                        delay += self.unicast_reply(i, 2, r.map(|()| Vec::new()), &mut out);
                    }
                }
            }
            Instruction::FactoryReset(scope) => {
                for &i in &targets {
                    if unicast {
                        delay += self.unicast_reply(i, 2, Ok(Vec::new()), &mut out);
                    }
                    self.servos[i].factory_reset(*scope);
                }
            }
            Instruction::Reboot => {
                for &i in &targets {
                    if unicast {
                        delay += self.unicast_reply(i, 2, Ok(Vec::new()), &mut out);
                    }
                    self.servos[i].reboot();
                }
            }
            Instruction::ClearMultiTurn => {
                for &i in &targets {
                    self.servos[i].clear_multi_turn();
                    if unicast {
                        delay += self.unicast_reply(i, 2, Ok(Vec::new()), &mut out);
                    }
                }
            }
            Instruction::ControlTableBackup(op) => {
                for &i in &targets {
                    let r = self.servos[i].backup(*op);
                    if unicast {
                        delay += self.unicast_reply(i, 2, r.map(|()| Vec::new()), &mut out);
                    }
                }
            }
            Instruction::SyncWrite {
                address, entries, ..
            } => {
                for e in entries {
                    if let Some(i) = self.index_of(e.id) {
                        let _ = self.servos[i].write(*address, &e.data);
                    }
                }
            }
            Instruction::BulkWrite(entries) => {
                for e in entries {
                    if let Some(i) = self.index_of(e.id) {
                        let _ = self.servos[i].write(e.address, &e.data);
                    }
                }
            }
            Instruction::SyncRead {
                address,
                length,
                ids,
            } => {
                for &sid in ids {
                    if let Some(i) = self.index_of(sid) {
                        let r = self.servos[i].read(*address, *length);
                        delay += self.unicast_reply(i, 1, r, &mut out);
                    }
                }
            }
            Instruction::BulkRead(entries) => {
                for e in entries {
                    if let Some(i) = self.index_of(e.id) {
                        let r = self.servos[i].read(e.address, e.length);
                        delay += self.unicast_reply(i, 1, r, &mut out);
                    }
                }
            }
            Instruction::FastSyncRead {
                address,
                length,
                ids,
            } => {
                let reads: Vec<(u8, u16, u16)> =
                    ids.iter().map(|&i| (i, *address, *length)).collect();
                delay += self.fast_reply(&reads, &mut out);
            }
            Instruction::FastBulkRead(entries) => {
                let reads: Vec<(u8, u16, u16)> = entries
                    .iter()
                    .map(|e| (e.id, e.address, e.length))
                    .collect();
                delay += self.fast_reply(&reads, &mut out);
            }
        }
        (out, delay)
    }

    /// The combined reply; it stops at the first servo that is absent or silent.
    fn fast_reply(&self, reads: &[(u8, u16, u16)], out: &mut Vec<u8>) -> f64 {
        let expected: Vec<Expected> = reads
            .iter()
            .map(|&(id, _, length)| Expected { id, length })
            .collect();
        let start = fast::begin(&expected, out);
        let mut delay = 0.0;
        for &(id, address, length) in reads {
            let Some(i) = self.index_of(id) else { break };
            let s = &self.servos[i];
            if s.status_return_level() < 1 {
                break;
            }
            let (err, data) = match s.read(address, length) {
                Ok(d) => (self.status_byte(i, None), d),
                Err(e) => (self.status_byte(i, Some(e)), vec![0; usize::from(length)]),
            };
            fast::push_block(start, id, err, &data, out);
            delay += s.return_delay();
        }
        if out.len() == start + packet::PREFIX_LEN + 1 {
            out.truncate(start);
        }
        delay
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn no_input_panics_the_emulator(insts in proptest::collection::vec((prop_oneof![Just(1u8), Just(254u8), any::<u8>()], any::<u8>(), proptest::collection::vec(any::<u8>(), 0..24)), 1..12)) {
            let mut emu = Emulator::new(&[1, 2, 3]).with_faults(Faults::uniform(0.3).unwrap(), 5);
            for (id, inst, params) in insts {
                let mut raw = Vec::new();
                if packet::encode_instruction(id, inst, &params, &mut raw).is_ok() {
                    let _ = emu.process(&raw);
                    emu.advance(0.01);
                }
            }
        }
    }

    #[test]
    fn status_return_level_and_broadcast() {
        let mut emu = Emulator::new(&[1, 2]);
        let mut out = Vec::new();
        Instruction::Write {
            address: 68,
            data: vec![0],
        }
        .encode(1, &mut out)
        .unwrap();
        assert!(emu.process(&out)[0].bytes.is_empty()); // the new level applies to this reply
        out.clear();
        Instruction::Read {
            address: 132,
            length: 4,
        }
        .encode(1, &mut out)
        .unwrap();
        assert!(emu.process(&out)[0].bytes.is_empty()); // level 0: only ping replies
        out.clear();
        Instruction::Ping.encode(BROADCAST_ID, &mut out).unwrap();
        assert_eq!(emu.process(&out)[0].bytes.len(), 28); // both answer
        out.clear();
        Instruction::Write {
            address: 65,
            data: vec![1],
        }
        .encode(BROADCAST_ID, &mut out)
        .unwrap();
        assert!(emu.process(&out)[0].bytes.is_empty());
        assert_eq!(emu.servo(2).unwrap().get(&ct::LED), 1);
    }
}
