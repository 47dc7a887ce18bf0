//! The letter score over a real Alg. 1 run: what `WaypointRecorder` records gives back Alg. 1's
//! own figures (each waypoint's final ε and path length, the commands), so the score of a
//! simulation and the score of a run log agree with the controller. Test doubles in `common`.

use crate::common;

use std::time::Duration;

use common::*;
use nalgebra::Vector3;
use pom_control::ControllerParams;
use pom_control::score::{WaypointRecorder, iterations_time, score_letter};

#[test]
fn the_recorded_runs_score_what_alg_1_reported() {
    let (shared, mut c) = setup(wide(), 1.0, ControllerParams::new().max_iterations(40));
    let start = start_pom(&shared);
    // A square-ish letter 6 mm across in a palm-parallel plane, plus one waypoint out of reach
    // of the budget (a 30 cm jump) so that a miss is scored too.
    let waypoints = vec![
        start + Vector3::new(0.002, 0.0, 0.0),
        start + Vector3::new(0.006, 0.0, 0.0),
        start + Vector3::new(0.006, 0.005, 0.0),
        start + Vector3::new(0.3, 0.005, 0.0),
    ];
    let mut recorder = WaypointRecorder::default();
    let outcomes = c.run_waypoints(&waypoints, &mut recorder).expect("finite");
    assert_eq!(outcomes.len(), 4);
    assert!(outcomes[..3].iter().all(|o| o.reached()) && !outcomes[3].reached());

    let runs = recorder.runs();
    assert_eq!(runs.len(), outcomes.len());
    for (r, o) in runs.iter().zip(&outcomes) {
        assert_eq!(r.reached, o.reached());
        assert_eq!(
            r.path.len(),
            o.iterations + 1,
            "iteration 0, then one per command"
        );
    }
    let commands: usize = outcomes.iter().map(|o| o.iterations).sum();
    assert_eq!(recorder.commands(), commands);

    let score = score_letter(&waypoints, &runs, iterations_time(recorder.commands())).unwrap();
    // Alg. 1's path lengths, bit for bit: the same sums in the same order.
    let traveled = outcomes.iter().skip(1).map(|o| o.traveled).sum::<f64>() + 0.0;
    assert_eq!(score.traveled.to_bits(), traveled.to_bits());
    let errors: Vec<f64> = outcomes.iter().map(|o| o.error).collect();
    let mean = errors.iter().sum::<f64>() / 4.0;
    let e = score.error.expect("every run saw the POM");
    assert!((e.mean - mean).abs() < 1e-15, "{} vs {mean}", e.mean);
    assert_eq!((score.waypoints, score.started, score.reached), (4, 4, 3));
    assert!(!score.all_reached());
    // PTP: 4 mm + 5 mm + 294 mm in the plane.
    assert!((score.ptp - 0.303).abs() < 1e-12, "{}", score.ptp);
    assert_eq!(
        score.time,
        Duration::from_secs_f64(commands as f64 / 30.0),
        "{commands} commands at 30 Hz"
    );
}
