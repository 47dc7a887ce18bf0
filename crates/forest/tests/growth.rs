//! The bounded-memory options (`max_samples`, `max_leaf_nodes`) and the fit observer.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use forest::{
    Dataset, ForestError, ForestParams, Matrix, MaxSamples, Observe, R2, cross_validate,
    cross_validate_observed, r2_score, synthetic::regression_15x3,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Independent continuous features (no ties) and two smooth noisy outputs.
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

#[test]
fn max_leaf_nodes_bounds_every_tree() {
    let data = regression_15x3(2_000, 3).unwrap();
    for k in [2usize, 3, 17, 100] {
        let f = ForestParams::new()
            .n_trees(6)
            .max_leaf_nodes(Some(k))
            .seed(4)
            .fit(&data)
            .unwrap();
        let counts = f.tree_leaf_counts();
        assert_eq!(counts.len(), 6);
        // 2,000 noisy rows can always be split further: every tree reaches the limit exactly.
        assert!(counts.iter().all(|&c| c == k), "k = {k}: {counts:?}");
        assert_eq!(f.n_leaves(), 6 * k);
        assert_eq!(f.params().max_leaf_nodes(), Some(k));
    }
    // The other limits still apply: depth 1 allows two leaves whatever the leaf limit.
    let f = ForestParams::new()
        .n_trees(3)
        .max_leaf_nodes(Some(50))
        .max_depth(Some(1))
        .fit(&data)
        .unwrap();
    assert_eq!(f.tree_leaf_counts(), [2, 2, 2]);
}

/// Best-first with a leaf limit the tree never reaches grows the depth-first tree: the same
/// splits, found in another order (bootstrap off, every feature, unique best splits).
#[test]
fn an_unreached_leaf_limit_grows_the_depth_first_tree() {
    let data = continuous(1_500, 5);
    let test = continuous(500, 6);
    let depth_first = ForestParams::new()
        .n_trees(1)
        .bootstrap(false)
        .min_samples_leaf(20)
        .fit(&data)
        .unwrap();
    let leaves = depth_first.n_leaves();
    let best_first = ForestParams::new()
        .n_trees(1)
        .bootstrap(false)
        .min_samples_leaf(20)
        .max_leaf_nodes(Some(leaves + 10))
        .fit(&data)
        .unwrap();
    assert_eq!(best_first.n_leaves(), leaves);
    assert_eq!(
        best_first.predict(test.x()).unwrap(),
        depth_first.predict(test.x()).unwrap()
    );
    // A limit below that keeps the splits that decrease the impurity most: the training error
    // falls as the limit grows.
    let mse = |k: usize| {
        let f = ForestParams::new()
            .n_trees(1)
            .bootstrap(false)
            .min_samples_leaf(20)
            .max_leaf_nodes(Some(k))
            .fit(&data)
            .unwrap();
        assert_eq!(f.n_leaves(), k);
        1.0 - r2_score(data.y(), &f.predict(data.x()).unwrap())
            .unwrap()
            .mean
    };
    let errors: Vec<f64> = [2, 4, 8, 16, 32].map(mse).to_vec();
    assert!(errors.windows(2).all(|w| w[1] < w[0]), "{errors:?}");
}

#[test]
fn max_samples_draws_fewer_rows_and_smaller_trees() {
    let data = regression_15x3(3_000, 7).unwrap();
    let full = ForestParams::new().n_trees(8).seed(2).fit(&data).unwrap();
    let tenth = ForestParams::new()
        .n_trees(8)
        .seed(2)
        .max_samples(Some(MaxSamples::Fraction(0.1)))
        .fit(&data)
        .unwrap();
    // 300 draws show at most 300 distinct rows, so at most 300 leaves a tree; 3,000 draws about
    // 1,900.
    assert!(tenth.tree_leaf_counts().iter().all(|&c| c <= 300));
    assert!(full.tree_leaf_counts().iter().all(|&c| c > 1_000));
    assert!(tenth.memory_bytes() < full.memory_bytes());
    let count = ForestParams::new()
        .n_trees(8)
        .seed(2)
        .max_samples(Some(MaxSamples::Count(300)))
        .fit(&data)
        .unwrap();
    // Fraction 0.1 of 3,000 rows is 300 draws: the same forest.
    assert_eq!(
        count.predict(data.x()).unwrap(),
        tenth.predict(data.x()).unwrap()
    );
    assert_eq!(
        ForestParams::new()
            .max_samples(Some(MaxSamples::Count(3_001)))
            .fit(&data)
            .unwrap_err(),
        ForestError::InvalidParameter {
            name: "max_samples",
            value: "3001".into(),
            expected: "a count of at most the number of training rows"
        }
    );
    // Out-of-bag scoring sees the rows a small bootstrap left out.
    let oob = ForestParams::new()
        .n_trees(8)
        .max_samples(Some(MaxSamples::Fraction(0.2)))
        .oob_score(true)
        .fit(&data)
        .unwrap();
    assert!(oob.oob_r2().unwrap().mean > 0.3);
}

