//! numpy arrays in and out: the package's one conversion path.
//!
//! Every array a caller hands in is read in its logical (row-major, C) order whatever its memory
//! layout: a C-contiguous float64 array is borrowed as it is, any other layout (Fortran order, a
//! transposed view, a strided slice, a negative stride) is copied in row-major order. Array-likes
//! that are not float64 arrays (lists, integer arrays) go through `numpy.asarray(x, float64)`
//! first. So `f(np.asfortranarray(x))` answers exactly as `f(x)`; a wrong number of dimensions
//! or a wrong shape is a `ValueError` naming the argument.

use std::borrow::Cow;

use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::value_error;

/// A 2-D float64 array as (rows, cols, row-major data): borrowed when the array is
/// C-contiguous, else copied in row-major order.
pub(crate) fn matrix<'a>(a: &'a PyReadonlyArray2<'_, f64>) -> (usize, usize, Cow<'a, [f64]>) {
    let [rows, cols] = [a.shape()[0], a.shape()[1]];
    // `as_slice` accepts Fortran-contiguous arrays too (their memory is column-major): only a
    // C-contiguous array is read in place.
    let data = match a.as_slice() {
        Ok(s) if a.is_c_contiguous() => Cow::Borrowed(s),
        _ => Cow::Owned(a.as_array().iter().copied().collect()),
    };
    (rows, cols, data)
}

/// A 1-D float64 array's values in order: borrowed when contiguous, else copied.
pub(crate) fn vector<'a>(a: &'a PyReadonlyArray1<'_, f64>) -> Cow<'a, [f64]> {
    match a.as_slice() {
        Ok(s) => Cow::Borrowed(s),
        Err(_) => Cow::Owned(a.as_array().iter().copied().collect()),
    }
}

/// `x` as a 2-D float64 array: itself when it is one (any layout), else `numpy.asarray(x,
/// dtype=float64)`.
///
/// # Errors
/// numpy's `ValueError`/`TypeError` for what it cannot convert; `ValueError` naming `what` for
/// an array that is not 2-D.
pub(crate) fn matrix_of<'py>(
    x: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<PyReadonlyArray2<'py, f64>> {
    if let Ok(a) = x.cast::<PyArray2<f64>>() {
        return a.try_readonly().map_err(value_error);
    }
    let py = x.py();
    let kw = PyDict::new(py);
    kw.set_item("dtype", "float64")?;
    let arr = py
        .import("numpy")?
        .call_method("asarray", (x,), Some(&kw))?;
    let ndim: usize = arr.getattr("ndim")?.extract()?;
    if ndim != 2 {
        return Err(value_error(format!(
            "{what}: expected a 2-D array, got a {ndim}-D one"
        )));
    }
    arr.cast_into::<PyArray2<f64>>()
        .map_err(|_| value_error(format!("{what}: expected a float64 array")))?
        .try_readonly()
        .map_err(value_error)
}

/// `x` as a `rows × cols` matrix in row-major order (`rows` `None`: any number, at least one).
///
/// # Errors
/// As [`matrix_of`]; `ValueError` naming `what`, the shape expected and the shape found.
pub(crate) fn shaped<'py>(
    x: &Bound<'py, PyAny>,
    what: &str,
    rows: Option<usize>,
    cols: usize,
    meaning: &str,
) -> PyResult<(usize, Vec<f64>)> {
    let a = matrix_of(x, what)?;
    let (n, k, data) = matrix(&a);
    let rows_ok = rows.map_or(n > 0, |r| r == n);
    if !rows_ok || k != cols {
        let want = rows.map_or("n".to_owned(), |r| r.to_string());
        return Err(value_error(format!(
            "{what}: expected a {want} × {cols} array ({meaning}), got {n} × {k}"
        )));
    }
    Ok((n, data.into_owned()))
}

/// Exactly `N` values.
pub(crate) fn fixed<const N: usize>(what: &str, v: &[f64]) -> PyResult<[f64; N]> {
    <[f64; N]>::try_from(v)
        .map_err(|_| value_error(format!("{what}: expected {N} values, got {}", v.len())))
}

/// A `rows × cols` float64 array from row-major `data`.
pub(crate) fn to_matrix<'py>(
    py: Python<'py>,
    data: Vec<f64>,
    rows: usize,
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray1::from_vec(py, data).reshape([rows, cols])
}

/// A 1-D float64 array.
pub(crate) fn to_vector<'py>(py: Python<'py>, data: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, data)
}
