//! Alg. 1 (POM Control) as an executor, [`PomController`].

use std::time::Instant;

use grasp_frame::{ContactTriangle, GraspFrame, PomTransform, Twist};
use nalgebra::{Isometry3, Point3};

use crate::error::{ControlError, Result};
use crate::hand::Hand;
use crate::latency::{InFlight, MAX_LATENCY};
use crate::map::TransitionMap;
use crate::modes::{Mode, ModeClassifier, ModeCounts, ModeObservation, ModeParams};
#[cfg(doc)]
use crate::observe::ControlObserver;
use crate::observe::{Command, Flow, Iteration, Observe, PaceAt, Parts, Timings};
use crate::outcome::{Failure, NoProgress, Outcome, Termination};
use crate::planner::{Greedy, Plan, PlanError, PlanInput, Planner};
use crate::tracker::{Observation, Tracker};

/// How Alg. 1 line 4 turns a POM goal *position* into a grasp-frame goal X_g.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum GoalMode {
    /// Pivot the object about the grasp-frame origin for motion across the lever to the POM and
    /// translate along it ([`PomTransform::inv_trans_position_pivoting`]). This is how a hand with
    /// three actuators and a six-DOF grasp frame moves a point 5–7.5 cm from its contacts: mostly
    /// by tilting the object. The default.
    #[default]
    Pivot,
    /// Keep the grasp frame's orientation and translate it ([`PomTransform::inv_trans_position`]):
    /// right for a hand that can translate the object freely.
    KeepOrientation,
}

/// The parameters of Alg. 1 and of its Cartesian velocity reference `carVel`.
///
/// `carVel(X, X_g)` is the twist from X to X_g ([`Twist::between`]) scaled so that the POM
/// motion it asks for (the distance ε from the POM to its goal, for the whole twist) becomes
///
/// ```text
/// step = ε                                                if land and ε ≤ d + speed
///        min(ε, speed · clamp(ε / slow_radius, min_fraction, 1))  otherwise
/// ```
///
/// i.e. `speed` metres per iteration far from the goal, slowing linearly inside `slow_radius` (the
/// scaling Sec. V-B suggests to reduce waypoint error) but never below `min_fraction · speed`, so
/// the POM does not stall short of the threshold d. With `land` (the default) the last step aims at
/// the goal itself once it is within d plus one step: otherwise the POM stops just inside the
/// threshold, and the final error ε is close to d whatever the map's accuracy.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ControllerParams {
    /// The goal threshold d, m (paper: 1 mm in Table I, 2 mm in the handwriting task).
    pub tolerance: f64,
    /// The iteration budget `iter` (paper: 100 or 300; one iteration is 1/30 s).
    pub max_iterations: usize,
    /// Length of the Cartesian velocity reference far from the goal, m per iteration.
    pub speed: f64,
    /// Distance inside which the reference shrinks linearly, m.
    pub slow_radius: f64,
    /// Smallest fraction of `speed` the reference shrinks to.
    pub min_fraction: f64,
    /// Whether the last step aims at the goal itself once it is within `tolerance + speed`.
    #[serde(default = "land_default")]
    pub land: bool,
    /// Consecutive failed observations tolerated (the hand holds still) before giving up.
    pub tracker_retries: usize,
    /// How a position goal becomes a grasp-frame goal.
    pub goal: GoalMode,
    /// No-progress detection ([`Stall`]): `None`, the default, runs every goal to `tolerance` or
    /// `max_iterations` as Alg. 1 does.
    #[serde(default)]
    pub stall: Option<Stall>,
    /// Manipulation modes ([`ModeParams`]): every iteration is classified; the executor reacts
    /// only with [`ModeParams::react`] (off by default, and in parameters serialised before the
    /// field existed).
    #[serde(default)]
    pub modes: ModeParams,
    /// How many frames old each observation is (the cameras' latency, in iterations): above 0,
    /// each step is planned from the observed grasp frame moved by the motions planned for the
    /// last `latency` frames, a Smith predictor ([`crate::latency`]); ε, the reached test, the
    /// modes and the stall detection stay the observation's. 0, the default (and in parameters
    /// serialised before the field existed), is Alg. 1 as written. At most
    /// [`MAX_LATENCY`](crate::MAX_LATENCY).
    #[serde(default)]
    pub latency: usize,
}

