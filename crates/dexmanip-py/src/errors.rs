//! Python exceptions for the crates' typed errors.
//!
//! Bad input (a wrong shape, a value out of range, a damaged file) is `ValueError`, as numpy and
//! scikit-learn raise it; everything else the crates refuse is `dexmanip.DexmanipError`, whose
//! message is the Rust error's.

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;

create_exception!(
    _native,
    DexmanipError,
    PyException,
    "An operation of dexmanip failed (the message is the Rust error's)."
);

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("DexmanipError", m.py().get_type::<DexmanipError>())
}

/// A bad input: `ValueError` with the error's message.
pub(crate) fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A failure of the crates: `DexmanipError` with the error's message.
pub(crate) fn failed(e: impl std::fmt::Display) -> PyErr {
    DexmanipError::new_err(e.to_string())
}

/// The forest's errors: the ones about the caller's data or file are `ValueError`.
pub(crate) fn forest(e: forest::ForestError) -> PyErr {
    use forest::ForestError as E;
    match e {
        E::Io { .. } => pyo3::exceptions::PyOSError::new_err(e.to_string()),
        // scikit-learn's words, which its estimator checks look for.
        E::NonFiniteInput { .. } | E::NonFinite { .. } => {
            value_error(format!("Input X contains NaN or infinity ({e})"))
        }
        _ => value_error(e),
    }
}

/// The energy model's errors: bad input is `ValueError`, a grasp that cannot be found or is lost
/// is `DexmanipError`.
pub(crate) fn energy(e: underactuated_energy::EnergyError) -> PyErr {
    use underactuated_energy::EnergyError as E;
    match e {
        E::InvalidModel { .. }
        | E::ModelFile { .. }
        | E::InvalidParameter { .. }
        | E::DimensionMismatch { .. }
        | E::NonFinite { .. }
        | E::Grasp(_)
        | E::UnknownRule { .. }
        | E::ContradictoryRule { .. } => value_error(e),
        _ => failed(e),
    }
}
