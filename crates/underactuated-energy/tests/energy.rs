//! End-to-end tests of the energy model: grasps, solves, transition maps, errors.

use crate::common;

use std::sync::Arc;
use underactuated_energy::Solver;

use grasp_frame::{ContactTriangle, GraspFrame, PomTransform, Twist};
use nalgebra::{Isometry3, Vector3};
use underactuated_energy::{
    BoundState, EnergyError, Grasp, GraspSettings, HandModel, Invalidity, RandomGraspParams, Scale,
    SolveOptions, ValidityParams, solve, validity,
};

/// Table I's five objects and the handwriting object of Sec. V-B.
const TABLE_ONE: [[f64; 3]; 6] = [
    [0.091, 0.061, 0.091],
    [0.067, 0.042, 0.067],
    [0.074, 0.048, 0.078],
    [0.073, 0.052, 0.073],
    [0.077, 0.047, 0.067],
    [0.075, 0.080, 0.078],
];

fn model() -> Arc<HandModel> {
    Arc::new(HandModel::model_o())
}

#[test]
fn table_one_objects_are_grasped_exactly() {
    for sides in TABLE_ONE {
        let t = ContactTriangle::from_sides(sides[0], sides[1], sides[2]).expect("Table I");
        let g = Grasp::for_triangle(model(), &t, GraspSettings::default()).expect("graspable");
        let eq = g.equilibrium();
        assert!(
            eq.constraint_residual <= 1e-10,
            "{sides:?}: {}",
            eq.constraint_residual
        );
        assert!(eq.stationarity_residual <= 1e-9);
        assert_eq!(g.triangle(), t);
        let p = g.contacts();
        let got = ContactTriangle::from_contacts(p[0], p[1], p[2])
            .expect("valid")
            .sides();
        for k in 0..3 {
            assert!((got[k] - sides[k]).abs() < 1e-10);
        }
        assert!(eq.tensions.iter().all(|t| *t > 0.0));
        assert!(g.validity().is_valid());
        // Fingertips above the palm, contacts squeezing inward.
        assert!(g.contacts().iter().all(|p| p.z > 0.05));
        let o = g.frame().origin();
        for (p, f) in g.contacts().iter().zip(g.validity().contact_forces) {
            assert!(f.dot(&(o - p)) > 0.0);
        }
        common::transition_map_matches_central_differences(&g, 2e-5);
    }
}

#[test]
fn random_grasps_are_seeded_and_valid() {
    let params = RandomGraspParams::new();
    let a = Grasp::random_seeded(model(), 7, &params, GraspSettings::default()).expect("found");
    let b = Grasp::random_seeded(model(), 7, &params, GraspSettings::default()).expect("found");
    assert_eq!(a.joint_angles(), b.joint_angles());
    let r = a.triangle().virtual_radius();
    assert!((0.035..=0.055).contains(&r));
    assert!(a.validity().is_valid());
    let c = Grasp::random_seeded(model(), 8, &params, GraspSettings::default()).expect("found");
    assert_ne!(a.joint_angles(), c.joint_angles());
}

#[test]
fn pom_transition_map_matches_finite_differences() {
    let g = common::random_grasp(model(), 3);
    let pom = PomTransform::from_translation(Vector3::new(0.0, 0.0, 0.05)).expect("finite");
    let map = g
        .pom_transition_map(&pom, &mut Solver::new())
        .expect("valid");
    let h = 1e-6;
    for act in 0..3 {
        let mut da = [0.0; 3];
        da[act] = h;
        let (up, _) = g.step(&da, &mut Solver::new()).expect("tiny step");
        da[act] = -h;
        let (dn, _) = g.step(&da, &mut Solver::new()).expect("tiny step");
        let fd = (pom.pom_position(&up.frame()) - pom.pom_position(&dn.frame())) / (2.0 * h);
        assert!(
            (map.column(act) - fd).amax() < 1e-6 * map.amax().max(1e-3),
            "{act}"
        );
    }
}

