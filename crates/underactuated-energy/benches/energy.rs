//! Criterion benches of the energy model: the warm equilibrium solve of the Model O (the control
//! loop's and the collection's inner step), the cold grasp from inverse kinematics, and collection
//! throughput. `cargo bench -p underactuated-energy --bench energy`.

use std::hint::black_box;
use std::sync::Arc;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use underactuated_energy::{
    CollectParams, Grasp, GraspSettings, HandModel, RandomGraspParams, SolveOptions, Solver,
    collect,
};

/// The Model O and the seeded random grasp both solve benches start from.
fn model_o_grasp() -> (Arc<HandModel>, Grasp) {
    let model = Arc::new(HandModel::model_o());
    let g = Grasp::random_seeded(
        Arc::clone(&model),
        3,
        &RandomGraspParams::new(),
        GraspSettings::default(),
    )
    .expect("a random grasp");
    (model, g)
}

fn warm_solve(c: &mut Criterion) {
    let (model, g) = model_o_grasp();
    let a = g.actuation().map(|v| v + 0.01);
    let t = g.triangle();
    let start = g.joint_angles().to_vec();
    let options = SolveOptions::new();
    let mut solver = Solver::new();
    c.bench_function("warm_solve_model_o", |b| {
        b.iter(|| {
            solver
                .solve(&model, &t, black_box(&a), &start, &options)
                .expect("converges")
        })
    });
    c.bench_function("step_model_o (solve + validity + frame)", |b| {
        b.iter(|| {
            g.step(black_box(&[0.01, -0.005, 0.0]), &mut solver)
                .expect("valid step")
        })
    });
}

fn cold_solve(c: &mut Criterion) {
    let (model, g) = model_o_grasp();
    let contacts = g.contacts();
    c.bench_function("cold_grasp_from_ik_model_o", |b| {
        b.iter(|| {
            Grasp::from_contacts(
                Arc::clone(&model),
                black_box(contacts),
                GraspSettings::default(),
            )
            .expect("valid")
        })
    });
}

fn throughput(c: &mut Criterion) {
    let model = HandModel::model_o();
    let params = CollectParams::new().pairs(580).triangles(10).seed(1);
    let mut group = c.benchmark_group("collect");
    group.throughput(Throughput::Elements(580));
    group.sample_size(20);
    group.bench_function("collect_580_pairs", |b| {
        b.iter(|| collect(&model, &params, &mut ()).expect("collects"))
    });
    group.finish();
}

criterion_group!(benches, warm_solve, cold_solve, throughput);
criterion_main!(benches);
