//! Sync Read and Bulk Read: one request, one status packet per servo, each servo's data or error
//! handed to a callback (or collected).

use std::time::Instant;

use crate::fast::Expected;
use crate::instruction::{self, BulkReadEntry, code};
use crate::packet::{BROADCAST_ID, wire_len};
use crate::transport::Transport;
use crate::{Error, Result};

use super::attribution::bit;
use super::{Bus, Collected};

/// A servo's place in a multi-servo read.
#[derive(Debug)]
pub(super) enum Slot {
    /// Its reply is awaited.
    Pending,
    /// Its result has been given to the caller.
    Reported,
    /// Refused before sending (it could not be resynchronised); reported once the request is out.
    Refused(Error),
}

impl<T: Transport> Bus<T> {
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
    /// nothing is sent and `on_reply` is not called) or the transport failed ([`Error::Device`], [`Error::PortGone`]:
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

    /// A read answered by one status packet per servo, the request in `request`, the replies
    /// in `expected`.
    pub(super) fn read_each(&mut self, on_reply: &mut dyn FnMut(u8, Result<&[u8]>)) -> Result<()> {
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
}