/// No-progress detection: a goal whose ε has not come down by `min_progress` in `window`
/// iterations ends with [`Termination::Unreachable`](crate::Termination::Unreachable), its reason
/// a [`NoProgress`](crate::NoProgress).
///
/// The executor keeps a mark, ε at iteration 0 to begin with. An iteration whose ε is below
/// the mark by at least `min_progress` moves the mark there; when `window` iterations have passed
/// since the mark last moved, the goal ends (after that iteration's reached and stop checks, so a
/// goal reached on the last iteration is reached). The mark only moves down: a planner that
/// detours away from the goal for longer than `window` iterations is cut short, so give such a
/// planner a longer window (or none).
///
/// Validated with the rest of [`ControllerParams`]: `window` ≥ 1, `min_progress` finite and ≥ 0.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stall {
    /// Iterations without progress that end a goal.
    pub window: usize,
    /// The decrease of ε that counts as progress, m.
    pub min_progress: f64,
}

impl Default for ControllerParams {
    fn default() -> Self {
        Self {
            tolerance: 1e-3,
            max_iterations: 300,
            speed: 1e-3,
            slow_radius: 4e-3,
            min_fraction: 0.3,
            land: true,
            tracker_retries: 3,
            goal: GoalMode::Pivot,
            stall: None,
            modes: ModeParams::default(),
            latency: 0,
        }
    }
}

impl ControllerParams {
    /// The defaults: d = 1 mm, 300 iterations, 1 mm per iteration, slowing inside 4 mm to no less
    /// than 0.3 mm per iteration, the last step landing on the goal, three tracker retries.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets d, m.
    #[must_use]
    pub fn tolerance(mut self, d: f64) -> Self {
        self.tolerance = d;
        self
    }

    /// Sets the iteration budget.
    #[must_use]
    pub fn max_iterations(mut self, n: usize) -> Self {
        self.max_iterations = n;
        self
    }

    /// Sets the reference length far from the goal, m per iteration.
    #[must_use]
    pub fn speed(mut self, speed: f64) -> Self {
        self.speed = speed;
        self
    }

    /// Sets the slowing radius, m.
    #[must_use]
    pub fn slow_radius(mut self, r: f64) -> Self {
        self.slow_radius = r;
        self
    }

    /// Sets whether the last step aims at the goal itself (see the type's docs).
    #[must_use]
    pub fn land(mut self, land: bool) -> Self {
        self.land = land;
        self
    }

    /// Sets the smallest fraction of the speed.
    #[must_use]
    pub fn min_fraction(mut self, f: f64) -> Self {
        self.min_fraction = f;
        self
    }

    /// Sets how a position goal becomes a grasp-frame goal.
    #[must_use]
    pub fn goal(mut self, goal: GoalMode) -> Self {
        self.goal = goal;
        self
    }

    /// Alg. 1 `invTrans` for a POM goal position, by [`ControllerParams::goal`].
    ///
    /// # Errors
    /// A grasp-frame error for a non-finite goal.
    pub fn goal_frame(
        &self,
        t: &PomTransform,
        m_goal: &Point3<f64>,
        grasp: &GraspFrame,
    ) -> grasp_frame::Result<GraspFrame> {
        match self.goal {
            GoalMode::Pivot => t.inv_trans_position_pivoting(m_goal, grasp),
            GoalMode::KeepOrientation => t.inv_trans_position(m_goal, grasp),
        }
    }

