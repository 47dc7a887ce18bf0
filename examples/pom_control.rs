//! Alg. 1 with your own `Hand` and `Tracker` (`pom-control`): a toy three-actuator plant, a
//! tracker that drops every seventh frame, and a map written by hand. Swap in your hand's driver,
//! your camera rig and the learned map (`pom_control::LearnedMap`) and the loop is the same.
//!
//! ```sh
//! cargo run --release --example pom_control
//! ```

use std::cell::RefCell;
use std::rc::Rc;

use grasp_frame::{ContactTriangle, GraspFrame, Twist};
use nalgebra::{Isometry3, Matrix3, Point3, Vector3};
use pom_control::letters::Letter;
use pom_control::{
    ActuatorLimits, ControllerParams, GoalMode, Hand, Observation, PathRecorder, PomController,
    Tracker, TransitionMap,
};

/// The plant: three actuator angles move the held object by a coupled linear map (every
/// actuator moves it along all three axes), 10 mm per radian.
#[derive(Debug)]
struct Plant {
    a: [f64; 3],
    frames: u64,
}

fn coupling() -> Matrix3<f64> {
    Matrix3::new(1.0, 0.3, -0.2, -0.1, 1.0, 0.25, 0.2, -0.3, 1.0) * 0.01
}

type Shared = Rc<RefCell<Plant>>;

/// Your hand: here it moves the plant; a real one sends servo goals (see `model_o::ModelOHand`).
#[derive(Debug)]
struct MyHand {
    plant: Shared,
    limits: [ActuatorLimits; 3],
}

#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct MyError(&'static str);

impl Hand for MyHand {
    type Error = MyError;
    fn limits(&self) -> &[ActuatorLimits] {
        &self.limits
    }
    fn read_actuators(&mut self, out: &mut [f64]) -> Result<(), MyError> {
        out.copy_from_slice(&self.plant.borrow().a);
        Ok(())
    }
    fn execute(&mut self, step: &[f64]) -> Result<(), MyError> {
        let mut p = self.plant.borrow_mut();
        for (a, s) in p.a.iter_mut().zip(step) {
            *a += s;
        }
        Ok(())
    }
}

/// Your tracker: here it reads the plant, dropping every seventh frame as a camera might.
#[derive(Debug)]
struct MyTracker {
    plant: Shared,
    triangle: ContactTriangle,
}

impl Tracker for MyTracker {
    type Error = MyError;
    fn observe(&mut self) -> Result<Observation, MyError> {
        let mut p = self.plant.borrow_mut();
        p.frames += 1;
        if p.frames % 7 == 0 {
            return Err(MyError("frame dropped"));
        }
        let shift = coupling() * Vector3::from(p.a);
        let x = Isometry3::translation(shift.x, shift.y, 0.12 + shift.z);
        let contacts = self.triangle.canonical_contacts().map(|c| x * c);
        // The POM is 5 cm above the grasp frame (an AprilTag on the object).
        let pom = x * Isometry3::translation(0.0, 0.0, 0.05);
        Ok(Observation { contacts, pom })
    }
}

/// Your map h(X, Ẋ, T) → ȧ: here the plant's inverse coupling (a learned map goes here).
#[derive(Debug)]
struct MyMap(Matrix3<f64>);

impl TransitionMap for MyMap {
    type Error = MyError;
    fn actuators(&self) -> usize {
        3
    }
    fn actuation(
        &self,
        _x: &GraspFrame,
        step: &Twist,
        _t: &ContactTriangle,
        out: &mut [f64],
    ) -> Result<(), MyError> {
        out.copy_from_slice((self.0 * step.translation).as_slice());
        Ok(())
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let plant: Shared = Rc::new(RefCell::new(Plant {
        a: [0.0; 3],
        frames: 0,
    }));
    let inverse = coupling().try_inverse().ok_or("singular coupling")?;
    let triangle = ContactTriangle::from_sides(0.075, 0.080, 0.078)?;
    let mut controller = PomController::new(
        MyHand {
            plant: plant.clone(),
            limits: [ActuatorLimits::new(-3.0, 3.0, 0.1)?; 3],
        },
        MyTracker {
            plant: plant.clone(),
            triangle,
        },
        MyMap(inverse),
        // This plant translates the object freely, so the goal keeps the grasp's orientation;
        // d = 2 mm and 300 iterations per waypoint, as in the handwriting task.
        ControllerParams::new()
            .tolerance(2e-3)
            .max_iterations(300)
            .goal(GoalMode::KeepOrientation),
    )?;
    let start = Point3::new(0.0, 0.0, 0.17);
    let letter = Letter::new('L').ok_or("no letter L")?;
    let waypoints = letter.waypoints_at(&start);
    let mut path = PathRecorder::default();
    let outcomes = controller.run_waypoints(&waypoints, &mut path)?;
    for (w, o) in waypoints.iter().zip(&outcomes) {
        println!(
            "waypoint ({:6.1}, {:6.1}) mm: {:?} in {} iterations, ε = {:.2} mm",
            w.x * 1000.0,
            w.y * 1000.0,
            o.termination,
            o.iterations,
            o.error * 1000.0
        );
    }
    println!(
        "wrote an L: {} POM positions, {:.1} mm of path",
        path.path.len(),
        path.path
            .windows(2)
            .map(|p| (p[1] - p[0]).norm())
            .sum::<f64>()
            * 1000.0
    );
    Ok(())
}
