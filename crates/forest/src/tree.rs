//! Growing one tree: scikit-learn's best splitter with the multi-output squared-error criterion,
//! on presorted feature columns that are stably re-partitioned at every split, depth first or,
//! with a leaf limit, best first.
//!
//! The tree works on the distinct samples of its bootstrap (weight = times drawn), so the
//! sample-count rules (`min_samples_split`, `min_samples_leaf`) count distinct samples, as
//! scikit-learn's do.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::data::Matrix;
use crate::layout::{LEAF, Node};

/// The training features in single precision, each column sorted by value (ties by row) as
/// `(value, row)` entries, feature-major: sorted once per forest, filtered per tree.
#[derive(Debug)]
pub(crate) struct Presorted {
    n: usize,
    n_features: usize,
    sorted: Vec<Entry>,
}

impl Presorted {
    /// Presorts the columns of `x`; the caller has checked that `x` fits `f32` and `u32` indices.
    /// `None` when `stop` says so (polled between columns).
    pub(crate) fn new(x: &Matrix, stop: &dyn Fn() -> bool) -> Option<Self> {
        let (n, nf) = (x.rows(), x.cols());
        let mut sorted = Vec::with_capacity(n * nf);
        let mut col: Vec<Entry> = Vec::with_capacity(n);
        for f in 0..nf {
            if stop() {
                return None;
            }
            col.clear();
            col.extend(x.iter_rows().enumerate().map(|(i, row)| Entry {
                v: row[f] as f32,
                s: i as u32,
            }));
            col.sort_by(|a, b| a.v.total_cmp(&b.v));
            sorted.extend_from_slice(&col);
        }
        Some(Self {
            n,
            n_features: nf,
            sorted,
        })
    }
}

/// The per-tree settings resolved from [`ForestParams`](crate::ForestParams).
#[derive(Debug, Clone, Copy)]
pub(crate) struct TreeSettings {
    pub(crate) max_depth: usize,
    pub(crate) min_samples_split: usize,
    pub(crate) min_samples_leaf: usize,
    pub(crate) max_features: usize,
    pub(crate) bootstrap: bool,
    /// Bootstrap draws per tree (scikit-learn's resolved `max_samples`; used with `bootstrap`).
    pub(crate) n_draws: usize,
    /// Best-first growth up to this many leaves (`None`: depth first, unlimited).
    pub(crate) max_leaf_nodes: Option<usize>,
    /// Adjacent values closer than this are not split between, and a feature whose range in a
    /// node is within it is constant there (scikit-learn's `FEATURE_THRESHOLD`).
    pub(crate) min_split_gap: f64,
    /// Whether the tree records which rows it saw (for the out-of-bag score).
    pub(crate) keep_in_bag: bool,
}

/// A grown tree in the compact layout with tree-local indices.
///
/// Child references are either a local internal-node index or `LEAF | v`, where a value row
/// `v < n_train` is training row `v`'s target (a leaf holding one distinct sample predicts exactly
/// that sample's target) and `v = n_train + j` is row `j` of `own_values`.
#[derive(Debug)]
pub(crate) struct GrownTree {
    pub(crate) nodes: Vec<Node>,
    pub(crate) root: u32,
    pub(crate) own_values: Vec<f64>,
    /// Σ over the tree's splits on each feature of W·impurity − W_L·impurity_L − W_R·impurity_R.
    pub(crate) importance: Vec<f64>,
    /// The root's weighted sample count.
    pub(crate) root_weight: f64,
    /// Which training rows the tree saw, a bit per row (bit `i % 64` of word `i / 64`); empty
    /// unless `keep_in_bag` (n bits per tree is the most memory a tree's bookkeeping takes).
    pub(crate) in_bag: Vec<u64>,
}

#[derive(Debug, Clone, Copy)]
struct Entry {
    v: f32,
    s: u32,
}

#[derive(Debug, Clone, Copy)]
struct Task {
    start: usize,
    end: usize,
    depth: usize,
    parent: usize,
    is_left: bool,
    n_constants: usize,
}

