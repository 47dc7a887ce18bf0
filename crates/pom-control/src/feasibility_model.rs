//! The learned feasibility model: a small random forest that predicts from (X, T, ȧ) whether the
//! grasp survives the actuator step ȧ, trained on a collection's accepted steps (the pairs),
//! rejected steps ([`underactuated_energy::RejectedSteps`]) and boundary-walk steps, kept and
//! lost ([`underactuated_energy::BoundarySteps`]: the walks that reach the joint stops).
//!
//! A regression forest on the 0/1 label (1: the step kept the grasp) averages leaf frequencies,
//! so its output is the survival probability. Its inputs are the 15 values
//! [`FEASIBILITY_FEATURE_NAMES`]: X as g_o, g_x, g_y (the map's encoding of the grasp frame), the
//! triangle's sides, and the step. Training holds back a seeded fifth of the *triangles* (all
//! steps of an object, so the held-back score is that of objects the model has not seen) and
//! reports accuracy at 0.5 and ROC AUC there ([`FeasibilityReport`]: on the held-back pairs and
//! lost steps, and apart on the held-back boundary steps); the model kept is the one so scored
//! (fitted on the other triangles).
//!
//! # Part file
//!
//! A feasibility model's bytes ([`FeasibilityModel::to_bytes`], the optional part of a map file)
//! are a [`checked_file`] container of kind `DXFEASIB`, format 1: header the
//! [`FeasibilityReport`] as JSON, payload the forest's own model file.

use forest::{Dataset, Forest, ForestParams, Matrix};
use grasp_frame::{ContactTriangle, GraspFrame};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use underactuated_energy::{Pairs, ReasonCounts, RejectedSteps, ValidityRule};

use crate::feasibility::Feasibility;

/// The number of inputs of the feasibility model.
pub const FEASIBILITY_FEATURE_COUNT: usize = 24;

/// The inputs of the feasibility model, in order: X (g_o, g_x, g_y in the palm frame), T, ȧ,
/// then the three contacts p1, p2, p3 in the palm frame that X and T place (the fingertips,
/// whose positions decide the joint angles and so the stops a step meets).
pub const FEASIBILITY_FEATURE_NAMES: [&str; FEASIBILITY_FEATURE_COUNT] = [
    "x_ox", "x_oy", "x_oz", "x_gx_x", "x_gx_y", "x_gx_z", "x_gy_x", "x_gy_y", "x_gy_z", "t_12",
    "t_23", "t_31", "da_1", "da_2", "da_3", "p1_x", "p1_y", "p1_z", "p2_x", "p2_y", "p2_z", "p3_x",
    "p3_y", "p3_z",
];

/// The magic of a feasibility part.
const MAGIC: [u8; 8] = *b"DXFEASIB";
/// Its format.
const VERSION: u32 = 1;

/// Why a feasibility model could not be trained, read or queried.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FeasibilityError {
    /// The forest failed.
    #[error("forest: {0}")]
    Forest(#[from] forest::ForestError),
    /// A step of another length than the model's actuators.
    #[error("a step of {found} values; the feasibility model judges steps of {expected}")]
    StepLength {
        /// The actuators.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// A query with a NaN or infinite value.
    #[error("{what} is not finite")]
    NonFinite {
        /// What was not.
        what: &'static str,
    },
    /// Pairs that do not carry rejected steps (collected before they were recorded, or with
    /// `rejected_per_pair(0)`): collect them again with `dexmanip collect`.
    #[error(
        "the pairs carry no rejected steps (collected before they were recorded): collect them again to train a feasibility model"
    )]
    NoRejectedSteps,
    /// Too few triangles to hold any back.
    #[error("{triangles} triangle(s): holding back needs at least 2")]
    TooFewTriangles {
        /// The triangles in the pairs.
        triangles: usize,
    },
    /// A training parameter out of its domain.
    #[error("invalid feasibility parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// Its name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is wrong.
        reason: &'static str,
    },
    /// Scores and labels of different lengths ([`roc_auc`]).
    #[error("{scores} scores but {labels} labels")]
    Lengths {
        /// Scores given.
        scores: usize,
        /// Labels given.
        labels: usize,
    },
    /// A part that is not a sound container.
    #[error("feasibility part: {0}")]
    File(#[from] checked_file::FileError),
    /// A part whose header does not decode, or whose forest has another shape.
    #[error("feasibility part: {message}")]
    Corrupt {
        /// What is wrong.
        message: String,
    },
}

