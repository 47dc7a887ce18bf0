//! The fitted forest: training over trees in parallel and assembling the compact layout.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::data::Dataset;
use crate::error::{ForestError, Result};
use crate::eval::R2;
use crate::layout::{self, Block, LEAF, MAX_INDEX, Node};
use crate::observe::Observe;
use crate::pages;
use crate::params::{ForestValidParams, ParamGuard, ParamsV2};
use crate::tree::{GrownTree, Presorted, TreeSettings, grow};

/// The most features a forest takes (feature indices are stored in 31 bits).
pub const MAX_FEATURES: usize = MAX_INDEX;

/// A fitted multi-output random-forest regressor.
///
/// The prediction for a row is the mean over the trees of the leaf's output vector. Internal
/// nodes send `x[feature] as f32 <= threshold` left (scikit-learn's single-precision convention),
/// and are stored in a flat, depth-first, 16-byte-per-node layout shared by all trees, walked in
/// 32-byte two-level blocks when the forest has at most 256 features (see the crate docs);
/// [`Forest::predict_into`] walks several trees at a time without allocating.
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
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(try_from = "ForestFields")]
pub struct Forest {
    pub(crate) n_features: usize,
    pub(crate) n_outputs: usize,
    pub(crate) n_train: usize,
    pub(crate) feature_names: Option<Vec<String>>,
    pub(crate) target_names: Option<Vec<String>>,
    pub(crate) params: ForestValidParams,
    /// Each tree's root reference into `tables`.
    pub(crate) roots: Vec<u32>,
    pub(crate) tables: Tables,
    pub(crate) values: Vec<f64>,
    pub(crate) importances: Vec<f64>,
    pub(crate) oob: Option<R2>,
}

/// What the trees are walked in: two-level blocks, or the stored nodes themselves (forests of
/// more than 256 features, or nodes not in fitting's preorder).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Tables {
    /// Blocks (`roots` are block references), and the number of internal nodes they hold.
    Blocks {
        blocks: Vec<Block>,
        n_internal: usize,
    },
    /// Nodes (`roots` are node references).
    Nodes(Vec<Node>),
}

impl Tables {
    /// The bytes the blocks or nodes take.
    pub(crate) fn bytes(&self) -> usize {
        match self {
            Tables::Blocks { blocks, .. } => blocks.len() * size_of::<Block>(),
            Tables::Nodes(nodes) => nodes.len() * size_of::<Node>(),
        }
    }
}

/// A forest's serialized form: the fields of [`ForestFields`] in their order, the trees as nodes.
#[derive(Serialize)]
struct ForestOut<'a> {
    n_features: usize,
    n_outputs: usize,
    n_train: usize,
    feature_names: &'a Option<Vec<String>>,
    target_names: &'a Option<Vec<String>>,
    params: &'a ForestValidParams,
    roots: &'a [u32],
    nodes: &'a [Node],
    values: &'a [f64],
    importances: &'a [f64],
    oob: &'a Option<R2>,
}

impl Serialize for Forest {
    fn serialize<S: serde::Serializer>(
        &self,
        serializer: S,
    ) -> std::result::Result<S::Ok, S::Error> {
        let wide;
        let (roots, nodes) = match &self.tables {
            Tables::Nodes(nodes) => (&self.roots[..], &nodes[..]),
            Tables::Blocks { blocks, .. } => {
                wide = layout::from_blocks(blocks, &self.roots);
                (&wide.1[..], &wide.0[..])
            }
        };
        ForestOut {
            n_features: self.n_features,
            n_outputs: self.n_outputs,
            n_train: self.n_train,
            feature_names: &self.feature_names,
            target_names: &self.target_names,
            params: &self.params,
            roots,
            nodes,
            values: &self.values,
            importances: &self.importances,
            oob: &self.oob,
        }
        .serialize(serializer)
    }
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
    params: ForestValidParams,
    roots: Vec<u32>,
    nodes: Vec<Node>,
    values: Vec<f64>,
    importances: Vec<f64>,
    oob: Option<R2>,
}

/// The serialized fields of a format-2 model file, whose parameters predate `max_samples` and
/// `max_leaf_nodes` (read as `None`, which is what those forests were fitted with).
#[derive(Deserialize)]
pub(crate) struct ForestFieldsV2 {
    n_features: usize,
    n_outputs: usize,
    n_train: usize,
    feature_names: Option<Vec<String>>,
    target_names: Option<Vec<String>>,
    params: ParamsV2,
    roots: Vec<u32>,
    nodes: Vec<Node>,
    values: Vec<f64>,
    importances: Vec<f64>,
    oob: Option<R2>,
}

