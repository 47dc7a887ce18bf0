//! The seam between the protocol and the wire.

use std::time::{Duration, Instant};

use crate::Result;

/// Moves bytes to and from a Dynamixel bus.
///
/// Implementations: [`SerialTransport`](crate::SerialTransport) (a USB or on-board UART, or a
/// pseudo-terminal) and `emulator::MemoryTransport` (the emulator in memory, feature
/// `emulator`). The [`Bus`](crate::Bus) drives one transaction at a time: `send` the instruction,
/// then `receive` until the reply is decoded or the deadline passes.
pub trait Transport {
    /// Discards any input still pending (stale or late replies), then writes `packet` whole, in
    /// one write.
    ///
    /// # Errors
    /// [`Error::Device`](crate::Error::Device) (or [`Error::PortGone`](crate::Error::PortGone)) when the device fails.
    fn send(&mut self, packet: &[u8]) -> Result<()>;

    /// Reads the bytes that arrive before `deadline` into `buf`, returning as soon as at least one
    /// byte is there. `Ok(0)` means nothing arrived before the deadline (an in-memory transport,
    /// where every reply is already there, returns `Ok(0)` at once when it has nothing more).
    ///
    /// # Errors
    /// [`Error::Device`](crate::Error::Device) (or [`Error::PortGone`](crate::Error::PortGone)) when the device fails.
    fn receive(&mut self, buf: &mut [u8], deadline: Instant) -> Result<usize>;

    /// How long to wait for a reply of `reply_bytes` bytes after a send: the reply's time on the
    /// wire plus the return delay and the adapter's latency.
    fn reply_timeout(&self, reply_bytes: usize) -> Duration;
}

impl<T: Transport + ?Sized> Transport for &mut T {
    fn send(&mut self, packet: &[u8]) -> Result<()> {
        (**self).send(packet)
    }
    fn receive(&mut self, buf: &mut [u8], deadline: Instant) -> Result<usize> {
        (**self).receive(buf, deadline)
    }
    fn reply_timeout(&self, reply_bytes: usize) -> Duration {
        (**self).reply_timeout(reply_bytes)
    }
}

impl<T: Transport + ?Sized> Transport for Box<T> {
    fn send(&mut self, packet: &[u8]) -> Result<()> {
        (**self).send(packet)
    }
    fn receive(&mut self, buf: &mut [u8], deadline: Instant) -> Result<usize> {
        (**self).receive(buf, deadline)
    }
    fn reply_timeout(&self, reply_bytes: usize) -> Duration {
        (**self).reply_timeout(reply_bytes)
    }
}

/// The time `bytes` bytes take on a UART at `baud` bit/s (10 bits a byte: start, 8 data, stop).
#[must_use]
pub fn byte_time(bytes: usize, baud: u32) -> Duration {
    Duration::from_secs_f64(bytes as f64 * 10.0 / f64::from(baud.max(1)))
}
