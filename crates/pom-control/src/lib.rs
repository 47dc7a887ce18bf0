#![doc = include_str!("../README.md")]
#![cfg_attr(docsrs, feature(doc_cfg))]

mod controller;
mod error;
mod hand;
pub mod letters;
mod map;
mod outcome;
mod tracker;
pub mod waypoints;

#[cfg(feature = "experiments")]
pub mod experiments;
#[cfg(feature = "learned")]
mod learned;
#[cfg(feature = "sim")]
pub mod sim;
#[cfg(feature = "sim")]
pub mod workspace;

pub use controller::{ControlObserver, ControllerParams, GoalMode, PathRecorder, PomController};
pub use error::{ControlError, Result};
pub use hand::{ActuatorLimits, Hand};
#[cfg(feature = "learned")]
pub use learned::{LearnedMap, LearnedMapError, MapInfo, STEP_LEVER, step_size};
pub use map::TransitionMap;
pub use outcome::{Failure, Outcome, Termination};
pub use tracker::{Observation, Tracker};
pub use waypoints::random_waypoints;
