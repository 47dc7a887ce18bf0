//! Watching, pacing and stopping Alg. 1: [`Observe`], the one observer of the executor, and
//! [`ControlObserver`], its short form.

use std::time::Duration;

use grasp_frame::{ContactTriangle, GraspFrame, Twist};
use nalgebra::Point3;

use crate::modes::Mode;
use crate::outcome::Outcome;
use crate::tracker::Observation;

/// What an observer tells the executor after each hook.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[must_use]
pub enum Flow {
    /// Go on.
    #[default]
    Continue,
    /// Stop now: nothing more is sent to the hand, and the goal ends with
    /// [`Termination::Interrupted`](crate::Termination::Interrupted) (unless the iteration that
    /// said so also reached it).
    Stop,
}

/// The controller's parts, lent to an observer during a hook: a runner reads its tracker's
/// quality figures or takes its simulated time here without wrapping the tracker. The hand is
/// lent for reading only, so that every command goes through the executor's limits.
#[derive(Debug)]
#[non_exhaustive]
pub struct Parts<'a, H, T, M> {
    /// The hand.
    pub hand: &'a H,
    /// The tracker.
    pub tracker: &'a mut T,
    /// The map.
    pub map: &'a M,
}

/// When [`Observe::pace`] is called: before observation attempt `attempt` (0 first, then one per
/// retry after a failed observation) of iteration `iteration` (0: the goal's first observation,
/// Alg. 1 lines 1–3; i ≥ 1: lines 10–12 after the hand command of iteration i).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PaceAt {
    /// The iteration, 0 to `max_iterations`.
    pub iteration: usize,
    /// The attempt, 0 to `tracker_retries`.
    pub attempt: usize,
}

/// One iteration's hand command: what the planner asked and what was sent.
#[derive(Debug, Clone, Copy)]
#[non_exhaustive]
pub struct Command<'a> {
    /// The iteration, 1 to `max_iterations`.
    pub iteration: usize,
    /// X_g, the grasp-frame goal of the iteration (Alg. 1 line 4).
    pub goal_frame: GraspFrame,
    /// Ẋ, the grasp-frame reference the planner chose (line 7 for [`Greedy`](crate::Greedy)).
    pub reference: Twist,
    /// The actuator positions read before the command, rad.
    pub positions: &'a [f64],
    /// ȧ as the planner asked for it (line 8), rad.
    pub requested: &'a [f64],
    /// ȧ as sent (line 9): clamped to the hand's limits, rad.
    pub sent: &'a [f64],
}

/// Wall time an iteration spent in each phase. Iteration 0 has only `pace` and `tracker`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub struct Timings {
    /// In [`Observe::pace`] (waiting for the deadline), over every attempt.
    pub pace: Duration,
    /// In the planner, its map queries included (lines 7–8).
    pub plan: Duration,
    /// In the hand: reading the positions and executing the step (line 9).
    pub hand: Duration,
    /// In the tracker, over every attempt, failed ones included (lines 10–12).
    pub tracker: Duration,
}

/// The whole of one iteration, as [`Observe::iteration`] sees it after the observation that ends
/// it (palm frame, m, rad).
#[derive(Debug, Clone, Copy)]
#[non_exhaustive]
pub struct Iteration<'a> {
    /// 0 for the goal's first observation (before any command), then 1 to `max_iterations`.
    pub index: usize,
    /// M_g, the goal.
    pub goal: &'a Point3<f64>,
    /// The observation that ends the iteration.
    pub observation: &'a Observation,
    /// X, the grasp frame of the observed contacts (Eq. 7).
    pub grasp: &'a GraspFrame,
    /// T, the contact triangle.
    pub triangle: &'a ContactTriangle,
    /// M's position.
    pub pom: Point3<f64>,
    /// ε, M's distance from M_g (line 13).
    pub distance: f64,
    /// The command of the iteration (`None` for iteration 0).
    pub command: Option<Command<'a>>,
    /// The iteration's manipulation mode ([`ModeClassifier`](crate::ModeClassifier);
    /// [`Mode::Normal`] for iteration 0).
    pub mode: Mode,
    /// Where the time went.
    pub timings: Timings,
}

