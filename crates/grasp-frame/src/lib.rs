#![doc = include_str!("../README.md")]

mod error;
pub mod features;
mod frame;
mod pom;
mod triangle;
mod twist;

pub use error::{GraspError, Result};
pub use features::{FEATURE_COUNT, FEATURE_NAMES};
pub use frame::{COINCIDENT_TOLERANCE, COLLINEAR_TOLERANCE, GraspFrame, MAX_COORDINATE};
pub use pom::PomTransform;
pub use triangle::{ContactTriangle, SIDE_NAMES};
pub use twist::Twist;
