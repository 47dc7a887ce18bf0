//! Letting go: `release` (open within the limits, wait, torque off), `shutdown`, and torque off
//! on drop.

use std::time::{Duration, Instant};

use crate::control_table as ct;
use crate::transport::Transport;
use crate::{Error, Result, SyncWriteEntry};

use super::ModelOHand;
#[cfg(doc)]
use super::ModelOParams;

/// Time between two position reads while [`ModelOHand::release`] waits for the release pose.
const RELEASE_POLL: Duration = Duration::from_millis(2);

/// Time between two sendings of the release goals while the pose is not reached: a lost Sync
/// Write costs at most this long (the servos take ~100 ms to travel 0.1 rad at the XM430's
/// no-load speed anyway).
const RELEASE_RESEND: Duration = Duration::from_millis(100);

/// The outcome of [`ModelOHand::release`]: torque is off on all four servos.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Release {
    /// Whether every tendon came within the release tolerance of its release angle before the
    /// timeout.
    pub reached: bool,
    /// The release angles used: the ones asked, clamped into the actuator limits, rad.
    pub target: [f64; 3],
    /// The tendons' positions last read, rad.
    pub positions: [f64; 3],
    /// The time from sending the release goals to the last read.
    pub elapsed: Duration,
    /// How many times the release goals were sent (again every 100 ms while the pose was not
    /// reached, since a Sync Write has no reply and a noisy bus may lose it).
    pub sends: u32,
}

impl<T: Transport> ModelOHand<T> {
    /// Opens the hand and lets go: sends the release angles `open` (rad, clamped into the
    /// actuator limits — never outside them; the ab/adduction servo keeps its angle), polls the
    /// present positions until every tendon is within the release tolerance
    /// ([`ModelOParams::release_tolerance`]) of its angle or `timeout` has passed — sending the
    /// goals again every 100 ms meanwhile, since a lost Sync Write is not reported — then
    /// switches torque off on all four servos — also when the move failed. The hand sends
    /// nothing afterwards. Reads that fail on a noisy bus are retried until the timeout;
    /// [`Release::positions`] are those of the last read that came through.
    ///
    /// # Errors
    /// Before anything is sent: [`Error::ShutDown`] when already shut down, and
    /// [`Error::ActuatorLimit`] for a non-finite angle (value NaN; the hand keeps holding).
    /// Otherwise a device error of the move, or the last communication error when not one
    /// position read came through before the timeout; else the error of switching torque off.
    pub fn release(&mut self, open: [f64; 3], timeout: Duration) -> Result<Release> {
        if self.shut_down {
            return Err(Error::ShutDown);
        }
        let mut target = [0.0; 3];
        let mut goals = [0i64; 4];
        for i in 0..3 {
            let l = &self.limits[i];
            if !open[i].is_finite() {
                return Err(Error::ActuatorLimit {
                    actuator: i,
                    what: "position",
                    value: f64::NAN,
                    min: l.min(),
                    max: l.max(),
                });
            }
            target[i] = open[i].clamp(l.min(), l.max());
            let (lo, hi) = self.tick_limits(i);
            goals[i] = self.params.calibration.servos[i]
                .to_ticks(target[i])
                .clamp(lo, hi);
        }
        goals[3] = self.tick_limits(3).0;
        let moved = self.move_to(target, goals, timeout);
        let off = self.shutdown();
        let release = moved?;
        off?;
        Ok(release)
    }

    fn move_to(&mut self, target: [f64; 3], goals: [i64; 4], timeout: Duration) -> Result<Release> {
        let ids = self.params.calibration.ids();
        // Goals are within 0..=4095 ticks (clamped into the tick limits), so the i32 is exact.
        let entries: [SyncWriteEntry<[u8; 4]>; 4] =
            std::array::from_fn(|i| SyncWriteEntry::new(ids[i], (goals[i] as i32).to_le_bytes()));
        self.fresh = false;
        self.forget_goals();
        let start = Instant::now();
        let mut sent_at: Option<Instant> = None;
        let mut sends = 0u32;
        let mut positions: Option<[f64; 3]> = None;
        let mut last_error = None;
        loop {
            // A Sync Write has no reply and a noisy bus may lose it: the goals are sent again
            // every RELEASE_RESEND until the pose is reached or the time is up.
            if sent_at.is_none_or(|t| t.elapsed() >= RELEASE_RESEND) {
                match self.bus.sync_write(ct::GOAL_POSITION.address, 4, &entries) {
                    Ok(()) => sends += 1,
                    Err(e) if e.is_communication() => last_error = Some(e),
                    Err(e) => return Err(e),
                }
                sent_at = Some(Instant::now());
            }
            match self.read_positions() {
                Ok(ticks) => {
                    let p: [f64; 3] =
                        std::array::from_fn(|i| self.params.calibration.servos[i].to_rad(ticks[i]));
                    self.present = p;
                    positions = Some(p);
                }
                Err(e) if Self::retryable(&e) => last_error = Some(e),
                Err(e) => return Err(e),
            }
            let elapsed = start.elapsed();
            let reached = positions.is_some_and(|p| {
                (0..3).all(|i| (p[i] - target[i]).abs() <= self.params.release_tolerance)
            });
            if reached || elapsed >= timeout {
                return match (positions, last_error) {
                    // Not one read came through in the whole time: the pose is unknown.
                    (None, Some(e)) => Err(e),
                    (p, _) => Ok(Release {
                        reached,
                        target,
                        positions: p.unwrap_or(target.map(|_| f64::NAN)),
                        elapsed,
                        sends,
                    }),
                };
            }
            std::thread::sleep(RELEASE_POLL.min(timeout - elapsed));
        }
    }

    /// Switches every servo's torque off, each write retried `retries` times on a communication
    /// failure. The hand sends nothing afterwards (drop included), whether or not the writes
    /// succeeded.
    ///
    /// # Errors
    /// The first error of the four writes (all four are attempted).
    pub fn shutdown(&mut self) -> Result<()> {
        self.shut_down = true;
        self.forget_goals();
        let mut first = Ok(());
        for i in 0..4 {
            let id = self.id(i);
            // A noisy bus may eat a torque-off write: each is retried (`retries` times) on a
            // communication failure.
            let mut r = self.bus.write_item(id, &ct::TORQUE_ENABLE, 0);
            let mut tries = 0;
            while r.as_ref().is_err_and(Error::is_communication) && tries < self.params.retries {
                tries += 1;
                r = self.bus.write_item(id, &ct::TORQUE_ENABLE, 0);
            }
            if first.is_ok() {
                first = r;
            }
        }
        first
    }
}

impl<T: Transport> Drop for ModelOHand<T> {
    fn drop(&mut self) {
        if !self.shut_down {
            let _ = self.shutdown();
        }
    }
}
