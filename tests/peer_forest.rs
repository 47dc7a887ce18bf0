//! The forest against scikit-learn 1.9.1 (`tests/peers/forest_sklearn.py`) on the same data.
//!
//! Sizes are kept small because CI runs these in debug mode; the full-size comparison (29,000 ×
//! 15 → 3, 200 trees, depth 30) is the `forest_vs_sklearn` bench program.

use std::path::Path;

use dexmanip::peers;
use forest::{Dataset, ForestParams, Matrix, MaxSamples, r2_score, synthetic::regression_15x3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::json;

/// Writes a matrix as raw little-endian f64, row-major.
fn write_matrix(path: &Path, m: &Matrix) {
    let bytes: Vec<u8> = m.as_slice().iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(path, bytes).unwrap();
}

fn read_matrix(path: &Path, rows: usize, cols: usize) -> Matrix {
    let bytes = std::fs::read(path).unwrap();
    let data: Vec<f64> = bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    Matrix::new(rows, cols, data).unwrap()
}

/// Fits scikit-learn's `model` ("forest" or "tree") on `train` and returns its test predictions.
fn sklearn_predict(
    model: &str,
    train: &Dataset,
    test: &Matrix,
    params: serde_json::Value,
) -> Matrix {
    sklearn_fit(model, train, test, params).0
}

/// As [`sklearn_predict`], also returning `feature_importances_`.
fn sklearn_fit(
    model: &str,
    train: &Dataset,
    test: &Matrix,
    params: serde_json::Value,
) -> (Matrix, Vec<f64>) {
    let (pred, importances, _) = sklearn_run(model, train, test, params);
    (pred, importances)
}

/// As [`sklearn_fit`], also returning each tree's leaf count.
fn sklearn_run(
    model: &str,
    train: &Dataset,
    test: &Matrix,
    params: serde_json::Value,
) -> (Matrix, Vec<f64>, Vec<usize>) {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n);
    write_matrix(&p("x.bin"), train.x());
    write_matrix(&p("y.bin"), train.y());
    write_matrix(&p("xt.bin"), test);
    let req = json!({
        "model": model,
        "train_x": p("x.bin"), "train_y": p("y.bin"), "test_x": p("xt.bin"),
        "n_train": train.n_rows(), "n_test": test.rows(),
        "n_features": train.n_features(), "n_outputs": train.n_outputs(),
        "params": params, "pred_out": p("pred.bin"),
    });
    let out = peers::run_json("forest_sklearn.py", &req).expect("the scikit-learn peer runs");
    let importances = out["importances"]
        .as_array()
        .expect("importances")
        .iter()
        .map(|v| v.as_f64().expect("a number"))
        .collect();
    let leaves = out["leaves"]
        .as_array()
        .expect("leaves")
        .iter()
        .map(|v| v.as_u64().expect("a count") as usize)
        .collect();
    (
        read_matrix(&p("pred.bin"), test.rows(), train.n_outputs()),
        importances,
        leaves,
    )
}

/// The test R² of our forest is not below scikit-learn's by more than 0.002: 50 trees of depth
/// ≤ 30 on 4,000 rows of the synthetic 15 → 3 set, averaged over the seeds 1, 2, 3 on both sides.
///
/// Why averaged, and why 20,000 test rows: at this size the test R² of one 50-tree forest moves by
/// about ±0.0015 from seed to seed (measured on both sides: ours 0.7999–0.8020, scikit-learn's
/// 0.8005–0.8026 over seeds 1–5), so a single pair of seeds could differ by more than 0.002 with
/// two equally good learners; the mean of three halves that spread, and a large test set removes
/// the test sample's own noise. The seeds are fixed, so the test is deterministic.
#[test]
#[ignore = "needs the peers venv: tests/peers/setup.sh"]
fn test_r2_is_not_below_sklearn() {
    let train = regression_15x3(4_000, 11).unwrap();
    let test = regression_15x3(20_000, 12).unwrap();
    let seeds = [1u64, 2, 3];
    let (mut ours, mut theirs) = (0.0, 0.0);
    for seed in seeds {
        let forest = ForestParams::new()
            .n_trees(50)
            .max_depth(Some(30))
            .seed(seed)
            .fit(&train)
            .unwrap();
        let a = r2_score(test.y(), &forest.predict_par(test.x()).unwrap()).unwrap();
        let p = sklearn_predict(
            "forest",
            &train,
            test.x(),
            json!({"n_estimators": 50, "max_depth": 30, "random_state": seed, "n_jobs": 2}),
        );
        let b = r2_score(test.y(), &p).unwrap();
        println!("seed {seed}: test R² ours {:.5} {:?}", a.mean, a.per_output);
        println!("        scikit-learn {:.5} {:?}", b.mean, b.per_output);
        ours += a.mean / seeds.len() as f64;
        theirs += b.mean / seeds.len() as f64;
    }
    println!("mean test R²: ours {ours:.5}, scikit-learn {theirs:.5}");
    assert!(
        ours >= theirs - 0.002,
        "ours {ours} < scikit-learn {theirs} - 0.002"
    );
}