#[derive(Debug, Clone, Copy)]
enum Kind {
    Internal {
        feature: u32,
        threshold: f32,
        left: usize,
        right: usize,
    },
    Leaf {
        value: u32,
    },
}

#[derive(Debug, Clone, Copy)]
struct BuildNode {
    kind: Kind,
    weight: f64,
    impurity: f64,
}

/// The best split of one feature's sorted segment: (count going left, threshold).
type ScanFn = fn(&[Entry], &[f64], &[f64], f64, usize, f64, &mut f64) -> Option<(usize, f32)>;

const NONE: usize = usize::MAX;

/// A found split of a node: its feature and threshold, where its samples were partitioned
/// (`pos`: the first right sample) and the constant-feature count its children start from.
#[derive(Debug, Clone, Copy)]
struct Split {
    feature: u32,
    threshold: f32,
    pos: usize,
    n_constants: usize,
}

/// A node evaluated (its sums, impurity and best split, its samples partitioned if it splits).
#[derive(Debug, Clone, Copy)]
struct Eval {
    n_node: usize,
    w_node: f64,
    sq: f64,
    impurity: f64,
    split: Option<Split>,
}

/// A node waiting in the best-first frontier, with its weighted impurity decrease.
#[derive(Debug)]
struct Record {
    task: Task,
    eval: Eval,
    total: Vec<f64>,
    improvement: f64,
    seq: usize,
}

impl PartialEq for Record {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other).is_eq()
    }
}
impl Eq for Record {}
impl PartialOrd for Record {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Record {
    /// The larger decrease first; of equal ones, the node added first.
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.improvement
            .total_cmp(&other.improvement)
            .then(other.seq.cmp(&self.seq))
    }
}

/// One tree's working state: its distinct samples' statistics, the per-feature sorted segments
/// and the growing nodes.
struct Builder<'a> {
    s: &'a TreeSettings,
    n: usize,
    nf: usize,
    k: usize,
    m: usize,
    stride: usize,
    rows: Vec<u32>,
    stats: Vec<f64>,
    wsq: Vec<f64>,
    entries: Vec<Entry>,
    scan: ScanFn,
    samples: Vec<u32>,
    goes_left: Vec<bool>,
    scratch: Vec<Entry>,
    scratch_s: Vec<u32>,
    features: Vec<usize>,
    constant_features: Vec<usize>,
    total: Vec<f64>,
    own_values: Vec<f64>,
    bnodes: Vec<BuildNode>,
}