#[test]
fn steps_warm_start_and_report_twists() {
    // The paper's rule: under the physical one this step leaves contact 2's friction cone by
    // 0.01 rad on the URDF's Model O, and the test is about warm starts, not the cone.
    let g = Grasp::random_seeded(
        model(),
        12,
        &underactuated_energy::RandomGraspParams::new(),
        GraspSettings::with_rule(underactuated_energy::ValidityRule::paper()),
    )
    .expect("a random grasp is found");
    let (next, twist) = g
        .step(&[0.01, 0.0, -0.01], &mut Solver::new())
        .expect("small step");
    assert!(
        next.equilibrium().iterations <= 4,
        "{}",
        next.equilibrium().iterations
    );
    assert!(next.equilibrium().constraint_residual <= 1e-10);
    let expected = Twist::between(g.frame().pose(), next.frame().pose());
    assert_eq!(twist, expected);
    // First order: the twist is the transition map times the step.
    let lin = g.transition_map(&mut Solver::new()).expect("valid") * Vector3::new(0.01, 0.0, -0.01);
    assert!(
        (lin.fixed_rows::<3>(0) - twist.translation).norm()
            < 0.05 * twist.translation.norm() + 1e-6
    );
    // A zero step is no motion.
    let (same, zero) = g.step(&[0.0; 3], &mut Solver::new()).expect("zero step");
    assert!(zero.translation.norm() < 1e-12 && zero.rotation.norm() < 1e-12);
    assert!((same.joint_angles()[0] - g.joint_angles()[0]).abs() < 1e-12);
}

#[test]
fn bad_steps_are_typed_errors() {
    let g = common::random_grasp(model(), 5);
    assert_eq!(
        g.step(&[f64::NAN, 0.0, 0.0], &mut Solver::new())
            .unwrap_err(),
        EnergyError::NonFinite {
            what: "actuation step"
        }
    );
    let (min, max) = g.actuator_limits()[1];
    let a = g.actuation();
    assert_eq!(
        g.step(&[0.0, -a[1] - 1.0, 0.0], &mut Solver::new())
            .unwrap_err(),
        EnergyError::ActuationOutOfRange {
            actuator: 1,
            value: a[1] + (-a[1] - 1.0),
            min,
            max
        }
    );
    // Closing one finger by 0.4 rad loses the grasp: a typed error, never NaN.
    let err = g.step(&[0.4, 0.0, 0.0], &mut Solver::new()).unwrap_err();
    assert!(
        matches!(
            err,
            EnergyError::InvalidGrasp { .. }
                | EnergyError::JointLimit { .. }
                | EnergyError::NotConverged { .. }
        ),
        "{err:?}"
    );
}

#[test]
fn invalid_grasps_name_the_check() {
    let g = common::random_grasp(model(), 5);
    let q = g.joint_angles().to_vec();
    // A friction coefficient of 0.01 puts every real contact force outside its cone.
    let strict = GraspSettings {
        validity: ValidityParams::new().friction(0.01),
        ..GraspSettings::default()
    };
    let err = Grasp::from_joint_angles(model(), &q, strict).unwrap_err();
    assert!(
        matches!(err, EnergyError::InvalidGrasp { reason: Invalidity::OutsideFrictionCone { contact: 0, max_angle, .. } } if (max_angle - 0.01f64.atan()).abs() < 1e-15),
        "{err:?}"
    );
    let strict = GraspSettings {
        validity: ValidityParams::new().max_condition(1.5),
        ..GraspSettings::default()
    };
    let err = Grasp::from_joint_angles(model(), &q, strict).unwrap_err();
    assert!(
        matches!(err, EnergyError::InvalidGrasp { reason: Invalidity::IllConditioned { condition, bound } } if condition > 1.5 && bound.to_bits() == 1.5f64.to_bits()),
        "{err:?}"
    );
    let strict = GraspSettings {
        validity: ValidityParams::new().min_tension(1e6),
        ..GraspSettings::default()
    };
    let err = Grasp::from_joint_angles(model(), &q, strict).unwrap_err();
    assert!(
        matches!(err, EnergyError::InvalidGrasp { reason: Invalidity::NegativeTension { finger: 0, min, .. } } if min.to_bits() == 1e6f64.to_bits()),
        "{err:?}"
    );
    let strict = GraspSettings {
        validity: ValidityParams::new().min_height(1.0),
        ..GraspSettings::default()
    };
    let err = Grasp::from_joint_angles(model(), &q, strict).unwrap_err();
    assert!(
        matches!(err, EnergyError::InvalidGrasp { reason: Invalidity::BelowPalm { contact: 0, min, .. } } if min.to_bits() == 1.0f64.to_bits()),
        "{err:?}"
    );
    // Straight fingers leaning outward: the springs push the tips apart, so the contacts pull.
    let err = Grasp::from_joint_angles(
        model(),
        &[1.3, 0.3, 1.3, 0.3, 1.3, 0.3],
        GraspSettings::default(),
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            EnergyError::InvalidGrasp {
                reason: Invalidity::NotPressing { .. } | Invalidity::OutsideFrictionCone { .. }
            }
        ),
        "{err:?}"
    );
    let bad = GraspSettings {
        validity: ValidityParams::new().friction(-1.0),
        ..GraspSettings::default()
    };
    assert_eq!(
        Grasp::from_joint_angles(model(), &q, bad).unwrap_err(),
        EnergyError::InvalidParameter {
            name: "friction",
            value: -1.0,
            reason: "must be finite and positive"
        }
    );
}

