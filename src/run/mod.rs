//! `dexmanip run`: Alg. 1 on a physical Model O with cameras — or on its digital twin — with a
//! life cycle a real hand needs: start-up, grasp forming, a 30 Hz loop with deadlines, a safe stop
//! on every path out, and a JSON Lines log that `dexmanip report` turns into the paper's tables.
//!
//! The runner is generic over the hand ([`RunHand`]: a [`Hand`] that can also set its goal current
//! and release), the tracker ([`RunTracker`]) and the map, so that the same code drives
//! `model_o::ModelOHand` over a serial port (a real bus, or the twin's pseudo-terminal) and the
//! test doubles of its unit tests. Start-up of the servos (their checks, torque on) belongs to
//! the hand's constructor; [`Runner::run`] takes a started hand and owns everything after:
//!
//! 1. **home**: the tendons to the home pose (actuator 0, clamped into the limits) in steps of at
//!    most the limits' `max_step`, one per period;
//! 2. **form the grasp**: the goal current set to the forming current, the tendons closed by
//!    `form_step` per period until the tracker sees all three contacts on the object, then the
//!    contact triangle T checked against the task's object (`triangle_tolerance`), then the goal
//!    current raised to the run current;
//! 3. **the loop**: Alg. 1 ([`PomController::reach`]) for each goal, paced at `rate_hz`: each
//!    iteration sleeps until its deadline before it observes (the servos move meanwhile); one
//!    whose own work — map, bus, tracking, runner; not the twin's simulated photons — overran the
//!    period is marked late and counted, and the next one starts at once;
//! 4. **stop**, on completion, on a stop request (Ctrl-C) and on any error: no new goal is sent
//!    (the servos hold the last one), then the hand goes to its release pose and torque goes off;
//!    the log gets its [`log::End`] record and is synced.

pub mod log;
pub mod report;
mod settings;
pub mod signal;
pub mod task;
pub mod twin;

mod model_o;

use std::cell::RefCell;
use std::rc::Rc;
use std::time::{Duration, Instant};

use grasp_frame::{ContactTriangle, GraspFrame, Twist};
use nalgebra::Point3;
use pom_control::{
    ActuatorLimits, Command, Flow, Hand, Observation, Observe, Outcome, PaceAt, Parts,
    PomController, Termination, Tracker, TransitionMap,
};
use serde::Serialize;

pub use log::{End, Event, Header, Iteration, LogError, LogWriter, Record, RunLog, WaypointEnd};
pub use settings::{MAX_TIMEOUT_S, MAX_TRIANGLE_TOLERANCE, RunSettings};
pub use signal::StopFlag;
pub use task::{Task, TaskError};

/// A hand the runner can drive: Alg. 1's [`Hand`], plus what start-up and stop need.
pub trait RunHand: Hand {
    /// The tendon servos' present currents, A, positive when closing (contact detection).
    ///
    /// # Errors
    /// The hand's error.
    fn tendon_currents(&mut self) -> Result<[f64; 3], Self::Error>;

    /// Sets the tendon servos' goal current, A (current-based position mode).
    ///
    /// # Errors
    /// The hand's error (a current above the servos' limit, a bus failure).
    fn set_goal_current(&mut self, amperes: f64) -> Result<(), Self::Error>;

    /// Moves to `pose` (clamped into the limits), waits until it is reached or `timeout` passes,
    /// then switches torque off on every servo — torque off is attempted whatever happened before.
    fn release(&mut self, pose: [f64; 3], timeout: Duration) -> Release;
}

/// How a [`RunHand::release`] went.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct Release {
    /// Whether the release pose was reached.
    pub reached: bool,
    /// Whether torque went off on every servo.
    pub torque_off: bool,
    /// What failed.
    pub errors: Vec<String>,
}