impl Builder<'_> {
    /// Sums the node's samples into `self.total`, decides whether it is a leaf and, if not,
    /// searches its best split (scikit-learn's feature draw) and partitions its samples.
    fn evaluate(&mut self, t: &Task, rng: &mut ChaCha8Rng) -> Eval {
        let (s, k, m, nf, stride) = (self.s, self.k, self.m, self.nf, self.stride);
        let n_node = t.end - t.start;
        self.total.fill(0.0);
        let mut w_node = 0.0;
        let mut sq = 0.0;
        for &l in &self.samples[t.start..t.end] {
            let st = &self.stats[l as usize * stride..(l as usize + 1) * stride];
            for (t, v) in self.total.iter_mut().zip(&st[..k]) {
                *t += v;
            }
            w_node += st[k];
            sq += self.wsq[l as usize];
        }
        let mut impurity = sq / w_node;
        for &tk in &self.total {
            impurity -= (tk / w_node) * (tk / w_node);
        }
        impurity /= k as f64;

        let is_leaf = t.depth >= s.max_depth
            || n_node < s.min_samples_split
            || n_node < 2 * s.min_samples_leaf
            || impurity <= f64::EPSILON;
        let mut eval = Eval {
            n_node,
            w_node,
            sq,
            impurity,
            split: None,
        };
        if is_leaf {
            return eval;
        }
        // scikit-learn's Fisher-Yates feature draw with constant-feature tracking.
        let features = &mut self.features;
        let entries = &self.entries;
        let n_known = t.n_constants;
        let mut f_i = nf;
        let (mut n_found, mut n_drawn, mut n_visited) = (0, 0, 0);
        let mut n_total = n_known;
        let mut best_proxy = f64::NEG_INFINITY;
        let mut best: Option<(usize, usize, f32)> = None;
        while f_i > n_total && (n_visited < s.max_features || n_visited <= n_found + n_drawn) {
            n_visited += 1;
            let mut f_j = rng.random_range(n_drawn..f_i - n_found);
            if f_j < n_known {
                features.swap(n_drawn, f_j);
                n_drawn += 1;
                continue;
            }
            f_j += n_found;
            let feat = features[f_j];
            let seg = &entries[feat * m + t.start..feat * m + t.end];
            if f64::from(seg[n_node - 1].v) <= f64::from(seg[0].v) + s.min_split_gap {
                features.swap(f_j, n_total);
                n_found += 1;
                n_total += 1;
                continue;
            }
            f_i -= 1;
            features.swap(f_i, f_j);
            if let Some((n_left, thr)) = (self.scan)(
                seg,
                &self.stats,
                &self.total,
                w_node,
                s.min_samples_leaf,
                s.min_split_gap,
                &mut best_proxy,
            ) {
                best = Some((feat, n_left, thr));
            }
        }
        features[..n_known].copy_from_slice(&self.constant_features[..n_known]);
        self.constant_features[n_known..n_known + n_found]
            .copy_from_slice(&features[n_known..n_known + n_found]);
        let Some((feat, n_left, threshold)) = best else {
            return eval;
        };
        let best_seg = &self.entries[feat * m + t.start..feat * m + t.end];
        for (i, e) in best_seg.iter().enumerate() {
            self.goes_left[e.s as usize] = i < n_left;
        }
        for &f in &self.features[n_total..] {
            if f == feat {
                continue;
            }
            let seg = &mut self.entries[f * m + t.start..f * m + t.end];
            partition(seg, &self.goes_left, &mut self.scratch, |e| e.s);
        }
        partition(
            &mut self.samples[t.start..t.end],
            &self.goes_left,
            &mut self.scratch_s,
            |s| *s,
        );
        eval.split = Some(Split {
            feature: feat as u32,
            threshold,
            pos: t.start + n_left,
            n_constants: n_total,
        });
        eval
    }

    /// W·impurity − W_L·impurity_L − W_R·impurity_R of an evaluated node's split (its samples
    /// are partitioned; `self.total` holds its sums): the quantity best-first growth ranks
    /// nodes by (scikit-learn's `impurity_improvement` times the constant root weight).
    fn improvement(&self, t: &Task, e: &Eval, total: &[f64]) -> f64 {
        let Some(sp) = e.split else {
            return 0.0;
        };
        let (k, stride) = (self.k, self.stride);
        let mut left = vec![0.0; k];
        let (mut wl, mut sql) = (0.0, 0.0);
        for &l in &self.samples[t.start..sp.pos] {
            let st = &self.stats[l as usize * stride..(l as usize + 1) * stride];
            for (t, v) in left.iter_mut().zip(&st[..k]) {
                *t += v;
            }
            wl += st[k];
            sql += self.wsq[l as usize];
        }
        let (wr, sqr) = (e.w_node - wl, e.sq - sql);
        let (mut il, mut ir) = (sql / wl, sqr / wr);
        for j in 0..k {
            let r = total[j] - left[j];
            il -= (left[j] / wl) * (left[j] / wl);
            ir -= (r / wr) * (r / wr);
        }
        e.w_node * e.impurity - (wl * il + wr * ir) / k as f64
    }

    /// Records node `id` as its parent's child.
    fn link(&mut self, t: &Task, id: usize) {
        if t.parent != NONE {
            if let Kind::Internal { left, right, .. } = &mut self.bnodes[t.parent].kind {
                if t.is_left {
                    *left = id;
                } else {
                    *right = id;
                }
            }
        }
    }

    /// Adds a leaf for the evaluated node `t` with sums `total`.
    fn leaf(&mut self, t: &Task, e: &Eval, total: &[f64]) {
        let id = self.bnodes.len();
        self.link(t, id);
        let value = if e.n_node == 1 {
            self.rows[self.samples[t.start] as usize]
        } else {
            let row = (self.n + self.own_values.len() / self.k) as u32;
            self.own_values.extend(total.iter().map(|s| s / e.w_node));
            row
        };
        self.bnodes.push(BuildNode {
            kind: Kind::Leaf { value },
            weight: e.w_node,
            impurity: e.impurity,
        });
    }

    /// Adds an internal node for the evaluated node `t` and returns its children's tasks
    /// (left, right).
    fn internal(&mut self, t: &Task, e: &Eval, sp: Split) -> (Task, Task) {
        let id = self.bnodes.len();
        self.link(t, id);
        self.bnodes.push(BuildNode {
            kind: Kind::Internal {
                feature: sp.feature,
                threshold: sp.threshold,
                left: NONE,
                right: NONE,
            },
            weight: e.w_node,
            impurity: e.impurity,
        });
        let child = |start, end, is_left| Task {
            start,
            end,
            depth: t.depth + 1,
            parent: id,
            is_left,
            n_constants: sp.n_constants,
        };
        (child(t.start, sp.pos, true), child(sp.pos, t.end, false))
    }

    /// Depth first, left subtree before right (scikit-learn's `DepthFirstTreeBuilder`); `false`
    /// when `stop` said so (polled before every node).
    fn depth_first(&mut self, root: Task, rng: &mut ChaCha8Rng, stop: &dyn Fn() -> bool) -> bool {
        let mut stack = vec![root];
        while let Some(t) = stack.pop() {
            if stop() {
                return false;
            }
            let e = self.evaluate(&t, rng);
            match e.split {
                Some(sp) => {
                    let (left, right) = self.internal(&t, &e, sp);
                    stack.push(right);
                    stack.push(left);
                }
                None => {
                    let total = std::mem::take(&mut self.total);
                    self.leaf(&t, &e, &total);
                    self.total = total;
                }
            }
        }
        true
    }

    /// Best first (scikit-learn's `BestFirstTreeBuilder`): every node is evaluated (its split
    /// found) when it is added, left child before right; the frontier node whose split
    /// decreases the weighted impurity most is split next, while the tree has fewer than
    /// `max_leaves` leaves; the rest become leaves. `false` when `stop` said so (polled before
    /// every split).
    fn best_first(
        &mut self,
        root: Task,
        max_leaves: usize,
        rng: &mut ChaCha8Rng,
        stop: &dyn Fn() -> bool,
    ) -> bool {
        let mut frontier = std::collections::BinaryHeap::new();
        let mut seq = 0;
        let mut add =
            |b: &mut Self, t: Task, frontier: &mut std::collections::BinaryHeap<Record>| {
                let eval = b.evaluate(&t, rng);
                let total = b.total.clone();
                let improvement = b.improvement(&t, &eval, &total);
                frontier.push(Record {
                    task: t,
                    eval,
                    total,
                    improvement,
                    seq,
                });
                seq += 1;
            };
        add(self, root, &mut frontier);
        let mut splits_left = max_leaves - 1;
        while let Some(r) = frontier.pop() {
            if stop() {
                return false;
            }
            match r.eval.split {
                Some(sp) if splits_left > 0 => {
                    splits_left -= 1;
                    let (left, right) = self.internal(&r.task, &r.eval, sp);
                    add(self, left, &mut frontier);
                    add(self, right, &mut frontier);
                }
                _ => self.leaf(&r.task, &r.eval, &r.total),
            }
        }
        true
    }
}