/// How a feasibility model is trained, checked when it is: a small forest (a query is on the
/// planner's inner loop, a few hundred per control iteration).
#[derive(Debug, Clone, Copy, PartialEq)]
#[must_use]
pub struct FeasibilityParams {
    trees: usize,
    max_depth: usize,
    min_samples_leaf: usize,
    holdout: f64,
    by_triangle: bool,
    seed: u64,
}

impl Default for FeasibilityParams {
    fn default() -> Self {
        Self::new()
    }
}

impl FeasibilityParams {
    /// 40 trees of depth at most 20, leaves of at least 5 rows, a third of the inputs tried at
    /// each split, a fifth of the triangles held back, seed 0.
    ///
    /// Measured on the paper's collection under the `physical` rule (29,000 pairs, 2,630 lost
    /// steps), held-back ROC AUC by triangle / by row: 16 trees of depth 10 0.805 / 0.853,
    /// 32 × 14 0.830 / 0.882, 40 × 20 (leaves of 5, every input at each split) 0.863 / 0.900,
    /// this setting 0.860 / 0.905, 64 × 30 0.872 / 0.904, 40 × 30 0.871 / 0.904: deeper and
    /// more trees gain little, and each query walks every tree.
    pub fn new() -> Self {
        Self {
            trees: 40,
            max_depth: 20,
            min_samples_leaf: 5,
            holdout: 0.2,
            by_triangle: true,
            seed: 0,
        }
    }

    /// The number of trees asked for.
    #[must_use]
    pub fn tree_count(&self) -> usize {
        self.trees
    }

    /// The number of trees (1 to 1,000).
    pub fn trees(mut self, n: usize) -> Self {
        self.trees = n;
        self
    }

    /// The maximum depth (1 to 40).
    pub fn max_depth(mut self, depth: usize) -> Self {
        self.max_depth = depth;
        self
    }

    /// The fewest rows in a leaf (≥ 1).
    pub fn min_samples_leaf(mut self, n: usize) -> Self {
        self.min_samples_leaf = n;
        self
    }

    /// The fraction of triangles held back for the report, in (0, 1).
    pub fn holdout(mut self, fraction: f64) -> Self {
        self.holdout = fraction;
        self
    }

    /// Whether the held-back steps are those of whole triangles (default: the score of objects
    /// the model has not seen) or rows drawn one by one (the convention of the map's
    /// cross-validation: the score of new steps on seen objects).
    pub fn hold_back_triangles(mut self, on: bool) -> Self {
        self.by_triangle = on;
        self
    }

    /// The seed of the split and of the forest.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Checks the parameters (what [`FeasibilityModel::train`] does first), so that a caller can
    /// refuse them before other work.
    ///
    /// # Errors
    /// [`FeasibilityError::InvalidParameter`] naming the bad value.
    pub fn check(&self) -> Result<(), FeasibilityError> {
        self.forest().map(|_| ())
    }

