//! No-progress detection (`ControllerParams::stall`) and the waypoint protocol after an
//! unreachable goal: a stall ends the goal with the typed reason well before its budget, the
//! sequence goes on to the next waypoint, and the letter's score counts the waypoints reached.
//! Test doubles in `common` (a linear plant).

use crate::common;

use common::*;
use nalgebra::{Point3, Vector3};
use pom_control::score::{WaypointRecorder, iterations_time, score_letter};
use pom_control::{
    ActuatorLimits, ControlError, ControllerParams, NoProgress, PomController, Termination,
};

/// A goal 8 mm from the start.
fn goal(shared: &Shared) -> Point3<f64> {
    start_pom(shared) + Vector3::new(0.006, -0.004, 0.003)
}

fn no_progress(t: &Termination) -> NoProgress {
    let Termination::Unreachable { reason } = t else {
        panic!("{t:?}")
    };
    *reason
        .downcast_ref::<NoProgress>()
        .expect("the executor's type")
}

#[test]
fn a_stall_ends_a_goal_early_with_the_typed_reason() {
    // A map that answers a zero step: ε never moves, and the goal ends at the window.
    let params = ControllerParams::new().stall(10, 1e-4);
    let (shared, mut c) = setup(wide(), 0.0, params);
    let g = goal(&shared);
    let o = c.reach(&g, &mut ()).expect("finite goal");
    assert_eq!(o.iterations, 10, "{o:?}");
    let np = no_progress(&o.termination);
    assert_eq!(np.iterations, 10);
    assert_eq!(np.now.to_bits(), o.error.to_bits());
    assert!((np.best - np.now).abs() < 1e-15, "{np:?}");
    assert!(o.termination.may_continue());
    assert!(
        o.termination
            .to_string()
            .starts_with("unreachable: no progress in 10 iterations"),
        "{}",
        o.termination
    );

    // Progress slower than 0.1 mm per 10 iterations (a map at 0.5 % of the plant's gain moves
    // the POM 5 µm per iteration) stalls; 2 % (20 µm per iteration) does not.
    let (shared, mut c) = setup(wide(), 0.005, params);
    let o = c.reach(&goal(&shared), &mut ()).expect("finite goal");
    assert_eq!(o.iterations, 10, "{o:?}");
    let np = no_progress(&o.termination);
    assert!(np.best < np.now + 1e-15 && np.now < 8e-3, "{np:?}");
    let (shared, mut c) = setup(wide(), 0.02, params.max_iterations(60));
    let o = c.reach(&goal(&shared), &mut ()).expect("finite goal");
    assert_eq!(
        (o.termination.clone(), o.iterations),
        (Termination::IterationLimit, 60)
    );

    // Off (the default): the same stuck goal runs its whole budget.
    let (shared, mut c) = setup(wide(), 0.0, ControllerParams::new().max_iterations(50));
    let o = c.reach(&goal(&shared), &mut ()).expect("finite goal");
    assert_eq!(
        (o.termination.clone(), o.iterations),
        (Termination::IterationLimit, 50)
    );
    // A goal reached inside the window is reached.
    let (shared, mut c) = setup(wide(), 1.0, params);
    let o = c.reach(&goal(&shared), &mut ()).expect("finite goal");
    assert!(o.reached(), "{o:?}");
}

#[test]
fn an_unreachable_waypoint_is_skipped_the_next_is_run_and_the_letter_counts_what_was_reached() {
    // Actuators within ±0.3 rad move the POM about ±3 mm: the middle waypoint, 3 cm away, is out
    // of reach; the greedy steps press against the limits and ε stops coming down.
    let limits = ActuatorLimits::new(-0.3, 0.3, 0.2).expect("valid");
    let params = ControllerParams::new().stall(15, 1e-4);
    let (shared, mut c) = setup(limits, 1.0, params);
    let s = start_pom(&shared);
    let waypoints = [
        s + Vector3::new(0.001, 0.0, 0.0),
        s + Vector3::new(0.03, 0.0, 0.0),
        s + Vector3::new(0.0, 0.001, 0.0),
    ];
    let mut recorder = WaypointRecorder::default();
    let outcomes = c.run_waypoints(&waypoints, &mut recorder).expect("finite");
    assert_eq!(outcomes.len(), 3, "the sequence goes on after the stall");
    assert!(
        outcomes[0].reached() && outcomes[2].reached(),
        "{outcomes:?}"
    );
    no_progress(&outcomes[1].termination);
    assert!(outcomes[1].iterations < 60, "{:?}", outcomes[1]);
    let score = score_letter(
        &waypoints,
        &recorder.runs(),
        iterations_time(recorder.commands()),
    )
    .expect("finite");
    assert_eq!((score.started, score.reached), (3, 2));
    let row = pom_control::score::LetterResult::from_score('L', &score, &waypoints, &[]);
    assert_eq!(row.waypoints_reached, 2);
    assert!(!row.reached);

    // Rows written before the field existed still read (as 0 reached).
    let mut json = serde_json::to_value(&row).expect("serialises");
    assert_eq!(json["waypoints_reached"], 2);
    json.as_object_mut()
        .expect("an object")
        .remove("waypoints_reached");
    let old: pom_control::score::LetterResult =
        serde_json::from_value(json).expect("older JSON reads");
    assert_eq!(old.waypoints_reached, 0);
}

#[test]
fn bad_stall_parameters_are_typed_errors() {
    let bad = |params: ControllerParams| {
        let shared = plant(jacobian());
        let t = grasp_frame::ContactTriangle::from_sides(0.075, 0.080, 0.078).expect("valid");
        PomController::new(
            DoubleHand(shared.clone(), vec![wide(); 3]),
            DoubleTracker(shared, t),
            DoubleMap {
                j_inv: jacobian().try_inverse().expect("invertible"),
                gain: 1.0,
                fail: false,
            },
            params,
        )
        .err()
    };
    let p = ControllerParams::new();
    assert!(matches!(
        bad(p.stall(0, 1e-4)),
        Some(ControlError::InvalidParameter {
            name: "stall.window",
            ..
        })
    ));
    for v in [f64::NAN, -1e-4, f64::INFINITY] {
        let e = bad(p.stall(10, v));
        assert!(
            matches!(
                e,
                Some(ControlError::InvalidParameter { name: "stall.min_progress", value, .. })
                    if value.to_bits() == v.to_bits()
            ),
            "{v}: {e:?}"
        );
    }
    assert!(
        bad(p.stall(1, 0.0)).is_none(),
        "window 1, any decrease counts"
    );
    assert!(bad(p.stall(10, 1e-4).no_stall()).is_none());
    // The stall setting travels with the parameters, and older JSON without it reads as off.
    let json = serde_json::to_value(p.stall(7, 2e-4)).expect("serialises");
    assert_eq!(json["stall"]["window"], 7);
    let mut old = json.clone();
    old.as_object_mut().expect("an object").remove("stall");
    let read: ControllerParams = serde_json::from_value(old).expect("older JSON reads");
    assert_eq!(read.stall, None);
}
