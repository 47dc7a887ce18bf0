//! Evaluation: R² as scikit-learn's `r2_score`, seeded shuffled k-fold cross-validation, and the
//! out-of-bag score.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::data::{Dataset, Matrix};
use crate::error::{ForestError, Result};
use crate::forest::Forest;
use crate::observe::Observe;
use crate::params::ParamGuard;

/// Coefficients of determination, one per output, and their uniform average.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct R2 {
    /// R²_k = 1 − Σ(y − ŷ)² / Σ(y − ȳ)² for each output k.
    pub per_output: Vec<f64>,
    /// The mean of `per_output` (scikit-learn's `multioutput="uniform_average"`).
    pub mean: f64,
}

/// R² of predictions `y_pred` against `y_true`, as scikit-learn's `r2_score` with its defaults:
/// per output 1 − SS_res/SS_tot; an output with SS_tot = 0 scores 1 if SS_res = 0, else 0.
///
/// # Example
/// ```
/// use forest::{Matrix, r2_score};
/// let y = Matrix::from_rows(&[[1.0], [2.0], [3.0]])?;
/// let p = Matrix::from_rows(&[[1.0], [2.0], [4.0]])?;
/// assert!((r2_score(&y, &p)?.mean - 0.5).abs() < 1e-12);
/// # Ok::<(), forest::ForestError>(())
/// ```
///
/// # Errors
/// [`ForestError::ShapeMismatch`] when the shapes differ, [`ForestError::InvalidParameter`] for
/// fewer than two rows (R² is undefined).
pub fn r2_score(y_true: &Matrix, y_pred: &Matrix) -> Result<R2> {
    if y_true.cols() != y_pred.cols() {
        return Err(ForestError::ShapeMismatch {
            what: "prediction columns",
            expected: y_true.cols(),
            found: y_pred.cols(),
        });
    }
    if y_true.rows() != y_pred.rows() {
        return Err(ForestError::ShapeMismatch {
            what: "prediction rows",
            expected: y_true.rows(),
            found: y_pred.rows(),
        });
    }
    if y_true.rows() < 2 {
        return Err(ForestError::InvalidParameter {
            name: "rows",
            value: y_true.rows().to_string(),
            expected: "at least 2 rows for R²",
        });
    }
    Ok(r2_unchecked(
        y_true.as_slice(),
        y_pred.as_slice(),
        y_true.cols(),
    ))
}

/// R² of row-major `k`-column slices of equal length, at least two rows.
fn r2_unchecked(y: &[f64], p: &[f64], k: usize) -> R2 {
    let n = y.len() / k;
    let mut per_output = Vec::with_capacity(k);
    for j in 0..k {
        let mean = (0..n).map(|i| y[i * k + j]).sum::<f64>() / n as f64;
        let (mut res, mut tot) = (0.0, 0.0);
        for i in 0..n {
            let (a, b) = (y[i * k + j], p[i * k + j]);
            res += (a - b) * (a - b);
            tot += (a - mean) * (a - mean);
        }
        per_output.push(if res == 0.0 {
            1.0
        } else if tot == 0.0 {
            0.0
        } else {
            1.0 - res / tot
        });
    }
    let mean = per_output.iter().sum::<f64>() / k as f64;
    R2 { per_output, mean }
}

/// The result of [`cross_validate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CvReport {
    /// Each fold's test R², in fold order.
    pub folds: Vec<R2>,
    /// The mean over folds of each output's R², and of the averaged R².
    pub mean: R2,
}

/// Seeded shuffled k-fold cross-validation (scikit-learn's `KFold(k, shuffle=True)`): the rows are
/// shuffled with `seed`, cut into `k` folds (the first `n mod k` one row larger), and each fold is
/// predicted by a forest fitted with `params` on the other rows.
///
/// # Errors
/// [`ForestError::InvalidParameter`] for `k < 2`, more folds than rows, folds too small for R² (a
/// fold needs two rows) or bad forest parameters; any error of [`Forest::fit`].
pub fn cross_validate(
    data: &Dataset,
    params: &impl ParamGuard,
    k: usize,
    seed: u64,
) -> Result<CvReport> {
    cross_validate_observed(data, params, k, seed, &())
}