    fn forest(&self) -> Result<ForestParams, FeasibilityError> {
        let bad = |name, value: f64, reason| {
            Err(FeasibilityError::InvalidParameter {
                name,
                value,
                reason,
            })
        };
        if !(1..=1000).contains(&self.trees) {
            return bad("trees", self.trees as f64, "must be 1 to 1000");
        }
        if !(1..=40).contains(&self.max_depth) {
            return bad("max_depth", self.max_depth as f64, "must be 1 to 40");
        }
        if self.min_samples_leaf == 0 {
            return bad("min_samples_leaf", 0.0, "must be at least 1");
        }
        if !(self.holdout > 0.0 && self.holdout < 1.0) {
            return bad("holdout", self.holdout, "must be in (0, 1)");
        }
        Ok(ForestParams::new()
            .n_trees(self.trees)
            .max_depth(Some(self.max_depth))
            .min_samples_leaf(self.min_samples_leaf)
            .max_features(forest::MaxFeatures::Fraction(1.0 / 3.0))
            .seed(self.seed))
    }
}

/// What training measured, stored with the model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FeasibilityReport {
    /// The validity rule of the training steps (`None`: the pairs did not record one).
    pub rule: Option<ValidityRule>,
    /// The hand model of the training steps (`None`: not recorded).
    pub hand: Option<String>,
    /// Accepted steps (pairs) in all.
    pub survived: usize,
    /// Rejected steps kept by the collection, in all.
    pub rejected: usize,
    /// The kept rejected steps by reason.
    pub kept_by_reason: ReasonCounts,
    /// Every rejection the collection saw, by reason.
    pub seen_by_reason: ReasonCounts,
    /// Rows the model was fitted on.
    pub train_rows: usize,
    /// Rows held back (the steps of the held-back triangles).
    pub held_back_rows: usize,
    /// Of them, rejected steps.
    pub held_back_rejected: usize,
    /// Triangles held back whole (0 when rows were held back one by one).
    pub held_back_triangles: usize,
    /// Held-back accuracy, survival predicted at probability ≥ 0.5 (`None` when no row was held
    /// back).
    pub accuracy: Option<f64>,
    /// Held-back ROC AUC of the survival probability (`None` when the held-back steps are all of
    /// one class, as under the `paper` rule, which loses almost no step).
    pub roc_auc: Option<f64>,
    /// Boundary-walk steps that kept the grasp, in all (0 for pairs without boundary steps).
    #[serde(default)]
    pub boundary_survived: usize,
    /// Boundary-walk steps lost, in all.
    #[serde(default)]
    pub boundary_lost: usize,
    /// The lost boundary-walk steps by reason.
    #[serde(default)]
    pub boundary_lost_by_reason: ReasonCounts,
    /// Boundary-walk steps held back (not counted in `held_back_rows`: `accuracy` and `roc_auc`
    /// score the pairs and lost steps alone, comparable with a model trained without the walks).
    #[serde(default)]
    pub held_back_boundary_rows: usize,
    /// Held-back accuracy on the boundary-walk steps (`None`: none held back).
    #[serde(default)]
    pub boundary_accuracy: Option<f64>,
    /// Held-back ROC AUC on the boundary-walk steps (`None`: none held back, or all of one
    /// class).
    #[serde(default)]
    pub boundary_roc_auc: Option<f64>,
    /// The forest's trees.
    pub trees: usize,
    /// Its depth bound.
    pub max_depth: usize,
}

/// The learned feasibility model: P(the grasp survives ȧ | X, T), a small regression forest on
/// the 0/1 outcome of collected steps (module docs). Implements [`Feasibility`].
#[derive(Debug, Clone)]
pub struct FeasibilityModel {
    forest: Forest,
    report: FeasibilityReport,
}

/// The model's inputs from X (9 values: g_o, g_x, g_y), T (3) and ȧ (3): the contacts are
/// g_o + c_x g_x + c_y g_y for T's canonical contacts c (which lie in the grasp frame's xy-plane).
/// A triangle that is not one gives NaN contacts (the query refuses them).
fn encode(x: &[f64], t: &[f64], da: &[f64]) -> [f64; FEASIBILITY_FEATURE_COUNT] {
    let mut r = [f64::NAN; FEASIBILITY_FEATURE_COUNT];
    r[..9].copy_from_slice(&x[..9]);
    r[9..12].copy_from_slice(&t[..3]);
    r[12..15].copy_from_slice(&da[..3]);
    if let Ok(tri) = ContactTriangle::from_sides(t[0], t[1], t[2]) {
        for (k, c) in tri.canonical_contacts().iter().enumerate() {
            for j in 0..3 {
                r[15 + 3 * k + j] = x[j] + c.x * x[3 + j] + c.y * x[6 + j];
            }
        }
    }
    r
}

