//! The control cycle: `execute` (goals checked, then one Sync Write) and `read_actuators` (one
//! Fast Sync Read or Sync Read), allocating nothing; the tendons' currents.

use pom_control::{ActuatorLimits, Hand};

use crate::control_table as ct;
use crate::transport::Transport;
use crate::{Error, Result, SyncWriteEntry};

use super::params::check_goal_current;
use super::{LIMIT_TOLERANCE, ModelOHand, current_raw};

/// The goals of one step: in ticks (four servos), in rad (three tendons), and how many tendons'
/// goals the lead bound cut.
struct Plan {
    ticks: [i64; 4],
    rad: [f64; 3],
    bounded: u64,
}

impl<T: Transport> ModelOHand<T> {
    /// One read of `item` from the servos `ids`, allocating nothing: each servo's reply is
    /// decoded as it is handed over; the first servo (in the order of `ids`) without a value
    /// gives the error.
    pub(super) fn read_once<const N: usize>(
        &mut self,
        item: &ct::Item,
        ids: [u8; N],
    ) -> Result<[i64; N]> {
        let mut results: [Option<Result<i64>>; N] = std::array::from_fn(|_| None);
        let on_reply = |id: u8, r: Result<&[u8]>| {
            if let Some(k) = ids.iter().position(|&i| i == id) {
                results[k] = Some(r.and_then(|d| item.decode(d)));
            }
        };
        let (address, size) = (item.address, u16::from(item.size));
        if self.params.fast_read {
            self.bus.fast_sync_read_cb(address, size, &ids, on_reply)?;
        } else {
            self.bus.sync_read_cb(address, size, &ids, on_reply)?;
        }
        let mut values = [0i64; N];
        for (k, r) in results.into_iter().enumerate() {
            values[k] = r.unwrap_or(Err(Error::Timeout {
                // The bus reports every servo; this is a reply that never came.
                id: ids[k],
                timeout_us: 0,
                received: 0,
            }))?;
        }
        Ok(values)
    }

    /// Reads the four positions (see [`read_item_all`](Self::read_item_all)).
    pub(super) fn read_positions(&mut self) -> Result<[i64; 4]> {
        let ids = self.params.calibration.ids();
        self.read_item_all(&ct::PRESENT_POSITION, ids)
    }

    /// Checks a step and returns the four goals in ticks; sends nothing.
    ///
    /// The step is checked against `max_step`, and present + step (the position the step asks
    /// for) against `[min, max]`; each tendon's goal is then its last goal sent + the step, cut
    /// to present + step ± its lead bound ([`goal_leads`](Self::goal_leads)) and into
    /// `[min, max]` (present + step, into `[min, max]`, where the last goal is unknown:
    /// [`last_goals`](Self::last_goals)). The ab/adduction servo's goal is its set angle.
    ///
    /// # Errors
    /// [`Error::SizeMismatch`] and [`Error::ActuatorLimit`].
    pub fn goals_for(&self, step: &[f64]) -> Result<[i64; 4]> {
        self.plan(step).map(|p| p.ticks)
    }

    /// [`goals_for`](Self::goals_for), with the goals in rad and how many the bound cut.
    fn plan(&self, step: &[f64]) -> Result<Plan> {
        if step.len() != 3 {
            return Err(Error::SizeMismatch {
                what: "step",
                expected: 3,
                found: step.len(),
            });
        }
        let mut plan = Plan {
            ticks: [0; 4],
            rad: [0.0; 3],
            bounded: 0,
        };
        for (i, &s) in step.iter().enumerate() {
            let l = &self.limits[i];
            if !s.is_finite() || s.abs() > l.max_step() + LIMIT_TOLERANCE {
                return Err(Error::ActuatorLimit {
                    actuator: i,
                    what: "step",
                    value: if s.is_finite() { s } else { f64::NAN },
                    min: -l.max_step(),
                    max: l.max_step(),
                });
            }
            let target = self.present[i] + s;
            if !target.is_finite()
                || target < l.min() - LIMIT_TOLERANCE
                || target > l.max() + LIMIT_TOLERANCE
            {
                return Err(Error::ActuatorLimit {
                    actuator: i,
                    what: "position",
                    value: if target.is_finite() { target } else { f64::NAN },
                    min: l.min(),
                    max: l.max(),
                });
            }
            let (goal, bounded) = self.goal(i, s, target);
            let (lo, hi) = self.tick_limits(i);
            plan.ticks[i] = self.params.calibration.servos[i]
                .to_ticks(goal)
                .clamp(lo, hi);
            plan.rad[i] = goal;
            plan.bounded += u64::from(bounded);
        }
        plan.ticks[3] = self.tick_limits(3).0;
        Ok(plan)
    }

