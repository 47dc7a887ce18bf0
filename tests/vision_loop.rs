//! Vision in the loop: the simulated Model O's state rendered into the four-camera rig and read
//! back by tag-tracker gives the simulation's contacts and POM.

use grasp_frame::ContactTriangle;
use pom_control::Tracker;
use pom_control::experiments::{Plant, WRITING_OBJECT, WRITING_POM_HEIGHT, start_grasp};
use pom_control::sim::Simulation;
use tag_tracker::render::RenderSettings;
use tag_tracker::synthetic::model_o_rig;
use tag_tracker::{HandMarkers, RigTracker, SyntheticSource, TrackConfig, VisionTracker};

#[test]
fn the_cameras_see_the_simulated_grasp() {
    let markers = HandMarkers::model_o();
    let rig = model_o_rig().unwrap();
    let plant = Plant::with_rule(underactuated_energy::ValidityRule::paper());
    let sides = WRITING_OBJECT;
    let start = start_grasp(
        &plant,
        &ContactTriangle::from_sides(sides[0], sides[1], sides[2]).unwrap(),
    )
    .unwrap();
    let setup = Simulation::new(start, WRITING_POM_HEIGHT).unwrap();
    let sim = setup.sim.clone();
    let source = SyntheticSource::new(
        rig.clone(),
        RenderSettings::realistic(),
        1,
        30.0,
        move |_| Some(dexmanip::vision::scene(&sim, &markers)),
    );
    let mut t = VisionTracker::new(
        source,
        RigTracker::new(rig, TrackConfig::default()).unwrap(),
        markers,
        0.01,
    );
    let o = t.observe().unwrap_or_else(|e| panic!("{e}"));
    let s = setup.sim.borrow();
    let truth = s.grasp.contacts();
    for (i, (seen, real)) in o.contacts.iter().zip(&truth).enumerate() {
        assert!(
            (seen - real).norm() < 0.5e-3,
            "contact {i}: {seen} vs {real}"
        );
    }
    assert!((o.pom.translation.vector - s.pom_pose().translation.vector).norm() < 0.3e-3);
}

#[test]
fn the_letter_c_is_written_through_the_cameras() {
    let plant = Plant::with_rule(underactuated_energy::ValidityRule::paper());
    let params = pom_control::experiments::WritingParams::default();
    let rows = dexmanip::vision::write_text_vision("C", &plant, None, &params, 1).unwrap();
    assert_eq!(rows.len(), 1);
    let c = &rows[0];
    assert!(c.reached, "{c:?}");
    assert!(
        c.error_mean <= 1.2e-3,
        "mean waypoint error {} mm",
        c.error_mean * 1000.0
    );
    assert!(c.path_xy.len() > 5);
}