impl FeasibilityModel {
    /// Trains on the accepted (the pairs), rejected and boundary-walk steps of `pairs` with
    /// `params`, holding back a seeded fraction of the triangles for the report.
    ///
    /// # Errors
    /// [`FeasibilityError::NoRejectedSteps`] for pairs with neither rejected nor boundary steps,
    /// [`FeasibilityError::TooFewTriangles`], [`FeasibilityError::InvalidParameter`] and the
    /// forest's errors.
    pub fn train(pairs: &Pairs, params: &FeasibilityParams) -> Result<Self, FeasibilityError> {
        Self::train_observed(pairs, params, &())
    }

    /// [`FeasibilityModel::train`], telling `observer` of the fit's progress.
    ///
    /// # Errors
    /// As [`FeasibilityModel::train`].
    pub fn train_observed(
        pairs: &Pairs,
        params: &FeasibilityParams,
        observer: &impl forest::Observe,
    ) -> Result<Self, FeasibilityError> {
        let forest_params = params.forest()?;
        let boundary = pairs.boundary_steps();
        let no_rejected = RejectedSteps::new();
        let rejected = match (pairs.rejected_steps(), boundary) {
            (Some(r), _) => r,
            (None, Some(_)) => &no_rejected,
            (None, None) => return Err(FeasibilityError::NoRejectedSteps),
        };
        // The held-back triangles: a seeded shuffle of the distinct indices.
        let mut triangles: Vec<u32> = pairs.triangle_indices().to_vec();
        triangles.extend((0..rejected.len()).map(|i| rejected.triangle(i)));
        if let Some(b) = boundary {
            triangles.extend((0..b.len()).map(|i| b.triangle(i)));
        }
        triangles.sort_unstable();
        triangles.dedup();
        if params.by_triangle && triangles.len() < 2 {
            return Err(FeasibilityError::TooFewTriangles {
                triangles: triangles.len(),
            });
        }
        let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
        triangles.shuffle(&mut rng);
        let n_held = ((triangles.len() as f64 * params.holdout).round() as usize)
            .clamp(1, triangles.len().saturating_sub(1).max(1));
        let mut held: Vec<u32> = triangles[..n_held].to_vec();
        held.sort_unstable();
        // Rows are held back by triangle, or (the map's cross-validation's convention) each on
        // its own draw of a second stream.
        let mut row_rng = ChaCha8Rng::seed_from_u64(params.seed);
        row_rng.set_stream(1);
        let by_triangle = params.by_triangle;
        let holdout = params.holdout;
        let mut is_held = move |t: u32| {
            if by_triangle {
                held.binary_search(&t).is_ok()
            } else {
                row_rng.random_bool(holdout)
            }
        };
        let (mut train_x, mut train_y, mut test_x, mut test_y) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        // Which held-back rows are boundary-walk steps (scored apart, so that `roc_auc` stays
        // the score of the pairs and lost steps, comparable with models trained without them).
        let mut test_walk = Vec::new();
        let mut put = |t: u32, r: [f64; FEASIBILITY_FEATURE_COUNT], label: f64, walk: bool| {
            if is_held(t) {
                test_x.extend_from_slice(&r);
                test_y.push(label);
                test_walk.push(walk);
            } else {
                train_x.extend_from_slice(&r);
                train_y.push(label);
            }
        };
        for i in 0..pairs.len() {
            let f = pairs.features(i);
            put(
                pairs.triangle(i),
                encode(&f[..9], &f[15..18], pairs.targets(i)),
                1.0,
                false,
            );
        }
        for i in 0..rejected.len() {
            let s = rejected.state(i);
            put(
                rejected.triangle(i),
                encode(&s[..9], &s[9..12], rejected.step(i)),
                0.0,
                false,
            );
        }
        if let Some(b) = boundary {
            for i in 0..b.len() {
                let s = b.state(i);
                put(
                    b.triangle(i),
                    encode(&s[..9], &s[9..12], b.step(i)),
                    if b.survived(i) { 1.0 } else { 0.0 },
                    true,
                );
            }
        }
        let n_train = train_y.len();
        let data = Dataset::new(
            Matrix::new(n_train, FEASIBILITY_FEATURE_COUNT, train_x)?,
            Matrix::new(n_train, 1, train_y)?,
        )?
        .with_feature_names(FEASIBILITY_FEATURE_NAMES)?
        .with_target_names(["survives"])?;
        let forest = Forest::fit_observed(&data, &forest_params, observer)?;
        let n_test = test_y.len();
        let scores = forest
            .predict_par(&Matrix::new(n_test, FEASIBILITY_FEATURE_COUNT, test_x)?)?
            .into_vec();
        let all_labels: Vec<bool> = test_y.iter().map(|y| *y > 0.5).collect();
        let part = |walk: bool| -> (Vec<f64>, Vec<bool>) {
            scores
                .iter()
                .zip(&all_labels)
                .zip(&test_walk)
                .filter(|(_, w)| **w == walk)
                .map(|((s, l), _)| (*s, *l))
                .unzip()
        };
        let (walk_scores, walk_labels) = part(true);
        let (scores, labels) = part(false);
        let n_test = labels.len();
        let correct = scores
            .iter()
            .zip(&labels)
            .filter(|(s, l)| (**s >= 0.5) == **l)
            .count();
        let walk_correct = walk_scores
            .iter()
            .zip(&walk_labels)
            .filter(|(s, l)| (**s >= 0.5) == **l)
            .count();
        let report = FeasibilityReport {
            rule: pairs.provenance().map(|p| p.rule),
            hand: pairs.provenance().map(|p| p.hand.clone()),
            survived: pairs.len(),
            rejected: rejected.len(),
            kept_by_reason: rejected.kept(),
            seen_by_reason: *rejected.seen(),
            train_rows: n_train,
            held_back_rows: n_test,
            held_back_rejected: labels.iter().filter(|l| !**l).count(),
            held_back_triangles: if params.by_triangle { n_held } else { 0 },
            accuracy: (n_test > 0).then(|| correct as f64 / n_test as f64),
            roc_auc: roc_auc(&scores, &labels)?,
            boundary_survived: boundary.map_or(0, |b| b.survived_count()),
            boundary_lost: boundary.map_or(0, |b| b.len() - b.survived_count()),
            boundary_lost_by_reason: boundary.map(|b| b.lost()).unwrap_or_default(),
            held_back_boundary_rows: walk_labels.len(),
            boundary_accuracy: (!walk_labels.is_empty())
                .then(|| walk_correct as f64 / walk_labels.len() as f64),
            boundary_roc_auc: roc_auc(&walk_scores, &walk_labels)?,
            trees: params.trees,
            max_depth: params.max_depth,
        };
        Ok(Self { forest, report })
    }

