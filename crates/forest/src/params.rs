//! Hyper-parameters, split as linfa's `ParamGuard`: [`ForestParams`] is an unchecked builder with
//! scikit-learn's defaults and the paper's preset; [`ForestParams::check`] turns it into
//! [`ForestValidParams`], whose values are known to be in range and are read through plain
//! getters. Fitting takes either (the builder is checked first).

use serde::{Deserialize, Serialize};

use crate::data::Dataset;
use crate::error::{ForestError, Result};
use crate::forest::Forest;
use crate::observe::Observe;

/// The most trees a forest may have: 2¹⁶ = 65 536, 328 times the paper's 200.
///
/// Why this bound: a fit keeps about 120 bytes of bookkeeping per tree from the start (8 MB
/// here, where 2²⁴ trees took 1.9 GB before a single tree was grown), and every query walks every
/// tree — at about 30 ns a walk (the paper's 200 trees answer one row in 6.4 µs,
/// `docs/python.md`), 2¹⁶ trees take about 2 ms per query, a fifth of a 100 Hz control period;
/// more trees only shrink the forest's variance term (as 1/n_trees) far below the R² differences
/// a forest of hundreds already resolves.
pub const MAX_TREES: usize = 1 << 16;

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

/// The value as a user gives it: a count (`5`), a fraction (`0.5`), `all`, `sqrt` or `log2`
/// (error messages show it; `Count(5)` is Rust's spelling, not the user's).
impl std::fmt::Display for MaxFeatures {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MaxFeatures::All => f.write_str("all"),
            MaxFeatures::Sqrt => f.write_str("sqrt"),
            MaxFeatures::Log2 => f.write_str("log2"),
            MaxFeatures::Count(n) => write!(f, "{n}"),
            MaxFeatures::Fraction(x) => write!(f, "{x:?}"),
        }
    }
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
                        n.to_string(),
                        "a count between 1 and the number of features",
                    ));
                }
                n
            }
            MaxFeatures::Fraction(f) => {
                if !(f > 0.0 && f <= 1.0) {
                    return Err(bad(format!("{f:?}"), "a fraction in (0, 1]"));
                }
                ((f * n_features as f64).floor() as usize).max(1)
            }
        })
    }
}

/// How many bootstrap draws each tree takes (scikit-learn's `max_samples`; `None` in
/// [`ForestParams::max_samples`] is n, the number of training rows).
///
/// Draws are with replacement, so d draws show a tree about n·(1 − e^(−d/n)) distinct rows of the
/// n (63 % for d = n); a smaller bootstrap makes smaller trees (fewer leaves) and a smaller
/// working set per tree, at some cost in accuracy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum MaxSamples {
    /// This many draws (1 ≤ n ≤ the number of training rows, as scikit-learn requires).
    Count(usize),
    /// round(fraction · n) draws, at least 1 (0 < fraction ≤ 1; Python's round, ties to even).
    Fraction(f64),
}

/// The value as a user gives it: a count (`5000`) or a fraction (`0.25`).
impl std::fmt::Display for MaxSamples {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MaxSamples::Count(n) => write!(f, "{n}"),
            MaxSamples::Fraction(x) => write!(f, "{x:?}"),
        }
    }
}

impl MaxSamples {
    /// The number of bootstrap draws for `n_rows` training rows.
    ///
    /// # Errors
    /// [`ForestError::InvalidParameter`] for a count of zero or above `n_rows`, or a fraction
    /// outside (0, 1].
    pub fn resolve(self, n_rows: usize) -> Result<usize> {
        self.check()?;
        match self {
            MaxSamples::Count(n) if n > n_rows => Err(ForestError::InvalidParameter {
                name: "max_samples",
                value: n.to_string(),
                expected: "a count of at most the number of training rows",
            }),
            MaxSamples::Count(n) => Ok(n),
            MaxSamples::Fraction(f) => Ok(((f * n_rows as f64).round_ties_even() as usize).max(1)),
        }
    }