impl TryFrom<ForestFieldsV2> for ForestFields {
    type Error = ForestError;

    fn try_from(f: ForestFieldsV2) -> Result<ForestFields> {
        Ok(ForestFields {
            n_features: f.n_features,
            n_outputs: f.n_outputs,
            n_train: f.n_train,
            feature_names: f.feature_names,
            target_names: f.target_names,
            params: f.params.try_into()?,
            roots: f.roots,
            nodes: f.nodes,
            values: f.values,
            importances: f.importances,
            oob: f.oob,
        })
    }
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
            tables: Tables::Nodes(f.nodes),
            values: f.values,
            importances: f.importances,
            oob: f.oob,
        };
        forest.validate()?;
        Ok(forest.walkable())
    }
}

impl Forest {
    /// The forest as queries walk it: its nodes turned into blocks where they can be (see
    /// `layout`), the tables in allocations advised for huge pages (see `pages`).
    fn walkable(self) -> Forest {
        let Tables::Nodes(nodes) = &self.tables else {
            return self;
        };
        let (tables, roots) = match layout::to_blocks(nodes, &self.roots, self.n_features) {
            Some((blocks, roots)) => (
                Tables::Blocks {
                    blocks: pages::copy_of(&blocks),
                    n_internal: nodes.len() - 1,
                },
                roots,
            ),
            None => (Tables::Nodes(pages::copy_of(nodes)), self.roots.clone()),
        };
        Forest {
            roots,
            tables,
            values: pages::copy_of(&self.values),
            ..self
        }
    }

    /// Fits a forest to `data` with `params` (a [`crate::ForestParams`] builder, checked first,
    /// or checked [`ForestValidParams`]).
    ///
    /// Trees are grown in parallel with rayon (on a pool of `params.n_threads` threads when set);
    /// tree `i` draws its bootstrap and feature orders from the ChaCha8 stream `i` of the master
    /// seed, so any thread count gives the identical model.
    ///
    /// # Errors
    /// [`ForestError::InvalidParameter`] for bad parameters (also a `max_features` count above
    /// the feature count, or a `max_samples` count above the row count),
    /// [`ForestError::ThreadPool`] if the pool cannot be built, [`ForestError::TooLarge`] if the
    /// forest overflows the layout's 31-bit indices.
    pub fn fit(data: &Dataset, params: &impl ParamGuard) -> Result<Forest> {
        Self::fit_observed(data, params, &())
    }