    /// Ends a goal as unreachable when ε has not come down by `min_progress` (m) in `window`
    /// iterations ([`Stall`]; checked by [`ControllerParams::validate`]).
    #[must_use]
    pub fn stall(mut self, window: usize, min_progress: f64) -> Self {
        self.stall = Some(Stall {
            window,
            min_progress,
        });
        self
    }

    /// Turns no-progress detection off (the default).
    #[must_use]
    pub fn no_stall(mut self) -> Self {
        self.stall = None;
        self
    }

    /// Sets the manipulation modes' thresholds and reactions ([`ModeParams`]; checked by
    /// [`ControllerParams::validate`]).
    #[must_use]
    pub fn modes(mut self, modes: ModeParams) -> Self {
        self.modes = modes;
        self
    }

    /// Sets how many frames old each observation is, and so how many planned motions the executor
    /// adds to it (see the field; checked by [`ControllerParams::validate`]).
    #[must_use]
    pub fn latency(mut self, frames: usize) -> Self {
        self.latency = frames;
        self
    }

    /// Sets the tolerated consecutive tracker failures.
    #[must_use]
    pub fn tracker_retries(mut self, n: usize) -> Self {
        self.tracker_retries = n;
        self
    }

    /// Checks every parameter.
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`] naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        let positive = |name, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(ControlError::InvalidParameter {
                    name,
                    value,
                    reason: "must be finite and > 0",
                })
            }
        };
        positive("tolerance", self.tolerance)?;
        positive("speed", self.speed)?;
        positive("slow_radius", self.slow_radius)?;
        if !(self.min_fraction > 0.0 && self.min_fraction <= 1.0) {
            return Err(ControlError::InvalidParameter {
                name: "min_fraction",
                value: self.min_fraction,
                reason: "must lie in (0, 1]",
            });
        }
        if self.latency > MAX_LATENCY {
            return Err(ControlError::InvalidParameter {
                name: "latency",
                value: self.latency as f64,
                reason: "must be at most 30 frames (MAX_LATENCY)",
            });
        }
        if self.max_iterations == 0 {
            return Err(ControlError::InvalidParameter {
                name: "max_iterations",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        if let Some((name, value, reason)) = self.modes.check() {
            return Err(ControlError::InvalidParameter {
                name,
                value,
                reason,
            });
        }
        if let Some(stall) = self.stall {
            if stall.window == 0 {
                return Err(ControlError::InvalidParameter {
                    name: "stall.window",
                    value: 0.0,
                    reason: "must be at least 1",
                });
            }
            if !(stall.min_progress.is_finite() && stall.min_progress >= 0.0) {
                return Err(ControlError::InvalidParameter {
                    name: "stall.min_progress",
                    value: stall.min_progress,
                    reason: "must be finite and ≥ 0",
                });
            }
        }
        Ok(())
    }

    /// Alg. 1 `carVel`: the Cartesian velocity reference from X towards X_g, for a POM that is
    /// `epsilon` from its goal (m).
    #[must_use]
    pub fn car_vel(&self, grasp: &GraspFrame, goal: &GraspFrame, epsilon: f64) -> Twist {
        if epsilon.is_nan() || epsilon <= f64::EPSILON {
            return Twist::zero();
        }
        let length = if self.land && epsilon <= self.tolerance + self.speed {
            epsilon
        } else {
            let fraction = (epsilon / self.slow_radius).clamp(self.min_fraction, 1.0);
            (self.speed * fraction).min(epsilon)
        };
        Twist::between(grasp.pose(), goal.pose()).scaled(length / epsilon)
    }
}

fn land_default() -> bool {
    true
}

/// Alg. 1 as an executor: drives the point of manipulation M to goals by asking a [`Planner`] for
/// each step — by default [`Greedy`], Alg. 1's own `carVel` and one query of a [`TransitionMap`]
/// — and commanding a [`Hand`], observing through a [`Tracker`]; an [`Observe`] sees every
/// iteration whole, paces it and may stop it.
///
/// Every line of Alg. 1 is in [`PomController::reach`] (lines 7–8 by way of the planner). One
/// deliberate deviation: line 4 (X_g ← invTrans(M_g, t)) is repeated after line 12 in every
/// iteration, because t is recomputed there; with the paper's single X_g, a contact change
/// (Sec. V-C, t changes) would steer the grasp frame to a goal that no longer puts the POM on M_g.
#[derive(Debug)]
pub struct PomController<H, T, M, P = Greedy> {
    hand: H,
    tracker: T,
    map: M,
    planner: P,
    params: ControllerParams,
    positions: Vec<f64>,
    requested: Vec<f64>,
    step: Vec<f64>,
    modes: ModeClassifier,
    in_flight: InFlight,
}

enum Seen {
    Ok(Observation),
    Failed(Failure),
    Stopped,
}

impl<H: Hand, T: Tracker, M: TransitionMap> PomController<H, T, M> {
    /// A controller for a hand, a tracker and a map, stepping greedily as Alg. 1 does
    /// ([`PomController::with_planner`] for another planner).
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`] for bad parameters, [`ControlError::ActuatorCount`] when
    /// the map and the hand disagree on the number of actuators.
    pub fn new(hand: H, tracker: T, map: M, params: ControllerParams) -> Result<Self> {
        params.validate()?;
        let n = hand.limits().len();
        if map.actuators() != n {
            return Err(ControlError::ActuatorCount {
                expected: n,
                found: map.actuators(),
            });
        }
        Ok(Self {
            hand,
            tracker,
            map,
            planner: Greedy,
            params,
            positions: vec![0.0; n],
            requested: vec![0.0; n],
            step: vec![0.0; n],
            modes: ModeClassifier::new(params.modes),
            in_flight: InFlight::new(params.latency),
        })
    }
}

