//! One transaction: encode, send, and wait for the status packet that answers it.

use std::time::{Duration, Instant};

use crate::instruction::{self, Instruction};
use crate::packet::{BROADCAST_ID, wire_len};
use crate::transport::Transport;
use crate::{Error, Result, StatusError};

use super::attribution::bit;
use super::{Bus, servo_id};

/// How a transaction's wait ended, and whether anything but the awaited reply came.
pub(super) struct Wait {
    pub(super) result: Result<StatusError>,
    /// A status packet that was not the reply, a corrupt packet, or a reply cut short came.
    pub(super) noisy: bool,
}

impl<T: Transport> Bus<T> {
    /// Encodes `instruction` for `id` into `tx` and sends it.
    pub(super) fn send(&mut self, id: u8, instruction: &Instruction) -> Result<()> {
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
    pub(super) fn transmit_request(&mut self) -> Result<()> {
        std::mem::swap(&mut self.tx, &mut self.request);
        self.transmit()
    }

    /// Encodes the request `code` for `id` into `request`, validating it before anything is
    /// sent.
    pub(super) fn encode_request(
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
    pub(super) fn await_status(&mut self, id: u8, data_len: usize, fence: bool) -> Wait {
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

    pub(super) fn note_alert(&mut self, id: u8, error: StatusError) {
        if let Some(a) = self.alerts.get_mut(usize::from(id)) {
            if error.alert() {
                *a = true;
                // A hardware alert may have switched torque off.
                self.torque[usize::from(id)] = None;
            }
        }
    }

    /// One unicast transaction expecting `data_len` bytes of data back.
    pub(super) fn unicast(
        &mut self,
        id: u8,
        instruction: &Instruction,
        data_len: usize,
    ) -> Result<Vec<u8>> {
        servo_id(id)?;
        self.request.clear();
        instruction.encode(id, &mut self.request)?;
        self.unicast_from(id, id, data_len)
    }

    /// One unicast transaction, the request in `request`, to `id` whose reply comes from
    /// `reply_id` (another ID only when the request changes the servo's ID).
    pub(super) fn unicast_from(
        &mut self,
        id: u8,
        reply_id: u8,
        data_len: usize,
    ) -> Result<Vec<u8>> {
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
                if !e.is_device_failure() {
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
    pub(super) fn broadcast(&mut self, instruction: &Instruction) -> Result<()> {
        self.send(BROADCAST_ID, instruction)
    }
}
