//! The run log: JSON Lines, one record per line, each line written whole and flushed.
//!
//! The first line is a [`Header`] (the map, the hand, the tracker, the task and the settings);
//! then [`Event`]s (start-up, grasp formed, contact changes, a stop request), one [`Iteration`]
//! per Alg. 1 iteration, one [`WaypointEnd`] per goal, and last an [`End`] with the reason the
//! run ended. Every length is in metres, every angle in radians, every time in seconds
//! (`DESIGN.md`). A log is valid however the run ends: each record is one `write` of a whole line
//! followed by a flush, and the [`End`] record is written on every path out of the runner
//! (completion, Ctrl-C, any error), so a reader sees whole records only.

use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// The log format this code writes.
pub const LOG_VERSION: u32 = 1;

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

/// Something that happened outside an iteration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Seconds since the start.
    pub t: f64,
    /// What happened: `startup`, `grasp_formed`, `contact_change`, `stop_requested`, …
    pub what: String,
    /// Details.
    #[serde(default)]
    pub detail: serde_json::Value,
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
    /// The actuator positions read before the step, rad (`None` at iteration 0).
    pub a: Option<[f64; 3]>,
    /// ȧ as the map gave it, rad (`None` at iteration 0).
    pub a_dot_requested: Option<[f64; 3]>,
    /// ȧ as sent, clamped to the limits, rad (`None` at iteration 0 or when nothing was sent).
    pub a_dot_sent: Option<[f64; 3]>,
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
    /// Of `work_s`, the time in the tracker (detection and poses; not the twin's rendering), s.
    pub track_s: f64,
    /// Of `work_s`, the time in the map, s.
    pub map_s: f64,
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
    /// Why Alg. 1 stopped (`reached`, `iteration limit`, `tracker failure`, …).
    pub termination: String,
    /// The termination's message.
    pub message: String,
}

/// The last record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct End {
    /// Seconds since the start.
    pub t: f64,
    /// `completed` or why the run stopped early.
    pub reason: String,
    /// The reason's kind: `completed`, `interrupted`, `tracker`, `hand`, `map`, `startup`, `grasp`.
    pub kind: String,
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
    pub fn early(t: f64, reason: String, kind: &str) -> Self {
        Self {
            t,
            reason,
            kind: kind.to_owned(),
            iterations: 0,
            late: 0,
            reached: 0,
            attempted: 0,
            released: false,
            torque_off: false,
            stop_errors: Vec::new(),
        }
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

/// Writes a run log: each record one line, written whole and flushed.
#[derive(Debug)]
pub struct LogWriter {
    path: PathBuf,
    file: File,
    line: Vec<u8>,
}

impl LogWriter {
    /// Creates the log at `path` (which must not exist).
    ///
    /// # Errors
    /// [`LogError::Exists`] or [`LogError::Io`].
    pub fn create(path: &Path) -> Result<Self, LogError> {
        let file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(|e| {
                if e.kind() == std::io::ErrorKind::AlreadyExists {
                    LogError::Exists(path.to_owned())
                } else {
                    LogError::Io {
                        path: path.to_owned(),
                        source: e,
                    }
                }
            })?;
        Ok(Self {
            path: path.to_owned(),
            file,
            line: Vec::with_capacity(1024),
        })
    }

    /// The log's path.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends one record as one line (a single `write_all`, then a flush).
    ///
    /// # Errors
    /// [`LogError::Io`].
    pub fn write(&mut self, record: &Record) -> Result<(), LogError> {
        let io = |path: &Path, source| LogError::Io {
            path: path.to_owned(),
            source,
        };
        // A record is plain data (no maps with non-string keys): serialising cannot fail, but an
        // error is reported rather than assumed away. The line's buffer is reused.
        self.line.clear();
        serde_json::to_writer(&mut self.line, record)
            .map_err(|e| io(&self.path, std::io::Error::other(e)))?;
        self.line.push(b'\n');
        self.file
            .write_all(&self.line)
            .map_err(|e| io(&self.path, e))?;
        self.file.flush().map_err(|e| io(&self.path, e))
    }

    /// Flushes the log to the disk (at the end of a run).
    ///
    /// # Errors
    /// [`LogError::Io`].
    pub fn sync(&mut self) -> Result<(), LogError> {
        self.file.sync_all().map_err(|source| LogError::Io {
            path: self.path.clone(),
            source,
        })
    }
}

/// The longest line a log reader accepts, bytes. The longest line the runner writes is the
/// `goals` event (or a `contact_changed` event repeating it): about 130 bytes a goal, 1.3 MB at
/// [`MAX_GOALS`](super::task::MAX_GOALS); 16 MiB leaves ten times that and still stops a reader
/// of `/dev/zero` or a file with no line breaks after 16 MiB instead of growing without end.
pub const MAX_LOG_LINE: usize = 16 << 20;

/// How a line read with [`read_line_bounded`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum LineEnd {
    /// A whole line; the buffer holds it without its `\n` (or `\r\n`).
    Newline,
    /// The input ended without a line break after it (the buffer holds what there was).
    Unterminated,
    /// More than the bound without a line break (the buffer holds the bound plus one byte).
    TooLong,
    /// Nothing left.
    Eof,
}

