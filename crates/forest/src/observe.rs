//! Progress of fitting and cross-validation, argmin's `Observe` pattern: a trait whose methods
//! all do nothing by default, so an observer implements only what it watches, and `()` watches
//! nothing.
//!
//! Trees are grown in parallel, so [`Observe::tree_finished`] is called from rayon's worker
//! threads, in no particular order: an observer is `Send + Sync` and takes `&self` (count with
//! an atomic, draw with a thread-safe progress bar). An observer sees the fit; it cannot change
//! it — the same seed gives the same forest whatever observes it.
//!
//! One method lets it stop the fit instead, argmin's `TerminationReason::Interrupt`:
//! [`Observe::interrupted`] is polled before the work starts, between the presorted columns,
//! between trees and between the nodes of every tree, so a fit stops within about one node's
//! work of the observer saying so (milliseconds), and ends with
//! [`ForestError::Interrupted`](crate::ForestError::Interrupted) — no partial forest.

use crate::eval::R2;

/// Watches a fit ([`crate::Forest::fit_observed`]) or a cross-validation
/// ([`crate::cross_validate_observed`]). Every method has a no-op default.
///
/// # Example
/// ```
/// use std::sync::atomic::{AtomicUsize, Ordering};
/// use forest::{Dataset, ForestParams, Matrix, Observe};
///
/// #[derive(Default)]
/// struct Count(AtomicUsize);
/// impl Observe for Count {
///     fn tree_finished(&self, _done: usize, _n_trees: usize) {
///         self.0.fetch_add(1, Ordering::Relaxed);
///     }
/// }
///
/// let rows: Vec<[f64; 1]> = (0..50).map(|i| [i as f64]).collect();
/// let data = Dataset::new(Matrix::from_rows(&rows)?, Matrix::from_rows(&rows)?)?;
/// let count = Count::default();
/// ForestParams::new().n_trees(7).fit_observed(&data, &count)?;
/// assert_eq!(count.0.load(Ordering::Relaxed), 7);
/// # Ok::<(), forest::ForestError>(())
/// ```
pub trait Observe: Send + Sync {
    /// A fit of `n_trees` trees starts (once per fit; in a cross-validation, once per fold and
    /// once more if the caller then fits on all rows).
    fn fit_started(&self, _n_trees: usize) {}

    /// A tree of the present fit is grown: `done` trees of `n_trees` are (counted once each,
    /// 1 to `n_trees`, though calls from different threads may arrive out of order).
    fn tree_finished(&self, _done: usize, _n_trees: usize) {}

    /// Fold `fold` (0-based) of `k` starts: its forest is about to be fitted.
    fn fold_started(&self, _fold: usize, _k: usize) {}

    /// Fold `fold` of `k` is scored: `r2` is its test R².
    fn fold_finished(&self, _fold: usize, _k: usize, _r2: &R2) {}

    /// Whether the fit (or cross-validation) should stop now. Polled from any of the worker
    /// threads once per tree node, so it must be cheap — an atomic load (a Ctrl-C flag, a
    /// cancel button); the first `true` ends the fit with
    /// [`ForestError::Interrupted`](crate::ForestError::Interrupted). Never `true` by default.
    ///
    /// # Example
    /// ```
    /// use std::sync::atomic::{AtomicBool, Ordering};
    /// use forest::{Dataset, ForestError, ForestParams, Matrix, Observe};
    ///
    /// struct Cancel(AtomicBool);
    /// impl Observe for Cancel {
    ///     fn interrupted(&self) -> bool {
    ///         self.0.load(Ordering::Relaxed)
    ///     }
    /// }
    ///
    /// let rows: Vec<[f64; 1]> = (0..50).map(|i| [i as f64]).collect();
    /// let data = Dataset::new(Matrix::from_rows(&rows)?, Matrix::from_rows(&rows)?)?;
    /// let cancel = Cancel(AtomicBool::new(true)); // pressed before the fit starts
    /// let err = ForestParams::new().n_trees(7).fit_observed(&data, &cancel).unwrap_err();
    /// assert_eq!(err, ForestError::Interrupted { trees_done: 0, n_trees: 7 });
    /// # Ok::<(), forest::ForestError>(())
    /// ```
    fn interrupted(&self) -> bool {
        false
    }
}

/// Observes nothing.
impl Observe for () {}

impl<O: Observe + ?Sized> Observe for &O {
    fn fit_started(&self, n_trees: usize) {
        (**self).fit_started(n_trees);
    }
    fn tree_finished(&self, done: usize, n_trees: usize) {
        (**self).tree_finished(done, n_trees);
    }
    fn fold_started(&self, fold: usize, k: usize) {
        (**self).fold_started(fold, k);
    }
    fn fold_finished(&self, fold: usize, k: usize, r2: &R2) {
        (**self).fold_finished(fold, k, r2);
    }
    fn interrupted(&self) -> bool {
        (**self).interrupted()
    }
}
