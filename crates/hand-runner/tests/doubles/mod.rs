//! Test doubles of the runner's parts: a hand of any number of tendons whose fingers touch the
//! object at a known angle, a tracker that sees the object translate with the tendons (a linear
//! plant), the map that inverts it, and an operator; each can be told to fail.

#![allow(dead_code, unreachable_pub)]

use std::cell::RefCell;
use std::rc::Rc;
use std::time::Duration;

use grasp_frame::{ContactTriangle, GraspFrame, Twist};
use hand_runner::{
    Header, LogWriter, Operator, OperatorError, Release, RunHand, RunSettings, RunSummary,
    RunTracker, Runner, StopFlag, Task, TaskInfo,
};
use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use pom_control::{ActuatorLimits, Hand, Observation, Tracker, TransitionMap};

/// The angle at which every finger touches the object, rad.
pub const TOUCH: f64 = 0.3;
/// The object's displacement per radian of tendon (tendon i moves it along axis i), m.
pub const GAIN: f64 = 0.01;

/// The double's errors.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DoubleError {
    /// An injected bus fault.
    #[error("injected bus fault at call {0}")]
    Bus(usize),
    /// The fingers are not on the object.
    #[error("no grasp in view")]
    NotSeen,
    /// An injected camera failure.
    #[error("injected camera failure")]
    Camera,
    /// The operator could not move the object.
    #[error("the object is stuck")]
    Stuck,
}

/// What the hand, the tracker and the operator share.
#[derive(Debug)]
pub struct World {
    pub a: Vec<f64>,
    pub goal_current: f64,
    /// Fail every `execute` from this call on (counted from 1).
    pub fail_execute_from: Option<usize>,
    pub executes: usize,
    /// Ask `stop` at this `execute` call (after it is done).
    pub stop_at_execute: Option<(usize, StopFlag)>,
    /// Fail every observation after this many good ones.
    pub camera_fails_after: Option<usize>,
    pub observations: usize,
    pub good_observations: usize,
    /// Where the fingers touch (`TOUCH` on each by default).
    pub touch: f64,
    pub released: Option<Vec<f64>>,
    pub regrasps: usize,
    /// Offset of the object added at contact changes, m.
    pub pushed: f64,
    pub operator_fails: bool,
    /// The fingers have closed on the object once (it is held from then on).
    pub formed: bool,
    /// After this many good observations the third contact is seen 12 mm further from the
    /// first (side |p3p1| opens: the contacts come apart).
    pub apart_after: Option<usize>,
}

pub type Shared = Rc<RefCell<World>>;

pub fn world(n: usize) -> Shared {
    Rc::new(RefCell::new(World {
        a: vec![0.0; n],
        goal_current: 0.0,
        fail_execute_from: None,
        executes: 0,
        stop_at_execute: None,
        camera_fails_after: None,
        observations: 0,
        good_observations: 0,
        touch: TOUCH,
        released: None,
        regrasps: 0,
        pushed: 0.0,
        operator_fails: false,
        formed: false,
        apart_after: None,
    }))
}

/// A hand of `world.a.len()` tendons in [0, 3] rad, 0.05 rad per step.
#[derive(Debug)]
pub struct DoubleHand {
    pub world: Shared,
    limits: Vec<ActuatorLimits>,
}

impl DoubleHand {
    pub fn new(world: &Shared) -> Self {
        let n = world.borrow().a.len();
        Self {
            world: Rc::clone(world),
            limits: vec![ActuatorLimits::new(0.0, 3.0, 0.05).unwrap(); n],
        }
    }
}

impl Hand for DoubleHand {
    type Error = DoubleError;
    fn limits(&self) -> &[ActuatorLimits] {
        &self.limits
    }
    fn read_actuators(&mut self, positions: &mut [f64]) -> Result<(), DoubleError> {
        positions.copy_from_slice(&self.world.borrow().a);
        Ok(())
    }
    fn execute(&mut self, step: &[f64]) -> Result<(), DoubleError> {
        let mut w = self.world.borrow_mut();
        w.executes += 1;
        if w.fail_execute_from.is_some_and(|k| w.executes >= k) {
            return Err(DoubleError::Bus(w.executes));
        }
        for (a, s) in w.a.iter_mut().zip(step) {
            *a += s;
        }
        if let Some((k, stop)) = &w.stop_at_execute
            && *k == w.executes
        {
            stop.request();
        }
        Ok(())
    }
}

impl RunHand for DoubleHand {
    fn tendon_currents(&mut self, amperes: &mut [f64]) -> Result<(), DoubleError> {
        let w = self.world.borrow();
        for (c, a) in amperes.iter_mut().zip(&w.a) {
            // A servo stalled on the object draws most of its goal current.
            *c = if w.formed || *a >= w.touch - 1e-9 {
                0.8 * w.goal_current
            } else {
                0.0
            };
        }
        Ok(())
    }
    fn set_goal_current(&mut self, amperes: f64) -> Result<(), DoubleError> {
        self.world.borrow_mut().goal_current = amperes;
        Ok(())
    }
    fn release(&mut self, pose: &[f64], _timeout: Duration) -> Release {
        let mut w = self.world.borrow_mut();
        w.released = Some(pose.to_vec());
        w.a.copy_from_slice(pose);
        Release {
            reached: true,
            torque_off: true,
            errors: Vec::new(),
        }
    }
}

/// The writing object's contacts, the palm frame, at rest.
pub fn rest_contacts() -> [Point3<f64>; 3] {
    let [t12, t23, t31] = pom_control::letters::WRITING_OBJECT;
    let x = (t12 * t12 + t31 * t31 - t23 * t23) / (2.0 * t12);
    let y = (t31 * t31 - x * x).sqrt();
    [
        Point3::new(-0.04, -0.02, 0.1),
        Point3::new(-0.04 + t12, -0.02, 0.1),
        Point3::new(-0.04 + x, -0.02 + y, 0.1),
    ]
}