/// Reads one line of at most `max` bytes (its line break not counted) into `buf`, never more
/// than `max + 1` bytes whatever the input (`/dev/zero`, a file with no line breaks).
///
/// # Errors
/// The reader's I/O error.
pub(crate) fn read_line_bounded<R: BufRead>(
    reader: &mut R,
    buf: &mut Vec<u8>,
    max: usize,
) -> std::io::Result<LineEnd> {
    buf.clear();
    let n = reader
        .by_ref()
        .take(max as u64 + 1)
        .read_until(b'\n', buf)?;
    if n == 0 {
        return Ok(LineEnd::Eof);
    }
    if buf.last() == Some(&b'\n') {
        buf.pop();
        if buf.last() == Some(&b'\r') {
            buf.pop();
        }
        return Ok(LineEnd::Newline);
    }
    Ok(if buf.len() > max {
        LineEnd::TooLong
    } else {
        LineEnd::Unterminated
    })
}

/// Where a log stops being readable ([`RunLog::read_to_damage`]): the records before it are
/// whole, this line and everything after it are ignored.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct LogDamage {
    /// The first damaged line, from 1.
    pub line: usize,
    /// Whether it is the last line, cut without its line break (a run killed mid-write, a full
    /// disk, a copy cut short); otherwise a line inside the log that is not a record.
    pub cut_mid_line: bool,
    /// Why the line is not a record.
    pub reason: String,
}

impl std::fmt::Display for LogDamage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the log is cut at line {}{}: {}; the {} lines before it are read, line {} and \
             everything after it are ignored",
            self.line,
            if self.cut_mid_line {
                " (its last line ends mid-record)"
            } else {
                ""
            },
            self.reason,
            self.line - 1,
            self.line
        )
    }
}

/// A run log read back.
#[derive(Debug, Clone, PartialEq)]
pub struct RunLog {
    /// The header.
    pub header: Header,
    /// Every record after the header, in order.
    pub records: Vec<Record>,
}

impl RunLog {
    /// Reads a log. A missing [`End`] record is allowed (a run killed outright leaves none), an
    /// unreadable line is an error naming it. A last line that is a whole record without its
    /// line break is read.
    ///
    /// # Errors
    /// [`LogError`].
    pub fn read(path: &Path) -> Result<Self, LogError> {
        let (log, damage) = Self::read_inner(path)?;
        match damage {
            None => Ok(log),
            Some(d) => Err(LogError::Bad {
                path: path.to_owned(),
                line: d.line,
                reason: d.reason,
            }),
        }
    }

