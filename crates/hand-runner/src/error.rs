//! Why a run ended early: the phase it was in, and the error of the part that failed, kept as
//! its own type ([`Failure`]) so that a caller can downcast it.

use std::fmt;
use std::time::Duration;

use pom_control::{ControlError, Failure};
use serde::{Deserialize, Serialize};

use crate::log::LogError;
use crate::settings::SettingsError;
use crate::task::TaskError;

/// The part of a run's life cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Phase {
    /// Before the hand moved: the settings, the task, the hand's start-up checks.
    StartUp,
    /// The tendons to the home pose.
    Homing,
    /// Closing the fingers on the object and checking the grasp.
    Forming,
    /// Alg. 1, goal after goal.
    Loop,
    /// Waiting for the operator (or the twin) to change the contacts.
    ContactChange,
    /// The safe stop: the release pose and torque off.
    Stop,
}

impl Phase {
    /// A short name: `start-up`, `homing`, `forming`, `loop`, `contact change`, `stop`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::StartUp => "start-up",
            Self::Homing => "homing",
            Self::Forming => "forming",
            Self::Loop => "loop",
            Self::ContactChange => "contact change",
            Self::Stop => "stop",
        }
    }
}

impl fmt::Display for Phase {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a grasp could not be formed, or is not the task's object.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GraspError {
    /// The fingers did not stall on the object in time.
    #[error(
        "the fingers did not close on the object within {:.1} s: tendon currents {} A, contact at \
         {threshold:.3} A (is the object in the hand?)",
        timeout.as_secs_f64(), amps(currents)
    )]
    NotClosed {
        /// The time allowed.
        timeout: Duration,
        /// The tendon currents last read, A.
        currents: Vec<f64>,
        /// The current at which a tendon counts as in contact, A.
        threshold: f64,
    },
    /// The fingers are on the object but the tracker does not see the grasp.
    #[error(
        "the fingers are on the object (tendon currents {} A) but the tracker does not see the \
         grasp: {source}",
        amps(currents)
    )]
    NotSeen {
        /// The tendon currents, A.
        currents: Vec<f64>,
        /// The tracker's last error.
        source: Failure,
    },
    /// The contact triangle is not the expected object's.
    #[error(
        "the contact triangle's sides are {} mm, the expected object's {} mm (tolerance {:.1} mm)",
        mm(sides), mm(expected), tolerance * 1e3
    )]
    WrongObject {
        /// The sides seen, m.
        sides: [f64; 3],
        /// The sides expected, m.
        expected: [f64; 3],
        /// The tolerance on each side, m.
        tolerance: f64,
    },
}