/// Grows one tree on the presorted features and row-major targets `y` (`n × k`); `None` when
/// `stop` says so (polled before every node).
pub(crate) fn grow(
    pre: &Presorted,
    y: &[f64],
    k: usize,
    s: &TreeSettings,
    rng: &mut ChaCha8Rng,
    stop: &dyn Fn() -> bool,
) -> Option<GrownTree> {
    let (n, nf) = (pre.n, pre.n_features);
    let mut counts = vec![0u32; n];
    if s.bootstrap {
        for _ in 0..s.n_draws {
            counts[rng.random_range(0..n)] += 1;
        }
    } else {
        counts.fill(1);
    }
    let mut local_of = vec![u32::MAX; n];
    let mut rows: Vec<u32> = Vec::new();
    for (i, &c) in counts.iter().enumerate() {
        if c > 0 {
            local_of[i] = rows.len() as u32;
            rows.push(i as u32);
        }
    }
    let m = rows.len();
    let stride = k + 1;
    // stats[l·(k+1) ..] = (w·y_0, …, w·y_{k-1}, w); wsq[l] = w·Σ_k y_k².
    let mut stats = vec![0.0; m * stride];
    let mut wsq = vec![0.0; m];
    for (l, &r) in rows.iter().enumerate() {
        let r = r as usize;
        let w = f64::from(counts[r]);
        let yr = &y[r * k..(r + 1) * k];
        for j in 0..k {
            stats[l * stride + j] = w * yr[j];
        }
        stats[l * stride + k] = w;
        wsq[l] = w * yr.iter().map(|v| v * v).sum::<f64>();
    }
    // Each feature's sorted column, filtered to the tree's rows (branch-free: every entry is
    // written, the cursor advances for drawn rows; one slot of slack for the last write).
    let mut entries = vec![Entry { v: 0.0, s: 0 }; nf * m + 1];
    for f in 0..nf {
        let mut w = f * m;
        for e in &pre.sorted[f * n..(f + 1) * n] {
            let l = local_of[e.s as usize];
            entries[w] = Entry { v: e.v, s: l };
            w += usize::from(l != u32::MAX);
        }
    }
    entries.truncate(nf * m);
    drop(local_of);
    let scan: ScanFn = match k {
        1 => scan_fixed::<1>,
        2 => scan_fixed::<2>,
        3 => scan_fixed::<3>,
        4 => scan_fixed::<4>,
        5 => scan_fixed::<5>,
        6 => scan_fixed::<6>,
        _ => scan_dyn,
    };
    let mut b = Builder {
        s,
        n,
        nf,
        k,
        m,
        stride,
        rows,
        stats,
        wsq,
        entries,
        scan,
        samples: (0..m as u32).collect(),
        goes_left: vec![false; m],
        scratch: Vec::with_capacity(m),
        scratch_s: Vec::with_capacity(m),
        features: (0..nf).collect(),
        constant_features: vec![0; nf],
        total: vec![0.0; k],
        own_values: Vec::new(),
        bnodes: Vec::new(),
    };
    let root = Task {
        start: 0,
        end: m,
        depth: 0,
        parent: NONE,
        is_left: false,
        n_constants: 0,
    };
    let grown = match s.max_leaf_nodes {
        Some(max_leaves) => b.best_first(root, max_leaves, rng, stop),
        None => b.depth_first(root, rng, stop),
    };
    grown.then(|| finish(b.bnodes, b.own_values, nf, &counts, s.keep_in_bag))
}