    fn check(self) -> Result<()> {
        match self {
            MaxSamples::Count(0) => Err(ForestError::InvalidParameter {
                name: "max_samples",
                value: "0".into(),
                expected: "a count of at least 1",
            }),
            MaxSamples::Fraction(f) if !(f > 0.0 && f <= 1.0) => {
                Err(ForestError::InvalidParameter {
                    name: "max_samples",
                    value: format!("{f:?}"),
                    expected: "a fraction in (0, 1]",
                })
            }
            _ => Ok(()),
        }
    }
}

/// Checked hyper-parameters of a random forest: every value is in range (see [`ForestParams`]
/// for their meaning and defaults). The only ways to one are [`ForestParams::check`] and
/// deserialising (which checks too), so a fit never meets a bad value.
///
/// # Example
/// ```
/// use forest::{ForestError, ForestParams, MaxSamples};
/// let p = ForestParams::paper().max_samples(Some(MaxSamples::Fraction(0.5))).check()?;
/// assert_eq!((p.n_trees(), p.max_depth()), (200, Some(30)));
/// assert_eq!(p.max_samples(), Some(MaxSamples::Fraction(0.5)));
/// # Ok::<(), ForestError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawParams")]
pub struct ForestValidParams {
    n_trees: usize,
    max_depth: Option<usize>,
    min_samples_split: usize,
    min_samples_leaf: usize,
    max_features: MaxFeatures,
    bootstrap: bool,
    max_samples: Option<MaxSamples>,
    max_leaf_nodes: Option<usize>,
    oob_score: bool,
    seed: u64,
    n_threads: Option<usize>,
    min_split_gap: f64,
}

/// The serialized fields of [`ForestValidParams`], checked on the way in.
#[derive(Deserialize)]
struct RawParams {
    n_trees: usize,
    max_depth: Option<usize>,
    min_samples_split: usize,
    min_samples_leaf: usize,
    max_features: MaxFeatures,
    bootstrap: bool,
    max_samples: Option<MaxSamples>,
    max_leaf_nodes: Option<usize>,
    oob_score: bool,
    seed: u64,
    n_threads: Option<usize>,
    min_split_gap: f64,
}

impl TryFrom<RawParams> for ForestValidParams {
    type Error = ForestError;

    fn try_from(r: RawParams) -> Result<Self> {
        ForestParams(ForestValidParams {
            n_trees: r.n_trees,
            max_depth: r.max_depth,
            min_samples_split: r.min_samples_split,
            min_samples_leaf: r.min_samples_leaf,
            max_features: r.max_features,
            bootstrap: r.bootstrap,
            max_samples: r.max_samples,
            max_leaf_nodes: r.max_leaf_nodes,
            oob_score: r.oob_score,
            seed: r.seed,
            n_threads: r.n_threads,
            min_split_gap: r.min_split_gap,
        })
        .check()
    }
}

/// The parameters of model files of format 2 (before `max_samples` and `max_leaf_nodes`).
#[derive(Deserialize)]
pub(crate) struct ParamsV2 {
    n_trees: usize,
    max_depth: Option<usize>,
    min_samples_split: usize,
    min_samples_leaf: usize,
    max_features: MaxFeatures,
    bootstrap: bool,
    oob_score: bool,
    seed: u64,
    n_threads: Option<usize>,
    min_split_gap: f64,
}

impl TryFrom<ParamsV2> for ForestValidParams {
    type Error = ForestError;

    fn try_from(r: ParamsV2) -> Result<Self> {
        RawParams {
            n_trees: r.n_trees,
            max_depth: r.max_depth,
            min_samples_split: r.min_samples_split,
            min_samples_leaf: r.min_samples_leaf,
            max_features: r.max_features,
            bootstrap: r.bootstrap,
            max_samples: None,
            max_leaf_nodes: None,
            oob_score: r.oob_score,
            seed: r.seed,
            n_threads: r.n_threads,
            min_split_gap: r.min_split_gap,
        }
        .try_into()
    }
}

impl ForestValidParams {
    /// The number of trees (≥ 1).
    #[must_use]
    pub fn n_trees(&self) -> usize {
        self.n_trees
    }

