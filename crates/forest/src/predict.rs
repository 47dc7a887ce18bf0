//! Prediction: one row without allocating (trees walked in lock-step, each walk prefetching its
//! next block), and batches over blocks of rows, sequentially or in parallel: tree-major with the
//! next tree prefetched when a block is large, row by row when it is small.
//!
//! Every path sums the trees' leaf vectors in tree order and divides by the tree count, so a row
//! gets bit-identical outputs from [`Forest::predict_into`], [`Forest::predict`] and
//! [`Forest::predict_par`].

use rayon::prelude::*;

use crate::data::Matrix;
use crate::error::{ForestError, Result};
use crate::forest::{Forest, Tables};
use crate::layout::LEAF;

/// Rows walking one tree together in batch prediction. Measured with blocks on the paper's
/// forest, before the next tree was prefetched: 4 → 54,000, 6 → 66,000, 8 → 78,000,
/// 10 → 86,000, 12 → 62,000 and 16 → 62,000 rows/s (from 12 on the lanes no longer fit the
/// registers); with it, 8 and 10 lanes measured alike (130,000–145,000), 12 and 16 slower
/// (72,000–97,000).
const LANES: usize = 10;

/// Walks in flight in [`Forest::predict_into`], each prefetching its next block as soon as it
/// knows it. Measured on the paper's forest, median of distinct rows / of one row repeated:
/// 24 → 12.5 / 4.3 µs, 32 → 11.5–12.5 / 4.5 µs, 40 → 10.6 / 4.6 µs, 48 → 10.5 / 4.9 µs;
/// 24 walks without the prefetch took 22.3 / 4.2 µs (more walks did not help them: the loads
/// of the walks behind a miss wait in the reorder buffer, a prefetch does not).
const ROW_LANES: usize = 32;

/// Trees per window of [`Forest::predict_into`] (their leaves are kept on the stack).
const WINDOW: usize = 256;

/// Rows per block in batch prediction: the forest is swept once per block, so a block should be
/// large; its padded `f32` rows (64 bytes each for 16 features) stay in cache.
const BLOCK: usize = 4096;

/// Batch prediction goes tree-major, fetching each tree whole, when a block has at least one row
/// per this many cache lines of the mean tree (the paper's forest: 4,585 lines, so 574 rows);
/// smaller blocks go row by row through the one-row walk. Measured there, rows/s: row by row
/// 89,000–100,000 at any size; tree-major with whole trees fetched 5,200 for 10 rows, 40,000 for
/// 100, 85,000 for 300, 105,000–113,000 for 600, 147,000 for 10,000; tree-major without the
/// fetch (the former walk) 42,000–50,000 up to 300 rows, 87,000 for 10,000.
const TREE_LINES_PER_ROW: usize = 8;

/// Rows of at most this many features are converted to a padded `f32` array first.
const SMALL: usize = 64;

impl Forest {
    /// Predicts one row into `out` (length [`n_outputs`](Forest::n_outputs)), allocating nothing
    /// and starting no thread: for control loops.
    ///
    /// # Errors
    /// [`ForestError::FeatureCount`] / [`ForestError::OutputCount`] for wrong lengths,
    /// [`ForestError::NonFiniteInput`] for a NaN or infinite feature.
    pub fn predict_into(&self, row: &[f64], out: &mut [f64]) -> Result<()> {
        self.check_row(row)?;
        if out.len() != self.n_outputs {
            return Err(ForestError::OutputCount {
                expected: self.n_outputs,
                found: out.len(),
            });
        }
        self.predict_checked(row, out);
        Ok(())
    }

    /// Predicts one row into a new vector (allocates; see [`Forest::predict_into`]).
    ///
    /// # Errors
    /// As [`Forest::predict_into`].
    pub fn predict_row(&self, row: &[f64]) -> Result<Vec<f64>> {
        let mut out = vec![0.0; self.n_outputs];
        self.predict_into(row, &mut out)?;
        Ok(out)
    }

    /// Predicts every row of `x` on the calling thread.
    ///
    /// # Errors
    /// [`ForestError::FeatureCount`] when `x` has the wrong number of columns.
    pub fn predict(&self, x: &Matrix) -> Result<Matrix> {
        self.check_cols(x)?;
        let k = self.n_outputs;
        let mut out = vec![0.0; x.rows() * k];
        for (xb, ob) in x
            .as_slice()
            .chunks(BLOCK * self.n_features)
            .zip(out.chunks_mut(BLOCK * k))
        {
            self.predict_block(xb, ob);
        }
        Ok(Matrix::from_parts_unchecked(x.rows(), k, out))
    }