    /// [`Forest::fit`], telling `observer` when the fit starts and as each tree is grown (from
    /// the worker threads; see [`Observe`]). The observer does not change the model; it may stop
    /// the fit ([`Observe::interrupted`], polled between trees and between nodes).
    ///
    /// # Errors
    /// As [`Forest::fit`], and [`ForestError::Interrupted`] when the observer stopped the fit.
    pub fn fit_observed(
        data: &Dataset,
        params: &impl ParamGuard,
        observer: &impl Observe,
    ) -> Result<Forest> {
        let params = params.check_ref()?;
        let max_features = params.max_features().resolve(data.n_features())?;
        if data.n_rows() > MAX_INDEX {
            return Err(ForestError::TooLarge {
                what: "training rows",
                found: data.n_rows(),
                max: MAX_INDEX,
            });
        }
        let n_draws = match params.max_samples() {
            Some(m) => m.resolve(data.n_rows())?,
            None => data.n_rows(),
        };
        let settings = TreeSettings {
            max_depth: params.max_depth().unwrap_or(usize::MAX),
            min_samples_split: params.min_samples_split(),
            min_samples_leaf: params.min_samples_leaf(),
            max_features,
            bootstrap: params.bootstrap(),
            n_draws,
            max_leaf_nodes: params.max_leaf_nodes(),
            min_split_gap: params.min_split_gap(),
            keep_in_bag: params.oob_score(),
        };
        let n_trees = params.n_trees();
        // Once the observer says stop, every worker sees it at its next node without asking the
        // observer again.
        let stop = AtomicBool::new(false);
        let stopped = || {
            stop.load(Ordering::Relaxed) || {
                let asked = observer.interrupted();
                if asked {
                    stop.store(true, Ordering::Relaxed);
                }
                asked
            }
        };
        let done = AtomicUsize::new(0);
        let interrupted = || ForestError::Interrupted {
            trees_done: done.load(Ordering::Relaxed),
            n_trees,
        };
        if stopped() {
            return Err(interrupted());
        }
        let pre = Presorted::new(data.x(), &stopped).ok_or_else(interrupted)?;
        let y = data.y().as_slice();
        let k = data.n_outputs();
        let seed = params.seed();
        observer.fit_started(n_trees);
        let grow_all = || {
            (0..n_trees)
                .into_par_iter()
                .map(|t| {
                    if stopped() {
                        return None;
                    }
                    let mut rng = ChaCha8Rng::seed_from_u64(seed);
                    rng.set_stream(t as u64);
                    let tree = grow(&pre, y, k, &settings, &mut rng, &stopped)?;
                    let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                    observer.tree_finished(d, n_trees);
                    Some(tree)
                })
                .collect::<Option<Vec<GrownTree>>>()
        };
        let trees = match params.n_threads() {
            Some(threads) => rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .map_err(|e| ForestError::ThreadPool {
                    threads,
                    message: e.to_string(),
                })?
                .install(grow_all),
            None => grow_all(),
        }
        .ok_or_else(interrupted)?;
        drop(pre);
        let (mut forest, in_bag) = assemble(data, params, trees)?;
        if params.oob_score() {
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
        match &self.tables {
            Tables::Blocks { n_internal, .. } => *n_internal,
            Tables::Nodes(nodes) => nodes.len() - 1,
        }
    }

    /// The total number of leaves (each tree has one more leaf than internal nodes).
    #[must_use]
    pub fn n_leaves(&self) -> usize {
        self.n_internal_nodes() + self.roots.len()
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
            + self.tables.bytes()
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
        for &root in &self.roots {
            self.walk_leaves(root, |d| deepest = deepest.max(d));
        }
        deepest
    }

    /// The number of leaves of each tree, in tree order (at most `max_leaf_nodes` each when it
    /// was set).
    #[must_use]
    pub fn tree_leaf_counts(&self) -> Vec<usize> {
        self.roots
            .iter()
            .map(|&root| {
                let mut leaves = 0;
                self.walk_leaves(root, |_| leaves += 1);
                leaves
            })
            .collect()
    }

    /// Calls `leaf` with the depth of every leaf of the tree with root `root`.
    fn walk_leaves(&self, root: u32, mut leaf: impl FnMut(usize)) {
        let mut stack = vec![(root, 0usize)];
        while let Some((r, d)) = stack.pop() {
            if r & LEAF != 0 {
                leaf(d);
                continue;
            }
            match &self.tables {
                Tables::Nodes(nodes) => {
                    let n = &nodes[r as usize];
                    stack.push((n.left, d + 1));
                    stack.push((n.right, d + 1));
                }
                Tables::Blocks { blocks, .. } => {
                    let b = &blocks[r as usize];
                    for side in 0..2 {
                        if b.child_is_leaf(side) {
                            stack.push((b.refs[2 * side], d + 1));
                        } else {
                            stack.push((b.refs[2 * side], d + 2));
                            stack.push((b.refs[2 * side + 1], d + 2));
                        }
                    }
                }
            }
        }
    }

    /// The parameters the forest was fitted with (the thread count is not recorded: `None`).
    #[must_use]
    pub fn params(&self) -> &ForestValidParams {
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
            c = match &self.tables {
                Tables::Nodes(nodes) => nodes[c as usize].child(row),
                Tables::Blocks { blocks, .. } => {
                    blocks[c as usize].child(|f, t| (row[f] as f32) <= t)
                }
            };
        }
        (c & !LEAF) as usize
    }
}

