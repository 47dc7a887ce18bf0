//! [`Runner`]: one run's life cycle — home, form the grasp, the goals on Alg. 1's executor, and
//! the safe stop on every path out — and its log.

use std::time::Instant;

use grasp_frame::ContactTriangle;
use nalgebra::Point3;
use pom_control::{
    Failure, Greedy, Observation, Outcome, Planner, PomController, Termination, Tracker,
    TransitionMap,
};

use crate::error::{GraspError, OperatorError, Phase, RunError};
use crate::log::{
    End, EndKind, Event, FormedGrasp, Header, LogWriter, Record, RunEvent, WaypointEnd,
};
use crate::pacer::{GoalObserver, Pacer, origin_and_rotation_vector};
use crate::settings::CheckedSettings;
use crate::signal::StopFlag;
use crate::task::Task;
use crate::{Operator, RunHand, RunTracker};

/// How a run went: its end record (also the log's last line), the grasp when it was formed —
/// what a dry run is for — and the error that ended the run early, typed (the end record has
/// its message).
#[derive(Debug)]
pub struct RunSummary {
    /// The end record.
    pub end: End,
    /// The grasp as formed (`None` when the run ended before).
    pub grasp: Option<FormedGrasp>,
    /// Why the run ended early (`None`: it completed).
    pub error: Option<RunError>,
}

/// Drives one run and writes its log.
pub struct Runner<'a> {
    log: &'a mut LogWriter,
    settings: CheckedSettings,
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

#[derive(Debug, Default)]
struct Tally {
    reached: usize,
    attempted: usize,
}

