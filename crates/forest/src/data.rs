//! Row-major matrices of finite values and training sets (features with targets).

use serde::{Deserialize, Serialize};

use crate::error::{ForestError, Result};

/// A dense row-major `rows × cols` matrix of finite `f64` values.
///
/// Row `i` is the slice `data[i·cols .. (i+1)·cols]`. Construction checks the shape and that every
/// value is finite, so a `Matrix` never holds NaN or infinity.
///
/// # Example
/// ```
/// use forest::Matrix;
/// let m = Matrix::from_rows(&[[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])?;
/// assert_eq!((m.rows(), m.cols()), (3, 2));
/// assert_eq!(m.row(1), Some(&[3.0, 4.0][..]));
/// # Ok::<(), forest::ForestError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "MatrixFields")]
pub struct Matrix {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

/// The serialized fields of a [`Matrix`], checked by [`Matrix::new`] on the way in.
#[derive(Debug, Deserialize)]
struct MatrixFields {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

impl TryFrom<MatrixFields> for Matrix {
    type Error = ForestError;

    fn try_from(f: MatrixFields) -> Result<Matrix> {
        Matrix::new(f.rows, f.cols, f.data)
    }
}

impl Matrix {
    /// A matrix from row-major data.
    ///
    /// # Errors
    /// [`ForestError::InvalidParameter`] for zero columns, [`ForestError::ShapeMismatch`] when
    /// `data.len() != rows·cols`, [`ForestError::NonFinite`] for a NaN or infinite value.
    pub fn new(rows: usize, cols: usize, data: Vec<f64>) -> Result<Self> {
        if cols == 0 {
            return Err(ForestError::InvalidParameter {
                name: "cols",
                value: "0".into(),
                expected: "at least one column",
            });
        }
        let expected = rows.checked_mul(cols).ok_or(ForestError::ShapeMismatch {
            what: "matrix data",
            expected: usize::MAX,
            found: data.len(),
        })?;
        if data.len() != expected {
            return Err(ForestError::ShapeMismatch {
                what: "matrix data",
                expected,
                found: data.len(),
            });
        }
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return Err(ForestError::NonFinite {
                what: "matrix",
                row: i / cols,
                column: i % cols,
                value: data[i],
            });
        }
        Ok(Self { rows, cols, data })
    }

    /// A matrix from rows given as slices (arrays, `Vec`s, …) of equal length.
    ///
    /// # Errors
    /// [`ForestError::Empty`] for no rows, [`ForestError::ShapeMismatch`] for a row whose length
    /// differs from the first's, [`ForestError::NonFinite`] for a NaN or infinite value.
    pub fn from_rows<R: AsRef<[f64]>>(rows: &[R]) -> Result<Self> {
        let first = rows.first().ok_or(ForestError::Empty { what: "rows" })?;
        let cols = first.as_ref().len();
        let mut data = Vec::with_capacity(rows.len() * cols);
        for r in rows {
            let r = r.as_ref();
            if r.len() != cols {
                return Err(ForestError::ShapeMismatch {
                    what: "row length",
                    expected: cols,
                    found: r.len(),
                });
            }
            data.extend_from_slice(r);
        }
        Self::new(rows.len(), cols, data)
    }

    /// The number of rows.
    #[must_use]
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The number of columns.
    #[must_use]
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Row `i`, or `None` past the end.
    #[must_use]
    pub fn row(&self, i: usize) -> Option<&[f64]> {
        (i < self.rows).then(|| &self.data[i * self.cols..(i + 1) * self.cols])
    }

    /// The value at row `i`, column `j`, or `None` outside the matrix.
    #[must_use]
    pub fn get(&self, i: usize, j: usize) -> Option<f64> {
        (i < self.rows && j < self.cols).then(|| self.data[i * self.cols + j])
    }

    /// An iterator over the rows.
    pub fn iter_rows(&self) -> impl ExactSizeIterator<Item = &[f64]> + '_ {
        self.data.chunks_exact(self.cols)
    }

    /// The row-major values.
    #[must_use]
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// The row-major values, consuming the matrix.
    #[must_use]
    pub fn into_vec(self) -> Vec<f64> {
        self.data
    }

