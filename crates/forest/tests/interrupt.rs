//! Stopping a fit through the observer (`Observe::interrupted`) and the bound on the number of
//! trees: a fit stops between trees and inside a tree, a cross-validation between and inside
//! folds, with `ForestError::Interrupted`; an observer that never stops changes nothing.

use std::sync::atomic::{AtomicUsize, Ordering};

use forest::{
    Dataset, ForestError, ForestParams, MAX_TREES, MaxSamples, Observe, cross_validate,
    cross_validate_observed, synthetic::regression_15x3,
};

/// Stops once `trees` trees are finished or `polls` polls were answered, counting both.
#[derive(Default)]
struct StopAfter {
    trees: usize,
    polls: usize,
    finished: AtomicUsize,
    polled: AtomicUsize,
}

impl StopAfter {
    fn trees(trees: usize) -> Self {
        Self {
            trees,
            polls: usize::MAX,
            ..Self::default()
        }
    }
    fn polls(polls: usize) -> Self {
        Self {
            trees: usize::MAX,
            polls,
            ..Self::default()
        }
    }
}

impl Observe for StopAfter {
    fn tree_finished(&self, _done: usize, _n_trees: usize) {
        self.finished.fetch_add(1, Ordering::Relaxed);
    }
    fn interrupted(&self) -> bool {
        let p = self.polled.fetch_add(1, Ordering::Relaxed) + 1;
        self.finished.load(Ordering::Relaxed) >= self.trees || p > self.polls
    }
}

fn data() -> Dataset {
    regression_15x3(1500, 3).unwrap()
}

#[test]
fn the_observer_stops_the_fit_between_trees() {
    let stop = StopAfter::trees(3);
    let err = ForestParams::new()
        .n_trees(50)
        .n_threads(Some(1))
        .fit_observed(&data(), &stop)
        .unwrap_err();
    // One thread: the fourth tree is not started once three are done.
    assert_eq!(
        err,
        ForestError::Interrupted {
            trees_done: 3,
            n_trees: 50
        }
    );
    assert_eq!(err.to_string(), "interrupted after 3 of 50 trees");
}

#[test]
fn the_observer_stops_a_tree_between_its_nodes() {
    let data = data();
    // An uninterrupted one-tree fit polls before every node: at least once per node it has.
    let count = StopAfter::polls(usize::MAX);
    let tree = ForestParams::new()
        .n_trees(1)
        .fit_observed(&data, &count)
        .unwrap();
    let nodes = tree.n_internal_nodes() + tree.n_leaves();
    assert!(nodes > 1000, "{nodes}");
    assert!(count.polled.load(Ordering::Relaxed) >= nodes);
    // Stopped after 100 polls: well inside the tree, which is not finished.
    let stop = StopAfter::polls(100);
    let err = ForestParams::new()
        .n_trees(1)
        .fit_observed(&data, &stop)
        .unwrap_err();
    assert_eq!(
        err,
        ForestError::Interrupted {
            trees_done: 0,
            n_trees: 1
        }
    );
    assert_eq!(stop.finished.load(Ordering::Relaxed), 0);
    // Best-first growth polls between its splits too.
    let stop = StopAfter::polls(100);
    let err = ForestParams::new()
        .n_trees(1)
        .max_leaf_nodes(Some(10_000))
        .fit_observed(&data, &stop)
        .unwrap_err();
    assert!(matches!(
        err,
        ForestError::Interrupted { trees_done: 0, .. }
    ));
}

#[test]
fn cross_validation_stops_inside_a_fold() {
    // 4 folds of 10 trees: stopping after 15 trees is inside the second fold.
    let stop = StopAfter::trees(15);
    let err = cross_validate_observed(
        &data(),
        &ForestParams::new().n_trees(10).n_threads(Some(1)),
        4,
        1,
        &stop,
    )
    .unwrap_err();
    assert_eq!(
        err,
        ForestError::Interrupted {
            trees_done: 5,
            n_trees: 10
        }
    );
}

#[test]
fn an_observer_that_never_stops_changes_nothing_on_any_thread_count() {
    let data = data();
    let params = ForestParams::new()
        .n_trees(12)
        .seed(9)
        .oob_score(true)
        .max_samples(Some(MaxSamples::Fraction(0.7)));
    let plain = params.clone().n_threads(Some(1)).fit(&data).unwrap();
    for threads in [1, 2] {
        let watched = params
            .clone()
            .n_threads(Some(threads))
            .fit_observed(&data, &StopAfter::polls(usize::MAX))
            .unwrap();
        assert_eq!(watched.to_bytes().unwrap(), plain.to_bytes().unwrap());
        assert_eq!(watched.oob_r2(), plain.oob_r2());
    }
    let cv = cross_validate(&data, &params, 3, 2).unwrap();
    let watched =
        cross_validate_observed(&data, &params, 3, 2, &StopAfter::polls(usize::MAX)).unwrap();
    assert_eq!(cv, watched);
}

#[test]
fn too_many_trees_are_refused_before_anything_is_fitted() {
    // 2^24 trees (the old documented maximum) allocated 1.9 GB of per-tree bookkeeping first.
    let err = ForestParams::new()
        .n_trees(1 << 24)
        .fit(&data())
        .unwrap_err();
    assert_eq!(
        err,
        ForestError::InvalidParameter {
            name: "n_trees",
            value: "16777216".into(),
            expected: "at most 65536 trees (MAX_TREES)"
        }
    );
    assert_eq!(MAX_TREES, 65_536);
}
