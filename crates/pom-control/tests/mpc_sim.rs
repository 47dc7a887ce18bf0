//! `Mpc` on the simulated Model O under the `physical` rule (the URDF's joint stops): greedy Alg. 1
//! loses the grasp on the letter C at a joint stop; `Mpc` over the plant's exact feasibility
//! writes it to the end, every step valid.

use pom_control::experiments::{Plant, WRITING_OBJECT, WRITING_POM_HEIGHT, start_grasp, triangle};
use pom_control::letters::Letter;
use pom_control::sim::{ExactFeasibility, ExactMap, SimError, SimHand, SimTracker, Simulation};
use pom_control::{ControllerParams, Feasibility, Mpc, MpcParams, PomController, Termination};
use underactuated_energy::ValidityRule;

fn letter_c() -> (Simulation, Vec<nalgebra::Point3<f64>>) {
    let plant = Plant::with_rule(ValidityRule::physical());
    let tri = triangle(WRITING_OBJECT).expect("the writing object");
    let setup = Simulation::new(
        start_grasp(&plant, &tri).expect("a grasp"),
        WRITING_POM_HEIGHT,
    )
    .expect("a simulation");
    let wps = Letter::new('C').expect("C").waypoints_at(&setup.start);
    (setup, wps)
}

fn controller(setup: &Simulation) -> PomController<SimHand, SimTracker, ExactMap> {
    let params = ControllerParams::new().tolerance(2e-3).max_iterations(300);
    PomController::new(
        SimHand::new(setup.sim.clone(), setup.max_step).expect("a hand"),
        SimTracker::new(setup.sim.clone(), 0.0, 0.0, 0).expect("a tracker"),
        ExactMap::new(setup.sim.clone()),
        params,
    )
    .expect("a controller")
}

#[test]
fn under_the_joint_stops_mpc_writes_the_c_that_greedy_loses() {
    let (setup, wps) = letter_c();
    let greedy = controller(&setup)
        .run_waypoints(&wps, &mut ())
        .expect("finite waypoints");
    assert!(
        matches!(
            greedy.last().map(|o| &o.termination),
            Some(Termination::GraspLost(_))
        ),
        "greedy meets a joint stop: {greedy:?}"
    );

    let (setup, wps) = letter_c();
    let mpc = Mpc::new(ExactFeasibility::new(setup.sim.clone()), MpcParams::new()).expect("valid");
    let out = controller(&setup)
        .with_planner(mpc)
        .run_waypoints(&wps, &mut ())
        .expect("finite waypoints");
    assert_eq!(out.len(), wps.len());
    assert!(out.iter().all(|o| o.reached()), "{out:?}");
}

#[test]
fn the_exact_feasibility_refuses_a_step_of_another_length_and_judges_only_the_present() {
    let (setup, _) = letter_c();
    let f = ExactFeasibility::new(setup.sim.clone());
    let g = setup.sim.borrow().grasp.clone();
    let (frame, tri) = (g.frame(), g.triangle());
    assert!(matches!(
        f.survival(&frame, &tri, &[0.0; 2]),
        Err(SimError::Length(2))
    ));
    // A small step from the start grasp is valid; one past an actuator's range is not.
    assert!(f.survival(&frame, &tri, &[0.01, 0.0, 0.0]).expect("3") > 0.5);
    assert!(f.survival(&frame, &tri, &[100.0, 0.0, 0.0]).expect("3") < 0.5);
    // From a state that is not the plant's it cannot tell, and says so by 1.
    let away = grasp_frame::GraspFrame::from_pose(
        nalgebra::Isometry3::translation(0.01, 0.0, 0.0) * frame.pose(),
    )
    .expect("a frame");
    assert!(f.survival(&away, &tri, &[100.0, 0.0, 0.0]).expect("3") > 0.5);
}