impl<'a> Runner<'a> {
    /// Starts a run's log with `header` (its `settings` and `version` fields are filled in
    /// here).
    ///
    /// # Errors
    /// [`RunError::Log`].
    pub fn start(
        log: &'a mut LogWriter,
        mut header: Header,
        settings: CheckedSettings,
        stop: StopFlag,
    ) -> Result<Self, RunError> {
        header.version = crate::log::LOG_VERSION;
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

    /// The settings of the run.
    #[must_use]
    pub fn settings(&self) -> &CheckedSettings {
        &self.settings
    }

    fn t(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// Logs an event (a caller's own, such as the hand's start-up statuses).
    ///
    /// # Errors
    /// [`RunError::Log`].
    pub fn event(&mut self, event: RunEvent) -> Result<(), RunError> {
        let t = self.t();
        Ok(self.log.write(&Record::Event(Event { t, event }))?)
    }

    /// Ends a run that never got a hand (start-up failed or was interrupted): the end record says
    /// why; nothing was moved.
    ///
    /// # Errors
    /// [`RunError::Log`].
    pub fn abandon(mut self, error: RunError) -> Result<RunSummary, RunError> {
        let end = End::early(self.t(), error.to_string(), error.kind(), error.phase());
        self.finish(&end)?;
        Ok(RunSummary {
            end,
            grasp: None,
            error: Some(error),
        })
    }

    fn finish(&mut self, end: &End) -> Result<(), RunError> {
        self.ended = true;
        self.log.write(&Record::End(end.clone()))?;
        self.log.sync()?;
        Ok(())
    }

    /// Runs `task` with a started hand: home, form the grasp, the goals, and the safe stop on
    /// every path out. Returns the end record (also the log's last line) and the grasp formed.
    ///
    /// # Errors
    /// [`RunError::Log`] only when even the end record cannot be written; every other failure is
    /// the end record's reason.
    pub fn run<H: RunHand, T: RunTracker, M: TransitionMap>(
        self,
        hand: &mut H,
        tracker: &mut T,
        map: &M,
        task: &Task,
        operator: &mut dyn Operator,
    ) -> Result<RunSummary, RunError> {
        self.run_planned(hand, tracker, map, &mut Greedy, task, operator)
    }

    /// [`Runner::run`] choosing each step with `planner` instead of greedy Alg. 1 (an
    /// [`Mpc`](pom_control::Mpc) over the map's feasibility model, say). A goal the planner gives
    /// up ([`Termination::Unreachable`]) keeps the grasp: the run goes on to the next goal.
    ///
    /// # Errors
    /// As [`Runner::run`].
    ///
    /// An explore task ([`Task::Explore`]) takes its steps from its own
    /// [`Explore`](crate::explore::Explore) planner, not from `planner`.
    pub fn run_planned<H: RunHand, T: RunTracker, M: TransitionMap, P: for<'m> Planner<&'m M>>(
        self,
        hand: &mut H,
        tracker: &mut T,
        map: &M,
        planner: &mut P,
        task: &Task,
        operator: &mut dyn Operator,
    ) -> Result<RunSummary, RunError> {
        if let Task::Explore { seed, step_rad, .. } = task {
            let mut explore = crate::explore::Explore::new(*step_rad, *seed);
            return self.run_with(hand, tracker, map, &mut explore, task, operator);
        }
        self.run_with(hand, tracker, map, planner, task, operator)
    }

    fn run_with<H: RunHand, T: RunTracker, M: TransitionMap, P: for<'m> Planner<&'m M>>(
        mut self,
        hand: &mut H,
        tracker: &mut T,
        map: &M,
        planner: &mut P,
        task: &Task,
        operator: &mut dyn Operator,
    ) -> Result<RunSummary, RunError> {
        let mut pacer = Pacer::new(self.start, self.settings.period(), self.stop.clone());
        let mut tally = Tally::default();
        let mut grasp = None;
        let n = hand.limits().len();
        let result = self.drive(
            hand, tracker, map, planner, task, operator, &mut pacer, &mut tally, &mut grasp,
        );
        // The safe stop, whatever happened: no new goal; release pose; torque off. A release
        // pose of the wrong length was refused before anything moved; here the open hand stands
        // in for it.
        let pose = self
            .settings
            .pose("the release pose", self.settings.release_pose.as_ref(), n)
            .unwrap_or_else(|_| vec![0.0; n]);
        let release = hand.release(&pose, self.settings.release_timeout);
        let (reason, kind, phase) = match &result {
            Ok(()) if self.settings.dry_run => ("dry run".to_owned(), EndKind::Completed, None),
            Ok(()) => ("completed".to_owned(), EndKind::Completed, None),
            Err(e) => (e.to_string(), e.kind(), e.phase()),
        };
        let end = End {
            t: self.t(),
            reason,
            kind,
            phase,
            iterations: pacer.iterations,
            late: pacer.late_count,
            reached: tally.reached,
            attempted: tally.attempted,
            released: release.reached,
            torque_off: release.torque_off,
            stop_errors: release.errors,
        };
        self.finish(&end)?;
        Ok(RunSummary {
            end,
            grasp,
            error: result.err(),
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn drive<H: RunHand, T: RunTracker, M: TransitionMap, P: for<'m> Planner<&'m M>>(
        &mut self,
        hand: &mut H,
        tracker: &mut T,
        map: &M,
        planner: &mut P,
        task: &Task,
        operator: &mut dyn Operator,
        pacer: &mut Pacer,
        tally: &mut Tally,
        grasp: &mut Option<FormedGrasp>,
    ) -> Result<(), RunError> {
        task.validate()?;
        let n = hand.limits().len();
        if map.actuators() != n {
            return Err(RunError::Actuators {
                what: "the map",
                got: map.actuators(),
                hand: n,
            });
        }
        let home = self
            .settings
            .pose("the home pose", self.settings.home_pose.as_ref(), n)?;
        self.settings
            .pose("the release pose", self.settings.release_pose.as_ref(), n)?;
        self.check_stop(Phase::StartUp)?;
        self.home(hand, pacer, &home)?;
        self.event(RunEvent::Homed)?;
        let first = self.form(hand, tracker, task, pacer)?;
        let start = Point3::from(first.pom.translation.vector);
        let formed = formed_grasp(&first);
        *grasp = Some(formed.clone());
        self.event(RunEvent::GraspFormed(formed))?;
        hand.set_goal_current(self.settings.run_current)
            .map_err(|e| {
                self.stop_or(
                    Phase::Forming,
                    RunError::hand(Phase::Forming, "setting the run current", e),
                )
            })?;
        if self.settings.dry_run {
            return Ok(());
        }
        let mut goals = task.goals(&start)?;
        self.event(RunEvent::Goals(goals.clone()))?;
        let mut controller =
            PomController::new(&mut *hand, &mut *tracker, map, self.settings.control)
                .map_err(|source| RunError::Control { goal: 0, source })?
                .with_planner(planner);
        let mut changes = 0;
        for gi in 0..goals.len() {
            self.check_stop(Phase::Loop)?;
            if goals[gi].change_before {
                self.event(RunEvent::ContactChangeRequested { k: changes })?;
                operator
                    .contact_change(changes, &self.stop)
                    .map_err(|e| match e {
                        OperatorError::Interrupted => RunError::Interrupted {
                            phase: Phase::ContactChange,
                        },
                        OperatorError::Failed(source) => RunError::Operator { k: changes, source },
                    })?;
                controller.tracker_mut().regrasped();
                // Nothing sent before the change is in flight for the new contacts.
                controller.forget_in_flight();
                changes += 1;
                // As Alg. 1 lines 10–12 after a change: T and t come from the next observation;
                // the rest of the segment goes on in the palm-parallel plane through the new POM.
                // With cameras `latency` frames late, the first `latency` frames after the change
                // still show the object before it: they are read and set aside.
                let mut set_aside = self.settings.control.latency;
                let seen = loop {
                    pacer.pace();
                    let frame = controller.tracker_mut().observe();
                    pacer.add_sim(controller.tracker_mut().take_sim_time());
                    if set_aside == 0 {
                        break frame;
                    }
                    set_aside -= 1;
                };
                let seen = seen.map_err(|e| {
                    self.stop_or(
                        Phase::ContactChange,
                        RunError::Tracker {
                            phase: Phase::ContactChange,
                            source: Failure::new(e),
                        },
                    )
                })?;
                let z = seen.pom.translation.vector.z;
                let segment = goals[gi].segment.clone();
                for g in goals[gi..].iter_mut().filter(|g| g.segment == segment) {
                    g.position[2] = z;
                }
                self.event(RunEvent::ContactChanged {
                    k: changes - 1,
                    pom_z: z,
                    goals: goals[gi..].to_vec(),
                })?;
            }
            if let Some(n) = task.goal_iterations(gi) {
                // An explore goal: its own number of steps, never cut short for no progress.
                let params = self.settings.control.max_iterations(n).no_stall();
                controller
                    .set_params(params)
                    .map_err(|source| RunError::Control { goal: gi, source })?;
            }
            let goal = Point3::from(goals[gi].position);
            let mut observer = GoalObserver {
                log: self.log,
                pacer,
                goal: gi,
                goal_position: goals[gi].position,
                error: None,
            };
            let outcome = controller
                .reach(&goal, &mut observer)
                .map_err(|source| RunError::Control { goal: gi, source })?;
            if let Some(e) = observer.error.take() {
                return Err(e.into());
            }
            if goals[gi].segment != "return" {
                tally.attempted += 1;
                tally.reached += usize::from(outcome.reached());
            }
            self.log_outcome(gi, &outcome)?;
            self.check_stop(Phase::Loop)?;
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
            termination: o.termination.kind(),
            message: o.termination.to_string(),
        }))?)
    }

    fn check_stop(&self, phase: Phase) -> Result<(), RunError> {
        if self.stop.requested() {
            Err(RunError::Interrupted { phase })
        } else {
            Ok(())
        }
    }

    /// `error`, unless a stop was requested (then the interruption is the reason).
    fn stop_or(&self, phase: Phase, error: RunError) -> RunError {
        if self.stop.requested() {
            RunError::Interrupted { phase }
        } else {
            error
        }
    }

    fn hand_error<E>(&self, phase: Phase, action: &'static str, e: E) -> RunError
    where
        E: std::error::Error + Send + Sync + 'static,
    {
        self.stop_or(phase, RunError::hand(phase, action, e))
    }

    /// Steps the tendons to the home pose, one `max_step` per period.
    fn home<H: RunHand>(
        &mut self,
        hand: &mut H,
        pacer: &mut Pacer,
        home: &[f64],
    ) -> Result<(), RunError> {
        let n = hand.limits().len();
        let mut a = vec![0.0; n];
        let mut step = vec![0.0; n];
        let deadline = Instant::now() + self.settings.form_timeout;
        loop {
            self.check_stop(Phase::Homing)?;
            hand.read_actuators(&mut a)
                .map_err(|e| self.hand_error(Phase::Homing, "reading the tendons", e))?;
            let mut done = true;
            for (i, l) in hand.limits().iter().enumerate() {
                let target = home[i].clamp(l.min(), l.max());
                step[i] = l.clamp_step(a[i], target - a[i]);
                done &= (target - a[i]).abs() < 5e-3;
            }
            if done {
                return Ok(());
            }
            if Instant::now() > deadline {
                return Err(RunError::NotHomed {
                    timeout: self.settings.form_timeout,
                    positions: a,
                });
            }
            hand.execute(&step)
                .map_err(|e| self.hand_error(Phase::Homing, "stepping the tendons", e))?;
            pacer.pace();
        }
    }

    /// Closes the fingers at the forming current until every tendon is in contact — its
    /// servo's present current at least `contact_fraction` of the forming current, the servo
    /// stalled on the object — and the tracker sees all three contacts; then checks T against
    /// the task's object and holds the tendons where they are.
    fn form<H: RunHand, T: RunTracker>(
        &mut self,
        hand: &mut H,
        tracker: &mut T,
        task: &Task,
        pacer: &mut Pacer,
    ) -> Result<Observation, RunError> {
        const PHASE: Phase = Phase::Forming;
        hand.set_goal_current(self.settings.form_current)
            .map_err(|e| self.hand_error(PHASE, "setting the forming current", e))?;
        let n = hand.limits().len();
        let mut a = vec![0.0; n];
        let mut step = vec![0.0; n];
        let mut currents = vec![0.0; n];
        let deadline = Instant::now() + self.settings.form_timeout;
        let threshold = self.settings.contact_fraction * self.settings.form_current;
        loop {
            self.check_stop(PHASE)?;
            pacer.pace();
            hand.tendon_currents(&mut currents)
                .map_err(|e| self.hand_error(PHASE, "reading the tendon currents", e))?;
            if currents.iter().all(|c| *c >= threshold) {
                let o = self.observe_grasp(tracker, pacer, &currents)?;
                self.check_object(&o, task)?;
                // Hold the tendons where they are (a zero step: the Model O's driver keeps
                // each goal, bounded near the present position) before the current goes up,
                // so that they do not go on closing into the object.
                hand.read_actuators(&mut a)
                    .map_err(|e| self.hand_error(PHASE, "holding the grasp", e))?;
                step.iter_mut().for_each(|s| *s = 0.0);
                hand.execute(&step)
                    .map_err(|e| self.hand_error(PHASE, "holding the grasp", e))?;
                return Ok(o);
            }
            if Instant::now() > deadline {
                return Err(GraspError::NotClosed {
                    timeout: self.settings.form_timeout,
                    currents,
                    threshold,
                }
                .into());
            }
            hand.read_actuators(&mut a)
                .map_err(|e| self.hand_error(PHASE, "reading the tendons", e))?;
            // Close the tendons not yet in contact; hold the others.
            for (i, l) in hand.limits().iter().enumerate() {
                step[i] = if currents[i] >= threshold {
                    0.0
                } else {
                    l.clamp_step(a[i], self.settings.form_step)
                };
            }
            hand.execute(&step)
                .map_err(|e| self.hand_error(PHASE, "closing the tendons", e))?;
        }
    }

    /// The formed grasp as the tracker sees it, with Alg. 1's retries (a frame may miss a tag),
    /// one per period.
    fn observe_grasp<T: RunTracker>(
        &self,
        tracker: &mut T,
        pacer: &mut Pacer,
        currents: &[f64],
    ) -> Result<Observation, RunError> {
        let mut seen = tracker.observe();
        pacer.add_sim(tracker.take_sim_time());
        for _ in 0..self.settings.control.tracker_retries {
            if seen.is_ok() {
                break;
            }
            self.check_stop(Phase::Forming)?;
            pacer.pace();
            seen = tracker.observe();
            pacer.add_sim(tracker.take_sim_time());
        }
        seen.map_err(|e| {
            self.stop_or(
                Phase::Forming,
                GraspError::NotSeen {
                    currents: currents.to_vec(),
                    source: Failure::new(e),
                }
                .into(),
            )
        })
    }

    /// T of `o` against the task's object (or the settings' `object`).
    fn check_object(&self, o: &Observation, task: &Task) -> Result<(), RunError> {
        let sides = triangle_sides(o);
        let want = self.settings.object.unwrap_or(task.object().0);
        let worst = sides
            .iter()
            .zip(&want)
            .map(|(s, w)| (s - w).abs())
            .fold(0.0, f64::max);
        // NaN sides (a degenerate triangle) fail the check too.
        if worst.is_nan() || worst > self.settings.triangle_tolerance {
            return Err(GraspError::WrongObject {
                sides,
                expected: want,
                tolerance: self.settings.triangle_tolerance,
            }
            .into());
        }
        Ok(())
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
                EndKind::Aborted,
                None,
            )));
            let _ = self.log.sync();
        }
    }
}

