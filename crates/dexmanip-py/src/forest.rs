//! `dexmanip._native.Forest`: the `forest` crate's random forest, fitted from numpy arrays. The
//! scikit-learn estimator around it is `dexmanip.forest.RandomForestRegressor` (Python).

use forest::{Dataset, Forest as RustForest, ForestParams, Matrix, MaxFeatures, MaxSamples};
use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use crate::arrays::{matrix, to_matrix, to_vector, vector};
use crate::errors::{self, value_error};
use crate::interrupt::interruptible;

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Forest>()?;
    m.add("MAX_TREES", forest::MAX_TREES)?;
    m.add_function(wrap_pyfunction!(synthetic_15x3, m)?)
}

/// Features and targets.
type Xy<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// The `forest` crate's synthetic benchmark set (`forest::synthetic::regression_15x3`): `n` rows
/// of 15 features → 3 targets, seeded — the data of `cargo bench --bench forest_vs_sklearn`.
#[pyfunction]
fn synthetic_15x3<'py>(py: Python<'py>, n: usize, seed: u64) -> PyResult<Xy<'py>> {
    let d = forest::synthetic::regression_15x3(n, seed).map_err(errors::forest)?;
    let (x, y) = (d.x().as_slice().to_vec(), d.y().as_slice().to_vec());
    Ok((to_matrix(py, x, n, 15)?, to_matrix(py, y, n, 3)?))
}

/// A fitted random forest (multi-output regression). Immutable and thread-safe.
#[pyclass(module = "dexmanip._native", frozen)]
pub(crate) struct Forest {
    pub(crate) inner: RustForest,
}

/// `max_features` from Python: `None` (all), "sqrt", "log2", an int or a float in (0, 1].
fn max_features(v: &Bound<'_, PyAny>) -> PyResult<MaxFeatures> {
    if v.is_none() {
        return Ok(MaxFeatures::All);
    }
    if let Ok(s) = v.extract::<String>() {
        return match s.as_str() {
            "sqrt" => Ok(MaxFeatures::Sqrt),
            "log2" => Ok(MaxFeatures::Log2),
            other => Err(value_error(format!(
                "max_features {other:?}: expected \"sqrt\", \"log2\", None, an int or a float"
            ))),
        };
    }
    if v.is_instance_of::<pyo3::types::PyBool>() {
        return Err(value_error("max_features: a bool is not a count"));
    }
    if let Ok(n) = v.extract::<i64>() {
        return usize::try_from(n)
            .map(MaxFeatures::Count)
            .map_err(|_| value_error(format!("max_features {n}: expected a positive count")));
    }
    if let Ok(f) = v.extract::<f64>() {
        return Ok(if (f - 1.0).abs() < f64::EPSILON {
            MaxFeatures::All
        } else {
            MaxFeatures::Fraction(f)
        });
    }
    Err(value_error(
        "max_features: expected \"sqrt\", \"log2\", None, an int or a float",
    ))
}

/// `max_samples` from Python: `None`, an int count or a float fraction.
fn max_samples(v: &Bound<'_, PyAny>) -> PyResult<Option<MaxSamples>> {
    if v.is_none() {
        return Ok(None);
    }
    if v.is_instance_of::<pyo3::types::PyBool>() {
        return Err(value_error("max_samples: a bool is not a count"));
    }
    if let Ok(n) = v.extract::<i64>() {
        return usize::try_from(n)
            .map(|n| Some(MaxSamples::Count(n)))
            .map_err(|_| value_error(format!("max_samples {n}: expected a positive count")));
    }
    if let Ok(f) = v.extract::<f64>() {
        return Ok(Some(MaxSamples::Fraction(f)));
    }
    Err(value_error("max_samples: expected None, an int or a float"))
}

#[pymethods]
impl Forest {
    /// Fits a forest on `x` (n × p) and `y` (n × k), float64 in any layout, with the
    /// interpreter released; Ctrl-C stops the fit within milliseconds and raises
    /// `KeyboardInterrupt`. Parameters as scikit-learn's `RandomForestRegressor` (resolved by
    /// the Python wrapper: integer `min_samples_*`, a seed, a thread count).
    #[staticmethod]
    #[pyo3(signature = (x, y, *, n_estimators, max_depth, min_samples_split, min_samples_leaf, max_features, bootstrap, max_samples, max_leaf_nodes, seed, n_threads))]
    #[allow(clippy::too_many_arguments)]
    fn fit(
        py: Python<'_>,
        x: PyReadonlyArray2<'_, f64>,
        y: PyReadonlyArray2<'_, f64>,
        n_estimators: usize,
        max_depth: Option<usize>,
        min_samples_split: usize,
        min_samples_leaf: usize,
        max_features: &Bound<'_, PyAny>,
        bootstrap: bool,
        max_samples: &Bound<'_, PyAny>,
        max_leaf_nodes: Option<usize>,
        seed: u64,
        n_threads: Option<usize>,
    ) -> PyResult<Self> {
        let params = ForestParams::new()
            .n_trees(n_estimators)
            .max_depth(max_depth)
            .min_samples_split(min_samples_split)
            .min_samples_leaf(min_samples_leaf)
            .max_features(self::max_features(max_features)?)
            .bootstrap(bootstrap)
            .max_samples(self::max_samples(max_samples)?)
            .max_leaf_nodes(max_leaf_nodes)
            .seed(seed)
            .n_threads(n_threads)
            .check()
            .map_err(errors::forest)?;
        let (n, p, xs) = matrix(&x);
        let (ny, k, ys) = matrix(&y);
        if n != ny {
            return Err(value_error(format!(
                "x has {n} rows but y has {ny}: one target row per sample"
            )));
        }
        let (xs, ys) = (xs.into_owned(), ys.into_owned());
        let inner = interruptible(py, move |cancel| {
            let data = Dataset::new(Matrix::new(n, p, xs)?, Matrix::new(n, k, ys)?)?;
            params.fit_observed(&data, cancel)
        })?
        .map_err(errors::forest)?;
        Ok(Self { inner })
    }

