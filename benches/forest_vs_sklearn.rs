//! The forest against scikit-learn's `RandomForestRegressor` at the paper's size, in one run:
//! 29,000 × 15 → 3 (the synthetic set of `forest::synthetic`), 200 trees, depth 30, all features,
//! bootstrap. Prints fit time (2 threads / `n_jobs=2`), single-row predict latency (median and
//! p99), batch rows/s on one thread (best of three passes), model size in memory, test R² on
//! 10,000 held-out rows, and the ratios.
//!
//! Run: `cargo bench --bench forest_vs_sklearn` (needs the peers venv: `tests/peers/setup.sh`).
//! Environment: `FOREST_BENCH_TREES` (default 200) to try a smaller forest.

use std::path::Path;
use std::time::Instant;

use dexmanip::peers;
use forest::{ForestParams, Matrix, r2_score, synthetic::regression_15x3};
use serde_json::json;

fn write_matrix(path: &Path, m: &Matrix) {
    let bytes: Vec<u8> = m.as_slice().iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(path, bytes).expect("write a matrix file");
}

fn read_matrix(path: &Path, rows: usize, cols: usize) -> Matrix {
    let bytes = std::fs::read(path).expect("read the predictions");
    let data: Vec<f64> = bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect();
    Matrix::new(rows, cols, data).expect("finite predictions")
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() as f64 * q) as usize).min(sorted.len() - 1)]
}

fn main() {
    // `cargo bench` passes `--bench`; nothing to parse.
    let trees: usize = std::env::var("FOREST_BENCH_TREES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(200);
    let load = || std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("load average at start: {}", load().trim());
    let train = regression_15x3(29_000, 1).expect("training set");
    let test = regression_15x3(10_000, 2).expect("test set");
    println!(
        "forest vs scikit-learn: {} × {} → {}, {trees} trees, depth ≤ 30, max_features all, bootstrap",
        train.n_rows(),
        train.n_features(),
        train.n_outputs()
    );

    // Ours.
    let params = ForestParams::paper()
        .n_trees(trees)
        .seed(1)
        .n_threads(Some(2));
    // Three fits (identical models: the seed is fixed); the best time is compared, all printed,
    // since other processes on the machine slow single runs down.
    let mut fits = Vec::new();
    let mut model = None;
    for _ in 0..3 {
        let t = Instant::now();
        model = Some(params.fit(&train).expect("fit"));
        fits.push(t.elapsed().as_secs_f64());
    }
    let model = model.expect("three fits");
    let fit_ours = fits.iter().copied().fold(f64::INFINITY, f64::min);
    let mut out = [0.0; 3];
    let n_single = 20_000;
    let mut lat = Vec::with_capacity(n_single);
    for i in 0..n_single {
        let row = test.x().row(i % test.n_rows()).expect("row");
        let t = Instant::now();
        model.predict_into(row, &mut out).expect("predict");
        lat.push(t.elapsed().as_secs_f64());
        std::hint::black_box(&out);
    }
    lat.sort_by(f64::total_cmp);
    let (med_ours, p99_ours) = (percentile(&lat, 0.5), percentile(&lat, 0.99));
    // Batch throughput: best of three passes (each about a tenth of a second), all printed, as
    // for the fit.
    let mut batches = Vec::new();
    let mut pred = None;
    for _ in 0..3 {
        let t = Instant::now();
        pred = Some(model.predict(test.x()).expect("batch"));
        batches.push(test.n_rows() as f64 / t.elapsed().as_secs_f64());
    }
    let pred_ours = pred.expect("three passes");
    let batch_ours = batches.iter().copied().fold(0.0, f64::max);
    let t = Instant::now();
    let pred_par = model.predict_par(test.x()).expect("batch");
    let batch_par = test.n_rows() as f64 / t.elapsed().as_secs_f64();
    assert_eq!(pred_par, pred_ours, "parallel and sequential batches agree");
    let r2_ours = r2_score(test.y(), &pred_ours).expect("r2");
    let bytes_ours = model.memory_bytes();
    let file_ours = model.to_bytes().expect("encode").len();

    // scikit-learn.
    let dir = tempfile::tempdir().expect("temp dir");
    let p = |n: &str| dir.path().join(n);
    write_matrix(&p("x.bin"), train.x());
    write_matrix(&p("y.bin"), train.y());
    write_matrix(&p("xt.bin"), test.x());
    let req = json!({
        "model": "forest",
        "train_x": p("x.bin"), "train_y": p("y.bin"), "test_x": p("xt.bin"),
        "n_train": train.n_rows(), "n_test": test.n_rows(),
        "n_features": train.n_features(), "n_outputs": train.n_outputs(),
        "params": {"n_estimators": trees, "max_depth": 30, "random_state": 1, "n_jobs": 2},
        "pred_out": p("pred.bin"),
        "bench": {"single_rows": 300, "batch_rows": 10_000},
    });
    let sk = peers::run_json("forest_sklearn.py", &req).expect("the scikit-learn peer runs");
    let num = |k: &str| sk[k].as_f64().expect("a number from the peer");
    let pred_sk = read_matrix(&p("pred.bin"), test.n_rows(), 3);
    let r2_sk = r2_score(test.y(), &pred_sk).expect("r2");

    let mib = |b: f64| b / 1_048_576.0;
    println!(
        "{:<34} {:>14} {:>14} {:>12}",
        "", "ours", "scikit-learn", "sklearn/ours"
    );
    let row = |name: &str, a: f64, b: f64, unit: &str| {
        println!(
            "{name:<34} {a:>11.3} {unit:<2} {b:>11.3} {unit:<2} {:>12.1}",
            b / a
        );
    };
    row(
        "fit, 2 threads (s; ours best of 3)",
        fit_ours,
        num("fit_s"),
        "s",
    );
    row(
        "predict one row, median (µs)",
        med_ours * 1e6,
        num("single_median_s") * 1e6,
        "µs",
    );
    row(
        "predict one row, p99 (µs)",
        p99_ours * 1e6,
        num("single_p99_s") * 1e6,
        "µs",
    );
    println!(
        "{:<34} {:>14.0} {:>14.0} {:>12.3}",
        "batch, 1 thread (rows/s; best of 3)",
        batch_ours,
        num("batch_rows_per_s"),
        num("batch_rows_per_s") / batch_ours
    );
    row(
        "model in memory (MiB)",
        mib(bytes_ours as f64),
        mib(num("model_bytes")),
        "Mi",
    );
    println!(
        "{:<34} {:>14.5} {:>14.5} {:>+12.5}",
        "test R² (mean of 3 outputs)",
        r2_ours.mean,
        r2_sk.mean,
        r2_ours.mean - r2_sk.mean
    );
    println!(
        "ours: batch on rayon's pool {batch_par:.0} rows/s; model file {:.1} MiB; {} internal nodes, {} leaves, deepest leaf {}",
        mib(file_ours as f64),
        model.n_internal_nodes(),
        model.n_leaves(),
        model.max_tree_depth()
    );
    println!(
        "per-output test R²: ours {:?}, scikit-learn {:?}",
        r2_ours.per_output, r2_sk.per_output
    );
    println!("our three fit times (s): {fits:.3?}");
    println!("our three batch passes (rows/s): {batches:.0?}");
    println!("load average at end: {}", load().trim());
}
