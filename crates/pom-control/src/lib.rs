#![doc = include_str!("../README.md")]

mod controller;
mod error;
pub mod experiments;
mod hand;
mod learned;
pub mod letters;
mod map;
pub mod sim;
mod tracker;
pub mod workspace;

pub use controller::{
    ControlObserver, ControllerParams, GoalMode, NoObserver, Outcome, PathRecorder, PomController,
    Termination,
};
pub use error::{ControlError, Result};
pub use hand::{ActuatorLimits, Hand};
pub use learned::{LearnedMap, LearnedMapError, MapInfo, STEP_LEVER, TARGET_NAMES, step_size};
pub use map::TransitionMap;
pub use tracker::{Observation, Tracker};