/// A tracker the runner can log and re-arm.
pub trait RunTracker: Tracker {
    /// Quality figures of the last observation (the tags' reprojection RMS, px), if it has any.
    fn quality(&self) -> Option<Vec<f64>> {
        None
    }
    /// Time the last observation spent simulating the world (the twin's plant and rendering),
    /// which the deadline does not count; zero for a real rig.
    fn take_sim_time(&mut self) -> Duration {
        Duration::ZERO
    }
    /// The object was moved in the grasp (a contact change): forget the last state, so that the
    /// jump is not refused as an outlier.
    fn regrasped(&mut self) {}
}

/// Whoever moves the object at a contact change: a person at the keyboard, or the twin.
pub trait Operator {
    /// Asks for contact change `k` (0: the first) and returns once it is done.
    ///
    /// # Errors
    /// [`RunError::Interrupted`] when a stop is requested while waiting, or the operator's own
    /// failure.
    fn contact_change(&mut self, k: usize, stop: &StopFlag) -> Result<(), RunError>;
}

/// Why a run ended before its task was done.
#[derive(Debug, Clone, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// Bad runner settings.
    #[error("settings: {0}")]
    Settings(String),
    /// A bad task.
    #[error("task: {0}")]
    Task(String),
    /// A stop was requested (Ctrl-C, SIGTERM).
    #[error("interrupted ({0})")]
    Interrupted(&'static str),
    /// The hand refused to start: its servos are not the ones configured (missing, another
    /// model, limits that disagree with the calibration, a goal current above their limit).
    /// Nothing moved; torque was never switched on.
    #[error("start-up refused: {0}")]
    Refused(String),
    /// The hand failed.
    #[error("hand: {0}")]
    Hand(String),
    /// The tracker failed beyond Alg. 1's retries.
    #[error("tracker: {0}")]
    Tracker(String),
    /// The map could not answer.
    #[error("map: {0}")]
    Map(String),
    /// The grasp could not be formed, or is not the task's object.
    #[error("grasp: {0}")]
    Grasp(String),
    /// The grasp was lost during the run.
    #[error("grasp lost: {0}")]
    GraspLost(String),
    /// The operator (or the twin) could not change the contacts.
    #[error("contact change: {0}")]
    Operator(String),
    /// The log could not be written.
    #[error("log: {0}")]
    Log(String),
}

impl RunError {
    /// The kind written in the log's end record: `settings`, `interrupted`, `refused`, `hand`,
    /// `tracker`, `map`, `grasp`, `grasp lost`, `operator` or `log`.
    #[must_use]
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Settings(_) | Self::Task(_) => "settings",
            Self::Interrupted(_) => "interrupted",
            Self::Refused(_) => "refused",
            Self::Hand(_) => "hand",
            Self::Tracker(_) => "tracker",
            Self::Map(_) => "map",
            Self::Grasp(_) => "grasp",
            Self::GraspLost(_) => "grasp lost",
            Self::Operator(_) => "operator",
            Self::Log(_) => "log",
        }
    }
}

impl From<LogError> for RunError {
    fn from(e: LogError) -> Self {
        Self::Log(e.to_string())
    }
}

/// Why a wrapped hand, tracker or map call failed: the inner error, or a stop request seen before
/// anything was sent.
#[derive(Debug, thiserror::Error)]
pub enum Paced<E> {
    /// The wrapped call's error.
    #[error(transparent)]
    Inner(E),
    /// A stop was requested: nothing was sent.
    #[error("stop requested")]
    Stopped,
}

/// What the runner has seen of the present iteration.
#[derive(Debug)]
struct Scratch {
    start: Instant,
    period: Duration,
    stop: StopFlag,
    goal: usize,
    /// When the present iteration began (its frame was taken).
    frame_at: Option<Instant>,
    /// Simulated time since `frame_at`.
    sim: Duration,
    a: Option<[f64; 3]>,
    requested: Option<[f64; 3]>,
    sent: Option<[f64; 3]>,
    observed: Option<Observation>,
    quality: Option<Vec<f64>>,
    late: bool,
    work: Duration,
    sim_of_last: Duration,
    /// Time in the hand, the tracker and the map since `frame_at`.
    bus: Duration,
    track: Duration,
    map: Duration,
    /// The same, of the iteration that ended at the last frame.
    last_bus: Duration,
    last_track: Duration,
    last_map: Duration,
    late_count: usize,
    iterations: usize,
}

