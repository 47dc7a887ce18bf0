#![doc = include_str!("../README.md")]

mod controller;
mod error;
mod hand;
pub mod letters;
mod map;
mod tracker;

pub use controller::{
    ControlObserver, ControllerParams, NoObserver, Outcome, PathRecorder, PomController,
    Termination,
};
pub use error::{ControlError, Result};
pub use hand::{ActuatorLimits, Hand};
pub use map::TransitionMap;
pub use tracker::{Observation, Tracker};