    /// Reads a log up to its first damaged line: every whole record before it, and where the
    /// damage is (`None`: the log is whole). A log cut mid-line (a run killed while writing, a
    /// full disk) or with a line that is not a record still gives everything before it; the
    /// rest is ignored, not guessed at. Lines are read with a bound ([`MAX_LOG_LINE`]).
    ///
    /// # Errors
    /// [`LogError::Io`]; [`LogError::Bad`] when the header itself is unreadable, of another
    /// version, or missing (without it nothing after can be trusted).
    pub fn read_to_damage(path: &Path) -> Result<(Self, Option<LogDamage>), LogError> {
        Self::read_inner(path)
    }

    fn read_inner(path: &Path) -> Result<(Self, Option<LogDamage>), LogError> {
        let file = File::open(path).map_err(|source| LogError::Io {
            path: path.to_owned(),
            source,
        })?;
        let mut reader = BufReader::new(file);
        let mut header = None;
        let mut records = Vec::new();
        let mut buf = Vec::new();
        let mut n = 0;
        let damage = loop {
            n += 1;
            let end = read_line_bounded(&mut reader, &mut buf, MAX_LOG_LINE).map_err(|source| {
                LogError::Io {
                    path: path.to_owned(),
                    source,
                }
            })?;
            let bad = |reason: String| LogError::Bad {
                path: path.to_owned(),
                line: n,
                reason,
            };
            let parsed: Result<Record, String> = match end {
                LineEnd::Eof => break None,
                LineEnd::TooLong if buf.contains(&0) => {
                    Err("a NUL byte: not a text line, not a run log".to_owned())
                }
                LineEnd::TooLong => Err(format!(
                    "longer than {MAX_LOG_LINE} bytes without a line break: not a run log line"
                )),
                LineEnd::Newline | LineEnd::Unterminated => {
                    if buf.iter().all(u8::is_ascii_whitespace) {
                        continue;
                    }
                    if buf.contains(&0) {
                        Err("a NUL byte: not a text line".to_owned())
                    } else {
                        serde_json::from_slice(&buf).map_err(|e| e.to_string())
                    }
                }
            };
            let record = match (parsed, header.is_some()) {
                (Ok(r), _) => r,
                (Err(reason), false) => return Err(bad(reason)),
                (Err(reason), true) => {
                    break Some(LogDamage {
                        line: n,
                        cut_mid_line: end == LineEnd::Unterminated,
                        reason,
                    });
                }
            };
            match (record, header.is_some()) {
                (Record::Header(h), false) => {
                    if h.version != LOG_VERSION {
                        return Err(bad(format!(
                            "log version {} (this program reads {LOG_VERSION})",
                            h.version
                        )));
                    }
                    header = Some(h);
                }
                (Record::Header(_), true) => {
                    break Some(LogDamage {
                        line: n,
                        cut_mid_line: false,
                        reason: "a second header".into(),
                    });
                }
                (_, false) => return Err(bad("the first record is not a header".into())),
                (r, true) => records.push(r),
            }
        };
        let header = header.ok_or_else(|| LogError::Bad {
            path: path.to_owned(),
            line: 1,
            reason: "empty log: no header".into(),
        })?;
        Ok((Self { header, records }, damage))
    }

    /// The end record, if the run wrote one.
    #[must_use]
    pub fn end(&self) -> Option<&End> {
        self.records.iter().rev().find_map(|r| match r {
            Record::End(e) => Some(e),
            _ => None,
        })
    }

    /// The iterations, in order.
    pub fn iterations(&self) -> impl Iterator<Item = &Iteration> {
        self.records.iter().filter_map(|r| match r {
            Record::Iteration(i) => Some(i),
            _ => None,
        })
    }

    /// The goals' ends, in order.
    pub fn waypoint_ends(&self) -> impl Iterator<Item = &WaypointEnd> {
        self.records.iter().filter_map(|r| match r {
            Record::WaypointEnd(w) => Some(w),
            _ => None,
        })
    }

    /// The events, in order.
    pub fn events(&self) -> impl Iterator<Item = &Event> {
        self.records.iter().filter_map(|r| match r {
            Record::Event(e) => Some(e),
            _ => None,
        })
    }
}