/// Independent continuous features (no ties, no redundancy) and two smooth noisy outputs.
fn continuous(n: usize, seed: u64) -> Dataset {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut x = Vec::with_capacity(n * 6);
    let mut y = Vec::with_capacity(n * 2);
    for _ in 0..n {
        let r: [f64; 6] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        x.extend_from_slice(&r);
        y.push((2.0 * r[0]).sin() + r[1] * r[2] + 0.1 * rng.random_range(-1.0..1.0));
        y.push(r[3] * r[3] - r[4] + 0.5 * r[5] + 0.1 * rng.random_range(-1.0..1.0));
    }
    Dataset::new(Matrix::new(n, 6, x).unwrap(), Matrix::new(n, 2, y).unwrap()).unwrap()
}

fn max_abs_diff(a: &Matrix, b: &Matrix) -> f64 {
    a.as_slice()
        .iter()
        .zip(b.as_slice())
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}

/// Bootstrap off, all features, continuous features: one tree predicts exactly what
/// scikit-learn's `DecisionTreeRegressor` predicts, on held-out rows (same splits, same
/// thresholds, same leaf means up to rounding), and has the same feature importances.
///
/// Leaves hold at least 20 samples: two features then never induce the same partition, so the
/// best split is unique and the order the features are drawn in (which differs: the generators
/// differ) cannot matter. A fully grown tree is compared on its training rows only: its last
/// splits separate two or three samples, which every feature does equally well, so the feature
/// drawn first wins, and held-out rows near those splits go either way. Measured on this data:
/// ours and scikit-learn's fully grown trees agree on about 52% of held-out rows, and
/// scikit-learn's own trees for `random_state` 0, 1, 2 differ in test R² (0.7731, 0.7683,
/// 0.7754; ours 0.7685) as much as ours differs from theirs.
#[test]
#[ignore = "needs the peers venv: tests/peers/setup.sh"]
fn single_tree_equals_sklearn_tree() {
    let train = continuous(3_000, 21);
    let test = continuous(2_000, 22);
    for (depth, leaf) in [(Some(8), 20), (None, 20), (Some(4), 1)] {
        let ours = ForestParams::new()
            .n_trees(1)
            .bootstrap(false)
            .max_depth(depth)
            .min_samples_leaf(leaf)
            .fit(&train)
            .unwrap();
        let p_ours = ours.predict(test.x()).unwrap();
        let p_theirs = sklearn_predict(
            "tree",
            &train,
            test.x(),
            json!({"max_depth": depth, "min_samples_leaf": leaf, "random_state": 0}),
        );
        let d = max_abs_diff(&p_ours, &p_theirs);
        println!("depth {depth:?} min_samples_leaf {leaf}: max |ours - sklearn| = {d:e}");
        assert!(
            d < 1e-9,
            "depth {depth:?} leaf {leaf}: predictions differ by {d}"
        );
    }
    // Fully grown: every leaf holds one sample, both interpolate the training set exactly.
    let ours = ForestParams::new()
        .n_trees(1)
        .bootstrap(false)
        .fit(&train)
        .unwrap();
    let p_theirs = sklearn_predict("tree", &train, train.x(), json!({"random_state": 0}));
    let d = max_abs_diff(&ours.predict(train.x()).unwrap(), &p_theirs);
    assert!(
        d < 1e-12,
        "fully grown trees differ on training rows by {d}"
    );
}

/// `max_leaf_nodes`: best-first growth gives scikit-learn's tree exactly — bootstrap off, all
/// features, leaves of at least 20 samples (unique best splits, as in
/// [`single_tree_equals_sklearn_tree`]): the same leaves, in number and in value, so the same
/// predictions on held-out rows. This checks the order as well as the splits: a tree cut at k
/// leaves in any other order than scikit-learn's (largest weighted impurity decrease first)
/// would keep other splits.
#[test]
#[ignore = "needs the peers venv: tests/peers/setup.sh"]
fn best_first_tree_equals_sklearn_tree() {
    let train = continuous(3_000, 21);
    let test = continuous(2_000, 22);
    for (leaves, leaf, depth) in [
        (2, 20, None),
        (8, 20, None),
        (40, 20, None),
        (30, 20, Some(4)),
        (25, 5, None),
    ] {
        let ours = ForestParams::new()
            .n_trees(1)
            .bootstrap(false)
            .max_depth(depth)
            .min_samples_leaf(leaf)
            .max_leaf_nodes(Some(leaves))
            .fit(&train)
            .unwrap();
        let (p_theirs, _, their_leaves) = sklearn_run(
            "tree",
            &train,
            test.x(),
            json!({"max_depth": depth, "min_samples_leaf": leaf, "max_leaf_nodes": leaves, "random_state": 0}),
        );
        let d = max_abs_diff(&ours.predict(test.x()).unwrap(), &p_theirs);
        println!(
            "max_leaf_nodes {leaves}, min_samples_leaf {leaf}, depth {depth:?}: leaves ours {:?} sklearn {their_leaves:?}, max |ours - sklearn| = {d:e}",
            ours.tree_leaf_counts()
        );
        assert_eq!(ours.tree_leaf_counts(), their_leaves);
        assert!(
            d < 1e-9,
            "max_leaf_nodes {leaves}: predictions differ by {d}"
        );
    }
}

