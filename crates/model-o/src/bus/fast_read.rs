//! Fast Sync Read and Fast Bulk Read: one request, one combined reply for every servo, a
//! truncated reply still giving the servos before the break.

use std::time::Instant;

use crate::fast::{self, Expected};
use crate::instruction::{self, BulkReadEntry, code};
use crate::packet::{BROADCAST_ID, PREFIX_LEN};
use crate::transport::Transport;
use crate::{Error, Result};

use super::attribution::MAX_FENCES;
use super::{Bus, Collected};

impl<T: Transport> Bus<T> {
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

    /// A read answered by one combined reply, the request in `request`, the blocks in
    /// `expected`.
    pub(super) fn read_fast(&mut self, on_reply: &mut dyn FnMut(u8, Result<&[u8]>)) -> Result<()> {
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
