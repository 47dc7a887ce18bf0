#![doc = include_str!("../README.md")]

mod error;
pub mod explore;
pub mod log;
mod pacer;
mod parts;
pub mod report;
mod runner;
mod settings;
pub mod signal;
pub mod task;

#[cfg(feature = "model-o")]
mod model_o;
#[cfg(feature = "tag-tracker")]
mod vision;

pub use error::{GraspError, OperatorError, Phase, RunError};
pub use log::{
    End, EndKind, Event, FormedGrasp, Goal, Header, Iteration, LogError, LogWriter, Record,
    RunEvent, RunLog, TaskInfo, WaypointEnd,
};
pub use parts::{Operator, Release, RunHand, RunTracker};
pub use runner::{RunSummary, Runner};
pub use settings::{
    CheckedSettings, MAX_RATE_HZ, MAX_TIMEOUT, MAX_TRIANGLE_TOLERANCE, RunSettings, SettingsError,
};
pub use signal::StopFlag;
pub use task::{Task, TaskError};