#[test]
fn initialisation_errors_are_typed() {
    let m = model();
    let q = [4.0, 0.5, 1.2, 0.5, 1.2, 0.5];
    assert_eq!(
        Grasp::from_joint_angles(Arc::clone(&m), &q, GraspSettings::default()).unwrap_err(),
        EnergyError::JointLimit {
            finger: 0,
            joint: 0,
            angle: 4.0,
            lower: 0.0,
            upper: 3.0
        }
    );
    assert_eq!(
        Grasp::from_joint_angles(Arc::clone(&m), &q[..5], GraspSettings::default()).unwrap_err(),
        EnergyError::DimensionMismatch {
            what: "joint angles",
            expected: 6,
            found: 5
        }
    );
    // A triangle far too large for the hand.
    let big = ContactTriangle::from_sides(0.3, 0.3, 0.3).expect("valid triangle");
    assert!(matches!(
        Grasp::for_triangle(Arc::clone(&m), &big, GraspSettings::default()).unwrap_err(),
        EnergyError::NotConverged { iterations: 50, .. } | EnergyError::JointLimit { .. }
    ));
    // An impossible triangle cannot even be built.
    assert!(ContactTriangle::from_sides(0.01, 0.01, 0.05).is_err());
    // Contacts from a grasp round-trip through inverse kinematics.
    let g = common::random_grasp(Arc::clone(&m), 2);
    let back = Grasp::from_contacts(Arc::clone(&m), g.contacts(), GraspSettings::default())
        .expect("reachable");
    for (x, y) in back.joint_angles().iter().zip(g.joint_angles()) {
        assert!((x - y).abs() < 1e-9);
    }
    // A triangle placed at an arbitrary pose is off the finger planes.
    let t = g.triangle();
    let pose = GraspFrame::from_pose(Isometry3::translation(0.01, 0.0, 0.1)).expect("finite");
    assert!(matches!(
        Grasp::at_pose(Arc::clone(&m), &t, &pose, GraspSettings::default()).unwrap_err(),
        EnergyError::OutOfPlane { .. }
    ));
    // At its own frame it is the same grasp.
    let again = Grasp::at_pose(Arc::clone(&m), &t, &g.frame(), GraspSettings::default())
        .expect("same grasp");
    assert!((again.joint_angles()[3] - g.joint_angles()[3]).abs() < 1e-8);
    // Three-joint fingers: iterative inverse kinematics puts the fingertips at the contacts; the
    // tendons then follow that pose and the energy decides the equilibrium (a different one: with
    // freedom, contacts alone do not fix the hand's state), on the same triangle.
    let demo = Arc::new(HandModel::three_joint_demo());
    let g3 = common::random_grasp(Arc::clone(&demo), 1);
    // (With μ = 2: the energy's equilibrium of this hand on the URDF's bases is 0.01 rad outside
    // contact 2's μ = 1 cone, which a grasp being formed must not be under either rule.)
    let grippy = GraspSettings {
        validity: underactuated_energy::ValidityParams::new().friction(2.0),
        ..GraspSettings::default()
    };
    let back3 = Grasp::from_contacts(Arc::clone(&demo), g3.contacts(), grippy).expect("reachable");
    let [s1, s2] = [back3.triangle().sides(), g3.triangle().sides()];
    for k in 0..3 {
        assert!((s1[k] - s2[k]).abs() < 1e-10);
    }
    assert!(back3.validity().is_valid());
    let far3 = [
        g3.contacts()[0],
        g3.contacts()[1],
        demo.fingers()[2].base() + Vector3::new(0.0, 0.0, 0.5),
    ];
    assert!(matches!(
        Grasp::from_contacts(Arc::clone(&demo), far3, GraspSettings::default()).unwrap_err(),
        EnergyError::Unreachable { finger: 2, .. }
    ));
    assert_eq!(
        Grasp::random_seeded(
            Arc::clone(&m),
            1,
            &RandomGraspParams::new().radius(0.2, 0.3).max_attempts(20),
            GraspSettings::default()
        )
        .unwrap_err(),
        EnergyError::NoGraspFound {
            attempts: 20,
            rejected: underactuated_energy::GraspRejections {
                radius: 20,
                ..Default::default()
            }
        }
    );
}

