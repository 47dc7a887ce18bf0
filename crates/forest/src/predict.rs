//! Prediction: one row without allocating (trees walked in lock-step), and batches tree-major
//! over blocks of rows, sequentially or in parallel.
//!
//! Every path sums the trees' leaf vectors in tree order and divides by the tree count, so a row
//! gets bit-identical outputs from [`Forest::predict_into`], [`Forest::predict`] and
//! [`Forest::predict_par`].

use rayon::prelude::*;

use crate::data::Matrix;
use crate::error::{ForestError, Result};
use crate::forest::Forest;
use crate::layout::LEAF;

/// Trees walked together by [`Forest::predict_into`]: independent walks overlap their memory
/// latency.
const LANES: usize = 8;

/// Rows per block in batch prediction: each tree's nodes are reused across a block.
const BLOCK: usize = 1024;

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
        let k = self.n_outputs;
        out.fill(0.0);
        for chunk in self.roots.chunks(LANES) {
            let mut cur = [0u32; LANES];
            let mut leaf = [LEAF; LANES];
            for (j, &r) in chunk.iter().enumerate() {
                park(r, &mut cur[j], &mut leaf[j]);
            }
            while cur != [0; LANES] {
                for (c, l) in cur.iter_mut().zip(&mut leaf) {
                    park(self.nodes[*c as usize].child(row), c, l);
                }
            }
            for &l in &leaf[..chunk.len()] {
                let v = (l & !LEAF) as usize * k;
                for (o, val) in out.iter_mut().zip(&self.values[v..v + k]) {
                    *o += val;
                }
            }
        }
        let n = self.roots.len() as f64;
        out.iter_mut().for_each(|o| *o /= n);
    }

    /// A block of rows (row-major, finite by `Matrix`'s invariant), tree-major, `LANES` rows
    /// walking each tree together.
    fn predict_block(&self, xb: &[f64], ob: &mut [f64]) {
        let (f, k) = (self.n_features, self.n_outputs);
        ob.fill(0.0);
        for &root in &self.roots {
            for (rows, outs) in xb.chunks(LANES * f).zip(ob.chunks_mut(LANES * k)) {
                let lanes = rows.len() / f;
                let mut cur = [0u32; LANES];
                let mut leaf = [LEAF; LANES];
                for j in 0..lanes {
                    park(root, &mut cur[j], &mut leaf[j]);
                }
                if lanes == LANES {
                    while cur != [0; LANES] {
                        for (j, (c, l)) in cur.iter_mut().zip(&mut leaf).enumerate() {
                            let row = &rows[j * f..(j + 1) * f];
                            park(self.nodes[*c as usize].child(row), c, l);
                        }
                    }
                } else {
                    while cur != [0; LANES] {
                        for (j, (c, l)) in cur.iter_mut().zip(&mut leaf).take(lanes).enumerate() {
                            let row = &rows[j * f..(j + 1) * f];
                            park(self.nodes[*c as usize].child(row), c, l);
                        }
                    }
                }
                for (j, &l) in leaf[..lanes].iter().enumerate() {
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

/// Moves a walk to child reference `r` without branching: an internal node becomes the cursor;
/// a leaf is recorded and the cursor parks on the sentinel.
#[inline(always)]
fn park(r: u32, cur: &mut u32, leaf: &mut u32) {
    let is_leaf = r & LEAF != 0;
    *leaf = if is_leaf { r } else { *leaf };
    *cur = if is_leaf { 0 } else { r };
}
