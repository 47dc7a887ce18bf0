//! One Alg. 1 iteration on the simulated Model O: tracker read + learned-map query + plant step.
//!
//! `cargo bench -p pom-control --bench control_iteration`

use std::hint::black_box;
use std::sync::Arc;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use forest::ForestParams;
use grasp_frame::{ContactTriangle, GraspFrame};
use pom_control::sim::{SimHand, SimTracker, Simulation};
use pom_control::{ControllerParams, Hand, LearnedMap, Tracker, TransitionMap};
use underactuated_energy::{CollectParams, Grasp, GraspSettings, HandModel, collect};

fn iteration(c: &mut Criterion) {
    let model = HandModel::model_o();
    let (pairs, _) = collect(
        &model,
        &CollectParams::new()
            .pairs(29_000)
            .triangles(500)
            .seed(1)
            .boundary_per_pair(0),
        &mut (),
    )
    .expect("collection runs");
    let map = LearnedMap::train_on_pairs(&pairs, &ForestParams::paper()).expect("training runs");
    let t = ContactTriangle::from_sides(0.073, 0.052, 0.073).expect("Table I object 4");
    let start =
        Grasp::for_triangle(Arc::new(model), &t, GraspSettings::default()).expect("graspable");
    let setup = Simulation::new(start.clone(), 0.05).expect("sim");
    let mut hand = SimHand::new(setup.sim.clone(), setup.max_step).expect("limits");
    let mut tracker = SimTracker::new(setup.sim.clone(), 0.0, 0.0, 1).expect("tracker");
    let params = ControllerParams::new();
    let goal = setup.start + nalgebra::Vector3::new(0.0, 0.0, 0.01);
    let mut a = [0.0; 3];
    let mut positions = [0.0; 3];
    c.bench_function(
        "control iteration (observe + forest query + plant step)",
        |b| {
            b.iter_batched(
                || setup.reset(start.clone()),
                |()| {
                    let o = tracker.observe().expect("observed");
                    let [p1, p2, p3] = o.contacts;
                    let x = GraspFrame::from_contacts(p1, p2, p3).expect("grasp frame");
                    let tri = ContactTriangle::from_contacts(p1, p2, p3).expect("triangle");
                    let t = grasp_frame::PomTransform::calc_trans(&x, &o.pom).expect("transform");
                    let xg = params.goal_frame(&t, &goal, &x).expect("goal");
                    let eps = (t.pom_position(&x) - goal).norm();
                    let step = params.car_vel(&x, &xg, eps);
                    map.actuation(&x, &step, &tri, &mut a).expect("query");
                    hand.read_actuators(&mut positions).expect("read");
                    for ((s, p), l) in a.iter_mut().zip(&positions).zip(hand.limits()) {
                        *s = l.clamp_step(*p, *s);
                    }
                    black_box(hand.execute(&a).is_ok())
                },
                BatchSize::SmallInput,
            );
        },
    );
}

criterion_group!(benches, iteration);
criterion_main!(benches);
