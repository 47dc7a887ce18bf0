//! Reply attribution: which replies may still come late from each servo, and the
//! resynchronising requests ("fences") that drain them (see [`Bus`], *Reply attribution*).

use crate::instruction::Instruction;
use crate::transport::Transport;
use crate::{Error, Result};

use super::Bus;

/// Lengths of replies that may still arrive late from one servo, as a bit set: bit `n` for a
/// status packet with `n` data bytes (`n` < 63), bit 63 for any longer one. 0: none.
pub(super) type LateSet = u64;

pub(super) fn bit(len: usize) -> LateSet {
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
pub(super) const MAX_FENCES: usize = 2;

impl<T: Transport> Bus<T> {
    /// The replies that may still come late from `id`: its own requests' and, on a fresh bus,
    /// an earlier process's.
    pub(super) fn late_set(&self, id: u8) -> LateSet {
        let i = usize::from(id);
        match (self.late.get(i), self.fresh.get(i)) {
            (Some(&l), Some(&fresh)) => l | if fresh { FRESH } else { 0 },
            _ => 0,
        }
    }

    /// The servo's reply is in: nothing older can follow it.
    pub(super) fn synced(&mut self, id: u8) {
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
    pub(super) fn unsynced(&mut self, id: u8, data_len: usize) {
        if let Some(l) = self.late.get_mut(usize::from(id)) {
            *l |= bit(data_len) | bit(0);
        }
    }

    /// Sends one resynchronising request to `id` and waits for its reply, dropping everything
    /// before it. `Ok(true)` when the reply came (the servo is in step again) or nothing at all
    /// came for the whole window (the line is quiet: nothing older is on its way).
    pub(super) fn fence(&mut self, id: u8) -> Result<bool> {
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
            Err(e) if e.is_device_failure() => Err(e),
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
    pub(super) fn prepare(&mut self, id: u8, data_len: usize) -> Result<()> {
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
}