    /// Predicts every row of `x`, blocks of rows in parallel on rayon's current pool. The result
    /// equals [`Forest::predict`]'s bit for bit.
    ///
    /// # Errors
    /// [`ForestError::FeatureCount`] when `x` has the wrong number of columns.
    pub fn predict_par(&self, x: &Matrix) -> Result<Matrix> {
        self.check_cols(x)?;
        let k = self.n_outputs;
        let mut out = vec![0.0; x.rows() * k];
        x.as_slice()
            .par_chunks(BLOCK * self.n_features)
            .zip(out.par_chunks_mut(BLOCK * k))
            .for_each(|(xb, ob)| self.predict_block(xb, ob));
        Ok(Matrix::from_parts_unchecked(x.rows(), k, out))
    }

    /// Whether the trees' internal roots ascend, so that each tree's entries run from its root
    /// to the next tree's (true of every forest this crate fits or loads into blocks; a model
    /// file could hold its trees in another order).
    fn trees_in_order(&self) -> bool {
        let mut internal = self.roots.iter().filter(|&&r| r & LEAF == 0);
        let mut last = internal.next();
        internal.all(|r| {
            let ascends = last < Some(r);
            last = Some(r);
            ascends
        })
    }

    /// Tree `t`'s entries in `table` (its blocks or nodes, from its root to the next internal
    /// root) when [`trees_in_order`](Self::trees_in_order): empty for a leaf root or a tree past
    /// the last. A prefetch hint only.
    fn tree_entries<'a, T>(&self, table: &'a [T], t: usize) -> &'a [T] {
        let Some(&root) = self.roots.get(t) else {
            return &[];
        };
        if root & LEAF != 0 {
            return &[];
        }
        let end = self.roots[t + 1..]
            .iter()
            .find(|&&r| r & LEAF == 0)
            .map_or(table.len(), |&r| r as usize);
        table.get(root as usize..end).unwrap_or(&[])
    }

    /// Whether a block of `rows` rows is predicted row by row rather than tree-major.
    fn row_by_row(&self, rows: usize) -> bool {
        let tree_lines = self.tables.bytes() / 64 / self.roots.len().max(1);
        rows * TREE_LINES_PER_ROW < tree_lines
    }

    fn check_row(&self, row: &[f64]) -> Result<()> {
        if row.len() != self.n_features {
            return Err(ForestError::FeatureCount {
                expected: self.n_features,
                found: row.len(),
            });
        }
        if let Some(index) = row.iter().position(|v| !v.is_finite()) {
            return Err(ForestError::NonFiniteInput {
                index,
                value: row[index],
            });
        }
        Ok(())
    }

    fn check_cols(&self, x: &Matrix) -> Result<()> {
        if x.cols() != self.n_features {
            return Err(ForestError::FeatureCount {
                expected: self.n_features,
                found: x.cols(),
            });
        }
        Ok(())
    }

    /// One row, lengths and finiteness already checked.
    fn predict_checked(&self, row: &[f64], out: &mut [f64]) {
        if self.n_features <= SMALL {
            // The row in single precision, padded: `feature & (SMALL - 1)` (a no-op, as every
            // feature index is below n_features) lets the compiler drop the bounds check.
            let mut xf = [0f32; SMALL];
            for (d, s) in xf.iter_mut().zip(row) {
                *d = *s as f32;
            }
            match &self.tables {
                Tables::Blocks { blocks, .. } => self.walk_row(
                    out,
                    |i| blocks[i as usize].child(|f, t| xf[f & (SMALL - 1)] <= t),
                    |i| prefetch(blocks, i),
                ),
                Tables::Nodes(nodes) => self.walk_row(
                    out,
                    |i| {
                        let n = &nodes[i as usize];
                        if xf[n.feature as usize & (SMALL - 1)] <= n.threshold {
                            n.left
                        } else {
                            n.right
                        }
                    },
                    |i| prefetch(nodes, i),
                ),
            }
        } else {
            match &self.tables {
                Tables::Blocks { blocks, .. } => self.walk_row(
                    out,
                    |i| blocks[i as usize].child(|f, t| (row[f] as f32) <= t),
                    |i| prefetch(blocks, i),
                ),
                Tables::Nodes(nodes) => self.walk_row(
                    out,
                    |i| nodes[i as usize].child(row),
                    |i| prefetch(nodes, i),
                ),
            }
        }
    }

    /// Sums the leaf vectors of every tree for one row into `out` and divides by the tree count.
    ///
    /// `ROW_LANES` walks advance in lock-step; a walk that reaches its leaf records it and its
    /// lane takes the next tree at once, so as many memory accesses are in flight at every step.
    /// A walk prefetches its next block (`prefetch`) the moment it knows it, a round of the other
    /// walks before it reads it: the memory accesses then overlap even when the processor's
    /// reorder buffer is full of instructions waiting behind one miss. Trees go in windows of
    /// `WINDOW`, whose leaves are summed in tree order.
    #[inline(always)]
    fn walk_row(&self, out: &mut [f64], child: impl Fn(u32) -> u32, prefetch: impl Fn(u32)) {
        let k = self.n_outputs;
        out.fill(0.0);
        let mut leaves = [0u32; WINDOW];
        for window in self.roots.chunks(WINDOW) {
            let n = window.len();
            let mut next = 0usize;
            // Hands out the next tree with an internal root (leaf roots are recorded directly).
            let take = |leaves: &mut [u32; WINDOW], next: &mut usize| -> (u32, usize) {
                while *next < n {
                    let t = *next;
                    *next += 1;
                    let r = window[t];
                    if r & LEAF == 0 {
                        return (r, t);
                    }
                    leaves[t] = r;
                }
                (0, 0)
            };
            let mut cur = [0u32; ROW_LANES];
            let mut tree = [0usize; ROW_LANES];
            for j in 0..ROW_LANES {
                (cur[j], tree[j]) = take(&mut leaves, &mut next);
            }
            while cur != [0; ROW_LANES] {
                for j in 0..ROW_LANES {
                    let r = child(cur[j]);
                    if r & LEAF == 0 {
                        prefetch(r);
                        cur[j] = r;
                    } else {
                        leaves[tree[j]] = r;
                        (cur[j], tree[j]) = take(&mut leaves, &mut next);
                    }
                }
            }
            for &l in &leaves[..n] {
                let v = (l & !LEAF) as usize * k;
                for (o, val) in out.iter_mut().zip(&self.values[v..v + k]) {
                    *o += val;
                }
            }
        }
        let n = self.roots.len() as f64;
        out.iter_mut().for_each(|o| *o /= n);
    }

    /// A block of rows (row-major, finite by `Matrix`'s invariant): row by row when it is small
    /// (`TREE_LINES_PER_ROW`), otherwise tree-major, `LANES` rows walking each tree together.
    /// Rows of up to 64 features are then first converted to `f32` arrays padded to a power of
    /// two (one cache line for 16 features), so that a block of rows stays in cache next to the
    /// tree being walked.
    fn predict_block(&self, xb: &[f64], ob: &mut [f64]) {
        if self.row_by_row(xb.len() / self.n_features) {
            for (row, out) in xb
                .chunks_exact(self.n_features)
                .zip(ob.chunks_exact_mut(self.n_outputs))
            {
                self.predict_checked(row, out);
            }
            return;
        }
        match self.n_features {
            0..=8 => self.predict_block_padded::<8>(xb, ob),
            9..=16 => self.predict_block_padded::<16>(xb, ob),
            17..=32 => self.predict_block_padded::<32>(xb, ob),
            33..=64 => self.predict_block_padded::<64>(xb, ob),
            f => {
                let rows: Vec<&[f64]> = xb.chunks_exact(f).collect();
                match &self.tables {
                    Tables::Blocks { blocks, .. } => {
                        self.walk_block(&rows, ob, blocks, |row: &&[f64], i| {
                            blocks[i as usize].child(|f, t| (row[f] as f32) <= t)
                        });
                    }
                    Tables::Nodes(nodes) => {
                        self.walk_block(&rows, ob, nodes, |row: &&[f64], i| {
                            nodes[i as usize].child(row)
                        });
                    }
                }
            }
        }
    }

    fn predict_block_padded<const P: usize>(&self, xb: &[f64], ob: &mut [f64]) {
        let xs: Vec<[f32; P]> = xb
            .chunks_exact(self.n_features)
            .map(|r| {
                let mut a = [0f32; P];
                a.iter_mut().zip(r).for_each(|(d, s)| *d = *s as f32);
                a
            })
            .collect();
        // `feature & (P - 1)` is the feature itself (every index is below n_features ≤ P); it
        // only lets the compiler drop the bounds check.
        match &self.tables {
            Tables::Blocks { blocks, .. } => {
                self.walk_block(&xs, ob, blocks, |row: &[f32; P], i| {
                    blocks[i as usize].child(|f, t| row[f & (P - 1)] <= t)
                })
            }
            Tables::Nodes(nodes) => self.walk_block(&xs, ob, nodes, |row: &[f32; P], i| {
                let n = &nodes[i as usize];
                if row[n.feature as usize & (P - 1)] <= n.threshold {
                    n.left
                } else {
                    n.right
                }
            }),
        }
    }

    /// Sums the leaf vectors of every tree for each row of `rows` into `ob` (`n_outputs` per
    /// row), tree by tree, `LANES` rows in lock-step, and divides by the tree count.
    ///
    /// `table` holds the trees' blocks or nodes. A tree's entries are contiguous, so while one
    /// tree is walked the next one's are prefetched, a slice per group of rows, in address order:
    /// the rows then find it in cache instead of missing on its lines one random step at a time
    /// (the first tree is prefetched whole before the walk starts). Trees out of order are not
    /// prefetched: their spans are unknown.
    #[inline(always)]
    fn walk_block<R, T>(
        &self,
        rows: &[R],
        ob: &mut [f64],
        table: &[T],
        child: impl Fn(&R, u32) -> u32,
    ) {
        let k = self.n_outputs;
        ob.fill(0.0);
        let per_line = (64 / size_of::<T>()).max(1);
        let groups = rows.len().div_ceil(LANES).max(1);
        let in_order = self.trees_in_order();
        let entries = |t| {
            if in_order {
                self.tree_entries(table, t)
            } else {
                &[]
            }
        };
        prefetch_all(entries(0), per_line);
        for (t, &root) in self.roots.iter().enumerate() {
            let next = entries(t + 1);
            let mut ahead = next.chunks(next.len().div_ceil(groups * per_line).max(1) * per_line);
            for (group, outs) in rows.chunks(LANES).zip(ob.chunks_mut(LANES * k)) {
                if let Some(part) = ahead.next() {
                    prefetch_all(part, per_line);
                }
                let mut cur = [0u32; LANES];
                let mut leaf = [LEAF; LANES];
                for j in 0..group.len() {
                    park(root, &mut cur[j], &mut leaf[j]);
                }
                if let Ok(full) = <&[R; LANES]>::try_from(group) {
                    while cur != [0; LANES] {
                        for j in 0..LANES {
                            park(child(&full[j], cur[j]), &mut cur[j], &mut leaf[j]);
                        }
                    }
                } else {
                    while cur != [0; LANES] {
                        for (j, row) in group.iter().enumerate() {
                            park(child(row, cur[j]), &mut cur[j], &mut leaf[j]);
                        }
                    }
                }
                for (j, &l) in leaf[..group.len()].iter().enumerate() {
                    let v = (l & !LEAF) as usize * k;
                    for (o, val) in outs[j * k..(j + 1) * k]
                        .iter_mut()
                        .zip(&self.values[v..v + k])
                    {
                        *o += val;
                    }
                }
            }
        }
        let n = self.roots.len() as f64;
        ob.iter_mut().for_each(|o| *o /= n);
    }
}