    /// The rows at `indices`, in that order (indices may repeat).
    ///
    /// # Errors
    /// [`ForestError::InvalidParameter`] for an index past the end, [`ForestError::Empty`] for
    /// no indices.
    pub fn select_rows(&self, indices: &[usize]) -> Result<Self> {
        if indices.is_empty() {
            return Err(ForestError::Empty {
                what: "row selection",
            });
        }
        let mut data = Vec::with_capacity(indices.len() * self.cols);
        for &i in indices {
            let r = self.row(i).ok_or_else(|| ForestError::InvalidParameter {
                name: "row index",
                value: i.to_string(),
                expected: "an index below the row count",
            })?;
            data.extend_from_slice(r);
        }
        Ok(Self {
            rows: indices.len(),
            cols: self.cols,
            data,
        })
    }

    /// A matrix known to be valid (internal use: shape and finiteness already hold).
    pub(crate) fn from_parts_unchecked(rows: usize, cols: usize, data: Vec<f64>) -> Self {
        debug_assert_eq!(data.len(), rows * cols);
        Self { rows, cols, data }
    }
}

/// A training set: features `x` (`n × n_features`) and targets `y` (`n × n_outputs`), with
/// optional column names that a fitted forest keeps.
///
/// Features must also be finite in single precision (|x| ≤ 3.4·10³⁸), since trees compare them as
/// `f32` (scikit-learn's convention).
///
/// # Example
/// ```
/// use forest::{Dataset, Matrix};
/// let x = Matrix::from_rows(&[[0.0, 1.0], [1.0, 0.0]])?;
/// let y = Matrix::from_rows(&[[1.0], [2.0]])?;
/// let data = Dataset::new(x, y)?.with_feature_names(["a", "b"])?.with_target_names(["t"])?;
/// assert_eq!(data.n_rows(), 2);
/// # Ok::<(), forest::ForestError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    x: Matrix,
    y: Matrix,
    feature_names: Option<Vec<String>>,
    target_names: Option<Vec<String>>,
}

impl Dataset {
    /// A training set from features and targets with the same number of rows.
    ///
    /// # Errors
    /// [`ForestError::Empty`] for no rows, [`ForestError::ShapeMismatch`] when the row counts
    /// differ, [`ForestError::TooManyFeatures`] past 2³¹ − 1 features, [`ForestError::NonFinite`]
    /// for a feature outside the `f32` range.
    pub fn new(x: Matrix, y: Matrix) -> Result<Self> {
        if x.rows() == 0 {
            return Err(ForestError::Empty { what: "dataset" });
        }
        if x.rows() != y.rows() {
            return Err(ForestError::ShapeMismatch {
                what: "target rows",
                expected: x.rows(),
                found: y.rows(),
            });
        }
        if x.cols() > crate::forest::MAX_FEATURES {
            return Err(ForestError::TooManyFeatures {
                found: x.cols(),
                max: crate::forest::MAX_FEATURES,
            });
        }
        if let Some(i) = x.as_slice().iter().position(|v| !(*v as f32).is_finite()) {
            return Err(ForestError::NonFinite {
                what: "features (as f32)",
                row: i / x.cols(),
                column: i % x.cols(),
                value: x.as_slice()[i],
            });
        }
        Ok(Self {
            x,
            y,
            feature_names: None,
            target_names: None,
        })
    }

    /// Names the feature columns.
    ///
    /// # Errors
    /// [`ForestError::NameCount`] when the count differs from the feature count.
    pub fn with_feature_names<S: Into<String>>(
        mut self,
        names: impl IntoIterator<Item = S>,
    ) -> Result<Self> {
        let names: Vec<String> = names.into_iter().map(Into::into).collect();
        if names.len() != self.x.cols() {
            return Err(ForestError::NameCount {
                what: "feature names",
                expected: self.x.cols(),
                found: names.len(),
            });
        }
        self.feature_names = Some(names);
        Ok(self)
    }

    /// Names the target columns.
    ///
    /// # Errors
    /// [`ForestError::NameCount`] when the count differs from the output count.
    pub fn with_target_names<S: Into<String>>(
        mut self,
        names: impl IntoIterator<Item = S>,
    ) -> Result<Self> {
        let names: Vec<String> = names.into_iter().map(Into::into).collect();
        if names.len() != self.y.cols() {
            return Err(ForestError::NameCount {
                what: "target names",
                expected: self.y.cols(),
                found: names.len(),
            });
        }
        self.target_names = Some(names);
        Ok(self)
    }

    /// The features.
    #[must_use]
    pub fn x(&self) -> &Matrix {
        &self.x
    }

    /// The targets.
    #[must_use]
    pub fn y(&self) -> &Matrix {
        &self.y
    }