/// Converts the build nodes to compact nodes and sums the impurity decreases.
///
/// The compact nodes are in preorder with the heavier child (more training weight, so the one a
/// query most likely takes) visited first: it is the next node, usually in the same cache line.
fn finish(
    bnodes: Vec<BuildNode>,
    own_values: Vec<f64>,
    nf: usize,
    counts: &[u32],
    keep_in_bag: bool,
) -> GrownTree {
    let mut compact_index = vec![0u32; bnodes.len()];
    let mut order: Vec<usize> = Vec::with_capacity(bnodes.len() / 2 + 1);
    let mut stack = vec![0usize];
    while let Some(i) = stack.pop() {
        if let Kind::Internal { left, right, .. } = bnodes[i].kind {
            compact_index[i] = order.len() as u32;
            order.push(i);
            if bnodes[right].weight > bnodes[left].weight {
                stack.push(left);
                stack.push(right);
            } else {
                stack.push(right);
                stack.push(left);
            }
        }
    }
    let reference = |i: usize| match bnodes[i].kind {
        Kind::Internal { .. } => compact_index[i],
        Kind::Leaf { value } => LEAF | value,
    };
    let mut nodes = Vec::with_capacity(order.len());
    for &i in &order {
        if let Kind::Internal {
            feature,
            threshold,
            left,
            right,
        } = bnodes[i].kind
        {
            nodes.push(Node {
                threshold,
                feature,
                left: reference(left),
                right: reference(right),
            });
        }
    }
    let mut importance = vec![0.0; nf];
    for b in &bnodes {
        if let Kind::Internal {
            feature,
            left,
            right,
            ..
        } = b.kind
        {
            let (l, r) = (&bnodes[left], &bnodes[right]);
            importance[feature as usize] +=
                b.weight * b.impurity - l.weight * l.impurity - r.weight * r.impurity;
        }
    }
    GrownTree {
        nodes,
        root: reference(0),
        own_values,
        importance,
        root_weight: bnodes[0].weight,
        in_bag: if keep_in_bag {
            counts
                .chunks(64)
                .map(|w| {
                    w.iter()
                        .enumerate()
                        .fold(0u64, |b, (i, &c)| b | (u64::from(c > 0) << i))
                })
                .collect()
        } else {
            Vec::new()
        },
    }
}

