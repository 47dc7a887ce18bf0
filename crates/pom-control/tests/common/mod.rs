//! Test doubles of `Hand`, `Tracker` and `TransitionMap` over a linear plant, shared by the
//! integration tests.
//!
//! The plant double is linear: the grasp frame translates by `GAIN · J · a` from a start pose, with
//! the contacts of a fixed triangle rigidly attached; the POM sits 5 cm along the grasp frame's z.
//! With `events` set, the hand and the tracker note every call in order (and the steps executed).
#![allow(dead_code)] // each test crate uses its own part of the doubles

use std::cell::RefCell;
use std::rc::Rc;

use grasp_frame::{ContactTriangle, GraspFrame, Twist};
use nalgebra::{Isometry3, Matrix3, Point3, Vector3};
use pom_control::{
    ActuatorLimits, ControllerParams, Hand, Observation, PomController, Tracker, TransitionMap,
};

#[derive(Debug, PartialEq, thiserror::Error)]
pub(crate) enum DoubleError {
    #[error("hand fault: overload")]
    Fault,
    #[error("grasp lost")]
    Lost,
    #[error("tracker dropped a frame")]
    Dropout,
    #[error("map cannot answer")]
    Map,
    #[error("hand refused a step outside its limits: {0}")]
    OutOfLimits(f64),
}

#[derive(Debug)]
pub(crate) struct Plant {
    pub(crate) a: [f64; 3],
    pub(crate) j: Matrix3<f64>,
    pub(crate) pom_offset: f64,
    pub(crate) fail_hand_at: Option<(usize, bool)>,
    pub(crate) drop_frames: usize,
    pub(crate) commands: usize,
    pub(crate) worst_violation: f64,
    /// When set, every call in order: `read`, `execute`, `observe`, `dropout`.
    pub(crate) events: Option<Vec<String>>,
    /// When `events` is set, every step executed.
    pub(crate) executed: Vec<[f64; 3]>,
    /// Positions read when `events` is set.
    pub(crate) read: Vec<[f64; 3]>,
}

impl Plant {
    pub(crate) fn note(&mut self, event: &str) {
        if let Some(e) = &mut self.events {
            e.push(event.to_owned());
        }
    }
}

pub(crate) type Shared = Rc<RefCell<Plant>>;

pub(crate) fn plant(j: Matrix3<f64>) -> Shared {
    Rc::new(RefCell::new(Plant {
        a: [0.0; 3],
        j,
        pom_offset: 0.05,
        fail_hand_at: None,
        drop_frames: 0,
        commands: 0,
        worst_violation: 0.0,
        events: None,
        executed: Vec::new(),
        read: Vec::new(),
    }))
}

#[derive(Debug)]
pub(crate) struct DoubleHand(pub(crate) Shared, pub(crate) Vec<ActuatorLimits>);

impl Hand for DoubleHand {
    type Error = DoubleError;
    fn limits(&self) -> &[ActuatorLimits] {
        &self.1
    }
    fn read_actuators(&mut self, out: &mut [f64]) -> Result<(), DoubleError> {
        let mut p = self.0.borrow_mut();
        out.copy_from_slice(&p.a);
        if p.events.is_some() {
            p.note("read");
            let a = p.a;
            p.read.push(a);
        }
        Ok(())
    }
    #[allow(clippy::needless_range_loop)] // three parallel arrays
    fn execute(&mut self, step: &[f64]) -> Result<(), DoubleError> {
        let mut p = self.0.borrow_mut();
        p.commands += 1;
        p.note("execute");
        if let Some((at, lost)) = p.fail_hand_at
            && p.commands >= at
        {
            return Err(if lost {
                DoubleError::Lost
            } else {
                DoubleError::Fault
            });
        }
        for i in 0..3 {
            let l = self.1[i];
            let next = p.a[i] + step[i];
            let violation = (step[i].abs() - l.max_step())
                .max(l.min() - next)
                .max(next - l.max());
            p.worst_violation = p.worst_violation.max(violation);
            if violation > 1e-12 {
                return Err(DoubleError::OutOfLimits(violation));
            }
        }
        for (a, s) in p.a.iter_mut().zip(step) {
            *a += s;
        }
        if p.events.is_some() {
            p.executed.push([step[0], step[1], step[2]]);
        }
        Ok(())
    }
    fn grasp_lost(e: &DoubleError) -> bool {
        matches!(e, DoubleError::Lost)
    }
}

