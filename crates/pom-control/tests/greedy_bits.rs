//! The greedy Alg. 1 step, bit for bit: a seeded simulation (the Model O's energy model, the exact
//! map, a tracker with noise and dropped frames) run through `PomController::run_waypoints`, every
//! observed POM, ε, command sent and outcome compared as f64 bit patterns with a recording.
//!
//! `tests/data/greedy-v1.txt` was recorded by this file at commit "pom-control: record the greedy
//! Alg. 1 path", *before* Alg. 1 became an executor with a planner seam, with
//! `POM_CONTROL_RECORD=1 cargo test -p pom-control --test it -- greedy_bits::`. Re-recording it proves
//! nothing: it is the old code path's output, kept so that the new one is held to it.
#![cfg(feature = "sim")]

use std::fmt::Write as _;
use std::sync::Arc;

use grasp_frame::ContactTriangle;
use nalgebra::Point3;
use pom_control::sim::{ExactMap, SimHand, SimTracker, Simulation};
use pom_control::{
    ControlObserver, ControllerParams, GoalMode, Outcome, PomController, random_waypoints,
};
use underactuated_energy::{Grasp, GraspSettings, HandModel, ValidityRule};

/// Writes every value the observer sees as hex bit patterns, one line per event.
#[derive(Debug, Default)]
struct Bits(String);

fn hex(v: f64) -> String {
    format!("{:016x}", v.to_bits())
}

impl ControlObserver for Bits {
    fn on_pom(&mut self, i: usize, pom: &Point3<f64>, error: f64) {
        let _ = writeln!(
            self.0,
            "pom {i} {} {} {} {}",
            hex(pom.x),
            hex(pom.y),
            hex(pom.z),
            hex(error)
        );
    }
    fn on_command(&mut self, i: usize, step: &[f64]) {
        let s: Vec<String> = step.iter().map(|v| hex(*v)).collect();
        let _ = writeln!(self.0, "cmd {i} {}", s.join(" "));
    }
    fn on_outcome(&mut self, _goal: &Point3<f64>, o: &Outcome) {
        let _ = writeln!(
            self.0,
            "end {} {} {} {}",
            o.iterations,
            hex(o.error),
            hex(o.traveled),
            o.termination.label()
        );
    }
}

/// One seeded run: Table I's object 2 triangle, six random waypoints in a 1.5 cm ball, the
/// tracker with 0.2 mm noise and 10 % dropped frames.
fn run(params: ControllerParams, seed: u64) -> String {
    let t = ContactTriangle::from_sides(0.073, 0.052, 0.073).expect("valid");
    // The paper's rule (no joint stops, force closure at forming only): the waypoints are run to
    // the end rather than lost at the first stop.
    let settings = GraspSettings::with_rule(ValidityRule::paper());
    let g = Grasp::for_triangle(Arc::new(HandModel::model_o()), &t, settings).expect("graspable");
    let s = Simulation::new(g, 0.05).expect("sim");
    let hand = SimHand::new(s.sim.clone(), s.max_step).expect("limits");
    let tracker = SimTracker::new(s.sim.clone(), 2e-4, 0.1, seed).expect("tracker");
    let mut c = PomController::new(hand, tracker, ExactMap::new(s.sim.clone()), params)
        .expect("valid controller");
    let waypoints = random_waypoints(&s.start, 0.015, 6, seed);
    let mut bits = Bits::default();
    c.run_waypoints(&waypoints, &mut bits).expect("finite");
    bits.0
}

fn recording() -> String {
    let mut all = String::new();
    let runs = [
        ("pivot", ControllerParams::new().max_iterations(120), 11),
        (
            "keep-orientation, no landing",
            ControllerParams::new()
                .max_iterations(80)
                .goal(GoalMode::KeepOrientation)
                .land(false)
                .tracker_retries(1),
            12,
        ),
    ];
    for (name, params, seed) in runs {
        let _ = writeln!(all, "run {name}");
        all.push_str(&run(params, seed));
    }
    all
}

#[test]
fn greedy_is_bit_for_bit_the_recorded_alg1() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/greedy-v1.txt");
    let now = recording();
    if std::env::var_os("POM_CONTROL_RECORD").is_some() {
        std::fs::write(path, &now).expect("writes the recording");
        return;
    }
    let recorded = std::fs::read_to_string(path).expect("the recording is in the repo");
    assert!(recorded.lines().count() > 100, "a real recording");
    for (k, (a, b)) in recorded.lines().zip(now.lines()).enumerate() {
        assert_eq!(a, b, "line {} differs", k + 1);
    }
    assert_eq!(recorded.lines().count(), now.lines().count());
}
