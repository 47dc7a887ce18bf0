//! The fitted forest: training over trees in parallel and assembling the compact layout.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::data::Dataset;
use crate::error::{ForestError, Result};
use crate::eval::R2;
use crate::layout::{LEAF, MAX_INDEX, Node};
use crate::pages;
use crate::params::ForestParams;
use crate::tree::{GrownTree, Presorted, TreeSettings, grow};

/// The most features a forest takes (feature indices are stored in 31 bits).
pub const MAX_FEATURES: usize = MAX_INDEX;

/// A fitted multi-output random-forest regressor.
///
/// The prediction for a row is the mean over the trees of the leaf's output vector. Internal
/// nodes send `x[feature] as f32 <= threshold` left (scikit-learn's single-precision convention),
/// and are stored in a flat, depth-first, 16-byte-per-node layout shared by all trees (see the
/// crate docs), which [`Forest::predict_into`] walks several trees at a time without allocating.
///
/// # Example
/// ```
/// use forest::{Dataset, ForestParams, Matrix};
/// let rows: Vec<[f64; 2]> = (0..200).map(|i| [i as f64 / 200.0, (i % 7) as f64]).collect();
/// let targets: Vec<[f64; 1]> = rows.iter().map(|r| [3.0 * r[0]]).collect();
/// let data = Dataset::new(Matrix::from_rows(&rows)?, Matrix::from_rows(&targets)?)?;
/// let forest = ForestParams::new().n_trees(20).seed(1).fit(&data)?;
/// let mut out = [0.0];
/// forest.predict_into(&[0.5, 3.0], &mut out)?;
/// assert!((out[0] - 1.5).abs() < 0.1);
/// # Ok::<(), forest::ForestError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ForestFields")]
pub struct Forest {
    pub(crate) n_features: usize,
    pub(crate) n_outputs: usize,
    pub(crate) n_train: usize,
    pub(crate) feature_names: Option<Vec<String>>,
    pub(crate) target_names: Option<Vec<String>>,
    pub(crate) params: ForestParams,
    pub(crate) roots: Vec<u32>,
    pub(crate) nodes: Vec<Node>,
    pub(crate) values: Vec<f64>,
    pub(crate) importances: Vec<f64>,
    pub(crate) oob: Option<R2>,
}

/// The serialized fields of a [`Forest`]: deserializing goes through them and
/// [`Forest::validate`], so no deserializer (bincode, JSON, …) can produce a forest whose walks
/// could loop or index out of bounds.
#[derive(Debug, Deserialize)]
pub(crate) struct ForestFields {
    n_features: usize,
    n_outputs: usize,
    n_train: usize,
    feature_names: Option<Vec<String>>,
    target_names: Option<Vec<String>>,
    params: ForestParams,
    roots: Vec<u32>,
    nodes: Vec<Node>,
    values: Vec<f64>,
    importances: Vec<f64>,
    oob: Option<R2>,
}

impl TryFrom<ForestFields> for Forest {
    type Error = ForestError;

    fn try_from(f: ForestFields) -> Result<Forest> {
        let forest = Forest {
            n_features: f.n_features,
            n_outputs: f.n_outputs,
            n_train: f.n_train,
            feature_names: f.feature_names,
            target_names: f.target_names,
            params: f.params,
            roots: f.roots,
            nodes: f.nodes,
            values: f.values,
            importances: f.importances,
            oob: f.oob,
        };
        forest.validate()?;
        Ok(forest.on_huge_pages())
    }
}

impl Forest {
    /// Moves the node and value tables of a decoded forest to allocations advised for huge pages
    /// (see `pages`; a fitted forest allocates them so in the first place).
    fn on_huge_pages(self) -> Forest {
        Forest {
            nodes: pages::copy_of(&self.nodes),
            values: pages::copy_of(&self.values),
            ..self
        }
    }