pub(crate) const GAIN: f64 = 0.01;

pub(crate) fn grasp_pose(p: &Plant) -> Isometry3<f64> {
    let d = p.j * Vector3::from(p.a) * GAIN;
    Isometry3::new(
        Vector3::new(0.0, 0.0, 0.1) + d,
        Vector3::new(0.1, -0.2, 0.3),
    )
}

#[derive(Debug)]
pub(crate) struct DoubleTracker(pub(crate) Shared, pub(crate) ContactTriangle);

impl Tracker for DoubleTracker {
    type Error = DoubleError;
    fn observe(&mut self) -> Result<Observation, DoubleError> {
        let mut p = self.0.borrow_mut();
        if p.drop_frames > 0 {
            p.drop_frames -= 1;
            p.note("dropout");
            return Err(DoubleError::Dropout);
        }
        p.note("observe");
        let x = grasp_pose(&p);
        let contacts = self.1.canonical_contacts().map(|c| x * c);
        Ok(Observation {
            contacts,
            pom: x * Isometry3::translation(0.0, 0.0, p.pom_offset),
        })
    }
}

/// The exact inverse of the plant, optionally amplified to provoke clamping.
#[derive(Debug)]
pub(crate) struct DoubleMap {
    pub(crate) j_inv: Matrix3<f64>,
    pub(crate) gain: f64,
    pub(crate) fail: bool,
}

impl TransitionMap for DoubleMap {
    type Error = DoubleError;
    fn actuators(&self) -> usize {
        3
    }
    fn actuation(
        &self,
        x: &GraspFrame,
        step: &Twist,
        _t: &ContactTriangle,
        out: &mut [f64],
    ) -> Result<(), DoubleError> {
        if self.fail {
            return Err(DoubleError::Map);
        }
        // The plant only translates: ask it for the POM motion of the requested twist.
        let lever = x.rotation() * Vector3::new(0.0, 0.0, 0.05);
        let pom_motion = step.translation + step.rotation.cross(&lever);
        let a = self.j_inv * pom_motion / GAIN * self.gain;
        out.copy_from_slice(a.as_slice());
        Ok(())
    }
}

pub(crate) fn jacobian() -> Matrix3<f64> {
    Matrix3::new(1.0, 0.2, -0.1, 0.1, 0.9, 0.3, -0.2, 0.1, 1.1)
}

pub(crate) fn setup(
    limits: ActuatorLimits,
    map_gain: f64,
    params: ControllerParams,
) -> (Shared, PomController<DoubleHand, DoubleTracker, DoubleMap>) {
    let j = jacobian();
    let shared = plant(j);
    let t = ContactTriangle::from_sides(0.075, 0.080, 0.078).expect("valid");
    let j_inv = j.try_inverse().expect("invertible");
    let c = PomController::new(
        DoubleHand(shared.clone(), vec![limits; 3]),
        DoubleTracker(shared.clone(), t),
        DoubleMap {
            j_inv,
            gain: map_gain,
            fail: false,
        },
        params,
    )
    .expect("valid controller");
    (shared, c)
}

pub(crate) fn start_pom(shared: &Shared) -> Point3<f64> {
    let p = shared.borrow();
    Point3::from(
        (grasp_pose(&p) * Isometry3::translation(0.0, 0.0, p.pom_offset))
            .translation
            .vector,
    )
}

pub(crate) fn wide() -> ActuatorLimits {
    ActuatorLimits::new(-5.0, 5.0, 0.2).expect("valid")
}
