#![doc = include_str!("../README.md")]
// `!(x >= lo)` is deliberate throughout: it rejects NaN, which `x < lo` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Index loops over joints, rows and contacts mirror the equations in docs/model.md.
#![allow(clippy::needless_range_loop)]

pub mod boundary;
pub mod collect;
pub mod dataset;
mod error;
mod grasp;
mod init;
mod kinematics;
mod linalg;
mod model;
mod model_file;
mod observed;
pub mod peer;
mod rule;
mod solver;
pub mod steps;
mod transition;
pub mod validity;

pub use boundary::BoundarySteps;
pub use checked_file::SharedIoError;
pub use collect::{CollectParams, CollectReport, Coverage, Observer, collect};
pub use dataset::{Pairs, Provenance, TARGET_NAMES};
pub use error::{EnergyError, GraspRejections, Result};
pub use grasp::{Grasp, GraspSettings};
pub use init::RandomGraspParams;
pub use model::presets;
pub use model::{FingerModel, FingerSpec, HandModel, HandSpec, JointSpec, Scale};
pub use observed::{Observed, ObservedLog};
pub use rule::{ForceChecks, ValidityRule};
pub use solver::{BoundState, Equilibrium, SolveOptions, Solver, solve};
pub use steps::{ReasonCounts, RejectReason, RejectedSteps};
pub use validity::{Invalidity, ValidityParams, ValidityReport};
