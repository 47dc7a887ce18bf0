//! Hyper-parameters: a validating builder with scikit-learn's defaults and the paper's preset.

use serde::{Deserialize, Serialize};

use crate::data::Dataset;
use crate::error::{ForestError, Result};
use crate::forest::Forest;

/// How many features each node considers, drawn without replacement in a fresh random order.
///
/// As scikit-learn, features found constant in a node do not count, and the search goes on past
/// the limit until one non-constant feature has been evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum MaxFeatures {
    /// Every feature (scikit-learn's `max_features=1.0`, the regressor's default).
    All,
    /// ⌊√n_features⌋, at least 1.
    Sqrt,
    /// ⌊log₂ n_features⌋, at least 1.
    Log2,
    /// This many (1 ≤ n ≤ n_features).
    Count(usize),
    /// ⌊fraction · n_features⌋, at least 1 (0 < fraction ≤ 1).
    Fraction(f64),
}

impl MaxFeatures {
    /// The number of features for a dataset of `n_features` columns.
    ///
    /// # Errors
    /// [`ForestError::InvalidParameter`] for a count above `n_features` or zero, or a fraction
    /// outside (0, 1].
    pub fn resolve(self, n_features: usize) -> Result<usize> {
        let bad = |value: String, expected| ForestError::InvalidParameter {
            name: "max_features",
            value,
            expected,
        };
        Ok(match self {
            MaxFeatures::All => n_features,
            MaxFeatures::Sqrt => ((n_features as f64).sqrt().floor() as usize).max(1),
            MaxFeatures::Log2 => ((n_features as f64).log2().floor() as usize).max(1),
            MaxFeatures::Count(n) => {
                if n == 0 || n > n_features {
                    return Err(bad(
                        format!("Count({n})"),
                        "a count between 1 and the number of features",
                    ));
                }
                n
            }
            MaxFeatures::Fraction(f) => {
                if !(f > 0.0 && f <= 1.0) {
                    return Err(bad(format!("Fraction({f})"), "a fraction in (0, 1]"));
                }
                ((f * n_features as f64).floor() as usize).max(1)
            }
        })
    }
}

/// Hyper-parameters of a random forest, with scikit-learn's `RandomForestRegressor` defaults.
///
/// | parameter | default | scikit-learn |
/// |---|---|---|
/// | `n_trees` | 100 | `n_estimators` |
/// | `max_depth` | unlimited | `max_depth=None` |
/// | `min_samples_split` | 2 | same |
/// | `min_samples_leaf` | 1 | same |
/// | `max_features` | [`MaxFeatures::All`] | `max_features=1.0` |
/// | `bootstrap` | true | same |
/// | `oob_score` | false | same |
/// | `seed` | 0 | `random_state` (different generator: same semantics, not the same draws) |
/// | `n_threads` | rayon's default | `n_jobs` |
/// | `min_split_gap` | 1e-7 | `FEATURE_THRESHOLD` (a constant there) |
///
/// Setters never fail; [`ForestParams::validate`] (called by [`ForestParams::fit`]) checks the
/// values once and names the bad one.
///
/// # Example
/// ```
/// use forest::{ForestError, ForestParams};
/// let p = ForestParams::new().n_trees(200).max_depth(Some(30)).seed(7);
/// assert!(p.validate().is_ok());
/// assert!(matches!(
///     ForestParams::new().n_trees(0).validate(),
///     Err(ForestError::InvalidParameter { name: "n_trees", .. })
/// ));
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[must_use]
pub struct ForestParams {
    pub(crate) n_trees: usize,
    pub(crate) max_depth: Option<usize>,
    pub(crate) min_samples_split: usize,
    pub(crate) min_samples_leaf: usize,
    pub(crate) max_features: MaxFeatures,
    pub(crate) bootstrap: bool,
    pub(crate) oob_score: bool,
    pub(crate) seed: u64,
    pub(crate) n_threads: Option<usize>,
    pub(crate) min_split_gap: f64,
}

impl Default for ForestParams {
    fn default() -> Self {
        Self::new()
    }
}

impl ForestParams {
    /// scikit-learn's defaults (see the table above).
    pub fn new() -> Self {
        Self {
            n_trees: 100,
            max_depth: None,
            min_samples_split: 2,
            min_samples_leaf: 1,
            max_features: MaxFeatures::All,
            bootstrap: true,
            oob_score: false,
            seed: 0,
            n_threads: None,
            min_split_gap: 1e-7,
        }
    }

