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

/// A forest parameter's name as the Python API spells it (scikit-learn's names).
fn python_name(rust: &str) -> &str {
    match rust {
        "n_trees" => "n_estimators",
        "n_threads" => "n_jobs",
        "seed" => "random_state",
        other => other,
    }
}

/// The forest's errors: the ones about the caller's data or file are `ValueError`, worded as
/// scikit-learn words them (its parameter names, no Rust spellings such as `Count(0)`).
pub(crate) fn forest(e: forest::ForestError) -> PyErr {
    use forest::ForestError as E;
    match e {
        E::InvalidParameter {
            name,
            value,
            expected,
        } => value_error(format!(
            "The '{}' parameter must be {expected}, got {value}.",
            python_name(name)
        )),
        // Raised by a fit that KeyboardInterrupt stopped (`interrupt::interruptible` raises the
        // interrupt itself; this is the fallback for any other canceller).
        E::Interrupted { .. } => pyo3::exceptions::PyKeyboardInterrupt::new_err(e.to_string()),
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