impl Scratch {
    fn t(&self, at: Instant) -> f64 {
        at.duration_since(self.start).as_secs_f64()
    }

    /// Sleeps until the next frame is due; marks the iteration late when its own work overran.
    fn pace(&mut self) {
        let now = Instant::now();
        if let Some(at) = self.frame_at {
            let work = now.duration_since(at).saturating_sub(self.sim);
            self.work = work;
            self.late = work > self.period;
            if !self.late {
                // Interruptible: wake at least every 10 ms to look at the stop flag.
                let mut left = self.period - work;
                while !left.is_zero() && !self.stop.requested() {
                    let nap = left.min(Duration::from_millis(10));
                    std::thread::sleep(nap);
                    left = left.saturating_sub(nap);
                }
            }
        }
        self.frame_at = Some(Instant::now());
        self.sim = Duration::ZERO;
        self.last_bus = std::mem::take(&mut self.bus);
        self.last_track = std::mem::take(&mut self.track);
        self.last_map = std::mem::take(&mut self.map);
    }
}

type Shared = Rc<RefCell<Scratch>>;

fn arr3(v: &[f64]) -> Option<[f64; 3]> {
    <[f64; 3]>::try_from(v).ok()
}

/// The hand as Alg. 1 sees it in a run: stop requests checked before every transaction, what is
/// read and sent noted for the log.
struct PacedHand<'a, H> {
    hand: &'a mut H,
    shared: Shared,
}

impl<H: Hand> PacedHand<'_, H> {
    /// One transaction: refused before anything is sent when a stop was asked, timed as bus
    /// time.
    fn transact(
        &mut self,
        f: impl FnOnce(&mut H) -> Result<(), H::Error>,
    ) -> Result<std::cell::RefMut<'_, Scratch>, Paced<H::Error>> {
        if self.shared.borrow().stop.requested() {
            return Err(Paced::Stopped);
        }
        let t0 = Instant::now();
        let r = f(self.hand).map_err(Paced::Inner);
        let mut s = self.shared.borrow_mut();
        s.bus += t0.elapsed();
        r.map(|()| s)
    }
}

impl<H: Hand> Hand for PacedHand<'_, H> {
    type Error = Paced<H::Error>;
    fn limits(&self) -> &[ActuatorLimits] {
        self.hand.limits()
    }
    fn read_actuators(&mut self, positions: &mut [f64]) -> Result<(), Self::Error> {
        let mut s = self.transact(|h| h.read_actuators(positions))?;
        s.a = arr3(positions);
        Ok(())
    }
    fn execute(&mut self, step: &[f64]) -> Result<(), Self::Error> {
        let mut s = self.transact(|h| h.execute(step))?;
        s.sent = arr3(step);
        Ok(())
    }
    fn grasp_lost(error: &Self::Error) -> bool {
        matches!(error, Paced::Inner(e) if H::grasp_lost(e))
    }
}

/// The tracker as Alg. 1 sees it in a run: paced to the loop rate.
struct PacedTracker<'a, T> {
    tracker: &'a mut T,
    shared: Shared,
}

impl<T: RunTracker> Tracker for PacedTracker<'_, T> {
    type Error = Paced<T::Error>;
    fn observe(&mut self) -> Result<Observation, Self::Error> {
        // The frame's deadline was kept, and a stop looked at, by the executor's pace hook
        // (`Logger::pace`); a stop asked since is the next hook's.
        let t0 = Instant::now();
        let seen = self.tracker.observe();
        let spent = t0.elapsed();
        let sim = self.tracker.take_sim_time();
        let mut s = self.shared.borrow_mut();
        s.sim += sim;
        s.sim_of_last = sim;
        s.track += spent.saturating_sub(sim);
        let o = seen.map_err(Paced::Inner)?;
        s.observed = Some(o);
        s.quality = self.tracker.quality();
        Ok(o)
    }
}

