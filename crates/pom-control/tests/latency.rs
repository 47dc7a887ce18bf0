//! Late observations (`ControllerParams::latency`): on the simulated Model O with the energy
//! model's exact map, a tracker that delivers each observation L frames after it was captured
//! makes Alg. 1 as written overshoot its goals; the executor told the latency plans from the
//! observation moved by the motions still in flight and reaches them sooner and closer. With no
//! latency the predictor is off and the controller is today's, bit for bit.
#![cfg(feature = "experiments")]

use std::collections::VecDeque;

use grasp_frame::ContactTriangle;
use nalgebra::Point3;
use pom_control::experiments::{Plant, start_grasp};
use pom_control::sim::{ExactMap, SimError, SimHand, SimTracker, Simulation};
use pom_control::{
    ControlError, ControllerParams, MAX_LATENCY, Observation, PomController, Termination, Tracker,
    random_waypoints,
};
use underactuated_energy::ValidityRule;

/// The simulated cameras `frames` frames late: every call captures the plant now and returns the
/// capture of `frames` calls before (the oldest one while the pipeline fills).
#[derive(Debug)]
struct Late {
    inner: SimTracker,
    frames: usize,
    pipeline: VecDeque<Observation>,
}

impl Tracker for Late {
    type Error = SimError;
    fn observe(&mut self) -> Result<Observation, SimError> {
        let now = self.inner.observe()?;
        self.pipeline.push_back(now);
        while self.pipeline.len() > self.frames + 1 {
            self.pipeline.pop_front();
        }
        Ok(self.pipeline.front().copied().expect("just pushed"))
    }
}

/// Table I's object 4 from its start grasp under the paper's rule, the POM 5 cm above.
fn simulation() -> Simulation {
    let t = ContactTriangle::from_sides(0.073, 0.052, 0.073).expect("valid");
    let plant = Plant::with_rule(ValidityRule::paper());
    let start = start_grasp(&plant, &t).expect("graspable");
    Simulation::new(start, 0.05).expect("sim")
}

/// Mean final error (m), total iterations and goals reached over seeded waypoints within 1 cm,
/// with the cameras `frames` late and the executor told `latency`.
fn run(frames: usize, latency: usize) -> (f64, usize, usize) {
    let s = simulation();
    let hand = SimHand::new(s.sim.clone(), s.max_step).expect("limits");
    let tracker = Late {
        inner: SimTracker::new(s.sim.clone(), 0.0, 0.0, 1).expect("tracker"),
        frames,
        pipeline: VecDeque::new(),
    };
    let params = ControllerParams::new()
        .tolerance(2e-3)
        .max_iterations(300)
        .latency(latency);
    let mut c =
        PomController::new(hand, tracker, ExactMap::new(s.sim.clone()), params).expect("valid");
    let goals: Vec<Point3<f64>> = random_waypoints(&s.start, 0.01, 12, 5);
    let outcomes = c.run_waypoints(&goals, &mut ()).expect("finite goals");
    let reached = outcomes
        .iter()
        .filter(|o| o.termination == Termination::Reached)
        .count();
    let error = outcomes.iter().map(|o| o.error).sum::<f64>() / outcomes.len() as f64;
    let iterations = outcomes.iter().map(|o| o.iterations).sum();
    (error, iterations, reached)
}

#[test]
fn told_the_cameras_latency_the_executor_reaches_goals_sooner_and_closer() {
    let (ideal_error, ideal_iterations, ideal_reached) = run(0, 0);
    let (late_error, late_iterations, late_reached) = run(3, 0);
    let (told_error, told_iterations, told_reached) = run(3, 3);
    assert_eq!(ideal_reached, 12, "{ideal_error} {ideal_iterations}");
    assert_eq!(told_reached, 12, "{told_error} {told_iterations}");
    // Three frames late, Alg. 1 as written overshoots: more iterations, a larger error.
    assert!(
        late_iterations > ideal_iterations && late_error > ideal_error,
        "late {late_error} m in {late_iterations} (reached {late_reached}); ideal {ideal_error} \
         in {ideal_iterations}"
    );
    // Told the latency, it gets back most of what the latency cost.
    assert!(
        told_iterations < late_iterations && told_error < late_error,
        "told {told_error} m in {told_iterations}; late {late_error} in {late_iterations}"
    );
    assert!(
        told_error - ideal_error < 0.5 * (late_error - ideal_error),
        "told {told_error}, late {late_error}, ideal {ideal_error}"
    );
}

#[test]
fn the_predictor_is_off_at_zero_and_on_above_it() {
    // Off at 0 — the default, and then the executor is Alg. 1 as recorded bit for bit by
    // tests/greedy_bits.rs — and on above it: told a latency prompt cameras do not have, it
    // plans from a pose the object has not reached and the run changes.
    assert_eq!(ControllerParams::new().latency, 0);
    let a = run(0, 0);
    let c = run(0, 2);
    assert!(c.1 != a.1 || c.0.to_bits() != a.0.to_bits(), "{a:?} {c:?}");
}

#[test]
fn a_latency_above_the_largest_is_refused_by_name() {
    let e = ControllerParams::new()
        .latency(MAX_LATENCY + 1)
        .validate()
        .expect_err("too late");
    assert!(
        matches!(
            e,
            ControlError::InvalidParameter {
                name: "latency",
                ..
            }
        ),
        "{e:?}"
    );
    ControllerParams::new()
        .latency(MAX_LATENCY)
        .validate()
        .expect("the largest is fine");
}

#[test]
fn parameters_serialised_before_the_field_read_as_no_latency() {
    let mut v = serde_json::to_value(ControllerParams::new().latency(4)).expect("json");
    assert_eq!(v["latency"], 4);
    v.as_object_mut().expect("object").remove("latency");
    let p: ControllerParams = serde_json::from_value(v).expect("old parameters read");
    assert_eq!(p.latency, 0);
}