    /// The maximum depth (`None`: unlimited; else ≥ 1).
    #[must_use]
    pub fn max_depth(&self) -> Option<usize> {
        self.max_depth
    }

    /// The fewest distinct samples a node needs to be split (≥ 2).
    #[must_use]
    pub fn min_samples_split(&self) -> usize {
        self.min_samples_split
    }

    /// The fewest distinct samples each child of a split keeps (≥ 1).
    #[must_use]
    pub fn min_samples_leaf(&self) -> usize {
        self.min_samples_leaf
    }

    /// How many features each node considers.
    #[must_use]
    pub fn max_features(&self) -> MaxFeatures {
        self.max_features
    }

    /// Whether each tree trains on a bootstrap sample.
    #[must_use]
    pub fn bootstrap(&self) -> bool {
        self.bootstrap
    }

    /// The bootstrap size (`None`: as many draws as training rows; only with `bootstrap`).
    #[must_use]
    pub fn max_samples(&self) -> Option<MaxSamples> {
        self.max_samples
    }

    /// The most leaves a tree may have (`None`: unlimited, depth-first growth; else ≥ 2 and
    /// best-first growth).
    #[must_use]
    pub fn max_leaf_nodes(&self) -> Option<usize> {
        self.max_leaf_nodes
    }

    /// Whether the out-of-bag R² is computed while fitting.
    #[must_use]
    pub fn oob_score(&self) -> bool {
        self.oob_score
    }

    /// The master seed.
    #[must_use]
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The number of training threads (`None`: rayon's current pool).
    #[must_use]
    pub fn n_threads(&self) -> Option<usize> {
        self.n_threads
    }

    /// The smallest gap between adjacent feature values a split may fall in.
    #[must_use]
    pub fn min_split_gap(&self) -> f64 {
        self.min_split_gap
    }

    /// The same parameters with another thread count (it does not shape the model).
    pub(crate) fn with_threads(&self, n_threads: Option<usize>) -> Self {
        Self {
            n_threads,
            ..self.clone()
        }
    }

    /// Fits a forest to `data` (see [`Forest::fit`]).
    ///
    /// # Errors
    /// As [`Forest::fit`].
    pub fn fit(&self, data: &Dataset) -> Result<Forest> {
        Forest::fit(data, self)
    }

    /// Fits a forest to `data`, telling `observer` of each tree (see [`Forest::fit_observed`]).
    ///
    /// # Errors
    /// As [`Forest::fit`].
    pub fn fit_observed(&self, data: &Dataset, observer: &impl Observe) -> Result<Forest> {
        Forest::fit_observed(data, self, observer)
    }
}

/// Parameters that can be checked into [`ForestValidParams`]: the builder (checked on use) and
/// the checked parameters themselves (linfa's `ParamGuard`). Fitting and cross-validation take
/// either.
pub trait ParamGuard {
    /// The checked parameters, or the error naming the first bad value.
    ///
    /// # Errors
    /// [`ForestError::InvalidParameter`].
    fn check_ref(&self) -> Result<&ForestValidParams>;
}

impl ParamGuard for ForestValidParams {
    fn check_ref(&self) -> Result<&ForestValidParams> {
        Ok(self)
    }
}

impl ParamGuard for ForestParams {
    fn check_ref(&self) -> Result<&ForestValidParams> {
        ForestParams::check_ref(self)
    }
}

/// Hyper-parameters of a random forest, unchecked, with scikit-learn's `RandomForestRegressor`
/// defaults.
///
/// | parameter | default | scikit-learn |
/// |---|---|---|
/// | `n_trees` | 100 | `n_estimators` |
/// | `max_depth` | unlimited | `max_depth=None` |
/// | `min_samples_split` | 2 | same |
/// | `min_samples_leaf` | 1 | same |
/// | `max_features` | [`MaxFeatures::All`] | `max_features=1.0` |
/// | `bootstrap` | true | same |
/// | `max_samples` | n draws | `max_samples=None` ([`MaxSamples`]) |
/// | `max_leaf_nodes` | unlimited | `max_leaf_nodes=None` (set: best-first growth) |
/// | `oob_score` | false | same |
/// | `seed` | 0 | `random_state` (different generator: same semantics, not the same draws) |
/// | `n_threads` | rayon's default | `n_jobs` |
/// | `min_split_gap` | 1e-7 | `FEATURE_THRESHOLD` (a constant there) |
///
/// Setters never fail; [`ForestParams::check`] (also run by [`ForestParams::fit`]) checks the
/// values once, names the bad one, and gives [`ForestValidParams`] with plain getters.
///
/// # Example
/// ```
/// use forest::{ForestError, ForestParams};
/// let p = ForestParams::new().n_trees(200).max_depth(Some(30)).seed(7).check()?;
/// assert_eq!(p.n_trees(), 200);
/// assert!(matches!(
///     ForestParams::new().n_trees(0).check(),
///     Err(ForestError::InvalidParameter { name: "n_trees", .. })
/// ));
/// # Ok::<(), ForestError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
#[must_use]
pub struct ForestParams(ForestValidParams);

impl Default for ForestParams {
    fn default() -> Self {
        Self::new()
    }
}

impl From<ForestValidParams> for ForestParams {
    fn from(p: ForestValidParams) -> Self {
        Self(p)
    }
}

impl ForestParams {
    /// scikit-learn's defaults (see the table above).
    pub fn new() -> Self {
        Self(ForestValidParams {
            n_trees: 100,
            max_depth: None,
            min_samples_split: 2,
            min_samples_leaf: 1,
            max_features: MaxFeatures::All,
            bootstrap: true,
            max_samples: None,
            max_leaf_nodes: None,
            oob_score: false,
            seed: 0,
            n_threads: None,
            min_split_gap: 1e-7,
        })
    }

