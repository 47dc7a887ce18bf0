//! One query of the learned feasibility model (the default forest: 40 trees of depth ≤ 20) on
//! steps the `physical` collection tried, as a planner asks it hundreds of times per iteration.
//!
//! `cargo bench -p pom-control --bench feasibility`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use pom_control::{Feasibility, FeasibilityModel, FeasibilityParams};
use underactuated_energy::{CollectParams, GraspSettings, HandModel, ValidityRule, collect};

fn survival(c: &mut Criterion) {
    let (pairs, _) = collect(
        &HandModel::model_o(),
        &CollectParams::new()
            .pairs(29_000)
            .triangles(500)
            .settings(GraspSettings::with_rule(ValidityRule::physical())),
        &mut (),
    )
    .expect("collection runs");
    let model = FeasibilityModel::train(&pairs, &FeasibilityParams::new()).expect("training runs");
    // 256 distinct queries, so the walks are not one cached path.
    let queries: Vec<_> = (0..256)
        .map(|i| {
            let (x, _, t) =
                grasp_frame::features::decode(pairs.features(i * 97)).expect("a collected state");
            let da: [f64; 3] = pairs.targets(i * 97).try_into().expect("three actuators");
            (x, t, da)
        })
        .collect();
    let mut k = 0;
    c.bench_function("feasibility survival (40 trees, depth <= 20)", |b| {
        b.iter(|| {
            let (x, t, da) = &queries[k % queries.len()];
            k += 1;
            black_box(model.survival(x, t, da).expect("answers"))
        });
    });
}

criterion_group!(benches, survival);
criterion_main!(benches);
