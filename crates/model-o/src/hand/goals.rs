//! How goals are formed: each tendon's last goal sent plus the step, bounded so that it never
//! leads the present position by more than the step plus the position controller's deflection
//! at the largest current the tendon can draw; present + step where the last goal is unknown.
//!
//! Why: an XM430 in (current-based) position mode with Position I Gain 0 is a P controller of
//! finite stiffness k_c (`control_table::units::position_stiffness`), so a steady tendon load of
//! I amperes holds the shaft I / k_c short of its goal. A goal of *present + step* gives that
//! deflection back every cycle: with a zero step the goal is the deflected position and the shaft
//! sags another deflection, so a loaded tendon unwinds cycle after cycle. *Last goal + step*
//! keeps the deflection, so a held tendon holds and a sequence of steps moves the shaft by their
//! sum (under a steady load).

use crate::control_table as ct;
use crate::transport::Transport;

use super::{ModelOHand, current_raw};

impl<T: Transport> ModelOHand<T> {
    /// Each tendon's lead bound, rad: how far its goal may lead (or trail) its present position
    /// beyond the step. A goal is `last goal + step` cut into `present + step ± bound`, so
    /// `|goal − present| ≤ |step| + bound` always.
    ///
    /// The bound is the position controller's deflection at the largest current the tendon can
    /// draw, plus one tick (present positions are read in whole ticks): `I / k_c + 1` ticks,
    /// with `k_c = (Position P Gain / 128) · 2.3 A / 885` A per tick
    /// ([`position_stiffness`](ct::units::position_stiffness) with the XM430-W350's stall
    /// current at 12 V and the servo's P gain read at start-up and after each recovery), and I
    /// the Goal Current in current-based position mode (capped at the stall current), the stall
    /// current itself in position mode (full PWM: the most the P-term can push). At the default
    /// P gain 800 that is 0.0162 A per tick: 0.030 rad at a 0.3 A goal current, 0.219 rad in
    /// position mode. A P gain of 0 gives 0 (nothing is known to hold the shaft: goals are
    /// present + step). [`ModelOParams::max_goal_lead`](super::ModelOParams::max_goal_lead)
    /// caps it (0: always present + step, the behaviour before goals were tracked).
    ///
    /// The bound also absorbs travel lag: when the loop outpaces the servo (the shaft still on
    /// its way to the last goal), last goal + step leads the shaft by the distance still to go,
    /// so the goal may overshoot present + step by up to the bound. A `max_step` that the servo
    /// covers within one control period (as `ActuatorLimits` intends) keeps that lag small.
    #[must_use]
    pub fn goal_leads(&self) -> [f64; 3] {
        std::array::from_fn(|i| self.goal_lead(i))
    }

    fn goal_lead(&self, i: usize) -> f64 {
        let stall = ct::units::XM430_W350_STALL_CURRENT;
        let k_c = ct::units::position_stiffness(self.p_gain[i], stall);
        if k_c <= 0.0 {
            return 0.0;
        }
        // The Goal Current as the servo holds it (2.69 mA steps).
        let current = self.params.goal_current.map_or(stall, |g| {
            ct::units::current_to_ampere(current_raw(g)).min(stall)
        });
        let lead = (current / k_c + 1.0) * ct::units::RAD_PER_TICK;
        self.params.max_goal_lead.map_or(lead, |cap| lead.min(cap))
    }

    /// The last goal sent to each tendon, rad, from which the next step is taken; `None` where
    /// it is unknown or stale, and the next goal is present + step. It is forgotten:
    ///
    /// - at start-up (`connect` sets goal = present) and when a servo is recovered from an alert
    ///   (reboot, goal = present), for that servo;
    /// - when the Sync Write of the goals fails (they may or may not have arrived);
    /// - when a position read reports an error other than a communication failure (an alert
    ///   left unrecovered: the servo may be off torque);
    /// - on [`release`](Self::release) (other goals were sent) and [`shutdown`](Self::shutdown)
    ///   (torque off);
    /// - on [`forget_goals`](Self::forget_goals), for what the hand cannot see: a contact change
    ///   or regrasp that re-bases the tendons, or goals or torque written through
    ///   [`bus_mut`](Self::bus_mut).
    ///
    /// A refused step sends nothing and forgets nothing; a communication failure of a read
    /// leaves the servo's goal as it was, and is not a reason either.
    #[must_use]
    pub fn last_goals(&self) -> [Option<f64>; 3] {
        self.last_goal
    }

    /// Forgets the last goals, so that the next step is taken from the present positions (the
    /// tendons give back their deflection once): call it after a contact change or regrasp
    /// that re-bases the tendons, and after writing Goal Position or Torque Enable through
    /// [`bus_mut`](Self::bus_mut). (The lead bound keeps goals near the shafts without it.)
    pub fn forget_goals(&mut self) {
        self.last_goal = [None; 3];
    }

    /// Tendon `i`'s goal for a step `step` whose target `present + step` has been checked
    /// against the limits: last goal + step cut into target ± the lead bound (the target itself
    /// when the last goal is unknown), then into `[min, max]`. Returns the goal, rad, and
    /// whether the bound cut it.
    pub(super) fn goal(&self, i: usize, step: f64, target: f64) -> (f64, bool) {
        let l = &self.limits[i];
        let Some(last) = self.last_goal[i] else {
            return (target.clamp(l.min(), l.max()), false);
        };
        let lead = self.goal_lead(i);
        // Finite: target was checked, last is a goal sent (finite), 0 ≤ lead < ∞.
        let wanted = last + step;
        let (lo, hi) = (target - lead, target + lead);
        let goal = wanted.clamp(lo, hi);
        (goal.clamp(l.min(), l.max()), wanted < lo || wanted > hi)
    }
}