/// `max_samples` and `max_leaf_nodes` together: 50 trees on 4,000 rows of the 15 → 3 set, each
/// on a bootstrap of 30 % (1,200 draws) and at most 128 leaves, against scikit-learn with the
/// same options, test R² on 20,000 rows averaged over seeds 1, 2, 3 on both sides. Every tree
/// has exactly 128 leaves on both sides (1,200 draws give about 1,000 distinct rows, always
/// enough), and the mean R² agree within 0.004. Measured: ours 0.7215–0.7262 over the three
/// seeds (mean 0.7235), scikit-learn's 0.7219–0.7223 (mean 0.7221); with one seed's spread of
/// about ±0.0024 the mean of three moves by about ±0.0014, so 0.004 is about three of those.
#[test]
#[ignore = "needs the peers venv: tests/peers/setup.sh"]
fn bounded_forest_r2_matches_sklearn() {
    let train = regression_15x3(4_000, 11).unwrap();
    let test = regression_15x3(20_000, 12).unwrap();
    let seeds = [1u64, 2, 3];
    let (mut ours, mut theirs) = (0.0, 0.0);
    for seed in seeds {
        let forest = ForestParams::new()
            .n_trees(50)
            .max_depth(Some(30))
            .max_samples(Some(MaxSamples::Fraction(0.3)))
            .max_leaf_nodes(Some(128))
            .seed(seed)
            .fit(&train)
            .unwrap();
        assert!(forest.tree_leaf_counts().iter().all(|&c| c == 128));
        let a = r2_score(test.y(), &forest.predict_par(test.x()).unwrap()).unwrap();
        let (p, _, leaves) = sklearn_run(
            "forest",
            &train,
            test.x(),
            json!({"n_estimators": 50, "max_depth": 30, "max_samples": 0.3, "max_leaf_nodes": 128, "random_state": seed, "n_jobs": 2}),
        );
        assert!(leaves.iter().all(|&c| c == 128), "{leaves:?}");
        let b = r2_score(test.y(), &p).unwrap();
        println!(
            "seed {seed}: test R² ours {:.5}, scikit-learn {:.5}",
            a.mean, b.mean
        );
        ours += a.mean / seeds.len() as f64;
        theirs += b.mean / seeds.len() as f64;
    }
    println!("mean test R²: ours {ours:.5}, scikit-learn {theirs:.5}");
    assert!(
        (ours - theirs).abs() <= 0.004,
        "ours {ours} vs scikit-learn {theirs}"
    );
    // An integer max_samples is a count of draws on both sides: 1,000 draws, unlimited leaves.
    let forest = ForestParams::new()
        .n_trees(50)
        .max_depth(Some(30))
        .max_samples(Some(MaxSamples::Count(1_000)))
        .seed(1)
        .fit(&train)
        .unwrap();
    let a = r2_score(test.y(), &forest.predict_par(test.x()).unwrap()).unwrap();
    let (p, _, leaves) = sklearn_run(
        "forest",
        &train,
        test.x(),
        json!({"n_estimators": 50, "max_depth": 30, "max_samples": 1000, "random_state": 1, "n_jobs": 2}),
    );
    let b = r2_score(test.y(), &p).unwrap();
    let mean = |v: &[usize]| v.iter().sum::<usize>() as f64 / v.len() as f64;
    let (ol, tl) = (mean(&forest.tree_leaf_counts()), mean(&leaves));
    println!(
        "max_samples 1000: R² ours {:.5} sklearn {:.5}; mean leaves ours {ol} sklearn {tl}",
        a.mean, b.mean
    );
    // Fully grown on the ~885 distinct rows of 1,000 draws from 4,000 (measured: 885.9 leaves a
    // tree ours, 884.9 scikit-learn's; R² 0.7784 both): the leaf counts agree within 2 %.
    assert!((ol - tl).abs() / tl < 0.02, "leaves {ol} vs {tl}");
    assert!(
        (a.mean - b.mean).abs() <= 0.01,
        "R² {} vs {}",
        a.mean,
        b.mean
    );
}
