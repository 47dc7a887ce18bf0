//! Alg. 1 on the simulated Model O with the energy model's exact map.
#![cfg(feature = "experiments")]

use std::sync::Arc;

use grasp_frame::ContactTriangle;
use nalgebra::Vector3;
use pom_control::experiments::{MapKind, Plant, TABLE_ONE, TableOneParams, table_one_object};
use pom_control::sim::{ExactMap, SimHand, SimTracker};
use pom_control::sim::{POM_STEP_CAP, Simulation};
use pom_control::{
    ControllerParams, Hand, PathRecorder, PomController, Termination, random_waypoints,
};
use underactuated_energy::{Grasp, GraspSettings, HandModel};

const FRICTION: f64 = 2.0;

fn setup(sides_cm: [f64; 3]) -> (Grasp, Simulation) {
    let t = ContactTriangle::from_sides(
        sides_cm[0] / 100.0,
        sides_cm[1] / 100.0,
        sides_cm[2] / 100.0,
    )
    .expect("valid");
    let settings = GraspSettings {
        validity: underactuated_energy::ValidityParams::new().friction(FRICTION),
        ..GraspSettings::default()
    };
    let g = Grasp::for_triangle(Arc::new(HandModel::model_o()), &t, settings).expect("graspable");
    let s = Simulation::new(g.clone(), 0.05).expect("sim");
    (g, s)
}

#[test]
fn the_exact_map_reaches_nearby_waypoints_at_the_papers_step_sizes() {
    let (_, s) = setup([7.3, 5.2, 7.3]);
    let hand = SimHand::new(s.sim.clone(), s.max_step).expect("limits");
    let limits = hand.limits().to_vec();
    let tracker = SimTracker::new(s.sim.clone(), 0.0, 0.0, 1).expect("tracker");
    let mut c = PomController::new(
        hand,
        tracker,
        ExactMap::new(s.sim.clone()),
        ControllerParams::new(),
    )
    .expect("valid");
    let goal = s.start + Vector3::new(0.002, -0.001, 0.001);
    let mut path = PathRecorder::default();
    let o = c.reach(&goal, &mut path).expect("finite");
    assert_eq!(o.termination, Termination::Reached, "{o:?}");
    assert!(o.error < 1e-3);
    // Every iteration moves the POM by at most about the paper's observed 1.4 mm.
    for w in path.path.windows(2) {
        assert!(
            (w[1] - w[0]).norm() < 2.0 * POM_STEP_CAP,
            "{}",
            (w[1] - w[0]).norm()
        );
    }
    let a = s.sim.borrow().grasp.actuation();
    assert!(a.iter().zip(&limits).all(|(a, l)| l.contains(*a)));
}

#[test]
fn table_one_protocol_on_a_few_waypoints() {
    let params = TableOneParams {
        waypoints: 6,
        ..TableOneParams::default()
    };
    let row =
        table_one_object(&TABLE_ONE[3], &Plant::nominal(), MapKind::Exact, &params).expect("runs");
    assert_eq!(row.object, 4);
    assert!(row.completed_300 >= row.completed_100);
    assert!(row.completed_300 <= 6);
    assert!((row.radius - 0.03906).abs() < 1e-4);
    let w = random_waypoints(&nalgebra::Point3::origin(), 0.025, 50, 3);
    assert!(w.iter().all(|p| p.coords.norm() <= 0.025));
}

