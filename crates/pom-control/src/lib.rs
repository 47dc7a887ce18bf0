#![doc = include_str!("../README.md")]
#![cfg_attr(docsrs, feature(doc_cfg))]

mod controller;
mod error;
#[cfg(feature = "sim")]
mod exact_feasibility;
mod feasibility;
mod hand;
pub mod latency;
pub mod letters;
mod map;
mod modes;
pub mod mpc;
mod observe;
mod outcome;
mod planner;
pub mod score;
mod tracker;
pub mod waypoints;

#[cfg(feature = "learned")]
mod adapt;
#[cfg(feature = "experiments")]
pub mod experiments;
#[cfg(feature = "learned")]
mod feasibility_model;
#[cfg(feature = "sim")]
pub mod graph;
#[cfg(feature = "learned")]
mod learned;
#[cfg(all(feature = "learned", feature = "sim"))]
mod learned_or_exact;
#[cfg(feature = "sim")]
pub mod sim;
#[cfg(feature = "sim")]
pub mod workspace;

#[cfg(feature = "learned")]
pub use adapt::{AdaptError, Adaptation, DEFAULT_REAL_WEIGHT, MAX_REAL_WEIGHT};
pub use controller::{ControllerParams, GoalMode, PomController, Stall};
pub use error::{ControlError, Result};
pub use feasibility::Feasibility;
#[cfg(feature = "learned")]
pub use feasibility_model::{
    FEASIBILITY_FEATURE_COUNT, FEASIBILITY_FEATURE_NAMES, FeasibilityError, FeasibilityModel,
    FeasibilityParams, FeasibilityReport, roc_auc,
};
#[cfg(feature = "sim")]
pub use graph::{GraphParams, GraphPlanner};
pub use hand::{ActuatorLimits, Hand};
pub use latency::MAX_LATENCY;
#[cfg(feature = "learned")]
pub use learned::{LearnedMap, LearnedMapError, MapInfo, STEP_LEVER, step_size};
#[cfg(all(feature = "learned", feature = "sim"))]
pub use learned_or_exact::{LearnedOrExact, LearnedOrExactError};
pub use map::TransitionMap;
pub use modes::{
    MAX_STUCK_WINDOW, Mode, ModeClassifier, ModeCounts, ModeObservation, ModeParams, ObjectDropped,
    ObjectStuck,
};
pub use mpc::{GreedyOrMpc, Mpc, MpcError, MpcGiveUp, MpcParams};
pub use observe::{
    Command, ControlObserver, Flow, Iteration, Observe, PaceAt, Parts, PathRecorder, Timings,
};
pub use outcome::{Failure, NoProgress, Outcome, Termination, TerminationKind};
pub use planner::{Greedy, Plan, PlanError, PlanInput, Planner};
pub use tracker::{Observation, Tracker};
pub use waypoints::random_waypoints;
