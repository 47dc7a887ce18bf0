//! Criterion benches of `predict_one` (`Forest::predict_into`) and of fitting one tree, on a
//! synthetic 29,000 × 15 → 3 set (the size).

use criterion::{Criterion, criterion_group, criterion_main};
use forest::ForestParams;
use forest::synthetic::regression_15x3;

fn benches(c: &mut Criterion) {
    let data = regression_15x3(29_000, 1).unwrap();
    let one_tree = ForestParams::new()
        .n_trees(1)
        .max_depth(Some(30))
        .n_threads(Some(1));
    c.bench_function("fit one tree 29000x15->3 depth 30", |b| {
        b.iter(|| one_tree.fit(&data).unwrap())
    });
    let forest = ForestParams::paper().seed(3).fit(&data).unwrap();
    let queries = regression_15x3(1024, 2).unwrap();
    let mut out = [0.0; 3];
    let mut i = 0;
    c.bench_function("predict_one 200 trees depth 30", |b| {
        b.iter(|| {
            let row = queries.x().row(i % 1024).unwrap();
            i += 1;
            forest.predict_into(row, &mut out).unwrap();
            out[0]
        })
    });
}

criterion_group! {
    name = forest_benches;
    config = Criterion::default().sample_size(10);
    targets = benches
}
criterion_main!(forest_benches);