#[test]
fn solver_errors_are_typed() {
    let m = HandModel::model_o();
    let g = common::random_grasp(model(), 4);
    let t = g.triangle();
    let a = g.actuation();
    let far = vec![0.2; 6];
    let err = solve(&m, &t, &a, &far, &SolveOptions::new().max_iterations(1)).unwrap_err();
    assert!(
        matches!(err, EnergyError::NotConverged { iterations: 1, residual } if residual > 1e-3),
        "{err:?}"
    );
    assert_eq!(
        solve(&m, &t, &a, &far, &SolveOptions::new().tolerance(0.0)).unwrap_err(),
        EnergyError::InvalidParameter {
            name: "tolerance",
            value: 0.0,
            reason: "must lie in (0, 1e-6]"
        }
    );
    assert_eq!(
        solve(
            &m,
            &t,
            &[f64::INFINITY, 0.0, 0.0],
            &far,
            &SolveOptions::new()
        )
        .unwrap_err(),
        EnergyError::NonFinite { what: "actuation" }
    );
    // A joint vector of the wrong length.
    assert_eq!(
        solve(&m, &t, &a, &far[..5], &SolveOptions::new()).unwrap_err(),
        EnergyError::DimensionMismatch {
            what: "joint angles",
            expected: 6,
            found: 5
        }
    );
    // Three fingers on one base: coincident contacts make the KKT system singular.
    let mut spec = m.spec().clone();
    for i in 1..3 {
        spec.fingers[i].base = spec.fingers[0].base;
        spec.fingers[i].closing_azimuth = spec.fingers[0].closing_azimuth;
    }
    let same = spec.build().expect("valid model");
    let q0 = g.joint_angles();
    let start = [q0[0], q0[1], q0[0], q0[1], q0[0], q0[1]];
    assert_eq!(
        solve(&same, &t, &a, &start, &SolveOptions::new()).unwrap_err(),
        EnergyError::Singular { iteration: 1 }
    );
    // Letting every tendon out by 1 rad: the square system needs a distal joint far below its
    // stop.
    let open = [0, 1, 2].map(|i| a[i] - 1.0);
    let err = solve(&m, &t, &open, g.joint_angles(), &SolveOptions::new()).unwrap_err();
    assert!(
        matches!(err, EnergyError::JointLimit { joint: 1, angle, lower, upper, .. }
            if angle < -0.5 && lower.abs() < 1e-300 && (upper - 1.24).abs() < 1e-15),
        "{err:?}"
    );
    // Identical angles on the one-base hand: coincident contacts, no triangle.
    assert_eq!(
        Grasp::from_joint_angles(same, &start, GraspSettings::default()).unwrap_err(),
        EnergyError::Grasp(grasp_frame::GraspError::CoincidentContacts {
            first: 1,
            second: 2,
            distance: 0.0,
            tolerance: grasp_frame::COINCIDENT_TOLERANCE
        })
    );
}

