//! The run log: JSON Lines, one record per line, each line written whole and flushed.
//!
//! The first line is a [`Header`] (the map, the hand, the tracker, the task and the settings);
//! then [`Event`]s (start-up, grasp formed, contact changes, a stop request), one [`Iteration`]
//! per Alg. 1 iteration, one [`WaypointEnd`] per goal, and last an [`End`] with the reason the
//! run ended. Every length is in metres, every angle in radians, every time in seconds
//! (`DESIGN.md`). A log is valid however the run ends: each record is one `write` of a whole line
//! followed by a flush, and the [`End`] record is written on every path out of the runner
//! (completion, Ctrl-C, any error), so a reader sees whole records only.

use std::path::PathBuf;

use pom_control::{Mode, TerminationKind};
use serde::{Deserialize, Serialize};

use crate::error::Phase;

mod event;
pub mod pairs;
mod read;
mod write;

pub use event::{Event, FormedGrasp, RunEvent};
pub(crate) use read::{LineEnd, read_line_bounded};
pub use read::{LogDamage, MAX_LOG_LINE, RunLog};
pub use write::LogWriter;

/// The log format this code writes: 2. Version 1 (before the runner was its own crate) is read
/// too; its records are the same, but its `a`, `a_dot_*` always hold three values and its `end`
/// has no `phase`. See `docs/run-log.md`.
pub const LOG_VERSION: u32 = 2;

/// The log versions this code reads.
pub const LOG_VERSIONS: std::ops::RangeInclusive<u32> = 1..=LOG_VERSION;

/// One line of a run log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Record {
    /// The first line.
    Header(Header),
    /// Something that happened between iterations.
    Event(Event),
    /// One Alg. 1 iteration.
    Iteration(Iteration),
    /// A goal finished.
    WaypointEnd(WaypointEnd),
    /// The last line.
    End(End),
}

/// What the run was: written before the hand moves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// [`LOG_VERSION`].
    pub version: u32,
    /// The program that wrote the log (`dexmanip 0.1.0`).
    pub program: String,
    /// Seconds since the Unix epoch at the start.
    pub started_unix: f64,
    /// The task.
    pub task: TaskInfo,
    /// The map: its file and what it was trained on.
    pub map: serde_json::Value,
    /// The hand: the port (or `twin`), the calibration, each servo's status at start-up.
    pub hand: serde_json::Value,
    /// The tracker: the rig and markers, or the twin's cameras.
    pub tracker: serde_json::Value,
    /// The runner's settings (rate, Alg. 1's parameters, grasp forming, release pose).
    pub settings: serde_json::Value,
}

/// The task of a run, as logged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskInfo {
    /// `write`, `waypoints`, `random` or `contact-change`.
    pub kind: String,
    /// A human description (the letters, the waypoint file, …).
    pub description: String,
    /// The expected contact triangle's sides at the start, m.
    pub triangle_sides: [f64; 3],
    /// The POM's height above the grasp frame, m.
    pub pom_height: f64,
}

/// One goal of a task: the `goals` event lists them, in order, once the grasp is formed (they
/// are relative to the POM seen then); a `contact_changed` event lists the rest of them again
/// with the heights the change moved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Goal {
    /// The segment the goal belongs to: a letter (`"A"`) or `"waypoints"`.
    pub segment: String,
    /// The goal's index within its segment.
    pub index: usize,
    /// The POM goal, palm frame, m.
    pub position: [f64; 3],
    /// Whether the contacts change (the operator pushes the object down) before this goal.
    #[serde(default)]
    pub change_before: bool,
}

/// One Alg. 1 iteration (iteration 0 of a goal is its first observation, before any step).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Iteration {
    /// Seconds since the start, at the observation.
    pub t: f64,
    /// The goal's index in the `goals` event's list.
    pub goal: usize,
    /// The iteration within the goal.
    pub i: usize,
    /// The actuator positions read before the step, rad, one per actuator (`None` at
    /// iteration 0).
    pub a: Option<Vec<f64>>,
    /// ȧ as the planner gave it (Alg. 1's map), rad (`None` at iteration 0).
    pub a_dot_requested: Option<Vec<f64>>,
    /// ȧ as sent, clamped to the limits, rad (`None` at iteration 0).
    pub a_dot_sent: Option<Vec<f64>>,
    /// The grasp frame X observed: origin, m, and rotation vector, rad.
    pub x: [f64; 6],
    /// The contact triangle's sides observed, m.
    pub triangle: [f64; 3],
    /// The POM observed, palm frame, m.
    pub pom: [f64; 3],
    /// The goal, palm frame, m.
    pub goal_position: [f64; 3],
    /// ε: the POM's distance to the goal, m.
    pub distance: f64,
    /// The tracker's quality figures (the tags' reprojection RMS, px), when it has them.
    pub quality: Option<Vec<f64>>,
    /// Whether the iteration missed its deadline.
    pub late: bool,
    /// The iteration's own time (map, bus, tracking, runner), s: what the deadline is held to.
    pub work_s: f64,
    /// Time spent simulating the world in this iteration (the twin's plant and rendering), s;
    /// 0 on a physical hand. Not counted against the deadline.
    pub sim_s: f64,
    /// Of `work_s`, the time in the hand's calls (the bus), s.
    pub bus_s: f64,
    /// Of `work_s`, the time in the tracker (detection and poses; not the twin's rendering), s:
    /// that of the observation which began the iteration (the last one's, done after its frame).
    pub track_s: f64,
    /// Of `work_s`, the time in the planner (Alg. 1's map query), s.
    pub map_s: f64,
    /// The iteration's manipulation mode (`pom_control::Mode`: `normal`, `slip`, `stuck`,
    /// `drop`); `None` in logs written before the runner classified iterations.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode: Option<Mode>,
}