/// Stable partition of `seg` by `goes_left[key(e)]`: left items first, both sides in order.
/// Branch-free (each item is written to both destinations, one cursor advances): the side of a
/// sample is unpredictable.
fn partition<T: Copy>(
    seg: &mut [T],
    goes_left: &[bool],
    scratch: &mut Vec<T>,
    key: impl Fn(&T) -> u32,
) {
    if seg.is_empty() {
        return;
    }
    scratch.clear();
    scratch.resize(seg.len(), seg[0]);
    let (mut w, mut r) = (0, 0);
    for i in 0..seg.len() {
        let e = seg[i];
        let left = usize::from(goes_left[key(&e) as usize]);
        seg[w] = e;
        scratch[r] = e;
        w += left;
        r += 1 - left;
    }
    seg[w..].copy_from_slice(&scratch[..r]);
}

/// The split threshold between adjacent distinct values `a < b`: scikit-learn's midpoint
/// `a/2 + b/2` in double precision (or `a` if that rounds to `b`), stored as the largest `f32` not
/// above it, so that `x as f32 <= threshold` decides exactly as scikit-learn's `x <= midpoint`.
fn threshold_between(a: f32, b: f32) -> f32 {
    let (a64, b64) = (f64::from(a), f64::from(b));
    let mut t = a64 / 2.0 + b64 / 2.0;
    if t.to_bits() == b64.to_bits() || t.is_infinite() || t >= b64 {
        t = a64;
    }
    let r = t as f32;
    if f64::from(r) > t { next_down(r) } else { r }
}

fn next_down(r: f32) -> f32 {
    if r.to_bits() & 0x7fff_ffff == 0 {
        -f32::from_bits(1)
    } else if r > 0.0 {
        f32::from_bits(r.to_bits() - 1)
    } else {
        f32::from_bits(r.to_bits() + 1)
    }
}