    /// The paper's setting (Sec. IV-B): 200 trees of depth at most 30, other values at their
    /// defaults.
    pub fn paper() -> Self {
        Self::new().n_trees(200).max_depth(Some(30))
    }

    /// The number of trees (≥ 1, at most [`MAX_TREES`]).
    pub fn n_trees(mut self, n: usize) -> Self {
        self.0.n_trees = n;
        self
    }

    /// The maximum depth (root at depth 0; `None`: grow until leaves are pure or too small;
    /// else ≥ 1).
    pub fn max_depth(mut self, depth: Option<usize>) -> Self {
        self.0.max_depth = depth;
        self
    }

    /// The fewest distinct samples a node needs to be split (≥ 2).
    pub fn min_samples_split(mut self, n: usize) -> Self {
        self.0.min_samples_split = n;
        self
    }

    /// The fewest distinct samples each child of a split keeps (≥ 1).
    pub fn min_samples_leaf(mut self, n: usize) -> Self {
        self.0.min_samples_leaf = n;
        self
    }

    /// How many features each node considers.
    pub fn max_features(mut self, m: MaxFeatures) -> Self {
        self.0.max_features = m;
        self
    }

    /// Whether each tree trains on a bootstrap sample (draws with replacement, as integer
    /// sample weights) instead of the whole set.
    pub fn bootstrap(mut self, on: bool) -> Self {
        self.0.bootstrap = on;
        self
    }

    /// The bootstrap size, scikit-learn's `max_samples` (`None`: n draws for n rows). Needs
    /// `bootstrap`; a count above the number of training rows is refused when fitting.
    pub fn max_samples(mut self, m: Option<MaxSamples>) -> Self {
        self.0.max_samples = m;
        self
    }

    /// The most leaves a tree may have, scikit-learn's `max_leaf_nodes` (`None`: unlimited; else
    /// ≥ 2). When set, trees grow best-first as scikit-learn's `BestFirstTreeBuilder`: of the
    /// nodes that can be split, the one whose split decreases the weighted impurity most is
    /// split first, until the tree has this many leaves (the other limits still apply).
    pub fn max_leaf_nodes(mut self, n: Option<usize>) -> Self {
        self.0.max_leaf_nodes = n;
        self
    }

    /// Whether to compute the out-of-bag R² while fitting (needs `bootstrap`).
    pub fn oob_score(mut self, on: bool) -> Self {
        self.0.oob_score = on;
        self
    }