/// Sees the object translated by `GAIN · (a − touch)` along the first three axes.
#[derive(Debug)]
pub struct DoubleTracker {
    pub world: Shared,
}

impl Tracker for DoubleTracker {
    type Error = DoubleError;
    fn observe(&mut self) -> Result<Observation, DoubleError> {
        let mut w = self.world.borrow_mut();
        w.observations += 1;
        if !w.formed && w.a.iter().any(|a| *a < w.touch - 1e-9) {
            return Err(DoubleError::NotSeen);
        }
        w.formed = true;
        if w.camera_fails_after
            .is_some_and(|k| w.good_observations >= k)
        {
            return Err(DoubleError::Camera);
        }
        w.good_observations += 1;
        let d = Vector3::from_fn(|i, _| w.a.get(i).map_or(0.0, |a| GAIN * (a - w.touch)))
            + Vector3::new(0.0, 0.0, -w.pushed);
        let mut contacts = rest_contacts().map(|c| c + d);
        if w.apart_after.is_some_and(|k| w.good_observations > k) {
            let side = contacts[2] - contacts[0];
            contacts[2] = contacts[0] + side * (1.0 + 0.012 / side.norm());
        }
        let frame = GraspFrame::from_contacts(contacts[0], contacts[1], contacts[2]).unwrap();
        let pom = frame.pose() * Point3::new(0.0, 0.0, 0.075);
        Ok(Observation {
            contacts,
            pom: Isometry3::from_parts(Translation3::from(pom.coords), frame.pose().rotation),
        })
    }
}

impl RunTracker for DoubleTracker {
    fn regrasped(&mut self) {
        self.world.borrow_mut().regrasps += 1;
    }
}

/// The linear plant's inverse: tendon i for axis i, any further tendons still.
#[derive(Debug)]
pub struct DoubleMap {
    pub n: usize,
}

impl TransitionMap for DoubleMap {
    type Error = DoubleError;
    fn actuators(&self) -> usize {
        self.n
    }
    fn actuation(
        &self,
        grasp: &GraspFrame,
        step: &Twist,
        _triangle: &ContactTriangle,
        out: &mut [f64],
    ) -> Result<(), DoubleError> {
        // The plant only translates: ask it for the POM motion of the requested twist.
        let lever = grasp.rotation() * Vector3::new(0.0, 0.0, 0.075);
        let pom_motion = step.translation + step.rotation.cross(&lever);
        for (i, o) in out.iter_mut().enumerate() {
            *o = if i < 3 { pom_motion[i] / GAIN } else { 0.0 };
        }
        Ok(())
    }
}

/// Pushes the object down 5 mm at each change.
#[derive(Debug)]
pub struct DoubleOperator {
    pub world: Shared,
}

impl Operator for DoubleOperator {
    fn contact_change(&mut self, _k: usize, stop: &StopFlag) -> Result<(), OperatorError> {
        if stop.requested() {
            return Err(OperatorError::Interrupted);
        }
        let mut w = self.world.borrow_mut();
        if w.operator_fails {
            return Err(OperatorError::failed(DoubleError::Stuck));
        }
        w.pushed += 0.005;
        Ok(())
    }
}

pub fn header() -> Header {
    Header {
        version: 0,
        program: "test".into(),
        started_unix: 0.0,
        task: TaskInfo {
            kind: "write".into(),
            description: "C".into(),
            triangle_sides: pom_control::letters::WRITING_OBJECT,
            pom_height: 0.075,
        },
        map: serde_json::Value::Null,
        hand: serde_json::Value::Null,
        tracker: serde_json::Value::Null,
        settings: serde_json::Value::Null,
    }
}

/// Fast settings: 500 Hz, the forming and release timeouts short.
pub fn fast() -> RunSettings {
    RunSettings {
        rate_hz: 500.0,
        form_timeout: Duration::from_secs(5),
        ..RunSettings::default()
    }
}

pub fn letter_c() -> Task {
    Task::Write {
        text: "C".into(),
        scale: 1.0,
        origin: [0.0; 3],
    }
}

/// A run of `task` on the doubles with `settings`; the summary and the log read back.
pub fn run(
    world: &Shared,
    settings: RunSettings,
    task: &Task,
    stop: StopFlag,
) -> (RunSummary, hand_runner::RunLog) {
    run_planned(world, settings, task, stop, &mut pom_control::Greedy)
}

/// [`run`] with `planner` choosing the steps.
pub fn run_planned<P: for<'m> pom_control::Planner<&'m DoubleMap>>(
    world: &Shared,
    settings: RunSettings,
    task: &Task,
    stop: StopFlag,
    planner: &mut P,
) -> (RunSummary, hand_runner::RunLog) {
    let n = world.borrow().a.len();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.jsonl");
    let mut log = LogWriter::create(&path).unwrap();
    let runner = Runner::start(&mut log, header(), settings.check().unwrap(), stop).unwrap();
    let mut hand = DoubleHand::new(world);
    let mut tracker = DoubleTracker {
        world: Rc::clone(world),
    };
    let mut operator = DoubleOperator {
        world: Rc::clone(world),
    };
    let summary = runner
        .run_planned(
            &mut hand,
            &mut tracker,
            &DoubleMap { n },
            planner,
            task,
            &mut operator,
        )
        .unwrap();
    drop(log);
    let read = hand_runner::RunLog::read(&path).unwrap();
    (summary, read)
}
