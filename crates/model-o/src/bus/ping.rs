//! Ping: one servo, or all of them at once (the scan).

use std::time::Instant;

#[cfg(doc)]
use crate::Error;
use crate::Result;
use crate::instruction::Instruction;
use crate::packet::{BROADCAST_ID, wire_len};
use crate::transport::Transport;

use super::{Bus, PingInfo, Scan};

impl<T: Transport> Bus<T> {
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
    /// [`Error::Device`] (or [`Error::PortGone`]) from the transport.
    pub fn broadcast_ping(&mut self) -> Result<Vec<PingInfo>> {
        self.scan().map(|s| s.found)
    }

    /// Like [`broadcast_ping`](Self::broadcast_ping), and counts the replies that came but could
    /// not be read (bad CRC, cut short), so a caller can say that servos may be missing.
    ///
    /// # Errors
    /// [`Error::Device`] (or [`Error::PortGone`]) from the transport.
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
}
