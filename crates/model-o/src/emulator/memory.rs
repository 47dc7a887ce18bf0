//! The emulator as an in-memory [`Transport`] with virtual time.

use std::time::{Duration, Instant};

use super::{Emulator, FaultKind};
use crate::Result;
use crate::transport::{Transport, byte_time};

/// The emulator behind the [`Transport`] trait, in memory.
///
/// Each `send` is processed at once and advances the servos' clock by the transaction's wire
/// time at the configured baud rate (request and reply bytes, 10 bits each, plus return delays)
/// and by [`with_cycle_time`](Self::with_cycle_time)'s extra time, so runs are deterministic
/// and never sleep. `receive` hands out the reply and returns 0 ("deadline passed") when it has
/// nothing more. A delayed reply (the `delay` fault) arrives at the worst moment: just after the
/// next `send` has flushed the input, ahead of that request's own reply — as a reply later than
/// the client's deadline does on a pseudo-terminal or a USB adapter. The client must tell it
/// from the reply it waits for.
#[derive(Debug, Clone)]
pub struct MemoryTransport {
    emulator: Emulator,
    rx: Vec<u8>,
    read: usize,
    late: Vec<u8>,
    baud: u32,
    extra: f64,
    flushed: u64,
}

impl MemoryTransport {
    /// In-memory access to `emulator`, at 4 Mbit/s.
    #[must_use]
    pub fn new(emulator: Emulator) -> Self {
        Self {
            emulator,
            rx: Vec::new(),
            read: 0,
            late: Vec::new(),
            baud: 4_000_000,
            extra: 0.0,
            flushed: 0,
        }
    }

    /// Sets the baud rate used for the virtual clock.
    #[must_use]
    pub fn with_baud(mut self, baud: u32) -> Self {
        self.baud = baud.max(1);
        self
    }

    /// Adds `seconds` of virtual time to every transaction (a control loop's period).
    #[must_use]
    pub fn with_cycle_time(mut self, seconds: f64) -> Self {
        self.extra = if seconds.is_finite() {
            seconds.max(0.0)
        } else {
            0.0
        };
        self
    }

    /// The emulator.
    #[must_use]
    pub fn emulator(&self) -> &Emulator {
        &self.emulator
    }

    /// The emulator, mutably.
    pub fn emulator_mut(&mut self) -> &mut Emulator {
        &mut self.emulator
    }

    /// Stale bytes discarded by `send` so far.
    #[must_use]
    pub fn flushed(&self) -> u64 {
        self.flushed
    }
}

impl Transport for MemoryTransport {
    fn send(&mut self, packet: &[u8]) -> Result<()> {
        self.flushed += (self.rx.len() - self.read) as u64;
        self.rx.clear();
        self.read = 0;
        // Replies delayed past the last deadline come now, after the flush.
        self.rx.append(&mut self.late);
        let responses = self.emulator.process(packet);
        let mut wire = packet.len();
        let mut delay = 0.0;
        for r in responses {
            wire += r.bytes.len();
            if r.fault == Some(FaultKind::Delay) {
                self.late.extend_from_slice(&r.bytes);
            } else {
                delay += r.delay_s;
                self.rx.extend_from_slice(&r.bytes);
            }
        }
        let dt = byte_time(wire, self.baud).as_secs_f64() + delay + self.extra;
        self.emulator.advance(dt);
        Ok(())
    }

    fn receive(&mut self, buf: &mut [u8], _deadline: Instant) -> Result<usize> {
        let n = (self.rx.len() - self.read).min(buf.len());
        buf[..n].copy_from_slice(&self.rx[self.read..self.read + n]);
        self.read += n;
        Ok(n)
    }

    fn reply_timeout(&self, reply_bytes: usize) -> Duration {
        byte_time(reply_bytes, self.baud) + Duration::from_millis(1)
    }
}