    /// The paper's setting (Sec. IV-B): 200 trees of depth at most 30, other values at their
    /// defaults.
    pub fn paper() -> Self {
        Self::new().n_trees(200).max_depth(Some(30))
    }

    /// The number of trees (≥ 1).
    pub fn n_trees(mut self, n: usize) -> Self {
        self.n_trees = n;
        self
    }

    /// The maximum depth (root at depth 0; `None`: grow until leaves are pure or too small).
    pub fn max_depth(mut self, depth: Option<usize>) -> Self {
        self.max_depth = depth;
        self
    }

    /// The fewest distinct samples a node needs to be split (≥ 2).
    pub fn min_samples_split(mut self, n: usize) -> Self {
        self.min_samples_split = n;
        self
    }

    /// The fewest distinct samples each child of a split keeps (≥ 1).
    pub fn min_samples_leaf(mut self, n: usize) -> Self {
        self.min_samples_leaf = n;
        self
    }

    /// How many features each node considers.
    pub fn max_features(mut self, m: MaxFeatures) -> Self {
        self.max_features = m;
        self
    }

    /// Whether each tree trains on a bootstrap sample (n draws with replacement, as integer
    /// sample weights) instead of the whole set.
    pub fn bootstrap(mut self, on: bool) -> Self {
        self.bootstrap = on;
        self
    }

    /// Whether to compute the out-of-bag R² while fitting (needs `bootstrap`).
    pub fn oob_score(mut self, on: bool) -> Self {
        self.oob_score = on;
        self
    }

    /// The master seed; tree `i` draws from the ChaCha8 stream `i` of this seed, so the model is
    /// the same for any thread count.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// The number of training threads (`None`: rayon's current pool).
    pub fn n_threads(mut self, n: Option<usize>) -> Self {
        self.n_threads = n;
        self
    }

    /// The smallest gap between adjacent values of a feature that a split may fall in (≥ 0, in
    /// the feature's units; default 1e-7, scikit-learn's `FEATURE_THRESHOLD`). A feature whose
    /// range in a node is within it counts as constant there. Features whose informative
    /// differences are this small (displacements in metres of a few micrometres) should be
    /// scaled, or given a smaller gap.
    pub fn min_split_gap(mut self, gap: f64) -> Self {
        self.min_split_gap = gap;
        self
    }

    /// The smallest split gap.
    #[must_use]
    pub fn get_min_split_gap(&self) -> f64 {
        self.min_split_gap
    }

    /// The number of trees.
    #[must_use]
    pub fn get_n_trees(&self) -> usize {
        self.n_trees
    }

    /// The maximum depth.
    #[must_use]
    pub fn get_max_depth(&self) -> Option<usize> {
        self.max_depth
    }

    /// The master seed.
    #[must_use]
    pub fn get_seed(&self) -> u64 {
        self.seed
    }

    /// The max-features rule.
    #[must_use]
    pub fn get_max_features(&self) -> MaxFeatures {
        self.max_features
    }

    /// Whether bootstrap is on.
    #[must_use]
    pub fn get_bootstrap(&self) -> bool {
        self.bootstrap
    }

    /// The min-samples-split value.
    #[must_use]
    pub fn get_min_samples_split(&self) -> usize {
        self.min_samples_split
    }

    /// The min-samples-leaf value.
    #[must_use]
    pub fn get_min_samples_leaf(&self) -> usize {
        self.min_samples_leaf
    }