impl<H: Hand, T: Tracker, M: TransitionMap, P> PomController<H, T, M, P> {
    /// The same controller choosing its steps with `planner`.
    #[must_use]
    pub fn with_planner<Q: Planner<M>>(self, planner: Q) -> PomController<H, T, M, Q> {
        PomController {
            hand: self.hand,
            tracker: self.tracker,
            map: self.map,
            planner,
            params: self.params,
            positions: self.positions,
            requested: self.requested,
            step: self.step,
            modes: self.modes,
            in_flight: self.in_flight,
        }
    }

    /// The parameters.
    #[must_use]
    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    /// Replaces the parameters.
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`] for bad parameters (the old ones are kept).
    pub fn set_params(&mut self, params: ControllerParams) -> Result<()> {
        params.validate()?;
        self.params = params;
        self.modes.set_params(params.modes);
        self.in_flight.set_latency(params.latency);
        Ok(())
    }

    /// Forgets the motions in flight ([`ControllerParams::latency`]): call it when the grasp was
    /// formed again or the hand held still for longer than the latency between two goals (a
    /// contact change, a regrasp), so that no step of the old grasp is added to the new one's
    /// observations. Between goals run back to back nothing needs it: each goal's first
    /// observation counts as a frame with nothing sent.
    pub fn forget_in_flight(&mut self) {
        self.in_flight.clear();
    }

    /// The hand.
    pub fn hand_mut(&mut self) -> &mut H {
        &mut self.hand
    }

    /// The tracker.
    pub fn tracker_mut(&mut self) -> &mut T {
        &mut self.tracker
    }

    /// The map.
    pub fn map(&self) -> &M {
        &self.map
    }

    /// The planner.
    pub fn planner_mut(&mut self) -> &mut P {
        &mut self.planner
    }

    /// Takes the parts back.
    pub fn into_parts(self) -> (H, T, M) {
        (self.hand, self.tracker, self.map)
    }
}

impl<H: Hand, T: Tracker, M: TransitionMap, P: Planner<M>> PomController<H, T, M, P> {
    /// Observes, paced by `observer` before every attempt, retrying up to `tracker_retries`.
    fn observe<O: Observe<H, T, M> + ?Sized>(
        &mut self,
        iteration: usize,
        observer: &mut O,
        timings: &mut Timings,
    ) -> Seen {
        let mut attempt = 0;
        loop {
            let t0 = Instant::now();
            let flow = observer.pace(
                PaceAt { iteration, attempt },
                Parts {
                    hand: &self.hand,
                    tracker: &mut self.tracker,
                    map: &self.map,
                },
            );
            let t1 = Instant::now();
            timings.pace += t1 - t0;
            if flow == Flow::Stop {
                return Seen::Stopped;
            }
            let seen = self.tracker.observe();
            timings.tracker += t1.elapsed();
            match seen {
                Ok(o) => return Seen::Ok(o),
                Err(e) => {
                    attempt += 1;
                    // The hand held still for that frame: nothing more is in flight.
                    self.in_flight.frame(Twist::zero());
                    if attempt > self.params.tracker_retries {
                        return Seen::Failed(Failure::new(e));
                    }
                }
            }
        }
    }

    /// Alg. 1 for one POM goal position `m_goal` (palm frame): returns ε, the iterations, the path
    /// length and why it stopped. Never panics and never commands a step outside the hand's limits.
    ///
    /// `observer` sees every iteration, paces it and may stop it ([`Observe`] says in what
    /// order); any [`ControlObserver`] is one, and `&mut ()` observes nothing. Nothing on this
    /// path allocates, except the [`Failure`] of a run that fails.
    ///
    /// # Errors
    /// [`ControlError::NonFiniteGoal`] for a NaN or infinite goal (nothing is commanded).
    pub fn reach<O: Observe<H, T, M> + ?Sized>(
        &mut self,
        m_goal: &Point3<f64>,
        observer: &mut O,
    ) -> Result<Outcome> {
        if !m_goal.coords.iter().all(|c| c.is_finite()) {
            return Err(ControlError::NonFiniteGoal {
                x: m_goal.x,
                y: m_goal.y,
                z: m_goal.z,
            });
        }
        let d = self.params.tolerance;
        let mut traveled = 0.0;
        let end = |termination, observer: &mut O| {
            // Nothing was seen, so ε is unknown: report it as infinite rather than NaN.
            let o = Outcome {
                error: f64::INFINITY,
                iterations: 0,
                termination,
                traveled: 0.0,
                modes: ModeCounts::default(),
            };
            observer.outcome(m_goal, &o);
            Ok(o)
        };
        self.planner.begin(m_goal);
        let mut timings = Timings::default();
        // 1–3: T ← Camera.calcT(); M ← Camera.readPOM(); t ← calcTrans(T, M) — a frame with
        // nothing sent since the last goal's last one.
        self.in_flight.frame(Twist::zero());
        let mut seen = match self.observe(0, observer, &mut timings) {
            Seen::Ok(o) => o,
            Seen::Failed(e) => return end(Termination::TrackerFailure(e), observer),
            Seen::Stopped => return end(Termination::Interrupted, observer),
        };
        let (mut triangle, mut grasp, mut m, mut t) = match calc(&seen) {
            Ok(v) => v,
            Err(e) => return end(Termination::TrackerFailure(Failure::new(e)), observer),
        };
        let mut epsilon = (pos(&m) - m_goal).norm();
        self.modes.begin(triangle.sides());
        let mut modes = ModeCounts::default();
        let react = self.params.modes.react;
        let flow = observer.iteration(
            &Iteration {
                index: 0,
                goal: m_goal,
                observation: &seen,
                grasp: &grasp,
                triangle: &triangle,
                pom: pos(&m),
                distance: epsilon,
                command: None,
                mode: Mode::Normal,
                timings,
            },
            Parts {
                hand: &self.hand,
                tracker: &mut self.tracker,
                map: &self.map,
            },
        );
        let mut termination = Termination::IterationLimit;
        let mut iterations = 0;
        // No-progress detection (`Stall`): ε at the last progress, and when that was.
        let (mut mark, mut marked_at) = (epsilon, 0usize);
        let mut best = epsilon;
        if epsilon < d {
            termination = Termination::Reached;
        } else if flow == Flow::Stop {
            termination = Termination::Interrupted;
        } else {
            // 5: for i = 1 to iter
            for i in 1..=self.params.max_iterations {
                iterations = i;
                let mut timings = Timings::default();
                // 6: X ← invTrans(M, t) — moved by the motions still in flight when the
                // observations are late (`ControllerParams::latency`); the planner's ε is then
                // the predicted POM's.
                let x = match t.inv_trans(&m) {
                    Ok(x) => x,
                    Err(e) => {
                        termination = Termination::TrackerFailure(Failure::new(e));
                        break;
                    }
                };
                let (x, plan_distance) = if self.in_flight.active() {
                    let predicted = self.in_flight.predict(&x);
                    let d = (t.pom_position(&predicted) - m_goal).norm();
                    (predicted, d)
                } else {
                    (x, epsilon)
                };
                // 4 (repeated, see the type's docs): X_g ← invTrans(M_g, t)
                let x_goal = match self.params.goal_frame(&t, m_goal, &x) {
                    Ok(x) => x,
                    Err(e) => {
                        termination = Termination::TrackerFailure(Failure::new(e));
                        break;
                    }
                };
                // The positions the step will be clamped from (read before planning, so that a
                // planner can judge the step that will be sent).
                let t0 = Instant::now();
                let read = self.hand.read_actuators(&mut self.positions);
                timings.hand = t0.elapsed();
                if let Err(e) = read {
                    termination = hand_failure::<H>(e);
                    break;
                }
                // A hand whose limits changed length since `new` could leave a step unclamped:
                // nothing is sent, and the run ends as the hand's fault.
                let n = self.step.len();
                if self.hand.limits().len() != n {
                    termination =
                        Termination::HandFault(Failure::new(ControlError::ActuatorCount {
                            expected: n,
                            found: self.hand.limits().len(),
                        }));
                    break;
                }
                // 7: Ẋ ← carVel(X, X_g); 8: ȧ ← h(X, Ẋ, T) — the planner's choice (Greedy's
                // is exactly these two lines).
                let input = PlanInput {
                    positions: &self.positions,
                    limits: self.hand.limits(),
                    iteration: i,
                    observation: &seen,
                    triangle: &triangle,
                    transform: &t,
                    grasp: &x,
                    goal: m_goal,
                    goal_frame: &x_goal,
                    distance: plan_distance,
                    params: &self.params,
                };
                let t0 = Instant::now();
                let planned = self.planner.plan(&self.map, &input, &mut self.requested);
                timings.plan = t0.elapsed();
                let reference = match planned {
                    Ok(Plan::Step { reference }) => reference,
                    Ok(Plan::Unreachable { reason }) => {
                        termination = Termination::Unreachable { reason };
                        break;
                    }
                    Err(PlanError::Map(e)) => {
                        termination = Termination::MapFailure(Failure::new(e));
                        break;
                    }
                    Err(PlanError::Planner(e)) => {
                        termination = Termination::PlannerFailure(Failure::new(e));
                        break;
                    }
                };
                // 9: Hand.execute(ȧ), clamped to the hand's limits
                for (((s, r), p), l) in self
                    .step
                    .iter_mut()
                    .zip(&self.requested)
                    .zip(&self.positions)
                    .zip(self.hand.limits())
                {
                    *s = l.clamp_step(*p, *r);
                }
                // The POM motion the sent step was planned for (for the stuck test): Ẋ carried
                // to the POM, scaled by how much of the requested step is sent.
                let planned =
                    planned_pom_motion(&reference, &x, &pos(&m), &self.requested, &self.step);
                let sent_fraction = sent_fraction(&self.requested, &self.step);
                let command = Command {
                    iteration: i,
                    goal_frame: x_goal,
                    reference,
                    positions: &self.positions,
                    requested: &self.requested,
                    sent: &self.step,
                };
                let flow = observer.command(
                    &command,
                    Parts {
                        hand: &self.hand,
                        tracker: &mut self.tracker,
                        map: &self.map,
                    },
                );
                if flow == Flow::Stop {
                    termination = Termination::Interrupted;
                    break;
                }
                let t0 = Instant::now();
                let executed = self.hand.execute(&self.step);
                timings.hand += t0.elapsed();
                if let Err(e) = executed {
                    termination = hand_failure::<H>(e);
                    break;
                }
                self.in_flight.frame(reference.scaled(sent_fraction));
                // 10–12: T ← calcT(); M ← readPOM(); t ← calcTrans(T, M)
                seen = match self.observe(i, observer, &mut timings) {
                    Seen::Ok(o) => o,
                    Seen::Failed(e) => {
                        termination = Termination::TrackerFailure(e);
                        break;
                    }
                    Seen::Stopped => {
                        termination = Termination::Interrupted;
                        break;
                    }
                };
                let previous = pos(&m);
                match calc(&seen) {
                    Ok((tri, x, pom, trans)) => {
                        triangle = tri;
                        grasp = x;
                        m = pom;
                        t = trans;
                    }
                    Err(e) => {
                        termination = Termination::TrackerFailure(Failure::new(e));
                        break;
                    }
                }
                traveled += (pos(&m) - previous).norm();
                // 13: ε ← dist(M, M_g)
                epsilon = (pos(&m) - m_goal).norm();
                // The manipulation mode of what was seen (`ModeClassifier`).
                let mode = self.modes.classify(&ModeObservation {
                    sides: triangle.sides(),
                    before: previous,
                    after: pos(&m),
                    planned,
                    largest_step: self.step.iter().fold(0.0, |a: f64, s| a.max(s.abs())),
                });
                modes.add(mode);
                let flow = observer.iteration(
                    &Iteration {
                        index: i,
                        goal: m_goal,
                        observation: &seen,
                        grasp: &grasp,
                        triangle: &triangle,
                        pom: pos(&m),
                        distance: epsilon,
                        command: Some(Command {
                            iteration: i,
                            goal_frame: x_goal,
                            reference,
                            positions: &self.positions,
                            requested: &self.requested,
                            sent: &self.step,
                        }),
                        mode,
                        timings,
                    },
                    Parts {
                        hand: &self.hand,
                        tracker: &mut self.tracker,
                        map: &self.map,
                    },
                );
                // A drop ends the goal before anything else: the grasp is gone, whatever ε says.
                if react && mode == Mode::Drop {
                    termination = Termination::Dropped {
                        reason: Failure::new(self.modes.dropped()),
                    };
                    break;
                }
                // 14–15: if ε < d then break
                if epsilon < d {
                    termination = Termination::Reached;
                    break;
                }
                if flow == Flow::Stop {
                    termination = Termination::Interrupted;
                    break;
                }
                if react {
                    match mode {
                        Mode::Stuck => {
                            termination = Termination::Unreachable {
                                reason: Failure::new(self.modes.stuck()),
                            };
                            break;
                        }
                        // T and t are this observation's (lines 10–12 above), and so are the
                        // next iteration's X and X_g (lines 6 and 4); what was judged on the old
                        // T starts again: the planner's plans and the stall's mark.
                        Mode::Slip => {
                            self.planner.begin(m_goal);
                            (mark, marked_at) = (epsilon, i);
                        }
                        Mode::Normal | Mode::Drop => {}
                    }
                }
                if let Some(stall) = self.params.stall {
                    best = best.min(epsilon);
                    if epsilon <= mark - stall.min_progress {
                        (mark, marked_at) = (epsilon, i);
                    } else if i - marked_at >= stall.window {
                        termination = Termination::Unreachable {
                            reason: Failure::new(NoProgress {
                                iterations: i - marked_at,
                                best,
                                now: epsilon,
                            }),
                        };
                        break;
                    }
                }
            }
        }
        let o = Outcome {
            error: epsilon,
            iterations,
            termination,
            traveled,
            modes,
        };
        observer.outcome(m_goal, &o);
        Ok(o)
    }

    /// Runs a waypoint sequence as the paper does: the next waypoint starts where the last one
    /// ended, reached or not. Stops early on anything after which
    /// [`Termination::may_continue`] is false: a grasp loss, a failure, an interruption.
    ///
    /// # Errors
    /// [`ControlError::NonFiniteGoal`] for a NaN or infinite waypoint (checked before moving).
    pub fn run_waypoints<O: Observe<H, T, M> + ?Sized>(
        &mut self,
        waypoints: &[Point3<f64>],
        observer: &mut O,
    ) -> Result<Vec<Outcome>> {
        if let Some(w) = waypoints
            .iter()
            .find(|w| !w.coords.iter().all(|c| c.is_finite()))
        {
            return Err(ControlError::NonFiniteGoal {
                x: w.x,
                y: w.y,
                z: w.z,
            });
        }
        let mut outcomes = Vec::with_capacity(waypoints.len());
        for w in waypoints {
            let o = self.reach(w, observer)?;
            let stop = !o.termination.may_continue();
            outcomes.push(o);
            if stop {
                break;
            }
        }
        Ok(outcomes)
    }
}

/// |Δp + Δφ × (M − X's origin)|, the POM motion of the twist `reference` of the grasp frame
/// `x`, times |sent| / |requested| (the share of the step the limits let through).
fn planned_pom_motion(
    reference: &Twist,
    x: &GraspFrame,
    pom: &Point3<f64>,
    requested: &[f64],
    sent: &[f64],
) -> f64 {
    let lever = pom - x.origin();
    let motion = (reference.translation + reference.rotation.cross(&lever)).norm();
    let fraction = sent_fraction(requested, sent);
    if fraction > 0.0 {
        motion * fraction
    } else {
        0.0
    }
}

/// How much of the requested step was sent: |sent| / |requested|, at most 1; 0 when nothing (or
/// nothing finite) was requested.
fn sent_fraction(requested: &[f64], sent: &[f64]) -> f64 {
    let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
    let asked = norm(requested);
    if asked > 0.0 && asked.is_finite() {
        (norm(sent) / asked).min(1.0)
    } else {
        0.0
    }
}

fn pos(m: &Isometry3<f64>) -> Point3<f64> {
    Point3::from(m.translation.vector)
}

/// A hand error as the termination it causes.
fn hand_failure<H: Hand>(e: H::Error) -> Termination {
    if H::grasp_lost(&e) {
        Termination::GraspLost(Failure::new(e))
    } else {
        Termination::HandFault(Failure::new(e))
    }
}

/// The contact triangle, the grasp frame, the POM and t of an observation.
type Calc = (ContactTriangle, GraspFrame, Isometry3<f64>, PomTransform);

/// Alg. 1 `calcT`, `readPOM` and `calcTrans` for one observation (and the grasp frame they use).
fn calc(o: &Observation) -> grasp_frame::Result<Calc> {
    let [p1, p2, p3] = o.contacts;
    let triangle = ContactTriangle::from_contacts(p1, p2, p3)?;
    let grasp = GraspFrame::from_contacts(p1, p2, p3)?;
    let t = PomTransform::calc_trans(&grasp, &o.pom)?;
    Ok((triangle, grasp, o.pom, t))
}
