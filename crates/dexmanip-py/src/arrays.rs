//! numpy arrays in and out. The Python side hands in C-contiguous float64 arrays (it converts
//! anything else once, with numpy); these helpers check shapes and read them as slices.

use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::prelude::*;

use crate::errors::value_error;

/// A C-contiguous 2-D float64 array as (rows, cols, data).
pub(crate) fn matrix<'a>(a: &'a PyReadonlyArray2<'_, f64>) -> PyResult<(usize, usize, &'a [f64])> {
    let [rows, cols] = [a.shape()[0], a.shape()[1]];
    let data = a
        .as_slice()
        .map_err(|_| value_error("expected a C-contiguous float64 array"))?;
    Ok((rows, cols, data))
}

/// A C-contiguous 1-D float64 array.
pub(crate) fn vector<'a>(a: &'a PyReadonlyArray1<'_, f64>) -> PyResult<&'a [f64]> {
    a.as_slice()
        .map_err(|_| value_error("expected a C-contiguous float64 array"))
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
