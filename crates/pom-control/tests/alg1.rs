//! Alg. 1 against test doubles of `Hand`, `Tracker` and `TransitionMap` (`common`).

use crate::common;

use common::*;
use grasp_frame::{ContactTriangle, GraspFrame};
use nalgebra::{Isometry3, Matrix3, Point3, Vector3};
use pom_control::{
    ActuatorLimits, ControlError, ControlObserver, ControllerParams, Outcome, PathRecorder,
    PomController, Termination,
};
use proptest::prelude::*;
#[test]
fn reaches_a_goal_and_reports_the_path() {
    let (shared, mut c) = setup(wide(), 1.0, ControllerParams::new());
    let goal = start_pom(&shared) + Vector3::new(0.012, -0.005, 0.003);
    let mut path = PathRecorder::default();
    let o = c.reach(&goal, &mut path).expect("finite goal");
    assert_eq!(o.termination, Termination::Reached);
    assert!(o.error < 1e-3, "{o:?}");
    // 13.3 mm at 1 mm per iteration, slower inside 4 mm: between 13 and 25 iterations.
    assert!((13..=25).contains(&o.iterations), "{o:?}");
    assert_eq!(path.path.len(), o.iterations + 1);
    let last = path.path.last().expect("non-empty");
    assert!((last - goal).norm() < 1e-3);
    // The exact map moves the POM straight: the path is barely longer than the distance.
    assert!(o.traveled < 0.0134 + 1e-3, "{o:?}");
}

#[test]
fn a_goal_out_of_reach_ends_at_the_iteration_limit_within_limits() {
    let limits = ActuatorLimits::new(-0.5, 0.5, 0.05).expect("valid");
    let (shared, mut c) = setup(limits, 1.0, ControllerParams::new().max_iterations(100));
    let goal = start_pom(&shared) + Vector3::new(0.2, 0.0, 0.0);
    let o = c.reach(&goal, &mut ()).expect("finite goal");
    assert_eq!(o.termination, Termination::IterationLimit);
    assert_eq!(o.iterations, 100);
    assert!(o.error > 0.1);
    let p = shared.borrow();
    assert!(p.worst_violation <= 1e-12, "{}", p.worst_violation);
    assert!(p.a.iter().all(|a| a.abs() <= 0.5 + 1e-12), "{:?}", p.a);
}

#[test]
fn hand_faults_and_grasp_losses_are_terminations() {
    let (shared, mut c) = setup(wide(), 1.0, ControllerParams::new());
    shared.borrow_mut().fail_hand_at = Some((3, false));
    let goal = start_pom(&shared) + Vector3::new(0.01, 0.0, 0.0);
    let o = c.reach(&goal, &mut ()).expect("finite goal");
    // The user's own error comes back typed.
    let Termination::HandFault(f) = &o.termination else {
        panic!("{o:?}")
    };
    assert_eq!(f.downcast_ref::<DoubleError>(), Some(&DoubleError::Fault));
    assert_eq!(
        o.termination.to_string(),
        "hand fault: hand fault: overload"
    );
    assert_eq!(o.iterations, 3);

    let (shared, mut c) = setup(wide(), 1.0, ControllerParams::new());
    shared.borrow_mut().fail_hand_at = Some((2, true));
    let o = c.reach(&goal, &mut ()).expect("finite goal");
    let Termination::GraspLost(f) = &o.termination else {
        panic!("{o:?}")
    };
    assert_eq!(f.downcast_ref::<DoubleError>(), Some(&DoubleError::Lost));
}