/// Prefetches every cache line of `entries`, `per_line` entries to a line.
#[inline(always)]
fn prefetch_all<T>(entries: &[T], per_line: usize) {
    for i in (0..entries.len()).step_by(per_line) {
        prefetch(entries, i as u32);
    }
}

/// Asks the processor to start loading `table[i]` into cache, if `i` is in range. A hint: it
/// changes no value and never faults. Other architectures than x86-64 skip it.
#[inline(always)]
fn prefetch<T>(table: &[T], i: u32) {
    #[cfg(target_arch = "x86_64")]
    if let Some(entry) = table.get(i as usize) {
        // SAFETY: `_mm_prefetch`'s only target feature, SSE, is enabled on every x86-64 target;
        // it reads no memory architecturally (it may fetch a cache line, here of an entry of
        // `table`) and cannot fault.
        unsafe {
            use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
            _mm_prefetch::<_MM_HINT_T0>(std::ptr::from_ref(entry).cast());
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (table, i);
}

/// Moves a walk to child reference `r` without branching: an internal node becomes the cursor;
/// a leaf is recorded and the cursor parks on the sentinel.
#[inline(always)]
fn park(r: u32, cur: &mut u32, leaf: &mut u32) {
    let is_leaf = r & LEAF != 0;
    *leaf = if is_leaf { r } else { *leaf };
    *cur = if is_leaf { 0 } else { r };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ForestParams;
    use crate::synthetic::regression_15x3;

    /// Asserts that `predict` and `predict_par` of `x` and of its first three rows equal
    /// `predict_into` row by row, bit for bit.
    fn batches_agree_with_rows(f: &Forest, x: &Matrix) {
        let full = f.predict(x).unwrap();
        let par = f.predict_par(x).unwrap();
        let nf = x.cols();
        let few = Matrix::new(3, nf, x.as_slice()[..3 * nf].to_vec()).unwrap();
        let few = f.predict(&few).unwrap();
        let mut out = vec![0.0; f.n_outputs()];
        for (i, row) in x.iter_rows().enumerate() {
            f.predict_into(row, &mut out).unwrap();
            for (j, o) in out.iter().enumerate() {
                let bits = o.to_bits();
                assert_eq!(bits, full.get(i, j).unwrap().to_bits(), "row {i}");
                assert_eq!(bits, par.get(i, j).unwrap().to_bits(), "row {i}");
                if i < 3 {
                    assert_eq!(bits, few.get(i, j).unwrap().to_bits(), "row {i}");
                }
            }
        }
    }

    #[test]
    fn batches_on_both_sides_of_the_switch_agree_bit_for_bit() {
        let train = regression_15x3(3000, 1).unwrap();
        let f = ForestParams::new().n_trees(6).seed(4).fit(&train).unwrap();
        assert!(f.trees_in_order());
        assert!(f.row_by_row(3), "a few rows go row by row");
        assert!(!f.row_by_row(BLOCK), "a full block goes tree-major");
        // Two blocks and a last one of three rows, which goes row by row.
        let q = regression_15x3(2 * BLOCK + 3, 2).unwrap();
        batches_agree_with_rows(&f, q.x());
    }

    #[test]
    fn trees_out_of_order_predict_alike_without_their_spans() {
        let train = regression_15x3(2000, 3).unwrap();
        let f = ForestParams::new().n_trees(5).seed(2).fit(&train).unwrap();
        let Tables::Blocks { blocks, .. } = &f.tables else {
            panic!("15 features are walked in blocks");
        };
        // The nodes with the trees listed last first, as a model file could hold them.
        let (nodes, mut roots) = crate::layout::from_blocks(blocks, &f.roots);
        roots.reverse();
        let reversed = Forest {
            roots,
            tables: Tables::Nodes(nodes),
            ..f.clone()
        };
        assert!(!reversed.trees_in_order());
        assert!(reversed.row_by_row(3) && !reversed.row_by_row(BLOCK));
        let q = regression_15x3(BLOCK + 3, 4).unwrap();
        batches_agree_with_rows(&reversed, q.x());
    }

    #[test]
    fn tree_entries_span_each_tree() {
        let train = regression_15x3(500, 3).unwrap();
        let f = ForestParams::new().n_trees(4).seed(1).fit(&train).unwrap();
        let Tables::Blocks { blocks, .. } = &f.tables else {
            panic!("15 features are walked in blocks");
        };
        let spans: Vec<usize> = (0..4).map(|t| f.tree_entries(blocks, t).len()).collect();
        // The sentinel and the four trees' blocks, nothing more, nothing twice.
        assert_eq!(spans.iter().sum::<usize>() + 1, blocks.len());
        assert!(spans.iter().all(|&n| n > 0));
        assert!(f.tree_entries(blocks, 4).is_empty());
        // The same in the nodes (as a forest of more than 256 features is walked).
        let (nodes, roots) = crate::layout::from_blocks(blocks, &f.roots);
        let wide = Forest {
            roots,
            tables: Tables::Nodes(nodes.clone()),
            ..f.clone()
        };
        assert!(wide.trees_in_order());
        let spans: usize = (0..4).map(|t| wide.tree_entries(&nodes, t).len()).sum();
        assert_eq!(spans + 1, nodes.len());
    }
}