    /// Predicts every row of `x` (float64 in any layout, n × p): an n × k array. Rows in
    /// parallel for large batches, with the interpreter released.
    fn predict<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (n, p, xs) = matrix(&x);
        let k = self.inner.n_outputs();
        if n == 1 {
            // One row: no copy, no thread, no release of the interpreter (that costs more).
            let mut out = vec![0.0; k];
            self.inner
                .predict_into(&xs, &mut out)
                .map_err(errors::forest)?;
            return to_matrix(py, out, 1, k);
        }
        let xm = Matrix::new(n, p, xs.into_owned()).map_err(errors::forest)?;
        let inner = &self.inner;
        let y = py
            .detach(|| {
                if n >= 256 {
                    inner.predict_par(&xm)
                } else {
                    inner.predict(&xm)
                }
            })
            .map_err(errors::forest)?;
        to_matrix(py, y.into_vec(), n, k)
    }

    /// Predicts one row (1-D, length p) into `out` (1-D, length k): the control-loop call.
    fn predict_into(
        &self,
        row: PyReadonlyArray1<'_, f64>,
        mut out: numpy::PyReadwriteArray1<'_, f64>,
    ) -> PyResult<()> {
        let row = vector(&row);
        let out = out
            .as_slice_mut()
            .map_err(|_| value_error("out: expected a contiguous float64 array"))?;
        self.inner.predict_into(&row, out).map_err(errors::forest)
    }

    /// The native cost of one `predict_into` of `row`, s: the median of `n` calls, each timed in
    /// Rust (for the benchmark of the binding's overhead, whose Python side is a median of
    /// single calls too; not an API to build on).
    fn _native_predict_seconds(&self, row: PyReadonlyArray1<'_, f64>, n: usize) -> PyResult<f64> {
        let row = vector(&row);
        let row = &row[..];
        let mut out = vec![0.0; self.inner.n_outputs()];
        let mut times = Vec::with_capacity(n.max(1));
        for _ in 0..n.max(1) {
            let start = std::time::Instant::now();
            self.inner
                .predict_into(std::hint::black_box(row), &mut out)
                .map_err(errors::forest)?;
            std::hint::black_box(&out);
            times.push(start.elapsed().as_secs_f64());
        }
        times.sort_by(f64::total_cmp);
        Ok(times[times.len() / 2])
    }

    /// The impurity-based feature importances (they sum to 1).
    fn feature_importances<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_vector(py, self.inner.feature_importances().to_vec())
    }

    /// Number of features.
    #[getter]
    fn n_features(&self) -> usize {
        self.inner.n_features()
    }

    /// Number of outputs.
    #[getter]
    fn n_outputs(&self) -> usize {
        self.inner.n_outputs()
    }

    /// Number of trees.
    #[getter]
    fn n_trees(&self) -> usize {
        self.inner.n_trees()
    }

    /// Leaves per tree.
    fn tree_leaf_counts(&self) -> Vec<usize> {
        self.inner.tree_leaf_counts()
    }

    /// The model file's bytes (checksummed; the format `dexmanip forest fit` writes).
    fn to_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let bytes = self.inner.to_bytes().map_err(errors::forest)?;
        Ok(PyBytes::new(py, &bytes))
    }

    /// A forest from model file bytes (checked: a damaged file is a `ValueError`).
    #[staticmethod]
    fn from_bytes(py: Python<'_>, data: &[u8]) -> PyResult<Self> {
        let data = data.to_vec();
        let inner = py
            .detach(move || RustForest::from_bytes(&data))
            .map_err(errors::forest)?;
        Ok(Self { inner })
    }

    /// Writes the model file (atomically).
    fn save(&self, path: std::path::PathBuf) -> PyResult<()> {
        self.inner.save(&path).map_err(errors::forest)
    }

    /// Reads a model file.
    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<Self> {
        let inner = RustForest::load(&path).map_err(errors::forest)?;
        Ok(Self { inner })
    }
}