/// The executor's observer ([`PomController::reach`](crate::PomController::reach)): it sees
/// each iteration whole, paces it, and may stop it — argmin's `Observe` for Alg. 1. Every method
/// has a no-op default.
///
/// One iteration i ≥ 1 of a goal runs, in this order:
///
/// 1. the planner (lines 4, 6–8), the hand's positions read, the step clamped;
/// 2. [`Observe::command`] with what will be sent — [`Flow::Stop`] here sends nothing;
/// 3. the hand command (line 9);
/// 4. [`Observe::pace`] before each observation attempt — a runner waits for its frame deadline
///    here (the servos move meanwhile), a simulation does nothing — and the tracker (lines 10–12);
/// 5. [`Observe::iteration`] with everything above and ε (line 13); then lines 14–15.
///
/// Iteration 0 is step 4 and 5 alone (lines 1–3). [`Observe::outcome`] ends every goal, however
/// it ends. A [`Flow::Stop`] from any hook ends the goal there with
/// [`Termination::Interrupted`](crate::Termination::Interrupted), no further hand command sent;
/// an iteration that reaches the goal ends as reached even if its observer said stop.
///
/// `H`, `T`, `M` are the controller's hand, tracker and map types, lent through [`Parts`].
/// Every [`ControlObserver`] is an `Observe` for any parts.
///
/// # Example: stop after N iterations
///
/// ```
/// # use std::{cell::RefCell, rc::Rc};
/// # use grasp_frame::{ContactTriangle, GraspFrame, Twist};
/// # use nalgebra::{Isometry3, Point3};
/// # use pom_control::{ActuatorLimits, ControllerParams, GoalMode, Hand, Observation, Tracker, TransitionMap};
/// # type Shared = Rc<RefCell<[f64; 3]>>;
/// # #[derive(Debug)] struct MyHand(Shared, [ActuatorLimits; 3]);
/// # impl Hand for MyHand {
/// #     type Error = std::io::Error;
/// #     fn limits(&self) -> &[ActuatorLimits] { &self.1 }
/// #     fn read_actuators(&mut self, out: &mut [f64]) -> Result<(), Self::Error> { out.copy_from_slice(&*self.0.borrow()); Ok(()) }
/// #     fn execute(&mut self, s: &[f64]) -> Result<(), Self::Error> { for (a, s) in self.0.borrow_mut().iter_mut().zip(s) { *a += s } Ok(()) }
/// # }
/// # #[derive(Debug)] struct MyTracker(Shared, ContactTriangle);
/// # impl Tracker for MyTracker {
/// #     type Error = std::io::Error;
/// #     fn observe(&mut self) -> Result<Observation, Self::Error> {
/// #         let a = *self.0.borrow();
/// #         let x = Isometry3::translation(0.01 * a[0], 0.01 * a[1], 0.1 + 0.01 * a[2]);
/// #         Ok(Observation { contacts: self.1.canonical_contacts().map(|c| x * c), pom: x * Isometry3::translation(0.0, 0.0, 0.05) })
/// #     }
/// # }
/// # #[derive(Debug)] struct MyMap;
/// # impl TransitionMap for MyMap {
/// #     type Error = std::io::Error;
/// #     fn actuators(&self) -> usize { 3 }
/// #     fn actuation(&self, _: &GraspFrame, s: &Twist, _: &ContactTriangle, out: &mut [f64]) -> Result<(), Self::Error> {
/// #         for i in 0..3 { out[i] = s.translation[i] / 0.01 } Ok(())
/// #     }
/// # }
/// # let plant: Shared = Rc::default();
/// # let hand = MyHand(plant.clone(), [ActuatorLimits::new(-3.0, 3.0, 0.2)?; 3]);
/// # let tracker = MyTracker(plant, ContactTriangle::from_sides(0.075, 0.080, 0.078)?);
/// use pom_control::{Flow, Iteration, Observe, Parts, PomController, Termination};
///
/// /// Counts iterations and stops after `n` commands.
/// struct StopAfter { n: usize, seen: usize }
///
/// impl<H, T, M> Observe<H, T, M> for StopAfter {
///     fn iteration(&mut self, it: &Iteration<'_>, _parts: Parts<'_, H, T, M>) -> Flow {
///         self.seen += 1;
///         if it.index >= self.n { Flow::Stop } else { Flow::Continue }
///     }
/// }
///
/// let params = ControllerParams::new().goal(GoalMode::KeepOrientation);
/// let mut controller = PomController::new(hand, tracker, MyMap, params)?;
/// let mut stop = StopAfter { n: 3, seen: 0 };
/// let outcome = controller.reach(&Point3::new(0.02, 0.0, 0.15), &mut stop)?;
/// assert_eq!(outcome.termination, Termination::Interrupted);
/// assert_eq!(outcome.iterations, 3);
/// assert_eq!(stop.seen, 4); // iteration 0 (the first observation), then 1, 2, 3
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub trait Observe<H, T, M> {
    /// Before each observation attempt (see the trait's docs for where that falls): wait for a
    /// deadline here. `Flow::Stop` ends the goal before the tracker is asked.
    fn pace(&mut self, _at: PaceAt, _parts: Parts<'_, H, T, M>) -> Flow {
        Flow::Continue
    }

    /// Just before the hand command of an iteration, with what will be sent. `Flow::Stop` ends
    /// the goal with nothing sent.
    fn command(&mut self, _command: &Command<'_>, _parts: Parts<'_, H, T, M>) -> Flow {
        Flow::Continue
    }

    /// After the observation that ends an iteration (including iteration 0), with all of it.
    fn iteration(&mut self, _iteration: &Iteration<'_>, _parts: Parts<'_, H, T, M>) -> Flow {
        Flow::Continue
    }

    /// When a goal is finished, however it finished.
    fn outcome(&mut self, _goal: &Point3<f64>, _outcome: &Outcome) {}
}