#[test]
fn freedom_model_is_decided_by_the_energy() {
    let demo = Arc::new(HandModel::three_joint_demo());
    let g = common::random_grasp(Arc::clone(&demo), 1);
    let eq = g.equilibrium();
    assert_eq!(eq.joint_angles.len(), 9);
    assert!(eq.constraint_residual <= 1e-10);
    assert!(
        eq.stationarity_residual <= 1e-9,
        "{}",
        eq.stationarity_residual
    );
    let e = g
        .validity()
        .min_reduced_eigenvalue
        .expect("three free directions");
    assert!(e > 0.0);
    // The energy is minimal: feasible perturbations (re-solved) never lower it.
    let (next, _) = g
        .step(&[0.01, 0.0, 0.0], &mut Solver::new())
        .expect("small step");
    assert!(next.equilibrium().energy.is_finite());
    common::transition_map_matches_central_differences(&g, 1e-4);
    assert!(eq.bounds.iter().all(|b| *b == BoundState::Free));
    // The same equilibrium with springs a hundred times weaker is a saddle: the contact terms of
    // the Lagrangian's Hessian dominate.
    let weak = demo
        .scaled(Scale {
            stiffness: 0.01,
            ..Scale::default()
        })
        .expect("valid factors");
    let report = validity::check(
        &weak,
        eq,
        &g.actuation(),
        &g.triangle().sides(),
        &ValidityParams::new(),
    )
    .expect("valid parameters");
    assert!(
        matches!(report.failure, Some(Invalidity::NotStable { min_eigenvalue }) if min_eigenvalue < 0.0),
        "{report:?}"
    );
    assert!(matches!(
        report.into_result().unwrap_err(),
        EnergyError::InvalidGrasp {
            reason: Invalidity::NotStable { .. }
        }
    ));
}

#[test]
fn models_and_grasps_cross_threads() {
    fn send_sync<T: Send + Sync + Clone>() {}
    send_sync::<HandModel>();
    send_sync::<Grasp>();
    send_sync::<underactuated_energy::Pairs>();
}

#[test]
fn slack_tendons_release_instead_of_pushing() {
    let g = common::random_grasp(model(), 9);
    let t = g.triangle();
    let m = g.model();
    // Let tendon 0 out far: taut, it would have to push.
    let mut a = g.actuation();
    a[0] -= 0.3;
    let taut = solve(m, &t, &a, g.joint_angles(), &SolveOptions::new());
    let slack = solve(
        m,
        &t,
        &a,
        g.joint_angles(),
        &SolveOptions::new().slack_tendons(true),
    )
    .expect("slack solve");
    if let Ok(eq) = taut {
        assert!(eq.tensions[0] < 0.0 || slack.taut[0]);
    }
    assert!(!slack.taut[0], "{slack:?}");
    assert!(slack.tensions[0].abs() < 1e-15);
    // The slack tendon's constraint holds as an inequality: the finger is more flexed than the
    // tendon demands.
    let f = &m.fingers()[0];
    let flex = f
        .actuation_for(&slack.joint_angles[0..2])
        .expect("two angles");
    assert!(flex >= a[0] - 1e-12);
    assert!(slack.constraint_residual <= 1e-10);
}

/// The Model O's three fingers and an idle fourth, reordered so that `holding = [3, 0, 2]` is
/// physically the Model O: the thumb is spec finger 3, the +x finger 0 and the −x finger 2.
fn model_o_with_an_idle_finger() -> HandModel {
    let o = HandModel::model_o().spec().clone();
    let mut extra = o.fingers[0].clone();
    extra.base = [0.0, -0.045, 0.021];
    extra.closing_azimuth = std::f64::consts::FRAC_PI_2;
    underactuated_energy::HandSpec::new("Model O and an idle finger")
        .finger(o.fingers[1].clone())
        .finger(extra)
        .finger(o.fingers[2].clone())
        .finger(o.fingers[0].clone())
        .holding([3, 0, 2])
        .object_normals(true)
        .build()
        .expect("a valid four-finger hand")
}

