//! Retries and recovery: communication failures retried a bounded number of times, alerted
//! servos recovered (bounded per servo), and no value returned from before a recovery.

use crate::control_table as ct;
use crate::transport::Transport;
use crate::{Error, Result};

use super::ModelOHand;

impl<T: Transport> ModelOHand<T> {
    /// Reboot, restore, goal = present, torque on. A servo that alerts again after
    /// `max_recoveries` completed recoveries, with no read between that needed no recovery, is
    /// reported instead.
    fn recover(&mut self, i: usize) -> Result<()> {
        let id = self.id(i);
        if self.consecutive[i] >= self.params.max_recoveries {
            let hardware_error = self
                .bus
                .read_item(id, &ct::HARDWARE_ERROR_STATUS)
                .map_or(0xFF, |v| v as u8);
            return Err(Error::HardwareAlert { id, hardware_error });
        }
        self.bus.reboot(id)?;
        self.restore_ram(i)?;
        self.hold_and_enable(i)?;
        self.bus.clear_alert(id);
        self.consecutive[i] += 1;
        self.stats.recoveries += 1;
        Ok(())
    }

    /// Forgets the recovery history after the user has dealt with a persistent alert, so the
    /// next read recovers the servos again.
    pub fn clear_faults(&mut self) {
        self.consecutive = [0; 4];
    }

    pub(super) fn recover_alerts(&mut self) -> Result<()> {
        let alerted: Vec<u8> = self.bus.alerts().collect();
        for id in alerted {
            if (0..4).all(|i| self.id(i) != id) {
                self.bus.clear_alert(id);
            }
        }
        for i in 0..4 {
            if self.pending[i] || self.bus.alerts().any(|id| id == self.id(i)) {
                self.pending[i] = true;
                self.recover(i)?;
                self.pending[i] = false;
            }
        }
        Ok(())
    }

    pub(super) fn retryable(e: &Error) -> bool {
        e.is_communication() || matches!(e, Error::Status { .. })
    }

    /// Reads `item` from the servos `ids`; recovers alerted servos first (bounded by
    /// `max_recoveries` per servo), retries communication failures (bounded by `retries`). A
    /// value is returned only from a read that succeeded whole after every recovery: never one
    /// from before a recovery or from another servo.
    pub(super) fn read_item_all<const N: usize>(
        &mut self,
        item: &ct::Item,
        ids: [u8; N],
    ) -> Result<[i64; N]> {
        let mut attempts = 0;
        let mut recovered = false;
        loop {
            let result = self.read_once(item, ids);
            if self.pending.iter().any(|&p| p) || self.bus.alerts().next().is_some() {
                recovered = true;
                match self.recover_alerts() {
                    Ok(()) => {}
                    Err(e) if !Self::retryable(&e) || attempts >= self.params.retries => {
                        return Err(e);
                    }
                    Err(_) => {
                        attempts += 1;
                        self.stats.retries += 1;
                    }
                }
                // Read again: the data of an alerted read may predate the recovery.
                continue;
            }
            match result {
                Ok(t) => {
                    if !recovered {
                        self.consecutive = [0; 4];
                    }
                    return Ok(t);
                }
                Err(e) if !Self::retryable(&e) || attempts >= self.params.retries => return Err(e),
                Err(_) => {
                    attempts += 1;
                    self.stats.retries += 1;
                }
            }
        }
    }
}

/// Runs `f`, again after a communication failure (a lost, late or corrupt reply), `retries`
/// times at most; any other error at once.
pub(super) fn retried<R>(retries: u32, mut f: impl FnMut() -> Result<R>) -> Result<R> {
    let mut attempts = 0;
    loop {
        match f() {
            Err(e) if e.is_communication() && attempts < retries => attempts += 1,
            r => return r,
        }
    }
}