/// The contact triangle's sides of an observation (NaN for a degenerate one).
fn triangle_sides(o: &Observation) -> [f64; 3] {
    let [p1, p2, p3] = o.contacts;
    ContactTriangle::from_contacts(p1, p2, p3).map_or([f64::NAN; 3], |t| t.sides())
}

fn formed_grasp(o: &Observation) -> FormedGrasp {
    let [p1, p2, p3] = o.contacts;
    let x = grasp_frame::GraspFrame::from_contacts(p1, p2, p3)
        .map_or([f64::NAN; 6], |g| origin_and_rotation_vector(&g));
    let p = o.pom.translation.vector;
    FormedGrasp {
        triangle: triangle_sides(o),
        x,
        pom: [p.x, p.y, p.z],
    }
}

/// The run error of a termination that stops a waypoint sequence (one that may not continue).
fn termination_error(t: &Termination) -> RunError {
    match t {
        // A drop the executor saw (`ModeParams::react`) is a grasp lost: the safe stop follows.
        Termination::GraspLost(f) | Termination::Dropped { reason: f } => {
            RunError::GraspLost(f.clone())
        }
        Termination::TrackerFailure(f) => RunError::Tracker {
            phase: Phase::Loop,
            source: f.clone(),
        },
        Termination::MapFailure(f) => RunError::Map(f.clone()),
        Termination::PlannerFailure(f) => RunError::Planner(f.clone()),
        Termination::HandFault(f) => RunError::Hand {
            phase: Phase::Loop,
            action: "a control step",
            source: f.clone(),
        },
        // Interrupted, and any termination a later pom-control adds that stops a sequence
        // without an error of its own.
        _ => RunError::Interrupted { phase: Phase::Loop },
    }
}
