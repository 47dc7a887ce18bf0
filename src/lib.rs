//! `dexmanip`: the command-line program and the end-to-end pipelines of the workspace.
//!
//! The crates do the work (`grasp-frame` and the crates that later issues add); this library holds
//! the command line ([`cli`]) so that integration tests can drive it in-process, and the runner of
//! the Python peers ([`peers`]) shared by the peer tests and the peer benchmarks.

pub mod cli;
pub mod demo;
pub mod output;
pub mod peers;
pub mod plot;
pub mod run;
pub mod vision;