#[test]
fn tracker_dropouts_are_retried_then_reported() {
    let params = ControllerParams::new().tracker_retries(2);
    let (shared, mut c) = setup(wide(), 1.0, params);
    let goal = start_pom(&shared) + Vector3::new(0.005, 0.0, 0.0);
    shared.borrow_mut().drop_frames = 2; // within the retries
    let o = c.reach(&goal, &mut ()).expect("finite goal");
    assert_eq!(o.termination, Termination::Reached);

    let (shared, mut c) = setup(wide(), 1.0, params);
    shared.borrow_mut().drop_frames = 3; // one more than allowed, before anything is seen
    let o = c.reach(&goal, &mut ()).expect("finite goal");
    let Termination::TrackerFailure(f) = &o.termination else {
        panic!("{o:?}")
    };
    assert_eq!(f.downcast_ref::<DoubleError>(), Some(&DoubleError::Dropout));
    assert_eq!(o.iterations, 0);
    assert!(o.error.is_infinite());
    assert_eq!(shared.borrow().commands, 0);
}

#[test]
fn map_failures_and_bad_goals() {
    let (shared, mut c) = setup(wide(), 1.0, ControllerParams::new());
    let goal = start_pom(&shared) + Vector3::new(0.005, 0.0, 0.0);
    let bad = Point3::new(f64::NAN, 0.0, 0.0);
    assert!(matches!(
        c.reach(&bad, &mut ()),
        Err(ControlError::NonFiniteGoal { .. })
    ));
    assert!(matches!(
        c.run_waypoints(&[goal, bad], &mut ()),
        Err(ControlError::NonFiniteGoal { .. })
    ));
    assert_eq!(
        shared.borrow().commands,
        0,
        "nothing moves before the waypoints are checked"
    );
    let (_, _, map) = c.into_parts();
    let shared = plant(jacobian());
    let t = ContactTriangle::from_sides(0.075, 0.080, 0.078).expect("valid");
    let mut c = PomController::new(
        DoubleHand(shared.clone(), vec![wide(); 3]),
        DoubleTracker(shared.clone(), t),
        DoubleMap { fail: true, ..map },
        ControllerParams::new(),
    )
    .expect("valid");
    let o = c.reach(&goal, &mut ()).expect("finite goal");
    let Termination::MapFailure(f) = &o.termination else {
        panic!("{o:?}")
    };
    assert_eq!(f.downcast_ref::<DoubleError>(), Some(&DoubleError::Map));
}

#[test]
fn parameters_are_validated() {
    let check = |p: ControllerParams, name: &str| {
        let shared = plant(jacobian());
        let t = ContactTriangle::from_sides(0.075, 0.080, 0.078).expect("valid");
        let err = PomController::new(
            DoubleHand(shared.clone(), vec![wide(); 3]),
            DoubleTracker(shared, t),
            DoubleMap {
                j_inv: Matrix3::identity(),
                gain: 1.0,
                fail: false,
            },
            p,
        )
        .unwrap_err();
        assert!(
            matches!(err, ControlError::InvalidParameter { name: n, .. } if n == name),
            "{err:?}"
        );
    };
    check(ControllerParams::new().tolerance(0.0), "tolerance");
    check(ControllerParams::new().speed(f64::NAN), "speed");
    check(ControllerParams::new().slow_radius(-1.0), "slow_radius");
    check(ControllerParams::new().min_fraction(1.5), "min_fraction");
    check(ControllerParams::new().max_iterations(0), "max_iterations");

    let shared = plant(jacobian());
    let t = ContactTriangle::from_sides(0.075, 0.080, 0.078).expect("valid");
    let err = PomController::new(
        DoubleHand(shared.clone(), vec![wide(); 2]),
        DoubleTracker(shared, t),
        DoubleMap {
            j_inv: Matrix3::identity(),
            gain: 1.0,
            fail: false,
        },
        ControllerParams::new(),
    )
    .unwrap_err();
    assert_eq!(
        err,
        ControlError::ActuatorCount {
            expected: 2,
            found: 3
        }
    );
}