    /// Changes the three tendon servos' Goal Current, A, in one Sync Write, read back from the
    /// servos and sent again (`retries` times at most) until every one holds it.
    ///
    /// # Errors
    /// [`Error::ShutDown`] after [`shutdown`](Self::shutdown) or [`release`](Self::release);
    /// [`Error::InvalidConfig`] when the hand is in position mode or for a negative or
    /// non-finite value; [`Error::GoalCurrent`] above a servo's Current Limit (nothing is
    /// sent); [`Error::GoalNotTaken`] when a servo still holds another value after the retries;
    /// and the errors of the write and the read-back.
    pub fn set_goal_current(&mut self, amperes: f64) -> Result<()> {
        if self.shut_down {
            return Err(Error::ShutDown);
        }
        if self.params.goal_current.is_none() {
            return Err(Error::InvalidConfig {
                name: "goal current",
                value: amperes.to_string(),
                reason: "the hand is in position mode: connect with ModelOParams::current_based",
            });
        }
        check_goal_current(amperes)?;
        let raw = current_raw(amperes);
        for i in 0..3 {
            if raw > self.current_limits[i] {
                return Err(Error::GoalCurrent {
                    id: self.id(i),
                    goal: amperes,
                    limit: ct::units::current_to_ampere(self.current_limits[i]),
                });
            }
        }
        let ids = self.params.calibration.ids();
        // 0 ≤ raw ≤ Current Limit ≤ 1193: the i16 is exact.
        let entries: [SyncWriteEntry<[u8; 2]>; 3] =
            std::array::from_fn(|i| SyncWriteEntry::new(ids[i], (raw as i16).to_le_bytes()));
        // A Sync Write has no reply, and a noisy bus may lose it: read the goal back and send it
        // again until every servo has it, `retries` times at most.
        let tendons = [ids[0], ids[1], ids[2]];
        let mut attempts = 0;
        loop {
            self.bus.sync_write(ct::GOAL_CURRENT.address, 2, &entries)?;
            let held = self.read_item_all(&ct::GOAL_CURRENT, tendons)?;
            if held.iter().all(|&h| h == raw) {
                break;
            }
            if attempts >= self.params.retries {
                let k = held.iter().position(|&h| h != raw).unwrap_or(0);
                return Err(Error::GoalNotTaken {
                    id: tendons[k],
                    what: "Goal Current",
                    sent: raw,
                    held: held[k],
                });
            }
            attempts += 1;
            self.stats.retries += 1;
        }
        self.params.goal_current = Some(amperes);
        Ok(())
    }

    /// The three tendon servos' Present Current, A, in the actuators' sense: the servo's
    /// signed reading times the calibration direction, so a tendon pulling towards closing
    /// reads positive. One Fast Sync Read (or Sync Read, as configured), recovered and retried
    /// as the positions are (`retries`, `max_recoveries`); allocates nothing.
    ///
    /// # Errors
    /// After the retries, the first servo's error (in calibration order) of the last read; the
    /// bus's errors.
    pub fn present_currents(&mut self) -> Result<[f64; 3]> {
        let all = self.params.calibration.ids();
        let raw = self.read_item_all(&ct::PRESENT_CURRENT, [all[0], all[1], all[2]])?;
        Ok(std::array::from_fn(|k| {
            let direction = f64::from(self.params.calibration.servos[k].direction);
            direction * ct::units::current_to_ampere(raw[k])
        }))
    }
}

impl<T: Transport> Hand for ModelOHand<T> {
    type Error = Error;

    fn limits(&self) -> &[ActuatorLimits] {
        &self.limits
    }

    fn read_actuators(&mut self, positions: &mut [f64]) -> Result<()> {
        if positions.len() != 3 {
            return Err(Error::SizeMismatch {
                what: "positions",
                expected: 3,
                found: positions.len(),
            });
        }
        let ticks = match self.read_positions() {
            Ok(t) => t,
            Err(e) => {
                self.fresh = false;
                if !e.is_communication() {
                    // An alert left unrecovered (torque may be off) or a device error: the
                    // servos' goals are no longer known. A lost reply changes no goal.
                    self.forget_goals();
                }
                self.stats.reported += 1;
                return Err(e);
            }
        };
        for i in 0..3 {
            self.present[i] = self.params.calibration.servos[i].to_rad(ticks[i]);
            positions[i] = self.present[i];
        }
        self.fresh = true;
        Ok(())
    }

    fn execute(&mut self, step: &[f64]) -> Result<()> {
        if self.shut_down {
            return Err(Error::ShutDown);
        }
        if !self.fresh {
            let mut p = [0.0; 3];
            self.read_actuators(&mut p)?;
        }
        let plan = match self.plan(step) {
            Ok(p) => p,
            Err(e) => {
                self.stats.reported += 1;
                return Err(e);
            }
        };
        let ids = self.params.calibration.ids();
        // Goals are within 0..=4095 ticks (checked above), so the i32 is exact.
        let entries: [SyncWriteEntry<[u8; 4]>; 4] = std::array::from_fn(|i| {
            SyncWriteEntry::new(ids[i], (plan.ticks[i] as i32).to_le_bytes())
        });
        self.fresh = false;
        if let Err(e) = self.bus.sync_write(ct::GOAL_POSITION.address, 4, &entries) {
            // The goals may or may not have arrived: the next step starts from the present.
            self.forget_goals();
            self.stats.reported += 1;
            return Err(e);
        }
        self.last_goal = plan.rad.map(Some);
        self.stats.cycles += 1;
        self.stats.bounded += plan.bounded;
        Ok(())
    }
}
