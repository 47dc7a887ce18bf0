//! Growing one tree: scikit-learn's best splitter with the multi-output squared-error criterion,
//! on presorted feature columns that are stably re-partitioned at every split, depth first.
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
    pub(crate) fn new(x: &Matrix) -> Self {
        let (n, nf) = (x.rows(), x.cols());
        let mut sorted = Vec::with_capacity(n * nf);
        let mut col: Vec<Entry> = Vec::with_capacity(n);
        for f in 0..nf {
            col.clear();
            col.extend(x.iter_rows().enumerate().map(|(i, row)| Entry {
                v: row[f] as f32,
                s: i as u32,
            }));
            col.sort_by(|a, b| a.v.total_cmp(&b.v));
            sorted.extend_from_slice(&col);
        }
        Self {
            n,
            n_features: nf,
            sorted,
        }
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
    /// Adjacent values closer than this are not split between, and a feature whose range in a
    /// node is within it is constant there (scikit-learn's `FEATURE_THRESHOLD`).
    pub(crate) min_split_gap: f64,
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
    /// Which training rows the tree saw.
    pub(crate) in_bag: Vec<bool>,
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

/// Grows one tree on the presorted features and row-major targets `y` (`n × k`).
pub(crate) fn grow(
    pre: &Presorted,
    y: &[f64],
    k: usize,
    s: &TreeSettings,
    rng: &mut ChaCha8Rng,
) -> GrownTree {
    let (n, nf) = (pre.n, pre.n_features);
    let mut counts = vec![0u32; n];
    if s.bootstrap {
        for _ in 0..n {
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
    let scan: ScanFn = match k {
        1 => scan_fixed::<1>,
        2 => scan_fixed::<2>,
        3 => scan_fixed::<3>,
        4 => scan_fixed::<4>,
        5 => scan_fixed::<5>,
        6 => scan_fixed::<6>,
        _ => scan_dyn,
    };

    let mut samples: Vec<u32> = (0..m as u32).collect();
    let mut goes_left = vec![false; m];
    let mut scratch: Vec<Entry> = Vec::with_capacity(m);
    let mut scratch_s: Vec<u32> = Vec::with_capacity(m);
    let mut features: Vec<usize> = (0..nf).collect();
    let mut constant_features: Vec<usize> = vec![0; nf];
    let mut total = vec![0.0; k];
    let mut own_values: Vec<f64> = Vec::new();
    let mut bnodes: Vec<BuildNode> = Vec::new();
    let mut stack = vec![Task {
        start: 0,
        end: m,
        depth: 0,
        parent: NONE,
        is_left: false,
        n_constants: 0,
    }];

    while let Some(t) = stack.pop() {
        let n_node = t.end - t.start;
        total.fill(0.0);
        let mut w_node = 0.0;
        let mut sq = 0.0;
        for &l in &samples[t.start..t.end] {
            let st = &stats[l as usize * stride..(l as usize + 1) * stride];
            for j in 0..k {
                total[j] += st[j];
            }
            w_node += st[k];
            sq += wsq[l as usize];
        }
        let mut impurity = sq / w_node;
        for &tk in &total {
            impurity -= (tk / w_node) * (tk / w_node);
        }
        impurity /= k as f64;

        let mut is_leaf = t.depth >= s.max_depth
            || n_node < s.min_samples_split
            || n_node < 2 * s.min_samples_leaf
            || impurity <= f64::EPSILON;

        let mut split = None;
        if !is_leaf {
            // scikit-learn's Fisher-Yates feature draw with constant-feature tracking.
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
                if let Some((n_left, thr)) = scan(
                    seg,
                    &stats,
                    &total,
                    w_node,
                    s.min_samples_leaf,
                    s.min_split_gap,
                    &mut best_proxy,
                ) {
                    best = Some((feat, n_left, thr));
                }
            }
            features[..n_known].copy_from_slice(&constant_features[..n_known]);
            constant_features[n_known..n_known + n_found]
                .copy_from_slice(&features[n_known..n_known + n_found]);
            split = best.map(|b| (b, n_total));
            is_leaf = split.is_none();
        }

        let id = bnodes.len();
        if t.parent != NONE {
            if let Kind::Internal { left, right, .. } = &mut bnodes[t.parent].kind {
                if t.is_left {
                    *left = id;
                } else {
                    *right = id;
                }
            }
        }
        match split {
            Some(((feat, n_left, threshold), n_total)) if !is_leaf => {
                let pos = t.start + n_left;
                let best_seg = &entries[feat * m + t.start..feat * m + t.end];
                for (i, e) in best_seg.iter().enumerate() {
                    goes_left[e.s as usize] = i < n_left;
                }
                for &f in &features[n_total..] {
                    if f == feat {
                        continue;
                    }
                    let seg = &mut entries[f * m + t.start..f * m + t.end];
                    partition(seg, &goes_left, &mut scratch, |e| e.s);
                }
                partition(
                    &mut samples[t.start..t.end],
                    &goes_left,
                    &mut scratch_s,
                    |s| *s,
                );
                bnodes.push(BuildNode {
                    kind: Kind::Internal {
                        feature: feat as u32,
                        threshold,
                        left: NONE,
                        right: NONE,
                    },
                    weight: w_node,
                    impurity,
                });
                stack.push(Task {
                    start: pos,
                    end: t.end,
                    depth: t.depth + 1,
                    parent: id,
                    is_left: false,
                    n_constants: n_total,
                });
                stack.push(Task {
                    start: t.start,
                    end: pos,
                    depth: t.depth + 1,
                    parent: id,
                    is_left: true,
                    n_constants: n_total,
                });
            }
            _ => {
                let value = if n_node == 1 {
                    rows[samples[t.start] as usize]
                } else {
                    let row = (n + own_values.len() / k) as u32;
                    own_values.extend(total.iter().map(|s| s / w_node));
                    row
                };
                bnodes.push(BuildNode {
                    kind: Kind::Leaf { value },
                    weight: w_node,
                    impurity,
                });
            }
        }
    }
    finish(bnodes, own_values, nf, counts)
}

/// Converts the build nodes to compact nodes and sums the impurity decreases.
///
/// The compact nodes are in preorder with the heavier child (more training weight, so the one a
/// query most likely takes) visited first: it is the next node, usually in the same cache line.
fn finish(bnodes: Vec<BuildNode>, own_values: Vec<f64>, nf: usize, counts: Vec<u32>) -> GrownTree {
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
        in_bag: counts.iter().map(|&c| c > 0).collect(),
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