/// Scans one sorted segment for the split maximising Σ_k S_L,k²/W_L + Σ_k S_R,k²/W_R, with `K`
/// outputs known at compile time. Updates `best` and returns the split when it beats `best`.
#[inline(always)]
fn scan_fixed<const K: usize>(
    seg: &[Entry],
    stats: &[f64],
    total: &[f64],
    w_total: f64,
    min_leaf: usize,
    gap: f64,
    best: &mut f64,
) -> Option<(usize, f32)> {
    let mut tot = [0.0; K];
    tot.copy_from_slice(&total[..K]);
    let mut sl = [0.0; K];
    let mut wl = 0.0;
    let n = seg.len();
    let mut found = None;
    for p in 0..n - 1 {
        let e = seg[p];
        let st = &stats[e.s as usize * (K + 1)..e.s as usize * (K + 1) + K + 1];
        for j in 0..K {
            sl[j] += st[j];
        }
        wl += st[K];
        let next = seg[p + 1].v;
        if f64::from(next) <= f64::from(e.v) + gap {
            continue;
        }
        let nl = p + 1;
        if nl < min_leaf || n - nl < min_leaf {
            continue;
        }
        let wr = w_total - wl;
        let (mut pl, mut pr) = (0.0, 0.0);
        for j in 0..K {
            pl += sl[j] * sl[j];
            let r = tot[j] - sl[j];
            pr += r * r;
        }
        let proxy = pl / wl + pr / wr;
        if proxy > *best {
            *best = proxy;
            found = Some((nl, threshold_between(e.v, next)));
        }
    }
    found
}

/// [`scan_fixed`] for any number of outputs.
fn scan_dyn(
    seg: &[Entry],
    stats: &[f64],
    total: &[f64],
    w_total: f64,
    min_leaf: usize,
    gap: f64,
    best: &mut f64,
) -> Option<(usize, f32)> {
    let k = total.len();
    let mut sl = vec![0.0; k];
    let mut wl = 0.0;
    let n = seg.len();
    let mut found = None;
    for p in 0..n - 1 {
        let e = seg[p];
        let st = &stats[e.s as usize * (k + 1)..(e.s as usize + 1) * (k + 1)];
        for j in 0..k {
            sl[j] += st[j];
        }
        wl += st[k];
        let next = seg[p + 1].v;
        if f64::from(next) <= f64::from(e.v) + gap {
            continue;
        }
        let nl = p + 1;
        if nl < min_leaf || n - nl < min_leaf {
            continue;
        }
        let wr = w_total - wl;
        let (mut pl, mut pr) = (0.0, 0.0);
        for j in 0..k {
            pl += sl[j] * sl[j];
            let r = total[j] - sl[j];
            pr += r * r;
        }
        let proxy = pl / wl + pr / wr;
        if proxy > *best {
            *best = proxy;
            found = Some((nl, threshold_between(e.v, next)));
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threshold_is_sklearn_midpoint_rounded_down() {
        let t = threshold_between(1.0, 2.0);
        assert_eq!(t.to_bits(), 1.5f32.to_bits());
        // Adjacent floats: the midpoint rounds to b, so a is used.
        let a = 1.0f32;
        let b = f32::from_bits(a.to_bits() + 1);
        assert_eq!(threshold_between(a, b).to_bits(), a.to_bits());
        // A midpoint not representable in f32 is rounded down: every f32 x decides the same.
        let a = 0.1f32;
        let b = 0.3f32;
        let mid = f64::from(a) / 2.0 + f64::from(b) / 2.0;
        let t = threshold_between(a, b);
        assert!(f64::from(t) <= mid);
        let above = f32::from_bits(t.to_bits() + 1);
        assert!(f64::from(above) > mid);
        // Negative and zero-crossing values.
        let t = threshold_between(-1.0, -0.5);
        assert_eq!(t.to_bits(), (-0.75f32).to_bits());
        let t = threshold_between(-1e-45, 0.0);
        assert!(f64::from(t) <= -0.5e-45 && t < 0.0);
        assert!(next_down(0.0) < 0.0);
        assert!(next_down(-1.0) < -1.0);
    }

    #[test]
    fn partition_is_stable() {
        let mut seg = vec![0u32, 1, 2, 3, 4, 5];
        let goes_left = [false, true, false, true, true, false];
        let mut scratch = Vec::new();
        partition(&mut seg, &goes_left, &mut scratch, |s| *s);
        assert_eq!(seg, vec![1, 3, 4, 0, 2, 5]);
    }
}