#[test]
fn the_options_keep_the_model_independent_of_threads() {
    let data = regression_15x3(1_500, 8).unwrap();
    let p = ForestParams::new()
        .n_trees(10)
        .seed(11)
        .max_samples(Some(MaxSamples::Fraction(0.4)))
        .max_leaf_nodes(Some(40));
    let one = p.clone().n_threads(Some(1)).fit(&data).unwrap();
    let two = p.clone().n_threads(Some(2)).fit(&data).unwrap();
    assert!(one.to_bytes().unwrap() == two.to_bytes().unwrap());
    let other = p.seed(12).n_threads(Some(2)).fit(&data).unwrap();
    assert!(one.to_bytes().unwrap() != other.to_bytes().unwrap());
}

#[derive(Default)]
struct Recorder {
    started: AtomicUsize,
    trees: AtomicUsize,
    highest: AtomicUsize,
    folds: Mutex<Vec<(usize, usize, f64)>>,
}

impl Observe for Recorder {
    fn fit_started(&self, _n_trees: usize) {
        self.started.fetch_add(1, Ordering::Relaxed);
    }
    fn tree_finished(&self, done: usize, _n_trees: usize) {
        self.trees.fetch_add(1, Ordering::Relaxed);
        self.highest.fetch_max(done, Ordering::Relaxed);
    }
    fn fold_finished(&self, fold: usize, k: usize, r2: &R2) {
        self.folds.lock().unwrap().push((fold, k, r2.mean));
    }
}

#[test]
fn the_observer_sees_every_tree_and_fold_and_changes_nothing() {
    let data = regression_15x3(600, 9).unwrap();
    let p = ForestParams::new().n_trees(9).seed(1).n_threads(Some(2));
    let seen = Recorder::default();
    let watched = p.fit_observed(&data, &seen).unwrap();
    assert_eq!(seen.started.load(Ordering::Relaxed), 1);
    assert_eq!(seen.trees.load(Ordering::Relaxed), 9);
    assert_eq!(seen.highest.load(Ordering::Relaxed), 9);
    assert!(watched.to_bytes().unwrap() == p.fit(&data).unwrap().to_bytes().unwrap());

    let cv = Recorder::default();
    let report = cross_validate_observed(&data, &p, 3, 4, &cv).unwrap();
    assert_eq!(report, cross_validate(&data, &p, 3, 4).unwrap());
    assert_eq!(cv.started.load(Ordering::Relaxed), 3);
    assert_eq!(cv.trees.load(Ordering::Relaxed), 27);
    let folds = cv.folds.lock().unwrap().clone();
    let expected: Vec<(usize, usize, f64)> = report
        .folds
        .iter()
        .enumerate()
        .map(|(i, r)| (i, 3, r.mean))
        .collect();
    assert_eq!(folds.len(), 3);
    for (a, b) in folds.iter().zip(&expected) {
        assert_eq!((a.0, a.1, a.2.to_bits()), (b.0, b.1, b.2.to_bits()));
    }
    // A bad parameter is reported before anything is observed.
    let none = Recorder::default();
    assert!(
        ForestParams::new()
            .n_trees(0)
            .fit_observed(&data, &none)
            .is_err()
    );
    assert_eq!(none.started.load(Ordering::Relaxed), 0);
}

#[test]
fn checked_parameters_fit_as_the_builder_does() {
    let data = regression_15x3(400, 10).unwrap();
    let builder = ForestParams::new()
        .n_trees(5)
        .seed(3)
        .max_leaf_nodes(Some(30));
    let checked = builder.clone().check().unwrap();
    let a = builder.fit(&data).unwrap();
    let b = checked.fit(&data).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.params(), &checked);
    // The builder gives its checked values back through plain getters.
    assert_eq!(
        (checked.n_trees(), checked.seed(), checked.max_leaf_nodes()),
        (5, 3, Some(30))
    );
}