/// The map as Alg. 1 sees it in a run: ȧ as requested noted for the log.
struct PacedMap<'a, M> {
    map: &'a M,
    shared: Shared,
}

impl<M: TransitionMap> TransitionMap for PacedMap<'_, M> {
    type Error = M::Error;
    fn actuators(&self) -> usize {
        self.map.actuators()
    }
    fn actuation(
        &self,
        grasp: &GraspFrame,
        step: &Twist,
        triangle: &ContactTriangle,
        out: &mut [f64],
    ) -> Result<(), Self::Error> {
        let t0 = Instant::now();
        let r = self.map.actuation(grasp, step, triangle, out);
        let mut s = self.shared.borrow_mut();
        s.map += t0.elapsed();
        r?;
        s.requested = arr3(out);
        Ok(())
    }
}

/// Writes one [`Iteration`] per observed POM.
struct Logger<'a> {
    log: &'a mut LogWriter,
    shared: Shared,
    goal_position: [f64; 3],
    error: Option<LogError>,
}

impl<H, T, M> Observe<H, T, M> for Logger<'_> {
    /// Keeps the loop rate: sleeps until the frame is due (waking for a stop), then stops the
    /// goal — `Termination::Interrupted` — when a stop was asked.
    fn pace(&mut self, _at: PaceAt, _parts: Parts<'_, H, T, M>) -> Flow {
        let mut s = self.shared.borrow_mut();
        s.pace();
        if s.stop.requested() {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }

    /// A stop asked since the last frame: nothing more is sent.
    fn command(&mut self, _command: &Command<'_>, _parts: Parts<'_, H, T, M>) -> Flow {
        if self.shared.borrow().stop.requested() {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }

    fn iteration(&mut self, it: &pom_control::Iteration<'_>, _parts: Parts<'_, H, T, M>) -> Flow {
        self.record(it.index, &it.pom, it.distance);
        if self.error.is_some() {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}

impl Logger<'_> {
    fn record(&mut self, i: usize, pom: &Point3<f64>, distance: f64) {
        let mut s = self.shared.borrow_mut();
        let Some(o) = s.observed else { return };
        let (x, triangle) = frame_and_sides(&o);
        let record = Iteration {
            t: s.t(s.frame_at.unwrap_or(s.start)),
            goal: s.goal,
            i,
            a: s.a.take(),
            a_dot_requested: s.requested.take(),
            a_dot_sent: s.sent.take(),
            x,
            triangle,
            pom: [pom.x, pom.y, pom.z],
            goal_position: self.goal_position,
            distance,
            quality: s.quality.clone(),
            late: s.late && i > 0,
            work_s: if i > 0 { s.work.as_secs_f64() } else { 0.0 },
            sim_s: s.sim_of_last.as_secs_f64(),
            bus_s: if i > 0 { s.last_bus.as_secs_f64() } else { 0.0 },
            track_s: if i > 0 {
                s.last_track.as_secs_f64()
            } else {
                0.0
            },
            map_s: if i > 0 { s.last_map.as_secs_f64() } else { 0.0 },
        };
        if record.late {
            s.late_count += 1;
        }
        if i > 0 {
            s.iterations += 1;
        }
        drop(s);
        if self.error.is_none()
            && let Err(e) = self.log.write(&Record::Iteration(record))
        {
            self.error = Some(e);
            self.shared.borrow().stop.request();
        }
    }
}

/// The grasp frame (origin, rotation vector) and the triangle's sides of an observation.
fn frame_and_sides(o: &Observation) -> ([f64; 6], [f64; 3]) {
    let [p1, p2, p3] = o.contacts;
    let x = GraspFrame::from_contacts(p1, p2, p3).map_or([f64::NAN; 6], |g| {
        let pose = g.pose();
        let t = pose.translation.vector;
        let r = pose.rotation.scaled_axis();
        [t.x, t.y, t.z, r.x, r.y, r.z]
    });
    let sides = ContactTriangle::from_contacts(p1, p2, p3).map_or([f64::NAN; 3], |t| t.sides());
    (x, sides)
}

/// The record of a whole run, as its [`End`] record says.
pub type RunSummary = End;

/// Drives one run and writes its log.
pub struct Runner<'a> {
    log: &'a mut LogWriter,
    settings: RunSettings,
    stop: StopFlag,
    start: Instant,
    ended: bool,
}

impl std::fmt::Debug for Runner<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Runner")
            .field("log", &self.log.path())
            .field("settings", &self.settings)
            .finish_non_exhaustive()
    }
}