    /// The master seed; tree `i` draws from the ChaCha8 stream `i` of this seed, so the model is
    /// the same for any thread count.
    pub fn seed(mut self, seed: u64) -> Self {
        self.0.seed = seed;
        self
    }

    /// The number of training threads (`None`: rayon's current pool; else ≥ 1).
    pub fn n_threads(mut self, n: Option<usize>) -> Self {
        self.0.n_threads = n;
        self
    }

    /// The smallest gap between adjacent values of a feature that a split may fall in (≥ 0, in
    /// the feature's units; default 1e-7, scikit-learn's `FEATURE_THRESHOLD`). A feature whose
    /// range in a node is within it counts as constant there. Features whose informative
    /// differences are this small (displacements in metres of a few micrometres) should be
    /// scaled, or given a smaller gap.
    pub fn min_split_gap(mut self, gap: f64) -> Self {
        self.0.min_split_gap = gap;
        self
    }

    /// Checks every value and gives the checked parameters.
    ///
    /// # Errors
    /// [`ForestError::InvalidParameter`] naming the first bad value.
    pub fn check(self) -> Result<ForestValidParams> {
        self.check_ref()?;
        Ok(self.0)
    }

    /// Checks every value and borrows the checked parameters.
    ///
    /// # Errors
    /// [`ForestError::InvalidParameter`] naming the first bad value.
    pub fn check_ref(&self) -> Result<&ForestValidParams> {
        let p = &self.0;
        let bad = |name, value: String, expected| {
            Err(ForestError::InvalidParameter {
                name,
                value,
                expected,
            })
        };
        if p.n_trees == 0 {
            return bad("n_trees", "0".into(), "at least 1 tree");
        }
        if p.n_trees > MAX_TREES {
            return bad(
                "n_trees",
                p.n_trees.to_string(),
                "at most 65536 trees (MAX_TREES)",
            );
        }
        if p.max_depth == Some(0) {
            return bad(
                "max_depth",
                "0".into(),
                "unlimited or a depth of at least 1",
            );
        }
        if p.min_samples_split < 2 {
            return bad(
                "min_samples_split",
                p.min_samples_split.to_string(),
                "at least 2",
            );
        }
        if p.min_samples_leaf == 0 {
            return bad("min_samples_leaf", "0".into(), "at least 1");
        }
        if let MaxFeatures::Count(0) = p.max_features {
            return bad("max_features", "0".into(), "a count of at least 1");
        }
        if let MaxFeatures::Fraction(f) = p.max_features {
            if !(f > 0.0 && f <= 1.0) {
                return bad("max_features", format!("{f:?}"), "a fraction in (0, 1]");
            }
        }
        if let Some(m) = p.max_samples {
            m.check()?;
            if !p.bootstrap {
                return bad(
                    "max_samples",
                    m.to_string(),
                    "unset when bootstrap is off (every row is used once)",
                );
            }
        }
        if let Some(n) = p.max_leaf_nodes {
            if n < 2 {
                return bad("max_leaf_nodes", n.to_string(), "unlimited or at least 2");
            }
        }
        if p.oob_score && !p.bootstrap {
            return bad(
                "oob_score",
                "true".into(),
                "bootstrap on (no sample is out of bag)",
            );
        }
        if !(p.min_split_gap.is_finite() && p.min_split_gap >= 0.0) {
            return bad(
                "min_split_gap",
                p.min_split_gap.to_string(),
                "a finite gap of at least 0",
            );
        }
        if p.n_threads == Some(0) {
            return bad(
                "n_threads",
                "0".into(),
                "at least 1 thread (or unset: every core)",
            );
        }
        Ok(p)
    }

    /// Checks the parameters and fits a forest to `data`.
    ///
    /// # Errors
    /// As [`Forest::fit`].
    pub fn fit(&self, data: &Dataset) -> Result<Forest> {
        Forest::fit(data, self)
    }