fn assert_close(a: &[f64], b: &[f64], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}");
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= 1e-12, "{what}: {x} vs {y}");
    }
}

#[test]
fn idle_fingers_leave_the_grasps_unchanged() {
    let four = Arc::new(model_o_with_an_idle_finger());
    assert_eq!(four.holding(), [3, 0, 2]);
    assert_eq!(four.idle_fingers().len(), 1);
    assert_eq!(four.spec().fingers.len(), 4);
    let back = HandModel::from_json(&four.to_json()).expect("round trip");
    assert_eq!(&back, four.as_ref());
    for sides in TABLE_ONE {
        let t = ContactTriangle::from_sides(sides[0], sides[1], sides[2]).expect("Table I");
        let plain = Grasp::for_triangle(model(), &t, GraspSettings::default()).expect("graspable");
        let g = Grasp::for_triangle(Arc::clone(&four), &t, GraspSettings::default())
            .expect("graspable with an idle finger");
        assert_close(g.joint_angles(), plain.joint_angles(), "q*");
        assert_close(&g.actuation(), &plain.actuation(), "actuation");
        assert_close(
            &g.equilibrium().tensions,
            &plain.equilibrium().tensions,
            "tensions",
        );
        for (p, q) in g.contacts().iter().zip(plain.contacts()) {
            assert!((p - q).norm() <= 1e-12, "{sides:?}: {p} vs {q}");
        }
        assert_eq!(g.validity().is_valid(), plain.validity().is_valid());
        let (jg, jp) = (
            g.transition_map(&mut Solver::new()).expect("valid"),
            plain.transition_map(&mut Solver::new()).expect("valid"),
        );
        assert!((jg - jp).amax() <= 1e-12 * jp.amax().max(1.0));
        let da = [0.02, -0.01, 0.005];
        let ((ng, tg), (np, tp)) = (
            g.step(&da, &mut Solver::new()).expect("step"),
            plain.step(&da, &mut Solver::new()).expect("step"),
        );
        assert_close(ng.joint_angles(), np.joint_angles(), "stepped q*");
        assert!((tg.translation - tp.translation).norm() <= 1e-12);
        assert!((tg.rotation - tp.rotation).norm() <= 1e-12);
    }
}

#[test]
fn a_reformed_grasp_keeps_the_object_normals_and_checks_as_a_step() {
    let paper = GraspSettings::with_rule(underactuated_energy::ValidityRule::paper());
    let g = Grasp::random_seeded(model(), 12, &RandomGraspParams::new(), paper)
        .expect("a random grasp is found");
    let (next, _) = g
        .step(&[0.01, 0.0, -0.01], &mut Solver::new())
        .expect("small step");
    // The same hand, triangle and actuation: the same grasp, its normals carried, where a newly
    // formed one would set them from the fingertips again.
    let same = next
        .reform(
            model(),
            next.triangle(),
            next.actuation(),
            &mut Solver::new(),
        )
        .expect("re-formed");
    assert_close(same.joint_angles(), next.joint_angles(), "joint angles");
    assert_eq!(
        same.contact_normals_in_frame(),
        next.contact_normals_in_frame()
    );
    // A hand with another number of joints, and a non-finite actuation, are typed errors.
    let three = Arc::new(HandModel::three_joint_demo());
    assert!(matches!(
        next.reform(three, next.triangle(), next.actuation(), &mut Solver::new()),
        Err(EnergyError::DimensionMismatch {
            expected: 9,
            found: 6,
            ..
        })
    ));
    assert!(matches!(
        next.reform(model(), next.triangle(), [f64::NAN; 3], &mut Solver::new()),
        Err(EnergyError::NonFinite { .. })
    ));
}