    /// What training measured.
    #[must_use]
    pub fn report(&self) -> &FeasibilityReport {
        &self.report
    }

    /// The forest.
    #[must_use]
    pub fn forest(&self) -> &Forest {
        &self.forest
    }

    /// The part's bytes: a `DXFEASIB` container of the report (JSON) and the forest's file.
    ///
    /// # Errors
    /// The forest's encoding errors ([`FeasibilityError::Corrupt`] if the report did not encode,
    /// which a trained model's does).
    pub fn to_bytes(&self) -> Result<Vec<u8>, FeasibilityError> {
        let header = serde_json::to_vec(&self.report).map_err(|e| FeasibilityError::Corrupt {
            message: e.to_string(),
        })?;
        Ok(checked_file::encode(
            &MAGIC,
            VERSION,
            &header,
            &self.forest.to_bytes()?,
        ))
    }

    /// Reads a part's bytes.
    ///
    /// # Errors
    /// [`FeasibilityError::File`] for a damaged container, [`FeasibilityError::Corrupt`] for a
    /// report that does not decode or a forest of another shape, and the forest's file errors.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, FeasibilityError> {
        let file = checked_file::decode(bytes, &MAGIC, &[VERSION])?;
        let report: FeasibilityReport =
            serde_json::from_slice(file.header).map_err(|e| FeasibilityError::Corrupt {
                message: e.to_string(),
            })?;
        let forest = Forest::from_bytes(file.payload)?;
        if forest.n_features() != FEASIBILITY_FEATURE_COUNT || forest.n_outputs() != 1 {
            return Err(FeasibilityError::Corrupt {
                message: format!(
                    "a forest of {} features and {} outputs; the model needs {FEASIBILITY_FEATURE_COUNT} and 1",
                    forest.n_features(),
                    forest.n_outputs()
                ),
            });
        }
        Ok(Self { forest, report })
    }
}