impl<'a> Runner<'a> {
    /// Starts a run's log with `header` (its `settings` field is filled from `settings`).
    ///
    /// # Errors
    /// [`RunError::Settings`], [`RunError::Log`].
    pub fn start(
        log: &'a mut LogWriter,
        mut header: Header,
        settings: RunSettings,
        stop: StopFlag,
    ) -> Result<Self, RunError> {
        settings.validate()?;
        header.settings = serde_json::to_value(&settings).unwrap_or_default();
        log.write(&Record::Header(header))?;
        Ok(Self {
            log,
            settings,
            stop,
            start: Instant::now(),
            ended: false,
        })
    }

    /// Seconds since the start.
    fn t(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// Logs an event.
    ///
    /// # Errors
    /// [`RunError::Log`].
    pub fn event(&mut self, what: &str, detail: serde_json::Value) -> Result<(), RunError> {
        let t = self.t();
        Ok(self.log.write(&Record::Event(Event {
            t,
            what: what.to_owned(),
            detail,
        }))?)
    }

    /// Ends a run that never got a hand (start-up failed or was interrupted): the end record says
    /// why; nothing was moved.
    ///
    /// # Errors
    /// [`RunError::Log`].
    pub fn abandon(mut self, error: &RunError) -> Result<End, RunError> {
        let end = End::early(self.t(), error.to_string(), error.kind());
        self.finish(&end)?;
        Ok(end)
    }

    fn finish(&mut self, end: &End) -> Result<(), RunError> {
        self.ended = true;
        self.log.write(&Record::End(end.clone()))?;
        self.log.sync()?;
        Ok(())
    }

    /// Runs `task` with a started hand: home, form the grasp, the goals, and the safe stop on
    /// every path out. Returns the end record (also the log's last line).
    ///
    /// # Errors
    /// [`RunError::Log`] only when even the end record cannot be written; every other failure is
    /// the end record's reason.
    pub fn run<H: RunHand, T: RunTracker, M: TransitionMap>(
        mut self,
        hand: &mut H,
        tracker: &mut T,
        map: &M,
        task: &Task,
        operator: &mut dyn Operator,
    ) -> Result<End, RunError> {
        let shared: Shared = Rc::new(RefCell::new(Scratch {
            start: self.start,
            period: self.settings.period(),
            stop: self.stop.clone(),
            goal: 0,
            frame_at: None,
            sim: Duration::ZERO,
            a: None,
            requested: None,
            sent: None,
            observed: None,
            quality: None,
            late: false,
            work: Duration::ZERO,
            sim_of_last: Duration::ZERO,
            bus: Duration::ZERO,
            track: Duration::ZERO,
            map: Duration::ZERO,
            last_bus: Duration::ZERO,
            last_track: Duration::ZERO,
            last_map: Duration::ZERO,
            late_count: 0,
            iterations: 0,
        }));
        let mut tally = Tally::default();
        let result = self.drive(hand, tracker, map, task, operator, &shared, &mut tally);
        // The safe stop, whatever happened: no new goal; release pose; torque off.
        let release = hand.release(
            self.settings.release_pose,
            Duration::from_secs_f64(self.settings.release_timeout),
        );
        let s = shared.borrow();
        let (reason, kind) = match &result {
            Ok(()) if self.settings.dry_run => ("dry run".to_owned(), "completed".to_owned()),
            Ok(()) => ("completed".to_owned(), "completed".to_owned()),
            Err(e) => (e.to_string(), e.kind().to_owned()),
        };
        let end = End {
            t: self.t(),
            reason,
            kind,
            iterations: s.iterations,
            late: s.late_count,
            reached: tally.reached,
            attempted: tally.attempted,
            released: release.reached,
            torque_off: release.torque_off,
            stop_errors: release.errors,
        };
        drop(s);
        self.finish(&end)?;
        Ok(end)
    }

    #[allow(clippy::too_many_arguments)]
    fn drive<H: RunHand, T: RunTracker, M: TransitionMap>(
        &mut self,
        hand: &mut H,
        tracker: &mut T,
        map: &M,
        task: &Task,
        operator: &mut dyn Operator,
        shared: &Shared,
        tally: &mut Tally,
    ) -> Result<(), RunError> {
        task.validate().map_err(|e| RunError::Task(e.to_string()))?;
        if map.actuators() != hand.limits().len() {
            return Err(RunError::Map(format!(
                "the map commands {} actuators, the hand has {}",
                map.actuators(),
                hand.limits().len()
            )));
        }
        self.check_stop("before homing")?;
        self.home(hand, shared)?;
        self.event("homed", serde_json::Value::Null)?;
        let first = self.form(hand, tracker, task, shared)?;
        let start = Point3::from(first.pom.translation.vector);
        let (x, sides) = frame_and_sides(&first);
        self.event(
            "grasp_formed",
            serde_json::json!({"triangle": sides, "x": x, "pom": [start.x, start.y, start.z]}),
        )?;
        hand.set_goal_current(self.settings.run_current)
            .map_err(|e| RunError::Hand(format!("setting the run current: {e}")))?;
        if self.settings.dry_run {
            return Ok(());
        }
        let mut goals = task
            .goals(&start)
            .map_err(|e| RunError::Task(e.to_string()))?;
        self.event("goals", serde_json::to_value(&goals).unwrap_or_default())?;
        let mut paced_hand = PacedHand {
            hand,
            shared: shared.clone(),
        };
        let mut paced_tracker = PacedTracker {
            tracker,
            shared: shared.clone(),
        };
        let paced_map = PacedMap {
            map,
            shared: shared.clone(),
        };
        let mut controller = PomController::new(
            &mut paced_hand,
            &mut paced_tracker,
            &paced_map,
            self.settings.control,
        )
        .map_err(|e| RunError::Settings(e.to_string()))?;
        let mut changes = 0;
        for gi in 0..goals.len() {
            self.check_stop("between goals")?;
            if goals[gi].change_before {
                self.event(
                    "contact_change_requested",
                    serde_json::json!({"k": changes}),
                )?;
                operator.contact_change(changes, &self.stop)?;
                controller.tracker_mut().tracker.regrasped();
                changes += 1;
                // As Alg. 1 lines 10–12 after a change: T and t come from the next observation;
                // the rest of the segment goes on in the palm-parallel plane through the new POM.
                let seen = controller
                    .tracker_mut()
                    .observe()
                    .map_err(|e| self.stop_or(RunError::Tracker(e.to_string())))?;
                let z = seen.pom.translation.vector.z;
                let segment = goals[gi].segment.clone();
                for g in goals[gi..].iter_mut().filter(|g| g.segment == segment) {
                    g.position[2] = z;
                }
                self.event(
                    "contact_changed",
                    serde_json::json!({"k": changes - 1, "pom_z": z,
                        "goals": &goals[gi..]}),
                )?;
            }
            shared.borrow_mut().goal = gi;
            let goal = Point3::from(goals[gi].position);
            let mut logger = Logger {
                log: self.log,
                shared: shared.clone(),
                goal_position: goals[gi].position,
                error: None,
            };
            let outcome = controller
                .reach(&goal, &mut logger)
                .map_err(|e| RunError::Settings(e.to_string()))?;
            if let Some(e) = logger.error.take() {
                return Err(e.into());
            }
            if goals[gi].segment != "return" {
                tally.attempted += 1;
                tally.reached += usize::from(outcome.reached());
            }
            self.log_outcome(gi, &outcome)?;
            self.check_stop("during the goal")?;
            if !outcome.termination.may_continue() {
                return Err(termination_error(&outcome.termination));
            }
        }
        Ok(())
    }

    fn log_outcome(&mut self, goal: usize, o: &Outcome) -> Result<(), RunError> {
        let t = self.t();
        Ok(self.log.write(&Record::WaypointEnd(WaypointEnd {
            t,
            goal,
            error: o.error.is_finite().then_some(o.error),
            iterations: o.iterations,
            traveled: o.traveled,
            termination: o.termination.label().to_owned(),
            message: o.termination.to_string(),
        }))?)
    }

    fn check_stop(&self, when: &'static str) -> Result<(), RunError> {
        if self.stop.requested() {
            Err(RunError::Interrupted(when))
        } else {
            Ok(())
        }
    }

    /// `error`, unless a stop was requested (then the interruption is the reason).
    fn stop_or(&self, error: RunError) -> RunError {
        if self.stop.requested() {
            RunError::Interrupted("stop requested")
        } else {
            error
        }
    }

    /// Steps the tendons to the home pose, one `max_step` per period.
    fn home<H: RunHand>(&mut self, hand: &mut H, shared: &Shared) -> Result<(), RunError> {
        let n = hand.limits().len();
        let mut a = vec![0.0; n];
        let mut step = vec![0.0; n];
        let deadline = Instant::now() + Duration::from_secs_f64(self.settings.form_timeout);
        loop {
            self.check_stop("while homing")?;
            hand.read_actuators(&mut a)
                .map_err(|e| self.stop_or(RunError::Hand(format!("homing: {e}"))))?;
            let mut done = true;
            for (i, l) in hand.limits().iter().enumerate() {
                let target = self.settings.home_pose[i].clamp(l.min(), l.max());
                step[i] = l.clamp_step(a[i], target - a[i]);
                done &= (target - a[i]).abs() < 5e-3;
            }
            if done {
                return Ok(());
            }
            if Instant::now() > deadline {
                return Err(RunError::Hand(format!(
                    "the tendons did not reach the home pose within {} s (at {a:?} rad)",
                    self.settings.form_timeout
                )));
            }
            hand.execute(&step)
                .map_err(|e| self.stop_or(RunError::Hand(format!("homing: {e}"))))?;
            shared.borrow_mut().pace();
        }
    }

    /// Closes the fingers at the forming current until every tendon is in contact — its
    /// servo's present current at least `contact_current`, the servo stalled on the object —
    /// and the tracker sees all three contacts; then checks T against the task's object.
    fn form<H: RunHand, T: RunTracker>(
        &mut self,
        hand: &mut H,
        tracker: &mut T,
        task: &Task,
        shared: &Shared,
    ) -> Result<Observation, RunError> {
        hand.set_goal_current(self.settings.form_current)
            .map_err(|e| {
                self.stop_or(RunError::Hand(format!("setting the forming current: {e}")))
            })?;
        let n = hand.limits().len();
        let mut a = vec![0.0; n];
        let mut step = vec![0.0; n];
        let deadline = Instant::now() + Duration::from_secs_f64(self.settings.form_timeout);
        let threshold = self.settings.contact_fraction * self.settings.form_current;
        loop {
            self.check_stop("while forming the grasp")?;
            shared.borrow_mut().pace();
            let currents = hand.tendon_currents().map_err(|e| {
                self.stop_or(RunError::Hand(format!("reading the tendon currents: {e}")))
            })?;
            let touching: Vec<bool> = currents.iter().map(|c| *c >= threshold).collect();
            if touching.iter().all(|t| *t) {
                // The cameras get Alg. 1's retries (a frame may miss a tag), one per period.
                let mut seen = tracker.observe();
                let _ = tracker.take_sim_time();
                for _ in 0..self.settings.control.tracker_retries {
                    if seen.is_ok() {
                        break;
                    }
                    self.check_stop("while forming the grasp")?;
                    shared.borrow_mut().pace();
                    seen = tracker.observe();
                    let _ = tracker.take_sim_time();
                }
                let o = seen.map_err(|e| {
                    self.stop_or(RunError::Grasp(format!(
                        "the fingers are on the object (tendon currents {:.2}, {:.2}, {:.2} A) \
                         but the tracker does not see the grasp: {e}",
                        currents[0], currents[1], currents[2]
                    )))
                })?;
                let (_, sides) = frame_and_sides(&o);
                let want = self.settings.object.unwrap_or(task.object().0);
                let worst = sides
                    .iter()
                    .zip(&want)
                    .map(|(s, w)| (s - w).abs())
                    .fold(0.0, f64::max);
                // NaN sides (a degenerate triangle) fail the check too.
                if worst.is_nan() || worst > self.settings.triangle_tolerance {
                    return Err(RunError::Grasp(format!(
                        "the contact triangle's sides are {:.1}, {:.1}, {:.1} mm, the expected \
                         object's {:.1}, {:.1}, {:.1} mm (tolerance {:.1} mm)",
                        sides[0] * 1e3,
                        sides[1] * 1e3,
                        sides[2] * 1e3,
                        want[0] * 1e3,
                        want[1] * 1e3,
                        want[2] * 1e3,
                        self.settings.triangle_tolerance * 1e3
                    )));
                }
                // Hold the tendons where they are (goal = present position) before the
                // current goes up, so that they do not go on closing into the object.
                hand.read_actuators(&mut a)
                    .map_err(|e| self.stop_or(RunError::Hand(format!("holding the grasp: {e}"))))?;
                step.iter_mut().for_each(|s| *s = 0.0);
                hand.execute(&step)
                    .map_err(|e| self.stop_or(RunError::Hand(format!("holding the grasp: {e}"))))?;
                return Ok(o);
            }
            if Instant::now() > deadline {
                return Err(RunError::Grasp(format!(
                    "the fingers did not close on the object within {} s: tendon currents \
                     {:.3}, {:.3}, {:.3} A, contact at {threshold:.3} A (is the object in the hand?)",
                    self.settings.form_timeout, currents[0], currents[1], currents[2]
                )));
            }
            hand.read_actuators(&mut a)
                .map_err(|e| self.stop_or(RunError::Hand(format!("forming the grasp: {e}"))))?;
            // Close the tendons not yet in contact; hold the others.
            for (i, l) in hand.limits().iter().enumerate() {
                step[i] = if touching[i] {
                    0.0
                } else {
                    l.clamp_step(a[i], self.settings.form_step)
                };
            }
            hand.execute(&step)
                .map_err(|e| self.stop_or(RunError::Hand(format!("forming the grasp: {e}"))))?;
        }
    }
}

impl Drop for Runner<'_> {
    /// A runner dropped without an end record (a panic in a caller's hand or tracker) still
    /// leaves a valid log: the end record says so.
    fn drop(&mut self) {
        if !self.ended {
            let _ = self.log.write(&Record::End(End::early(
                self.t(),
                "the runner was dropped before the run ended".into(),
                "aborted",
            )));
            let _ = self.log.sync();
        }
    }
}

#[derive(Debug, Default)]
struct Tally {
    reached: usize,
    attempted: usize,
}

/// The run error of a termination that stops a waypoint sequence.
fn termination_error(t: &Termination) -> RunError {
    let message = t.failure().map_or_else(String::new, |f| f.to_string());
    match t {
        Termination::GraspLost(_) => RunError::GraspLost(message),
        Termination::TrackerFailure(_) => RunError::Tracker(message),
        Termination::MapFailure(_) => RunError::Map(message),
        Termination::Interrupted => RunError::Interrupted("during the goal"),
        _ => RunError::Hand(message),
    }
}

#[cfg(test)]
mod tests;