    /// Fits a forest to `data` with `params` (the same as [`ForestParams::fit`]).
    ///
    /// Trees are grown in parallel with rayon (on a pool of `params.n_threads` threads when set);
    /// tree `i` draws its bootstrap and feature orders from the ChaCha8 stream `i` of the master
    /// seed, so any thread count gives the identical model.
    ///
    /// # Errors
    /// [`ForestError::InvalidParameter`] for bad parameters, [`ForestError::ThreadPool`] if the
    /// pool cannot be built, [`ForestError::TooLarge`] if the forest overflows the layout's
    /// 31-bit indices.
    pub fn fit(data: &Dataset, params: &ForestParams) -> Result<Forest> {
        params.validate()?;
        let max_features = params.max_features.resolve(data.n_features())?;
        if data.n_rows() > MAX_INDEX {
            return Err(ForestError::TooLarge {
                what: "training rows",
                found: data.n_rows(),
                max: MAX_INDEX,
            });
        }
        let settings = TreeSettings {
            max_depth: params.max_depth.unwrap_or(usize::MAX),
            min_samples_split: params.min_samples_split,
            min_samples_leaf: params.min_samples_leaf,
            max_features,
            bootstrap: params.bootstrap,
            min_split_gap: params.min_split_gap,
        };
        let pre = Presorted::new(data.x());
        let y = data.y().as_slice();
        let k = data.n_outputs();
        let seed = params.seed;
        let grow_all = || {
            (0..params.n_trees)
                .into_par_iter()
                .map(|t| {
                    let mut rng = ChaCha8Rng::seed_from_u64(seed);
                    rng.set_stream(t as u64);
                    grow(&pre, y, k, &settings, &mut rng)
                })
                .collect::<Vec<GrownTree>>()
        };
        let trees = match params.n_threads {
            Some(threads) => rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .map_err(|e| ForestError::ThreadPool {
                    threads,
                    message: e.to_string(),
                })?
                .install(grow_all),
            None => grow_all(),
        };
        drop(pre);
        let (mut forest, in_bag) = assemble(data, params, trees)?;
        if params.oob_score {
            forest.oob = crate::eval::oob_r2(&forest, &in_bag, data);
        }
        Ok(forest)
    }

    /// The number of features a row must have.
    #[must_use]
    pub fn n_features(&self) -> usize {
        self.n_features
    }

    /// The number of outputs of a prediction.
    #[must_use]
    pub fn n_outputs(&self) -> usize {
        self.n_outputs
    }

    /// The number of trees.
    #[must_use]
    pub fn n_trees(&self) -> usize {
        self.roots.len()
    }

    /// The number of training rows.
    #[must_use]
    pub fn n_train_rows(&self) -> usize {
        self.n_train
    }

    /// The total number of internal (split) nodes.
    #[must_use]
    pub fn n_internal_nodes(&self) -> usize {
        self.nodes.len() - 1
    }

    /// The total number of leaves (each tree has one more leaf than internal nodes).
    #[must_use]
    pub fn n_leaves(&self) -> usize {
        self.nodes.len() - 1 + self.roots.len()
    }

    /// The rows of the leaf value table (training targets first, then multi-sample leaf means).
    #[must_use]
    pub fn n_value_rows(&self) -> usize {
        self.values.len() / self.n_outputs
    }

    /// The bytes the forest's tables take in memory (nodes, values, roots, importances, names).
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        let names = |n: &Option<Vec<String>>| {
            n.as_ref()
                .map_or(0, |v| v.iter().map(|s| s.len() + size_of::<String>()).sum())
        };
        size_of::<Self>()
            + self.nodes.len() * size_of::<Node>()
            + self.values.len() * size_of::<f64>()
            + self.roots.len() * size_of::<u32>()
            + self.importances.len() * size_of::<f64>()
            + names(&self.feature_names)
            + names(&self.target_names)
    }

    /// The depth of the deepest leaf over all trees (a single-leaf tree has depth 0).
    #[must_use]
    pub fn max_tree_depth(&self) -> usize {
        let mut deepest = 0;
        let mut stack = Vec::new();
        for &root in &self.roots {
            stack.push((root, 0usize));
            while let Some((r, d)) = stack.pop() {
                if r & LEAF != 0 {
                    deepest = deepest.max(d);
                } else {
                    let n = &self.nodes[r as usize];
                    stack.push((n.left, d + 1));
                    stack.push((n.right, d + 1));
                }
            }
        }
        deepest
    }

    /// The parameters the forest was fitted with (the thread count is not recorded: `None`).
    pub fn params(&self) -> &ForestParams {
        &self.params
    }

    /// The feature names of the training set, if it had them.
    #[must_use]
    pub fn feature_names(&self) -> Option<&[String]> {
        self.feature_names.as_deref()
    }

    /// The target names of the training set, if it had them.
    #[must_use]
    pub fn target_names(&self) -> Option<&[String]> {
        self.target_names.as_deref()
    }

    /// Impurity-based feature importances, as scikit-learn's `feature_importances_`: each tree's
    /// weighted impurity decreases per feature, divided by the root weight and normalised to sum
    /// 1; the mean over trees that split at all, normalised to sum 1 (all zero if none split).
    #[must_use]
    pub fn feature_importances(&self) -> &[f64] {
        &self.importances
    }

    /// The out-of-bag R² computed while fitting, when `oob_score` was on and some row was out of
    /// bag. Rows in every tree's bootstrap are left out of it.
    #[must_use]
    pub fn oob_r2(&self) -> Option<&R2> {
        self.oob.as_ref()
    }

    /// The value-table row of the leaf that `row` reaches in the tree with root `root`.
    #[inline]
    pub(crate) fn leaf_row(&self, root: u32, row: &[f64]) -> usize {
        let mut c = root;
        while c & LEAF == 0 {
            c = self.nodes[c as usize].child(row);
        }
        (c & !LEAF) as usize
    }
}

