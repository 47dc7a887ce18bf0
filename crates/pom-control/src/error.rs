//! The crate's one error type.

/// Why a control-crate call refused its input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ControlError {
    /// A controller parameter is out of range.
    #[error("controller parameter {name} = {value} is invalid: {reason}")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What it must satisfy.
        reason: &'static str,
    },
    /// Actuator limits that cannot hold a position.
    #[error("actuator limits min = {min}, max = {max}, max_step = {max_step} are invalid")]
    InvalidLimits {
        /// Lower bound, rad.
        min: f64,
        /// Upper bound, rad.
        max: f64,
        /// Largest step per iteration, rad.
        max_step: f64,
    },
    /// A slice had the wrong number of actuators.
    #[error("expected {expected} actuators, found {found}")]
    ActuatorCount {
        /// The hand's actuator count.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// A goal has a NaN or infinite coordinate.
    #[error("goal ({x}, {y}, {z}) has a non-finite coordinate")]
    NonFiniteGoal {
        /// x, m.
        x: f64,
        /// y, m.
        y: f64,
        /// z, m.
        z: f64,
    },
    /// A letter scored with more waypoint runs than waypoints
    /// ([`score_letter`](crate::score::score_letter)).
    #[error("{runs} waypoint runs for {waypoints} waypoints: at most one run per waypoint")]
    TooManyRuns {
        /// The letter's waypoints.
        waypoints: usize,
        /// The runs given.
        runs: usize,
    },
    /// A waypoint to score has a NaN or infinite coordinate.
    #[error("waypoint {index} has a non-finite coordinate")]
    NonFiniteWaypoint {
        /// Its index.
        index: usize,
    },
    /// A recorded POM position has a NaN or infinite coordinate.
    #[error("position {point} of waypoint run {run} has a non-finite coordinate")]
    NonFinitePath {
        /// The run's index (its waypoint's).
        run: usize,
        /// The position's index in the run's path.
        point: usize,
    },
}

/// `Result` with [`ControlError`].
pub type Result<T> = std::result::Result<T, ControlError>;