    /// Checks every value.
    ///
    /// # Errors
    /// [`ForestError::InvalidParameter`] naming the first bad value.
    pub fn validate(&self) -> Result<()> {
        let bad = |name, value: String, expected| {
            Err(ForestError::InvalidParameter {
                name,
                value,
                expected,
            })
        };
        if self.n_trees == 0 {
            return bad("n_trees", "0".into(), "at least 1 tree");
        }
        if self.n_trees > (1 << 24) {
            return bad("n_trees", self.n_trees.to_string(), "at most 2^24 trees");
        }
        if self.max_depth == Some(0) {
            return bad(
                "max_depth",
                "Some(0)".into(),
                "None or a depth of at least 1",
            );
        }
        if self.min_samples_split < 2 {
            return bad(
                "min_samples_split",
                self.min_samples_split.to_string(),
                "at least 2",
            );
        }
        if self.min_samples_leaf == 0 {
            return bad("min_samples_leaf", "0".into(), "at least 1");
        }
        if let MaxFeatures::Count(0) = self.max_features {
            return bad("max_features", "Count(0)".into(), "a count of at least 1");
        }
        if let MaxFeatures::Fraction(f) = self.max_features {
            if !(f > 0.0 && f <= 1.0) {
                return bad(
                    "max_features",
                    format!("Fraction({f})"),
                    "a fraction in (0, 1]",
                );
            }
        }
        if self.oob_score && !self.bootstrap {
            return bad(
                "oob_score",
                "true".into(),
                "bootstrap on (no sample is out of bag)",
            );
        }
        if !(self.min_split_gap.is_finite() && self.min_split_gap >= 0.0) {
            return bad(
                "min_split_gap",
                self.min_split_gap.to_string(),
                "a finite gap of at least 0",
            );
        }
        if self.n_threads == Some(0) {
            return bad("n_threads", "Some(0)".into(), "None or at least 1 thread");
        }
        Ok(())
    }

    /// Validates the parameters and fits a forest to `data`.
    ///
    /// # Errors
    /// [`ForestError::InvalidParameter`] for a bad value (also a `max_features` count above the
    /// feature count), [`ForestError::ThreadPool`] if the thread pool cannot be built,
    /// [`ForestError::TooLarge`] if the forest overflows the compact layout.
    pub fn fit(&self, data: &Dataset) -> Result<Forest> {
        Forest::fit(data, self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn name_of(p: ForestParams) -> &'static str {
        match p.validate() {
            Err(ForestError::InvalidParameter { name, .. }) => name,
            other => panic!("expected InvalidParameter, got {other:?}"),
        }
    }

    #[test]
    fn every_bad_value_is_named() {
        assert_eq!(name_of(ForestParams::new().n_trees(0)), "n_trees");
        assert_eq!(name_of(ForestParams::new().n_trees(1 << 25)), "n_trees");
        assert_eq!(name_of(ForestParams::new().max_depth(Some(0))), "max_depth");
        assert_eq!(
            name_of(ForestParams::new().min_samples_split(1)),
            "min_samples_split"
        );
        assert_eq!(
            name_of(ForestParams::new().min_samples_leaf(0)),
            "min_samples_leaf"
        );
        assert_eq!(
            name_of(ForestParams::new().max_features(MaxFeatures::Count(0))),
            "max_features"
        );
        assert_eq!(
            name_of(ForestParams::new().max_features(MaxFeatures::Fraction(1.5))),
            "max_features"
        );
        assert_eq!(
            name_of(ForestParams::new().bootstrap(false).oob_score(true)),
            "oob_score"
        );
        assert_eq!(name_of(ForestParams::new().n_threads(Some(0))), "n_threads");
        assert_eq!(
            name_of(ForestParams::new().min_split_gap(-1.0)),
            "min_split_gap"
        );
        assert_eq!(
            name_of(ForestParams::new().min_split_gap(f64::NAN)),
            "min_split_gap"
        );
        assert_eq!(
            ForestParams::new().n_trees(0).validate(),
            Err(ForestError::InvalidParameter {
                name: "n_trees",
                value: "0".into(),
                expected: "at least 1 tree"
            })
        );
    }

    #[test]
    fn presets_and_resolution() {
        let p = ForestParams::paper();
        assert_eq!(p.get_n_trees(), 200);
        assert_eq!(p.get_max_depth(), Some(30));
        assert!(p.validate().is_ok());
        assert_eq!(MaxFeatures::All.resolve(15).unwrap(), 15);
        assert_eq!(MaxFeatures::Sqrt.resolve(15).unwrap(), 3);
        assert_eq!(MaxFeatures::Log2.resolve(15).unwrap(), 3);
        assert_eq!(MaxFeatures::Log2.resolve(1).unwrap(), 1);
        assert_eq!(MaxFeatures::Fraction(0.5).resolve(15).unwrap(), 7);
        assert_eq!(MaxFeatures::Fraction(0.01).resolve(15).unwrap(), 1);
        assert_eq!(
            MaxFeatures::Count(16).resolve(15),
            Err(ForestError::InvalidParameter {
                name: "max_features",
                value: "Count(16)".into(),
                expected: "a count between 1 and the number of features"
            })
        );
    }
}
