//! `dexmanip._native`: the Rust side of the `dexmanip` Python package. The Python modules under
//! `python/dexmanip/` are the public API (`dexmanip.forest`, `.grasp`, `.energy`, `.control`); this
//! module holds what they call. Heavy work runs with the interpreter released (`Python::detach`).

use pyo3::prelude::*;

mod arrays;
mod control;
mod energy;
mod errors;
mod forest;
mod grasp;
mod interrupt;
mod planner;

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    forest::register(m)?;
    grasp::register(m)?;
    energy::register(m)?;
    control::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