#[test]
fn a_contact_change_mid_run_still_reaches_the_goal() {
    // The object slips down in the grasp halfway (Sec. V-C): t changes, and Alg. 1 recomputes it.
    #[derive(Debug)]
    struct Slip<'a>(&'a Shared, usize);
    impl ControlObserver for Slip<'_> {
        fn on_command(&mut self, i: usize, _step: &[f64]) {
            if i == self.1 {
                self.0.borrow_mut().pom_offset = 0.03;
            }
        }
    }
    let (shared, mut c) = setup(wide(), 1.0, ControllerParams::new());
    let goal = start_pom(&shared) + Vector3::new(0.01, 0.01, 0.0);
    let o = c.reach(&goal, &mut Slip(&shared, 5)).expect("finite goal");
    assert_eq!(o.termination, Termination::Reached, "{o:?}");
}

#[test]
fn waypoints_continue_from_where_the_last_ended() {
    let (shared, mut c) = setup(wide(), 1.0, ControllerParams::new().max_iterations(300));
    let s = start_pom(&shared);
    let w = [
        s + Vector3::new(0.01, 0.0, 0.0),
        s + Vector3::new(0.01, 0.01, 0.0),
        s,
    ];
    let mut path = PathRecorder::default();
    let out = c.run_waypoints(&w, &mut path).expect("finite");
    assert_eq!(out.len(), 3);
    assert!(out.iter().all(Outcome::reached), "{out:?}");
    let first_of_second = path.path[out[0].iterations + 1];
    let last_of_first = path.path[out[0].iterations];
    assert!((first_of_second - last_of_first).norm() < 1e-15);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Whatever the goal and however wrong the map, no command leaves the hand's limits.
    #[test]
    fn commands_never_leave_the_limits(
        dx in -0.1..0.1f64, dy in -0.1..0.1f64, dz in -0.1..0.1f64,
        gain in prop_oneof![Just(1.0), -5.0..5.0f64, Just(1e6)],
    ) {
        let limits = ActuatorLimits::new(-0.8, 0.6, 0.03).expect("valid");
        let (shared, mut c) = setup(limits, gain, ControllerParams::new().max_iterations(60));
        let goal = start_pom(&shared) + Vector3::new(dx, dy, dz);
        let o = c.reach(&goal, &mut ()).expect("finite goal");
        prop_assert!(matches!(o.termination, Termination::Reached | Termination::IterationLimit), "{o:?}");
        prop_assert!(o.error.is_finite());
        let p = shared.borrow();
        prop_assert!(p.worst_violation <= 1e-12, "{}", p.worst_violation);
    }
}

#[test]
fn the_last_step_lands_on_the_goal() {
    // A linear plant and its exact map: with landing the final step aims at the goal itself, so
    // the final error is well below d (measured 0.58 mm for d = 2 mm: the pivoting goal frame is
    // not the plant's straight line); without it the POM stops just inside d (1.75 mm).
    let d = 2e-3;
    let base = ControllerParams::new().tolerance(d);
    let offset = Vector3::new(0.0123, -0.0041, 0.0022);
    let (shared, mut c) = setup(wide(), 1.0, base);
    let goal = start_pom(&shared) + offset;
    let landed = c.reach(&goal, &mut ()).expect("finite goal");
    assert_eq!(landed.termination, Termination::Reached);
    assert!(landed.error < 0.4 * d, "{landed:?}");
    let (shared, mut c) = setup(wide(), 1.0, base.land(false));
    let goal = start_pom(&shared) + offset;
    let short = c.reach(&goal, &mut ()).expect("finite goal");
    assert_eq!(short.termination, Termination::Reached);
    assert!(short.error > 0.75 * d && short.error < d, "{short:?}");
    // The reference itself: the whole remaining twist inside d + speed, the slowed step outside.
    let x = GraspFrame::from_pose(Isometry3::identity()).expect("finite pose");
    let g = GraspFrame::from_pose(Isometry3::translation(0.0025, 0.0, 0.0)).expect("finite pose");
    let full = base.car_vel(&x, &g, 0.0025);
    assert!((full.translation.x - 0.0025).abs() < 1e-15);
    let slowed = base.land(false).car_vel(&x, &g, 0.0025);
    // speed 1 mm × 2.5/4 = 0.625 mm.
    assert!(
        (slowed.translation.x - 0.000625).abs() < 1e-12,
        "{slowed:?}"
    );
}
