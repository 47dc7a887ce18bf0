#![doc = include_str!("../README.md")]

mod data;
mod error;
mod eval;
mod forest;
mod io;
mod layout;
mod observe;
mod pages;
mod params;
mod predict;
pub mod synthetic;
mod tree;

pub use checked_file::SharedIoError;
pub use data::{Dataset, Matrix};
pub use error::{ForestError, Result};
pub use eval::{CvReport, R2, cross_validate, cross_validate_observed, r2_score};
pub use forest::{Forest, MAX_FEATURES};
pub use io::{FORMAT_VERSION, MAGIC};
pub use observe::Observe;
pub use params::{ForestParams, ForestValidParams, MAX_TREES, MaxFeatures, MaxSamples, ParamGuard};