/// [`cross_validate`], telling `observer` as each fold starts and is scored, and of every fold
/// forest's fit and trees (see [`Observe`]). The observer does not change the result.
///
/// The observer may stop it ([`Observe::interrupted`], polled between folds and inside each
/// fold's fit).
///
/// # Errors
/// As [`cross_validate`], and [`ForestError::Interrupted`] when the observer stopped it.
pub fn cross_validate_observed(
    data: &Dataset,
    params: &impl ParamGuard,
    k: usize,
    seed: u64,
    observer: &impl Observe,
) -> Result<CvReport> {
    let params = params.check_ref()?;
    let n = data.n_rows();
    if k < 2 || n / k < 2 {
        return Err(ForestError::InvalidParameter {
            name: "k_folds",
            value: k.to_string(),
            expected: "at least 2 folds, each of at least 2 rows",
        });
    }
    let mut order: Vec<usize> = (0..n).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for i in (1..n).rev() {
        let j = rng.random_range(0..=i);
        order.swap(i, j);
    }
    let mut folds = Vec::with_capacity(k);
    let mut start = 0;
    for f in 0..k {
        let size = n / k + usize::from(f < n % k);
        let test = &order[start..start + size];
        let mut in_test = vec![false; n];
        test.iter().for_each(|&i| in_test[i] = true);
        let train: Vec<usize> = (0..n).filter(|&i| !in_test[i]).collect();
        if observer.interrupted() {
            return Err(ForestError::Interrupted {
                trees_done: 0,
                n_trees: params.n_trees(),
            });
        }
        observer.fold_started(f, k);
        let forest = Forest::fit_observed(&data.select_rows(&train)?, params, observer)?;
        let test_data = data.select_rows(test)?;
        let pred = forest.predict_par(test_data.x())?;
        let r2 = r2_score(test_data.y(), &pred)?;
        observer.fold_finished(f, k, &r2);
        folds.push(r2);
        start += size;
    }
    let outputs = data.n_outputs();
    let per_output: Vec<f64> = (0..outputs)
        .map(|j| folds.iter().map(|r| r.per_output[j]).sum::<f64>() / k as f64)
        .collect();
    let mean = folds.iter().map(|r| r.mean).sum::<f64>() / k as f64;
    Ok(CvReport {
        folds,
        mean: R2 { per_output, mean },
    })
}

/// The out-of-bag R²: each training row predicted by the trees whose bootstrap missed it (summed
/// in tree order), over the rows some tree missed. `None` when fewer than two rows qualify.
pub(crate) fn oob_r2(forest: &Forest, in_bag: &[Vec<u64>], data: &Dataset) -> Option<R2> {
    let k = forest.n_outputs;
    let rows: Vec<Option<Vec<f64>>> = (0..data.n_rows())
        .into_par_iter()
        .map(|i| {
            let row = data.x().row(i)?;
            let mut sum = vec![0.0; k];
            let mut count = 0usize;
            for (t, &root) in forest.roots.iter().enumerate() {
                if (in_bag[t][i / 64] >> (i % 64)) & 1 == 0 {
                    let v = forest.leaf_row(root, row) * k;
                    sum.iter_mut()
                        .zip(&forest.values[v..v + k])
                        .for_each(|(s, x)| *s += x);
                    count += 1;
                }
            }
            (count > 0).then(|| sum.into_iter().map(|s| s / count as f64).collect())
        })
        .collect();
    let (mut y, mut p) = (Vec::new(), Vec::new());
    for (i, pred) in rows.into_iter().enumerate() {
        if let (Some(pred), Some(truth)) = (pred, data.y().row(i)) {
            y.extend_from_slice(truth);
            p.extend(pred);
        }
    }
    (y.len() >= 2 * k).then(|| r2_unchecked(&y, &p, k))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn r2_matches_sklearn_conventions() {
        let y = Matrix::from_rows(&[[1.0, 5.0], [2.0, 5.0], [3.0, 5.0]]).unwrap();
        let p = Matrix::from_rows(&[[1.0, 5.0], [2.0, 5.0], [4.0, 6.0]]).unwrap();
        let r = r2_score(&y, &p).unwrap();
        assert!((r.per_output[0] - 0.5).abs() < 1e-12);
        // Constant truth, imperfect prediction: 0.
        assert_eq!(r.per_output[1].to_bits(), 0.0f64.to_bits());
        assert!((r.mean - 0.25).abs() < 1e-12);
        let perfect = r2_score(&y, &y).unwrap();
        assert_eq!(perfect.per_output, vec![1.0, 1.0]);
    }

    #[test]
    fn r2_errors() {
        let y = Matrix::from_rows(&[[1.0], [2.0]]).unwrap();
        let y2 = Matrix::from_rows(&[[1.0, 2.0], [2.0, 3.0]]).unwrap();
        let y3 = Matrix::from_rows(&[[1.0], [2.0], [3.0]]).unwrap();
        let one = Matrix::from_rows(&[[1.0]]).unwrap();
        assert_eq!(
            r2_score(&y, &y2),
            Err(ForestError::ShapeMismatch {
                what: "prediction columns",
                expected: 1,
                found: 2
            })
        );
        assert_eq!(
            r2_score(&y, &y3),
            Err(ForestError::ShapeMismatch {
                what: "prediction rows",
                expected: 2,
                found: 3
            })
        );
        assert_eq!(
            r2_score(&one, &one),
            Err(ForestError::InvalidParameter {
                name: "rows",
                value: "1".into(),
                expected: "at least 2 rows for R²"
            })
        );
    }
}