/// A goal finished.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaypointEnd {
    /// Seconds since the start.
    pub t: f64,
    /// The goal's index in the `goals` event's list.
    pub goal: usize,
    /// The final ε, m (infinite is written as `null`).
    pub error: Option<f64>,
    /// Iterations used.
    pub iterations: usize,
    /// Path length of the POM, m.
    pub traveled: f64,
    /// Why Alg. 1 stopped (`reached`, `iteration limit`, `interrupted`, `tracker failure`, …).
    pub termination: TerminationKind,
    /// The termination's message.
    pub message: String,
}

/// The last record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct End {
    /// Seconds since the start.
    pub t: f64,
    /// `completed`, `dry run`, or why the run stopped early (the error's message).
    pub reason: String,
    /// The reason's kind.
    pub kind: EndKind,
    /// The phase the run was in when it ended early (from version 2; `None` for a completed
    /// run, a log error, and version 1 logs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase: Option<Phase>,
    /// Iterations run (all goals).
    pub iterations: usize,
    /// Iterations that missed their deadline.
    pub late: usize,
    /// Goals reached, of those attempted.
    pub reached: usize,
    /// Goals attempted.
    pub attempted: usize,
    /// Whether the hand reached its release pose.
    pub released: bool,
    /// Whether torque was switched off on every servo.
    pub torque_off: bool,
    /// What went wrong while stopping, if anything.
    #[serde(default)]
    pub stop_errors: Vec<String>,
}

impl End {
    /// The end of a run that never ran its task (nothing counted, nothing released).
    #[must_use]
    pub fn early(t: f64, reason: String, kind: EndKind, phase: Option<Phase>) -> Self {
        Self {
            t,
            reason,
            kind,
            phase,
            iterations: 0,
            late: 0,
            reached: 0,
            attempted: 0,
            released: false,
            torque_off: false,
            stop_errors: Vec::new(),
        }
    }

    /// Whether the run did its task (or its dry run) and stopped safely: released and torque
    /// off.
    #[must_use]
    pub fn safe_completion(&self) -> bool {
        self.kind == EndKind::Completed && self.released && self.torque_off
    }
}

/// Why a run ended: [`End::kind`]. Each serialises as the word version 1 wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum EndKind {
    /// The task (or the dry run) was done.
    #[serde(rename = "completed")]
    Completed,
    /// A stop was requested.
    #[serde(rename = "interrupted")]
    Interrupted,
    /// Bad settings or task; nothing moved.
    #[serde(rename = "settings")]
    Settings,
    /// The hand refused to start; nothing moved.
    #[serde(rename = "refused")]
    Refused,
    /// The hand failed.
    #[serde(rename = "hand")]
    Hand,
    /// The tracker failed.
    #[serde(rename = "tracker")]
    Tracker,
    /// The map failed.
    #[serde(rename = "map")]
    Map,
    /// The planner failed.
    #[serde(rename = "planner")]
    Planner,
    /// The grasp could not be formed, or is not the task's object.
    #[serde(rename = "grasp")]
    Grasp,
    /// The grasp was lost.
    #[serde(rename = "grasp lost")]
    GraspLost,
    /// The operator could not change the contacts.
    #[serde(rename = "operator")]
    Operator,
    /// The log could not be written.
    #[serde(rename = "log")]
    Log,
    /// The runner was dropped before the run ended (a panic in a caller's code).
    #[serde(rename = "aborted")]
    Aborted,
}

impl EndKind {
    /// Every kind, in declaration order.
    pub const ALL: [Self; 13] = [
        Self::Completed,
        Self::Interrupted,
        Self::Settings,
        Self::Refused,
        Self::Hand,
        Self::Tracker,
        Self::Map,
        Self::Planner,
        Self::Grasp,
        Self::GraspLost,
        Self::Operator,
        Self::Log,
        Self::Aborted,
    ];

    /// The word the log holds.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            Self::Completed => "completed",
            Self::Interrupted => "interrupted",
            Self::Settings => "settings",
            Self::Refused => "refused",
            Self::Hand => "hand",
            Self::Tracker => "tracker",
            Self::Map => "map",
            Self::Planner => "planner",
            Self::Grasp => "grasp",
            Self::GraspLost => "grasp lost",
            Self::Operator => "operator",
            Self::Log => "log",
            Self::Aborted => "aborted",
        }
    }
}

impl std::fmt::Display for EndKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.label())
    }
}

/// Why a log could not be written or read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LogError {
    /// The log exists already (a log is never overwritten).
    #[error("{0} exists already: a run log is never overwritten")]
    Exists(PathBuf),
    /// Creating or writing the log failed.
    #[error("{path}: {source}")]
    Io {
        /// The log.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A line is not a record.
    #[error("{path}:{line}: {reason}")]
    Bad {
        /// The log.
        path: PathBuf,
        /// The line, from 1.
        line: usize,
        /// Why.
        reason: String,
    },
}