fn amps(v: &[f64]) -> String {
    v.iter()
        .map(|c| format!("{c:.3}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn mm(v: &[f64]) -> String {
    v.iter()
        .map(|c| format!("{:.1}", c * 1e3))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Why a run ended before its task was done.
///
/// Every variant that comes from a part of the run (the hand, the tracker, the map, the
/// planner, the operator) keeps that part's error as a [`Failure`] — its own type, for
/// [`Failure::downcast_ref`] — and [`RunError::phase`] says where in the life cycle it happened.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// Bad runner settings (nothing moved).
    #[error("settings: {0}")]
    Settings(#[from] SettingsError),
    /// A bad task (nothing moved).
    #[error("task: {0}")]
    Task(#[from] TaskError),
    /// The hand and the map (or the settings) disagree on the number of actuators.
    #[error("{what} has {got} actuators, the hand {hand}")]
    Actuators {
        /// What disagrees with the hand: `the map`, `the home pose`, `the release pose`.
        what: &'static str,
        /// Its count.
        got: usize,
        /// The hand's.
        hand: usize,
    },
    /// A stop was requested (Ctrl-C, SIGTERM, a caller's [`StopFlag`](crate::StopFlag)).
    #[error("interrupted during {phase}")]
    Interrupted {
        /// Where the run was.
        phase: Phase,
    },
    /// The hand refused to start: its servos are not the ones configured (missing, another
    /// model, limits that disagree with the calibration, a current above their limit). Nothing
    /// moved; torque was never switched on.
    #[error("start-up refused: {0}")]
    Refused(Failure),
    /// The hand failed.
    #[error("hand ({phase}, {action}): {source}")]
    Hand {
        /// Where the run was.
        phase: Phase,
        /// What the runner asked of it (`reading the tendon currents`).
        action: &'static str,
        /// The hand's error.
        source: Failure,
    },
    /// The tendons did not reach the home pose in time.
    #[error(
        "hand (homing): the tendons did not reach the home pose within {:.1} s (at {positions:?} rad)",
        timeout.as_secs_f64()
    )]
    NotHomed {
        /// The time allowed.
        timeout: Duration,
        /// The tendons' last positions, rad.
        positions: Vec<f64>,
    },
    /// The tracker failed beyond Alg. 1's retries.
    #[error("tracker ({phase}): {source}")]
    Tracker {
        /// Where the run was.
        phase: Phase,
        /// The tracker's last error.
        source: Failure,
    },
    /// The map could not answer.
    #[error("map: {0}")]
    Map(Failure),
    /// The planner failed.
    #[error("planner: {0}")]
    Planner(Failure),
    /// Alg. 1 refused a goal or its parameters (a goal that is not finite, say).
    #[error("goal {goal}: {source}")]
    Control {
        /// The goal's index.
        goal: usize,
        /// Alg. 1's error.
        source: ControlError,
    },
    /// The grasp could not be formed, or is not the task's object.
    #[error("grasp: {0}")]
    Grasp(#[from] GraspError),
    /// The grasp was lost during the loop.
    #[error("grasp lost: {0}")]
    GraspLost(Failure),
    /// The operator (or the twin) could not change the contacts.
    #[error("contact change {k}: {source}")]
    Operator {
        /// The change, from 0.
        k: usize,
        /// The operator's error.
        source: Failure,
    },
    /// The log could not be written.
    #[error("log: {0}")]
    Log(#[from] LogError),
}

impl RunError {
    /// A hand's error during `phase`, doing `action`.
    pub fn hand<E>(phase: Phase, action: &'static str, error: E) -> Self
    where
        E: std::error::Error + Send + Sync + 'static,
    {
        Self::Hand {
            phase,
            action,
            source: Failure::new(error),
        }
    }

    /// The phase the run was in: [`Phase::StartUp`] for the settings, the task, a refused
    /// start-up and the actuator counts; [`Phase::Loop`] for the map, the planner, Alg. 1 and a
    /// lost grasp; [`Phase::Forming`] for the grasp; [`Phase::ContactChange`] for the
    /// operator; the log's own phase is not known ([`Phase::Loop`] is not assumed: `None`).
    #[must_use]
    pub fn phase(&self) -> Option<Phase> {
        Some(match self {
            Self::Settings(_) | Self::Task(_) | Self::Actuators { .. } | Self::Refused(_) => {
                Phase::StartUp
            }
            Self::Interrupted { phase }
            | Self::Hand { phase, .. }
            | Self::Tracker { phase, .. } => *phase,
            Self::NotHomed { .. } => Phase::Homing,
            Self::Grasp(_) => Phase::Forming,
            Self::Map(_) | Self::Planner(_) | Self::Control { .. } | Self::GraspLost(_) => {
                Phase::Loop
            }
            Self::Operator { .. } => Phase::ContactChange,
            Self::Log(_) => return None,
        })
    }

    /// The kind the log's end record gets.
    #[must_use]
    pub fn kind(&self) -> crate::log::EndKind {
        use crate::log::EndKind as K;
        match self {
            Self::Settings(_) | Self::Task(_) | Self::Actuators { .. } | Self::Control { .. } => {
                K::Settings
            }
            Self::Interrupted { .. } => K::Interrupted,
            Self::Refused(_) => K::Refused,
            Self::Hand { .. } | Self::NotHomed { .. } => K::Hand,
            Self::Tracker { .. } => K::Tracker,
            Self::Map(_) => K::Map,
            Self::Planner(_) => K::Planner,
            Self::Grasp(_) => K::Grasp,
            Self::GraspLost(_) => K::GraspLost,
            Self::Operator { .. } => K::Operator,
            Self::Log(_) => K::Log,
        }
    }

    /// The error of the part that failed (the hand's, the tracker's, …), when there is one.
    #[must_use]
    pub fn failure(&self) -> Option<&Failure> {
        match self {
            Self::Refused(f)
            | Self::Hand { source: f, .. }
            | Self::Tracker { source: f, .. }
            | Self::Map(f)
            | Self::Planner(f)
            | Self::GraspLost(f)
            | Self::Operator { source: f, .. } => Some(f),
            Self::Grasp(GraspError::NotSeen { source, .. }) => Some(source),
            _ => None,
        }
    }
}

/// What an [`Operator`](crate::Operator) can fail with.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OperatorError {
    /// A stop was requested while waiting.
    #[error("interrupted while waiting for the operator")]
    Interrupted,
    /// The operator's own failure (standard input closed, the twin could not push the object).
    #[error(transparent)]
    Failed(Failure),
}

impl OperatorError {
    /// The operator's own error.
    pub fn failed<E: std::error::Error + Send + Sync + 'static>(error: E) -> Self {
        Self::Failed(Failure::new(error))
    }
}