#[test]
fn the_writing_object_gets_a_valid_start_grasp_and_letters_report_the_papers_columns() {
    use pom_control::experiments::{
        ExperimentError, WRITING_OBJECT, WritingParams, start_grasp, triangle, write_letter,
    };
    // The paper's rule: under the physical one the URDF's distal stop (1.24 rad) ends the letter.
    let plant = Plant::with_rule(underactuated_energy::ValidityRule::paper());
    let t = ContactTriangle::from_sides(0.075, 0.080, 0.078).expect("valid");
    let g = start_grasp(&plant, &t).expect("a valid grasp exists on the actuation grid");
    assert!(g.validity().failure.is_none());
    // The start grasp has at least the friction margin of the nominal-pose grasp.
    let worst = |g: &Grasp| g.validity().cone_angles.iter().copied().fold(0.0, f64::max);
    if let Ok(nominal) = Grasp::for_triangle(plant.model.clone(), &t, plant.settings) {
        assert!(worst(&g) <= worst(&nominal) + 1e-12);
    }
    for (a, b) in g.triangle().sides().iter().zip(t.sides()) {
        assert!((a - b).abs() < 1e-9);
    }
    let object = triangle(WRITING_OBJECT).expect("valid");
    let mut path = PathRecorder::default();
    let r = write_letter(
        'A',
        &object,
        0.075,
        &plant,
        MapKind::Exact,
        &WritingParams::default(),
        &mut path,
    )
    .expect("runs");
    // The caller's observer sees the same POM path as the result records.
    assert_eq!(path.path.len(), r.path_xy.len());
    assert!(
        path.path
            .iter()
            .zip(&r.path_xy)
            .all(|(p, q)| (p.x - q[0]).abs() < 1e-15 && (p.y - q[1]).abs() < 1e-15)
    );
    assert_eq!((r.letter, r.waypoints), ('A', 7));
    // Under the paper's rule the Model O writes the whole letter, and the last step lands well
    // inside d = 2 mm.
    assert!(r.reached, "{r:?}");
    assert!(r.error_mean < 1e-3, "{}", r.error_mean);
    assert!((r.ptp - 0.0392).abs() < 1e-11);
    assert!(r.error_mean.is_finite() && r.error_sd.is_finite() && r.traveled >= 0.0);
    assert_eq!(r.target_xy.len(), 7);
    assert!(!r.path_xy.is_empty());
    assert!(matches!(
        write_letter(
            '1',
            &object,
            0.075,
            &plant,
            MapKind::Exact,
            &WritingParams::default(),
            &mut ()
        ),
        Err(ExperimentError::NoLetter('1'))
    ));
}

#[test]
fn robustness_plants_differ_from_the_nominal_model() {
    use pom_control::experiments::robustness_plants;
    let plants = robustness_plants(&Plant::nominal(), 1).expect("valid scalings");
    assert_eq!(plants.len(), 6);
    let nominal = &plants[0].1;
    for (name, p) in &plants[1..5] {
        assert_ne!(p.model.as_ref(), nominal.model.as_ref(), "{name}");
    }
    assert!((plants[5].1.noise - 3e-4).abs() < 1e-15);
}

#[test]
fn contact_changes_regrasp_near_the_pom_and_write_on() {
    use pom_control::experiments::{
        CONTACT_CHANGES, WritingParams, contact_change_c, grasp_near, start_grasp,
    };
    let plant = Plant::with_rule(underactuated_energy::ValidityRule::paper());
    let cm = |s: [f64; 3]| ContactTriangle::from_sides(s[0], s[1], s[2]);
    let (s0, h0) = (CONTACT_CHANGES[0].sides, CONTACT_CHANGES[0].pom_height);
    let g0 = start_grasp(&plant, &cm(s0).expect("valid")).expect("graspable");
    let here = Simulation::pom_above(&g0, h0)
        .expect("finite")
        .pom_position(&g0.frame());
    let (s1, h1) = (CONTACT_CHANGES[1].sides, CONTACT_CHANGES[1].pom_height);
    let t1 = cm(s1).expect("valid");
    let near = grasp_near(&plant, &t1, h1, &here).expect("graspable");
    let fresh = start_grasp(&plant, &t1).expect("graspable");
    let xy = |g: &Grasp, h: f64| {
        (Simulation::pom_above(g, h)
            .expect("finite")
            .pom_position(&g.frame())
            - here)
            .xy()
            .norm()
    };
    assert!(near.validity().is_valid());
    assert!(xy(&near, h1) <= xy(&fresh, h1) + 1e-12);
    let r =
        contact_change_c(&plant, MapKind::Exact, &WritingParams::default(), &mut ()).expect("runs");
    assert_eq!(r.waypoints, 4);
    assert!(r.reached, "{r:?}");
}
