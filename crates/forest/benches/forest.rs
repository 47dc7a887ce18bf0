//! Criterion benches of `predict_one` (`Forest::predict_into`) and of fitting one tree, on a
//! synthetic 29,000 × 15 → 3 set (the size).

use criterion::{Criterion, criterion_group, criterion_main};
use forest::{Dataset, ForestParams, Matrix};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn synthetic(n: usize, seed: u64) -> Dataset {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut x = Vec::with_capacity(n * 15);
    let mut y = Vec::with_capacity(n * 3);
    for _ in 0..n {
        let b: Vec<f64> = (0..10).map(|_| rng.random_range(-1.0..1.0)).collect();
        let row: Vec<f64> = b
            .iter()
            .copied()
            .chain([
                b[0] + b[1],
                b[2] * 2.0,
                b[3] - b[4],
                (b[5] * 3.0).sin(),
                b[6] * b[7],
            ])
            .collect();
        let noise = |rng: &mut ChaCha8Rng| rng.random_range(-0.05..0.05);
        y.push((3.0 * b[0]).sin() + b[1] * b[2] + noise(&mut rng));
        y.push(b[3] * b[3] - (2.0 * b[4]).cos() + noise(&mut rng));
        y.push((b[5] + b[6]).tanh() + 0.5 * b[7] + noise(&mut rng));
        x.extend(row);
    }
    Dataset::new(
        Matrix::new(n, 15, x).unwrap(),
        Matrix::new(n, 3, y).unwrap(),
    )
    .unwrap()
}

fn benches(c: &mut Criterion) {
    let data = synthetic(29_000, 1);
    let one_tree = ForestParams::new()
        .n_trees(1)
        .max_depth(Some(30))
        .n_threads(Some(1));
    c.bench_function("fit one tree 29000x15->3 depth 30", |b| {
        b.iter(|| one_tree.fit(&data).unwrap())
    });
    let forest = ForestParams::paper().seed(3).fit(&data).unwrap();
    let queries = synthetic(1024, 2);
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