    /// The number of rows.
    #[must_use]
    pub fn n_rows(&self) -> usize {
        self.x.rows()
    }

    /// The number of features.
    #[must_use]
    pub fn n_features(&self) -> usize {
        self.x.cols()
    }

    /// The number of outputs.
    #[must_use]
    pub fn n_outputs(&self) -> usize {
        self.y.cols()
    }

    /// The feature names, if given.
    #[must_use]
    pub fn feature_names(&self) -> Option<&[String]> {
        self.feature_names.as_deref()
    }

    /// The target names, if given.
    #[must_use]
    pub fn target_names(&self) -> Option<&[String]> {
        self.target_names.as_deref()
    }

    /// The rows at `indices` (names kept).
    ///
    /// # Errors
    /// As [`Matrix::select_rows`].
    pub fn select_rows(&self, indices: &[usize]) -> Result<Self> {
        Ok(Self {
            x: self.x.select_rows(indices)?,
            y: self.y.select_rows(indices)?,
            feature_names: self.feature_names.clone(),
            target_names: self.target_names.clone(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matrix_shape_errors() {
        assert_eq!(
            Matrix::new(2, 2, vec![1.0; 3]),
            Err(ForestError::ShapeMismatch {
                what: "matrix data",
                expected: 4,
                found: 3
            })
        );
        assert_eq!(
            Matrix::new(1, 0, vec![]),
            Err(ForestError::InvalidParameter {
                name: "cols",
                value: "0".into(),
                expected: "at least one column"
            })
        );
        let err = Matrix::new(2, 2, vec![1.0, 2.0, 3.0, f64::NAN]).unwrap_err();
        assert!(matches!(
            err,
            ForestError::NonFinite {
                what: "matrix",
                row: 1,
                column: 1,
                ..
            }
        ));
        assert_eq!(
            Matrix::from_rows(&[vec![1.0, 2.0], vec![3.0]]),
            Err(ForestError::ShapeMismatch {
                what: "row length",
                expected: 2,
                found: 1
            })
        );
        let empty: [[f64; 2]; 0] = [];
        assert_eq!(
            Matrix::from_rows(&empty),
            Err(ForestError::Empty { what: "rows" })
        );
    }

    #[test]
    fn matrix_access_and_select() {
        let m = Matrix::from_rows(&[[1.0, 2.0], [3.0, 4.0]]).unwrap();
        assert_eq!(m.get(1, 0).map(f64::to_bits), Some(3.0f64.to_bits()));
        assert_eq!(m.get(2, 0), None);
        assert_eq!(m.row(2), None);
        let s = m.select_rows(&[1, 1, 0]).unwrap();
        assert_eq!(s.as_slice(), &[3.0, 4.0, 3.0, 4.0, 1.0, 2.0]);
        assert!(matches!(
            m.select_rows(&[2]),
            Err(ForestError::InvalidParameter {
                name: "row index",
                ..
            })
        ));
        assert_eq!(
            m.select_rows(&[]),
            Err(ForestError::Empty {
                what: "row selection"
            })
        );
        assert_eq!(m.iter_rows().count(), 2);
    }

    #[test]
    fn dataset_errors() {
        let x = Matrix::from_rows(&[[1.0], [2.0]]).unwrap();
        let y1 = Matrix::from_rows(&[[1.0]]).unwrap();
        assert_eq!(
            Dataset::new(x.clone(), y1),
            Err(ForestError::ShapeMismatch {
                what: "target rows",
                expected: 2,
                found: 1
            })
        );
        let big = Matrix::from_rows(&[[1e300], [2.0]]).unwrap();
        let y = Matrix::from_rows(&[[1.0], [2.0]]).unwrap();
        assert!(matches!(
            Dataset::new(big, y.clone()),
            Err(ForestError::NonFinite {
                row: 0,
                column: 0,
                ..
            })
        ));
        let d = Dataset::new(x, y).unwrap();
        assert_eq!(
            d.clone().with_feature_names(["a", "b"]),
            Err(ForestError::NameCount {
                what: "feature names",
                expected: 1,
                found: 2
            })
        );
        assert_eq!(
            d.with_target_names(Vec::<String>::new()),
            Err(ForestError::NameCount {
                what: "target names",
                expected: 1,
                found: 0
            })
        );
        let empty = Matrix::new(0, 1, vec![]).unwrap();
        assert_eq!(
            Dataset::new(empty.clone(), empty),
            Err(ForestError::Empty { what: "dataset" })
        );
    }
}