    /// Checks the parameters and fits a forest to `data`, telling `observer` of each tree.
    ///
    /// # Errors
    /// As [`Forest::fit`].
    pub fn fit_observed(&self, data: &Dataset, observer: &impl Observe) -> Result<Forest> {
        Forest::fit_observed(data, self, observer)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn name_of(p: ForestParams) -> &'static str {
        match p.check() {
            Err(ForestError::InvalidParameter { name, .. }) => name,
            other => panic!("expected InvalidParameter, got {other:?}"),
        }
    }

    #[test]
    fn every_bad_value_is_named() {
        assert_eq!(name_of(ForestParams::new().n_trees(0)), "n_trees");
        assert_eq!(name_of(ForestParams::new().n_trees(1 << 25)), "n_trees");
        assert_eq!(
            ForestParams::new().n_trees(1 << 24).check(),
            Err(ForestError::InvalidParameter {
                name: "n_trees",
                value: "16777216".into(),
                expected: "at most 65536 trees (MAX_TREES)"
            })
        );
        assert!(ForestParams::new().n_trees(MAX_TREES).check().is_ok());
        assert_eq!(
            name_of(ForestParams::new().n_trees(MAX_TREES + 1)),
            "n_trees"
        );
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
            name_of(ForestParams::new().max_leaf_nodes(Some(1))),
            "max_leaf_nodes"
        );
        for m in [
            MaxSamples::Count(0),
            MaxSamples::Fraction(0.0),
            MaxSamples::Fraction(1.01),
            MaxSamples::Fraction(f64::NAN),
        ] {
            assert_eq!(
                name_of(ForestParams::new().max_samples(Some(m))),
                "max_samples"
            );
        }
        assert_eq!(
            ForestParams::new()
                .bootstrap(false)
                .max_samples(Some(MaxSamples::Count(5)))
                .check(),
            Err(ForestError::InvalidParameter {
                name: "max_samples",
                value: "5".into(),
                expected: "unset when bootstrap is off (every row is used once)"
            })
        );
        assert_eq!(
            ForestParams::new().n_trees(0).check(),
            Err(ForestError::InvalidParameter {
                name: "n_trees",
                value: "0".into(),
                expected: "at least 1 tree"
            })
        );
    }

    #[test]
    fn presets_and_resolution() {
        let p = ForestParams::paper().check().unwrap();
        assert_eq!(p.n_trees(), 200);
        assert_eq!(p.max_depth(), Some(30));
        assert_eq!(p.max_samples(), None);
        assert_eq!(p.max_leaf_nodes(), None);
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
                value: "16".into(),
                expected: "a count between 1 and the number of features"
            })
        );
    }

    #[test]
    fn max_samples_resolves_as_sklearn() {
        // scikit-learn's _get_n_samples_bootstrap: max(round(n · f), 1), Python's round (ties
        // to even), and an integer at most n.
        assert_eq!(MaxSamples::Fraction(0.5).resolve(5).unwrap(), 2); // round(2.5) = 2
        assert_eq!(MaxSamples::Fraction(0.5).resolve(7).unwrap(), 4); // round(3.5) = 4
        assert_eq!(MaxSamples::Fraction(0.3).resolve(10).unwrap(), 3);
        assert_eq!(MaxSamples::Fraction(1e-9).resolve(10).unwrap(), 1);
        assert_eq!(MaxSamples::Fraction(1.0).resolve(29_000).unwrap(), 29_000);
        assert_eq!(MaxSamples::Count(10).resolve(10).unwrap(), 10);
        assert_eq!(
            MaxSamples::Count(11).resolve(10),
            Err(ForestError::InvalidParameter {
                name: "max_samples",
                value: "11".into(),
                expected: "a count of at most the number of training rows"
            })
        );
    }

    #[test]
    fn deserialising_checks_the_values() {
        let good = ForestParams::paper().check().unwrap();
        let json = serde_json::to_string(&good).unwrap();
        let back: ForestValidParams = serde_json::from_str(&json).unwrap();
        assert_eq!(back, good);
        let bad = json.replace("\"n_trees\":200", "\"n_trees\":0");
        let err = serde_json::from_str::<ForestValidParams>(&bad).unwrap_err();
        assert!(err.to_string().contains("n_trees"), "{err}");
    }
}