/// Concatenates grown trees into the forest layout, rebasing node and own-value references.
fn assemble(
    data: &Dataset,
    params: &ForestParams,
    trees: Vec<GrownTree>,
) -> Result<(Forest, Vec<Vec<bool>>)> {
    let n_train = data.n_rows();
    let k = data.n_outputs();
    let nf = data.n_features();
    let total_nodes: usize = trees.iter().map(|t| t.nodes.len()).sum();
    if total_nodes >= MAX_INDEX {
        return Err(ForestError::TooLarge {
            what: "internal nodes",
            found: total_nodes,
            max: MAX_INDEX,
        });
    }
    let total_rows = n_train + trees.iter().map(|t| t.own_values.len() / k).sum::<usize>();
    if total_rows > MAX_INDEX {
        return Err(ForestError::TooLarge {
            what: "leaf value rows",
            found: total_rows,
            max: MAX_INDEX,
        });
    }
    let mut values = pages::with_capacity(total_rows * k);
    values.extend_from_slice(data.y().as_slice());
    let mut nodes = pages::with_capacity(total_nodes + 1);
    nodes.push(Node::SENTINEL);
    let mut roots = Vec::with_capacity(trees.len());
    let mut importance_sum = vec![0.0; nf];
    let mut splitting_trees = 0usize;
    let mut in_bag = Vec::with_capacity(trees.len());
    for tree in trees {
        // Bounded by the checks above: both offsets fit in 31 bits.
        let node_off = nodes.len() as u32;
        let value_off = (values.len() / k - n_train) as u32;
        let fix = |r: u32| {
            if r & LEAF == 0 {
                r + node_off
            } else if ((r & !LEAF) as usize) < n_train {
                r
            } else {
                r + value_off
            }
        };
        roots.push(fix(tree.root));
        nodes.extend(tree.nodes.iter().map(|n| Node {
            left: fix(n.left),
            right: fix(n.right),
            ..*n
        }));
        values.extend_from_slice(&tree.own_values);
        if !tree.nodes.is_empty() {
            splitting_trees += 1;
            let mut imp: Vec<f64> = tree
                .importance
                .iter()
                .map(|v| v / tree.root_weight)
                .collect();
            let s: f64 = imp.iter().sum();
            if s > 0.0 {
                imp.iter_mut().for_each(|v| *v /= s);
            }
            importance_sum
                .iter_mut()
                .zip(&imp)
                .for_each(|(a, b)| *a += b);
        }
        in_bag.push(tree.in_bag);
    }
    let mut importances = vec![0.0; nf];
    if splitting_trees > 0 {
        let mean: Vec<f64> = importance_sum
            .iter()
            .map(|v| v / splitting_trees as f64)
            .collect();
        let s: f64 = mean.iter().sum();
        if s > 0.0 {
            importances = mean.iter().map(|v| v / s).collect();
        }
    }
    let forest = Forest {
        n_features: nf,
        n_outputs: k,
        n_train,
        feature_names: data.feature_names().map(<[String]>::to_vec),
        target_names: data.target_names().map(<[String]>::to_vec),
        // The thread count does not shape the model: it is not recorded.
        params: params.clone().n_threads(None),
        roots,
        nodes,
        values,
        importances,
        oob: None,
    };
    Ok((forest, in_bag))
}
