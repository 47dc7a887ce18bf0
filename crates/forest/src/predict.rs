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
/// forest, before the next tree was prefetched: 4 → 54,000, 6 → 66,000, 8 → 78,000, 10 → 86,000, 12 → 62,000 and 16 → 62,000 rows/s
/// (from 12 on the lanes no longer fit the registers).
const LANES: usize = 10;

/// Walks in flight in [`Forest::predict_into`], each prefetching its next block as soon as it
/// knows it. Measured on the paper's forest, median of distinct rows / of one row repeated:
/// 24 → 12.5 / 4.3 µs, 32 → 11.5 / 4.5 µs, 40 → 10.6 / 4.6 µs, 48 → 10.5 / 4.9 µs; 24 walks
/// without the prefetch took 22.3 / 4.2 µs (more walks did not help them: the loads of the walks
/// behind a miss wait in the reorder buffer, a prefetch does not).
const ROW_LANES: usize = 32;

/// Trees per window of [`Forest::predict_into`] (their leaves are kept on the stack).
const WINDOW: usize = 256;

/// Rows per block in batch prediction: the forest is swept once per block, so a block should be
/// large; its padded `f32` rows (64 bytes each for 16 features) stay in cache.
const BLOCK: usize = 4096;

/// Batch prediction goes tree-major, fetching each tree whole, when a block has at least one row
/// per this many cache lines of the mean tree (the paper's forest: 4,500 lines, so 563 rows);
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

    /// Tree `t`'s entries in `table` (its blocks or nodes, from its root to the next internal
    /// root): empty for a leaf root, a tree past the last, or trees out of order (the range is
    /// only a prefetch hint).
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
    /// (the first tree is prefetched whole before the walk starts).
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
        prefetch_all(self.tree_entries(table, 0), per_line);
        for (t, &root) in self.roots.iter().enumerate() {
            let next = self.tree_entries(table, t + 1);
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
        // SAFETY: `_mm_prefetch` needs SSE, which every x86-64 processor has; it reads no
        // memory architecturally (only a cache line, from an address of `table` here) and
        // cannot fault.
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

    #[test]
    fn small_and_large_batches_take_their_paths_and_agree_bit_for_bit() {
        let train = regression_15x3(3000, 1).unwrap();
        let f = ForestParams::new().n_trees(6).seed(4).fit(&train).unwrap();
        let q = regression_15x3(2000, 2).unwrap();
        assert!(f.row_by_row(3), "a few rows go row by row");
        assert!(!f.row_by_row(q.n_rows()), "a large batch goes tree-major");
        let large = f.predict(q.x()).unwrap();
        let par = f.predict_par(q.x()).unwrap();
        let small = Matrix::new(3, q.n_features(), q.x().as_slice()[..3 * 15].to_vec()).unwrap();
        let small = f.predict(&small).unwrap();
        let mut out = [0.0; 3];
        for (i, row) in q.x().iter_rows().enumerate() {
            f.predict_into(row, &mut out).unwrap();
            for (j, o) in out.iter().enumerate() {
                let bits = o.to_bits();
                assert_eq!(bits, large.get(i, j).unwrap().to_bits(), "row {i}");
                assert_eq!(bits, par.get(i, j).unwrap().to_bits(), "row {i}");
                if i < 3 {
                    assert_eq!(bits, small.get(i, j).unwrap().to_bits(), "row {i}");
                }
            }
        }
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
    }
}