/// Watches Alg. 1 run through the POM positions and the commands alone; every method has a no-op
/// default. It is the short form of [`Observe`]: every `ControlObserver` is an `Observe`
/// (`on_pom` from [`Observe::iteration`], `on_command` from [`Observe::command`], `on_outcome`
/// from [`Observe::outcome`]), and never stops or paces a run.
pub trait ControlObserver {
    /// Called with every observed POM position (the first before any step), palm frame.
    fn on_pom(&mut self, _iteration: usize, _pom: &Point3<f64>, _error: f64) {}
    /// Called with every command about to be sent to the hand (already clamped), rad.
    fn on_command(&mut self, _iteration: usize, _step: &[f64]) {}
    /// Called when a goal is finished.
    fn on_outcome(&mut self, _goal: &Point3<f64>, _outcome: &Outcome) {}
}

/// `()` ignores everything: `controller.reach(&goal, &mut ())`.
impl ControlObserver for () {}

impl<O: ControlObserver + ?Sized, H, T, M> Observe<H, T, M> for O {
    fn command(&mut self, command: &Command<'_>, _parts: Parts<'_, H, T, M>) -> Flow {
        self.on_command(command.iteration, command.sent);
        Flow::Continue
    }
    fn iteration(&mut self, it: &Iteration<'_>, _parts: Parts<'_, H, T, M>) -> Flow {
        self.on_pom(it.index, &it.pom, it.distance);
        Flow::Continue
    }
    fn outcome(&mut self, goal: &Point3<f64>, outcome: &Outcome) {
        self.on_outcome(goal, outcome);
    }
}

/// An observer that records the POM path.
#[derive(Debug, Default, Clone)]
pub struct PathRecorder {
    /// Every POM position observed, palm frame.
    pub path: Vec<Point3<f64>>,
}

impl ControlObserver for PathRecorder {
    fn on_pom(&mut self, _iteration: usize, pom: &Point3<f64>, _error: f64) {
        self.path.push(*pom);
    }
}