/// Concatenates grown trees into the forest layout, rebasing node and own-value references.
fn assemble(
    data: &Dataset,
    params: &ForestValidParams,
    trees: Vec<GrownTree>,
) -> Result<(Forest, Vec<Vec<u64>>)> {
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
    let mut values = Vec::with_capacity(total_rows * k);
    values.extend_from_slice(data.y().as_slice());
    let mut nodes = Vec::with_capacity(total_nodes + 1);
    nodes.push(Node::SENTINEL);
    let mut roots = Vec::with_capacity(trees.len());
    let mut importance_sum = vec![0.0; nf];
    let mut splitting_trees = 0usize;
    let mut in_bag = Vec::with_capacity(if params.oob_score() { trees.len() } else { 0 });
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
        if params.oob_score() {
            in_bag.push(tree.in_bag);
        }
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
        params: params.with_threads(None),
        roots,
        tables: Tables::Nodes(nodes),
        values,
        importances,
        oob: None,
    };
    Ok((forest.walkable(), in_bag))
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::data::Matrix;
    use crate::params::ForestParams;
    use crate::synthetic::regression_15x3;

    /// The same forest walked in its nodes rather than its blocks.
    fn in_nodes(f: &Forest) -> Forest {
        let Tables::Blocks { blocks, .. } = &f.tables else {
            panic!("a fitted forest of 15 features is walked in blocks");
        };
        let (nodes, roots) = layout::from_blocks(blocks, &f.roots);
        Forest {
            roots,
            tables: Tables::Nodes(nodes),
            ..f.clone()
        }
    }

    #[test]
    fn blocks_walk_as_the_nodes_do() {
        let data = regression_15x3(3000, 4).unwrap();
        let f = ForestParams::new()
            .n_trees(12)
            .seed(2)
            .oob_score(true)
            .fit(&data)
            .unwrap();
        let wide = in_nodes(&f);
        assert_eq!(f.n_internal_nodes(), wide.n_internal_nodes());
        assert_eq!(f.n_leaves(), wide.n_leaves());
        assert_eq!(f.max_tree_depth(), wide.max_tree_depth());
        assert!(f.max_tree_depth() > 10);
        let test = regression_15x3(400, 5).unwrap();
        assert_eq!(
            f.predict(test.x()).unwrap(),
            wide.predict(test.x()).unwrap()
        );
        for row in test.x().iter_rows() {
            assert_eq!(f.predict_row(row).unwrap(), wide.predict_row(row).unwrap());
            for (&a, &b) in f.roots.iter().zip(&wide.roots) {
                assert_eq!(f.leaf_row(a, row), wide.leaf_row(b, row));
            }
        }
        // The file holds the nodes: both give the same bytes, which load back into blocks.
        let bytes = f.to_bytes().unwrap();
        assert_eq!(bytes, wide.to_bytes().unwrap());
        let back = Forest::from_bytes(&bytes).unwrap();
        assert!(matches!(back.tables, Tables::Blocks { .. }));
        assert_eq!(back, f);
    }

    #[test]
    fn more_than_256_features_walk_the_nodes() {
        let (n, nf) = (60, 300);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let x: Vec<f64> = (0..n * nf).map(|_| rng.random_range(-1.0..1.0)).collect();
        // The target depends on feature 299, beyond a byte.
        let y: Vec<f64> = x.chunks(nf).map(|r| r[299] + 0.1 * r[3]).collect();
        let data = Dataset::new(
            Matrix::new(n, nf, x).unwrap(),
            Matrix::new(n, 1, y).unwrap(),
        )
        .unwrap();
        let f = ForestParams::new().n_trees(4).fit(&data).unwrap();
        assert!(matches!(f.tables, Tables::Nodes(_)));
        assert!(f.feature_importances()[299] > 0.5);
        let batch = f.predict(data.x()).unwrap();
        for (i, row) in data.x().iter_rows().enumerate() {
            let one = f.predict_row(row).unwrap();
            assert_eq!(one[0].to_bits(), batch.get(i, 0).unwrap().to_bits());
        }
        let back = Forest::from_bytes(&f.to_bytes().unwrap()).unwrap();
        assert_eq!(back, f);
    }

    #[test]
    fn nodes_out_of_fitting_order_stay_nodes() {
        let leaf = |r: u32| LEAF | r;
        let node = |left, right| Node {
            threshold: 0.5,
            feature: 0,
            left,
            right,
        };
        // Root 1's children are 2 and 4: node 3 lies between them, unreachable, so blocks could
        // not give these nodes back.
        let nodes = [
            Node::SENTINEL,
            node(2, 4),
            node(leaf(0), leaf(1)),
            node(leaf(0), leaf(1)),
            node(leaf(1), leaf(0)),
        ];
        assert!(layout::to_blocks(&nodes, &[1], 1).is_none());
        // Without the stray node they can.
        let nodes = [
            Node::SENTINEL,
            node(2, 3),
            node(leaf(0), leaf(1)),
            node(leaf(1), leaf(0)),
        ];
        let (blocks, roots) = layout::to_blocks(&nodes, &[1, leaf(1)], 1).unwrap();
        assert_eq!(roots, [1, leaf(1)]);
        assert_eq!(blocks.len(), 2);
        assert_eq!(
            layout::from_blocks(&blocks, &roots),
            (nodes.to_vec(), vec![1, leaf(1)])
        );
    }
}