impl Feasibility for FeasibilityModel {
    type Error = FeasibilityError;

    fn actuators(&self) -> usize {
        3
    }

    /// The forest's mean leaf value at (X, T, ȧ), clamped to [0, 1]; allocates nothing.
    fn survival(
        &self,
        grasp: &GraspFrame,
        triangle: &ContactTriangle,
        step: &[f64],
    ) -> Result<f64, FeasibilityError> {
        if step.len() != 3 {
            return Err(FeasibilityError::StepLength {
                expected: 3,
                found: step.len(),
            });
        }
        let (o, gx, gy) = (grasp.origin(), grasp.x_axis(), grasp.y_axis());
        let x = [o.x, o.y, o.z, gx.x, gx.y, gx.z, gy.x, gy.y, gy.z];
        let f = encode(&x, &triangle.sides(), step);
        if !f.iter().all(|v| v.is_finite()) {
            return Err(FeasibilityError::NonFinite {
                what: "feasibility query",
            });
        }
        let mut out = [0.0];
        self.forest.predict_into(&f, &mut out)?;
        Ok(out[0].clamp(0.0, 1.0))
    }
}

/// The area under the ROC curve of `scores` for the labels `positive` (true: a positive, here
/// a step that survived): the probability that a random positive scores above a random negative,
/// a tie counting one half (the Mann–Whitney U over the mid-ranks of tied scores). `None` when
/// either class is empty.
///
/// # Example
/// ```
/// # #[cfg(feature = "learned")] {
/// use pom_control::roc_auc;
/// // Positives 0.9 and 0.5, negatives 0.5 and 0.1: pairs (0.9,0.5) 1, (0.9,0.1) 1,
/// // (0.5,0.5) ½, (0.5,0.1) 1 → 3.5 / 4.
/// let auc = roc_auc(&[0.9, 0.5, 0.5, 0.1], &[true, true, false, false])?;
/// assert_eq!(auc, Some(0.875));
/// # }
/// # Ok::<(), pom_control::FeasibilityError>(())
/// ```
///
/// # Errors
/// [`FeasibilityError::Lengths`] for slices of different lengths,
/// [`FeasibilityError::NonFinite`] for a NaN score.
pub fn roc_auc(scores: &[f64], positive: &[bool]) -> Result<Option<f64>, FeasibilityError> {
    if scores.len() != positive.len() {
        return Err(FeasibilityError::Lengths {
            scores: scores.len(),
            labels: positive.len(),
        });
    }
    if scores.iter().any(|s| s.is_nan()) {
        return Err(FeasibilityError::NonFinite { what: "a score" });
    }
    let n_pos = positive.iter().filter(|p| **p).count();
    let n_neg = positive.len() - n_pos;
    if n_pos == 0 || n_neg == 0 {
        return Ok(None);
    }
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|a, b| scores[*a].total_cmp(&scores[*b]));
    // Sum of the positives' ranks (1-based), tied scores sharing their mean rank.
    let mut rank_sum = 0.0;
    let mut i = 0;
    while i < order.len() {
        let mut j = i + 1;
        // A tie is exact equality (no NaN here): `total_cmp` says so without a float `==`.
        while j < order.len() && scores[order[j]].total_cmp(&scores[order[i]]).is_eq() {
            j += 1;
        }
        let mid_rank = (i + 1 + j) as f64 / 2.0;
        let tied_pos = order[i..j].iter().filter(|k| positive[**k]).count();
        rank_sum += mid_rank * tied_pos as f64;
        i = j;
    }
    let u = rank_sum - (n_pos * (n_pos + 1)) as f64 / 2.0;
    Ok(Some(u / (n_pos as f64 * n_neg as f64)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hand-computed case of the docs, and the brute force over every (positive, negative)
    /// pair on scores with many ties.
    #[test]
    fn roc_auc_counts_ties_as_halves() {
        assert_eq!(
            roc_auc(&[0.9, 0.5, 0.5, 0.1], &[true, true, false, false]).expect("same lengths"),
            Some(0.875)
        );
        // Perfect, inverted, all tied.
        assert_eq!(roc_auc(&[0.2, 0.8], &[false, true]).expect("ok"), Some(1.0));
        assert_eq!(roc_auc(&[0.2, 0.8], &[true, false]).expect("ok"), Some(0.0));
        assert_eq!(
            roc_auc(&[0.3; 5], &[true, false, true, false, true]).expect("ok"),
            Some(0.5)
        );
        let scores: Vec<f64> = (0..40).map(|i| f64::from((i * 7) % 5) / 4.0).collect();
        let labels: Vec<bool> = (0..40).map(|i| (i * 3) % 4 != 0).collect();
        let mut wins = 0.0;
        let mut n = 0.0;
        for (s, l) in scores.iter().zip(&labels) {
            for (t, m) in scores.iter().zip(&labels) {
                if *l && !*m {
                    n += 1.0;
                    wins += match s.total_cmp(t) {
                        std::cmp::Ordering::Greater => 1.0,
                        std::cmp::Ordering::Equal => 0.5,
                        std::cmp::Ordering::Less => 0.0,
                    };
                }
            }
        }
        let auc = roc_auc(&scores, &labels)
            .expect("ok")
            .expect("both classes");
        assert!((auc - wins / n).abs() < 1e-12, "{auc} vs {}", wins / n);
        assert_eq!(roc_auc(&[0.1, 0.2], &[true, true]).expect("ok"), None);
        assert!(matches!(
            roc_auc(&[0.1], &[true, false]),
            Err(FeasibilityError::Lengths {
                scores: 1,
                labels: 2
            })
        ));
        assert!(matches!(
            roc_auc(&[f64::NAN, 0.1], &[true, false]),
            Err(FeasibilityError::NonFinite { .. })
        ));
    }

    #[test]
    fn bad_parameters_are_named() {
        for (p, name) in [
            (FeasibilityParams::new().trees(0), "trees"),
            (FeasibilityParams::new().max_depth(0), "max_depth"),
            (
                FeasibilityParams::new().min_samples_leaf(0),
                "min_samples_leaf",
            ),
            (FeasibilityParams::new().holdout(1.0), "holdout"),
            (FeasibilityParams::new().holdout(f64::NAN), "holdout"),
        ] {
            assert!(
                matches!(p.forest(), Err(FeasibilityError::InvalidParameter { name: n, .. }) if n == name),
                "{name}"
            );
        }
    }
}
