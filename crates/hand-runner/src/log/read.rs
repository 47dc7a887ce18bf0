//! Reading a run log back, to its first damaged line, with a bound on every line.

use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use serde::Serialize;

use super::{End, Event, Header, Iteration, LOG_VERSIONS, LogError, Record, WaypointEnd};

/// The longest line a log reader accepts, bytes. The longest line the runner writes is the
/// `goals` event (or a `contact_changed` event repeating it): about 130 bytes a goal, 1.3 MB at
/// [`MAX_GOALS`](crate::task::MAX_GOALS); 16 MiB leaves ten times that and still stops a reader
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
                    if !LOG_VERSIONS.contains(&h.version) {
                        return Err(bad(format!(
                            "log version {} (this program reads versions {} to {})",
                            h.version,
                            LOG_VERSIONS.start(),
                            LOG_VERSIONS.end()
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
