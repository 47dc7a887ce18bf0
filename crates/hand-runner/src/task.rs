//! What a run does: letters, a waypoint file, random waypoints, or the letter C across contact
//! changes. A task becomes its goals once the grasp is formed, relative to the POM seen then.

use std::path::Path;

use nalgebra::{Point3, Vector3};
use pom_control::letters::Letter;
use pom_control::letters::{CONTACT_CHANGES, WRITING_OBJECT, WRITING_POM_HEIGHT};
use pom_control::random_waypoints;

use crate::log::Goal;

/// A run's task.
#[derive(Debug, Clone, PartialEq)]
pub enum Task {
    /// Letters (A–Z), each centred on the start POM (plus `origin`), scaled by `scale`, in the
    /// plane parallel to the palm (Sec. V-B). Before every letter after the first the POM is
    /// driven back to the centre (a goal of segment `return`, not scored).
    Write {
        /// The letters.
        text: String,
        /// Scale of the letters (1: the paper's 9.3 mm tall letters).
        scale: f64,
        /// Offset of the letters' centre from the start POM, m.
        origin: [f64; 3],
    },
    /// POM goals from a CSV file, palm frame, m (`x,y,z` per line, an optional header).
    Waypoints {
        /// Where the goals came from.
        source: String,
        /// The goals.
        goals: Vec<[f64; 3]>,
    },
    /// Table I's protocol: `n` seeded random goals in a ball of `radius` around the start POM.
    Random {
        /// Goals.
        n: usize,
        /// Radius of the ball, m.
        radius: f64,
        /// Seed.
        seed: u64,
    },
    /// The letter C with the object pushed down in the grasp before its second and third strokes
    /// (Sec. V-C, Fig. 7): the operator is asked at each change.
    ContactChange,
    /// The paper's collection protocol on the hand (Sec. IV-B): `steps` seeded random actuation
    /// steps of about `step_rad` around the grasp, within the limits, re-centring towards the
    /// start actuation before a limit ([`Explore`](crate::explore::Explore)), whose log gives
    /// observed action–reaction pairs ([`crate::log::pairs`]). Its goals are
    /// [`EXPLORE_GOAL_STEPS`] steps each (segment `explore`), aimed at a point
    /// [`EXPLORE_GOAL_OFFSET`] beyond the start POM that the walk never reaches: the executor
    /// runs and logs the steps, the explorer chooses them.
    Explore {
        /// Steps in all.
        steps: usize,
        /// Seed of the steps.
        seed: u64,
        /// The steps' typical size, rad (sizes uniform in [½, 3⁄2] × this).
        step_rad: f64,
    },
}

/// The steps of each goal of an explore task (the last one has the rest): Alg. 1's default
/// iteration limit, so that a log of an explore run reads like any other.
pub const EXPLORE_GOAL_STEPS: usize = 300;

/// How far beyond the start POM (along the palm's z axis) an explore task's goals lie, m: 10 cm,
/// twenty times the POM motion of the explorer's widest excursion, so that no goal is reached.
pub const EXPLORE_GOAL_OFFSET: f64 = 0.1;

/// The most steps an explore task takes: [`MAX_GOALS`] goals of [`EXPLORE_GOAL_STEPS`] (28
/// hours at 30 Hz).
pub const MAX_EXPLORE_STEPS: usize = MAX_GOALS * EXPLORE_GOAL_STEPS;

/// Why a task is unusable.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TaskError {
    /// A character outside A–Z.
    #[error("cannot write {0:?}: letters are A–Z")]
    NoLetter(char),
    /// Nothing to do.
    #[error("the task has no goals")]
    Empty,
    /// A bad number.
    #[error("{name} = {value}: {reason}")]
    Bad {
        /// The option.
        name: &'static str,
        /// Its value.
        value: String,
        /// Why.
        reason: &'static str,
    },
    /// More goals than a run may have ([`MAX_GOALS`]).
    #[error(
        "{what} makes {goals} goals, more than the {max} a run may have (20 times Table I's 500; \
         see docs/reliability.md)",
        max = MAX_GOALS
    )]
    TooManyGoals {
        /// What asked for them: the option and its value (`--n 100000`), the letters.
        what: String,
        /// How many goals that makes.
        goals: usize,
    },
    /// A goal that no run can have.
    #[error("goal {index}: {reason}")]
    Goal {
        /// The goal's index, from 0.
        index: usize,
        /// Why.
        reason: String,
    },
    /// A waypoint file that cannot be read.
    #[error("{path}:{line}: {reason}")]
    File {
        /// The file.
        path: String,
        /// The line, from 1 (0: the file itself).
        line: usize,
        /// Why.
        reason: String,
    },
}

/// The most goals a task may have, whatever its kind (`random --n`, the letters of `write`, the
/// rows of a waypoint file). 20 times the largest protocol of the paper (Table I's 500 random
/// waypoints per object); at the default 30 Hz and Alg. 1's 300 iterations per goal it is up to
/// 28 hours of running, far beyond any session with a hand. It also keeps what happens after
/// the grasp is formed small: the goals are made then (relative to the POM seen), the seeded
/// random goals' spacing check is quadratic (5·10⁷ distance checks at the bound), and the log's
/// `goals` event is one line of about 1.3 MB. Checked by [`Task::validate`] and by
/// [`Task::waypoint_file`], before anything moves.
pub const MAX_GOALS: usize = 10_000;
/// The longest line of a waypoint file, bytes: a row of three full-precision numbers is under
/// 80 bytes, so 4 KiB leaves room for any comment and stops at once on a file with no line
/// breaks (`/dev/zero`, a binary file).
pub const MAX_WAYPOINT_LINE: usize = 4096;
/// The largest waypoint file, bytes: [`MAX_GOALS`] rows of 1.6 KiB each (a row and a long
/// comment). Checked from the file's size for a regular file, while reading for anything else
/// (a pipe, a device).
pub const MAX_WAYPOINT_FILE: u64 = 16 << 20;
/// The farthest a goal may lie from the palm origin, m: nothing the Model O holds is further.
const MAX_REACH: f64 = 0.5;

/// Whether a waypoint file's first row names its columns x, y, z (in metres): `x,y,z`, any
/// case, quoted or not, each name optionally `pom_`-prefixed and followed by the unit `m`
/// (`x_m`, `x (m)`, `x [m]`, `x/m`). `Err` for a header in another unit (`x_mm`).
fn header_row(fields: &[&str]) -> Result<bool, String> {
    if fields.len() != 3 {
        return Ok(false);
    }
    let mut unit_error = None;
    for (f, axis) in fields.iter().zip(['x', 'y', 'z']) {
        let f = f
            .trim()
            .trim_matches(|c| c == '"' || c == '\'')
            .to_ascii_lowercase();
        let f = f.strip_prefix("pom_").unwrap_or(&f);
        let Some(rest) = f.strip_prefix(axis) else {
            return Ok(false);
        };
        let unit: String = rest
            .chars()
            .filter(|c| !matches!(c, '_' | ' ' | '(' | ')' | '[' | ']' | '/'))
            .collect();
        match unit.as_str() {
            "" | "m" => {}
            "mm" | "cm" | "um" | "µm" | "in" => {
                unit_error = Some(format!(
                    "the header {:?} names {unit}: a waypoint file is in metres",
                    fields.join(",")
                ));
            }
            _ => return Ok(false),
        }
    }
    unit_error.map_or(Ok(true), Err)
}

impl Task {
    /// Reads a waypoint file: `x,y,z` in metres per line, palm frame; `#` starts a comment. The
    /// first row may be a header naming the columns (`x,y,z`, or `x_m,y_m,z_m`, …); any other
    /// row that is not three numbers is an error naming its line. The file is read with a bound
    /// ([`MAX_WAYPOINT_FILE`], [`MAX_WAYPOINT_LINE`], [`MAX_GOALS`]), so a device or a pipe that
    /// never ends (`/dev/zero`) ends in an error at once.
    ///
    /// # Errors
    /// [`TaskError::File`] naming the line (0: the file itself), [`TaskError::Empty`].
    pub fn waypoint_file(path: &Path) -> Result<Self, TaskError> {
        use crate::log::{LineEnd, read_line_bounded};
        use std::io::{BufReader, Read};
        let name = path.display().to_string();
        let file_error = |line, reason: String| TaskError::File {
            path: name.clone(),
            line,
            reason,
        };
        let file = std::fs::File::open(path).map_err(|e| file_error(0, e.to_string()))?;
        if let Ok(meta) = file.metadata() {
            if meta.is_dir() {
                return Err(file_error(0, "a directory, not a waypoint file".into()));
            }
            if meta.is_file() && meta.len() > MAX_WAYPOINT_FILE {
                return Err(file_error(
                    0,
                    format!(
                        "{} bytes, more than the {MAX_WAYPOINT_FILE} a waypoint file may have \
                         (at most {MAX_GOALS} goals)",
                        meta.len()
                    ),
                ));
            }
        }
        let mut reader = BufReader::new(file.take(MAX_WAYPOINT_FILE + 1));
        let mut goals = Vec::new();
        let mut buf = Vec::new();
        let mut seen_content = false;
        for n in 1.. {
            let bad = |reason: String| file_error(n, reason);
            let end = read_line_bounded(&mut reader, &mut buf, MAX_WAYPOINT_LINE)
                .map_err(|e| bad(e.to_string()))?;
            // The reader stops after MAX_WAYPOINT_FILE + 1 bytes: once they are all taken, the
            // input (a pipe, a device: its size is not known up front) is too long.
            if reader.get_ref().limit() == 0 {
                return Err(file_error(
                    0,
                    format!(
                        "more than {MAX_WAYPOINT_FILE} bytes: not a waypoint file (at most \
                         {MAX_GOALS} goals)"
                    ),
                ));
            }
            match end {
                LineEnd::Eof => break,
                LineEnd::TooLong if buf.contains(&0) => {
                    return Err(bad("a NUL byte: not a text file".into()));
                }
                LineEnd::TooLong => {
                    return Err(bad(format!(
                        "longer than {MAX_WAYPOINT_LINE} bytes: not a waypoint file"
                    )));
                }
                LineEnd::Newline | LineEnd::Unterminated => {}
            }
            if buf.contains(&0) {
                return Err(bad("a NUL byte: not a text file".into()));
            }
            let text = std::str::from_utf8(&buf)
                .map_err(|e| bad(format!("not UTF-8 text (at byte {})", e.valid_up_to())))?;
            let line = text.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let first = !seen_content;
            seen_content = true;
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            let values: Result<Vec<f64>, _> = fields.iter().map(|f| f.parse::<f64>()).collect();
            let Ok(v) = values else {
                if first && header_row(&fields).map_err(bad)? {
                    continue;
                }
                return Err(bad(format!(
                    "expected x,y,z numbers in metres{}, found {line:?}",
                    if first { " (or a header x,y,z)" } else { "" }
                )));
            };
            if v.len() != 3 {
                return Err(bad(format!("expected 3 values, found {}", v.len())));
            }
            let p = [v[0], v[1], v[2]];
            check_goal(&p).map_err(bad)?;
            if goals.len() == MAX_GOALS {
                return Err(bad(format!(
                    "more than {MAX_GOALS} goals, the most a run may have"
                )));
            }
            goals.push(p);
        }
        if goals.is_empty() {
            return Err(TaskError::Empty);
        }
        Ok(Self::Waypoints {
            source: name,
            goals,
        })
    }

    /// How many goals the task makes (`return` goals included), counted without making them.
    /// Saturates rather than overflows.
    #[must_use]
    pub fn goal_count(&self) -> usize {
        match self {
            Self::Write { text, .. } => text
                .chars()
                .filter(|c| !c.is_whitespace())
                .filter_map(Letter::new)
                .enumerate()
                .fold(0usize, |n, (k, l)| {
                    n.saturating_add(l.waypoints.len() + usize::from(k > 0))
                }),
            Self::Waypoints { goals, .. } => goals.len(),
            Self::Random { n, .. } => *n,
            Self::ContactChange => Letter::new('C').map_or(0, |l| l.waypoints.len()),
            Self::Explore { steps, .. } => steps.div_ceil(EXPLORE_GOAL_STEPS),
        }
    }

    /// The iterations goal `goal` runs, when the task fixes them (an explore task's goals:
    /// [`EXPLORE_GOAL_STEPS`], the last one the rest); `None`: Alg. 1's own limit.
    #[must_use]
    pub fn goal_iterations(&self, goal: usize) -> Option<usize> {
        match self {
            Self::Explore { steps, .. } => Some(
                steps
                    .saturating_sub(goal * EXPLORE_GOAL_STEPS)
                    .min(EXPLORE_GOAL_STEPS),
            ),
            _ => None,
        }
    }

    /// Checks the task's settings.
    ///
    /// # Errors
    /// [`TaskError`].
    pub fn validate(&self) -> Result<(), TaskError> {
        match self {
            Self::Write {
                text,
                scale,
                origin,
            } => {
                if let Some(c) = text
                    .chars()
                    .find(|c| !c.is_whitespace() && Letter::new(*c).is_none())
                {
                    return Err(TaskError::NoLetter(c));
                }
                if text.trim().is_empty() {
                    return Err(TaskError::Empty);
                }
                let goals = self.goal_count();
                if goals > MAX_GOALS {
                    return Err(TaskError::TooManyGoals {
                        what: format!(
                            "TEXT ({} letters)",
                            text.chars().filter(|c| !c.is_whitespace()).count()
                        ),
                        goals,
                    });
                }
                if !(scale.is_finite() && *scale > 0.0 && *scale <= 10.0) {
                    return Err(TaskError::Bad {
                        name: "--scale",
                        value: scale.to_string(),
                        reason: "need a scale in (0, 10]",
                    });
                }
                if !origin.iter().all(|c| c.is_finite() && c.abs() <= 0.05) {
                    return Err(TaskError::Bad {
                        name: "--origin-mm",
                        value: format!("{:?}", origin.map(|c| c * 1e3)),
                        reason: "need finite offsets of at most 50 mm",
                    });
                }
                Ok(())
            }
            Self::Waypoints { goals, source } => {
                if goals.is_empty() {
                    return Err(TaskError::Empty);
                }
                if goals.len() > MAX_GOALS {
                    return Err(TaskError::TooManyGoals {
                        what: format!("the waypoints of {source}"),
                        goals: goals.len(),
                    });
                }
                for (i, p) in goals.iter().enumerate() {
                    check_goal(p).map_err(|reason| TaskError::Goal { index: i, reason })?;
                }
                Ok(())
            }
            Self::ContactChange => Ok(()),
            Self::Explore {
                steps, step_rad, ..
            } => {
                if *steps == 0 {
                    return Err(TaskError::Empty);
                }
                if *steps > MAX_EXPLORE_STEPS {
                    return Err(TaskError::TooManyGoals {
                        what: format!("--steps {steps}"),
                        goals: self.goal_count(),
                    });
                }
                if !(step_rad.is_finite()
                    && *step_rad > 0.0
                    && *step_rad <= crate::explore::MAX_STEP_RAD)
                {
                    return Err(TaskError::Bad {
                        name: "--step-rad",
                        value: step_rad.to_string(),
                        reason: "need a step in (0, 0.2] rad",
                    });
                }
                Ok(())
            }
            Self::Random { n, radius, .. } => {
                if *n == 0 {
                    return Err(TaskError::Empty);
                }
                if *n > MAX_GOALS {
                    return Err(TaskError::TooManyGoals {
                        what: format!("--n {n}"),
                        goals: *n,
                    });
                }
                if !(radius.is_finite() && *radius > 0.0 && *radius <= 0.05) {
                    return Err(TaskError::Bad {
                        name: "--radius-mm",
                        value: (radius * 1e3).to_string(),
                        reason: "need a radius in (0, 50] mm",
                    });
                }
                Ok(())
            }
        }
    }

    /// `write`, `waypoints`, `random` or `contact-change`.
    #[must_use]
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Write { .. } => "write",
            Self::Waypoints { .. } => "waypoints",
            Self::Random { .. } => "random",
            Self::ContactChange => "contact-change",
            Self::Explore { .. } => "explore",
        }
    }

    /// A one-line description.
    #[must_use]
    pub fn describe(&self) -> String {
        match self {
            Self::Write {
                text,
                scale,
                origin,
            } => format!("write {text:?} at scale {scale}, centre offset {origin:?} m"),
            Self::Waypoints { source, goals } => format!("{} goals from {source}", goals.len()),
            Self::Random { n, radius, seed } => {
                format!("{n} random goals within {radius} m of the start POM, seed {seed}")
            }
            Self::ContactChange => "the letter C across two contact changes (Sec. V-C)".into(),
            Self::Explore {
                steps,
                seed,
                step_rad,
            } => format!(
                "{steps} random actuation steps of about {step_rad} rad around the grasp, seed \
                 {seed} (the collection protocol of Sec. IV-B)"
            ),
        }
    }

    /// The object's contact triangle expected at the start, m, and its POM height, m.
    #[must_use]
    pub fn object(&self) -> ([f64; 3], f64) {
        match self {
            Self::ContactChange => (CONTACT_CHANGES[0].sides, CONTACT_CHANGES[0].pom_height),
            _ => (WRITING_OBJECT, WRITING_POM_HEIGHT),
        }
    }

    /// The goals, for a start POM at `start` (palm frame, m).
    ///
    /// # Errors
    /// [`TaskError`] from [`Task::validate`].
    pub fn goals(&self, start: &Point3<f64>) -> Result<Vec<Goal>, TaskError> {
        self.validate()?;
        let goal = |segment: &str, index, p: Point3<f64>, change_before| Goal {
            segment: segment.to_owned(),
            index,
            position: [p.x, p.y, p.z],
            change_before,
        };
        Ok(match self {
            Self::Write {
                text,
                scale,
                origin,
            } => {
                let centre = start + Vector3::from(*origin);
                let mut out = Vec::new();
                for (k, c) in text.chars().filter(|c| !c.is_whitespace()).enumerate() {
                    let letter = Letter::new(c).ok_or(TaskError::NoLetter(c))?;
                    if k > 0 {
                        out.push(goal("return", 0, centre, false));
                    }
                    for (i, w) in letter.waypoints.iter().enumerate() {
                        let p = centre + Vector3::new(w[0] * scale, w[1] * scale, 0.0);
                        out.push(goal(&c.to_ascii_uppercase().to_string(), i, p, false));
                    }
                }
                out
            }
            Self::Waypoints { goals, .. } => goals
                .iter()
                .enumerate()
                .map(|(i, p)| goal("waypoints", i, Point3::from(*p), false))
                .collect(),
            Self::Random { n, radius, seed } => random_waypoints(start, *radius, *n, *seed)
                .into_iter()
                .enumerate()
                .map(|(i, p)| goal("random", i, p, false))
                .collect(),
            Self::ContactChange => {
                let letter = Letter::new('C').ok_or(TaskError::NoLetter('C'))?;
                // As `contact_change_c`: the object is pushed down before waypoints 3 and 4
                // (indices 2 and 3), each time the POM has just reached the one before.
                letter
                    .waypoints_at(start)
                    .into_iter()
                    .enumerate()
                    .map(|(i, p)| goal("C", i, p, i >= 2))
                    .collect()
            }
            Self::Explore { .. } => {
                let beyond = start + Vector3::new(0.0, 0.0, EXPLORE_GOAL_OFFSET);
                (0..self.goal_count())
                    .map(|i| goal("explore", i, beyond, false))
                    .collect()
            }
        })
    }
}

/// Checks one goal: finite, and within [`MAX_REACH`] of the palm (a file in millimetres is
/// caught here).
fn check_goal(p: &[f64; 3]) -> Result<(), String> {
    if !p.iter().all(|c| c.is_finite()) {
        return Err("a value is not finite".into());
    }
    if Vector3::from(*p).norm() > MAX_REACH {
        return Err(format!(
            "({}, {}, {}) m is more than {MAX_REACH} m from the palm: positions are in metres",
            p[0], p[1], p[2]
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn letters_are_centred_with_returns_between() {
        let t = Task::Write {
            text: "AB".into(),
            scale: 2.0,
            origin: [0.001, 0.0, 0.0],
        };
        let start = Point3::new(0.0, 0.01, 0.1);
        let g = t.goals(&start).unwrap();
        let a = Letter::new('A').unwrap();
        let b = Letter::new('B').unwrap();
        assert_eq!(g.len(), a.waypoints.len() + 1 + b.waypoints.len());
        assert_eq!(g[a.waypoints.len()].segment, "return");
        assert_eq!(
            g[a.waypoints.len()].position.map(f64::to_bits),
            [0.001, 0.01, 0.1].map(f64::to_bits)
        );
        let w = a.waypoints[1];
        assert!((g[1].position[0] - (0.001 + 2.0 * w[0])).abs() < 1e-15);
        assert!((g[1].position[1] - (0.01 + 2.0 * w[1])).abs() < 1e-15);
        assert!(
            g.iter()
                .all(|g| g.position[2].to_bits() == 0.1f64.to_bits())
        );
    }

    #[test]
    fn contact_change_marks_the_last_two_waypoints() {
        let g = Task::ContactChange.goals(&Point3::origin()).unwrap();
        let flags: Vec<bool> = g.iter().map(|g| g.change_before).collect();
        assert_eq!(flags, [false, false, true, true]);
    }

    #[test]
    fn bad_tasks_are_refused() {
        let w = |text: &str, scale| Task::Write {
            text: text.into(),
            scale,
            origin: [0.0; 3],
        };
        assert!(matches!(
            w("A1", 1.0).validate(),
            Err(TaskError::NoLetter('1'))
        ));
        assert!(matches!(w("  ", 1.0).validate(), Err(TaskError::Empty)));
        assert!(matches!(
            w("A", f64::NAN).validate(),
            Err(TaskError::Bad { .. })
        ));
        assert!(matches!(w("A", 0.0).validate(), Err(TaskError::Bad { .. })));
        let r = Task::Random {
            n: 3,
            radius: -1.0,
            seed: 0,
        };
        assert!(matches!(r.validate(), Err(TaskError::Bad { .. })));
    }

    #[test]
    fn waypoint_files_name_their_bad_lines() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("w.csv");
        std::fs::write(&p, "x,y,z\n0.01,0.02,0.1\n# comment\n0.0,0.0,0.1 # home\n").unwrap();
        let Task::Waypoints { goals, .. } = Task::waypoint_file(&p).unwrap() else {
            panic!("not waypoints")
        };
        assert_eq!(goals, [[0.01, 0.02, 0.1], [0.0, 0.0, 0.1]]);
        for (text, line) in [
            ("0.01,0.02,0.1\n0.0,zero,0.1\n", 2),
            ("x,y,z\n1,2\n", 2),
            ("0,0,NaN\n", 1),
            ("10,20,100\n", 1),
        ] {
            std::fs::write(&p, text).unwrap();
            match Task::waypoint_file(&p) {
                Err(TaskError::File { line: l, .. }) => assert_eq!(l, line, "{text:?}"),
                other => panic!("{text:?}: {other:?}"),
            }
        }
        std::fs::write(&p, "x,y,z\n").unwrap();
        assert!(matches!(Task::waypoint_file(&p), Err(TaskError::Empty)));
    }

    #[test]
    fn every_kind_of_task_is_bounded_before_its_goals_are_made() {
        let random = |n| Task::Random {
            n,
            radius: 0.01,
            seed: 0,
        };
        match random(100_000_000_000).validate() {
            Err(TaskError::TooManyGoals { what, goals }) => {
                assert_eq!(
                    (what.as_str(), goals),
                    ("--n 100000000000", 100_000_000_000)
                );
            }
            other => panic!("{other:?}"),
        }
        random(MAX_GOALS).validate().unwrap();
        let write = |text: String| Task::Write {
            text,
            scale: 1.0,
            origin: [0.0; 3],
        };
        let ab = write("A B".into());
        assert_eq!(ab.goal_count(), ab.goals(&Point3::origin()).unwrap().len());
        let per_a = Letter::new('A').unwrap().waypoints.len() + 1;
        let most = (MAX_GOALS + 1) / per_a;
        write("A".repeat(most)).validate().unwrap();
        match write("A".repeat(most + 1)).validate() {
            Err(TaskError::TooManyGoals { what, goals }) => {
                assert_eq!(what, format!("TEXT ({} letters)", most + 1));
                assert_eq!(goals, (most + 1) * per_a - 1);
            }
            other => panic!("{other:?}"),
        }
        let waypoints = |goals: Vec<[f64; 3]>| Task::Waypoints {
            source: "w.csv".into(),
            goals,
        };
        assert!(matches!(
            waypoints(vec![[0.0, 0.0, 0.1]; MAX_GOALS + 1]).validate(),
            Err(TaskError::TooManyGoals { goals, .. }) if goals == MAX_GOALS + 1
        ));
        assert!(matches!(
            waypoints(vec![[0.0, 0.0, 0.1], [0.0, f64::NAN, 0.1]]).validate(),
            Err(TaskError::Goal { index: 1, .. })
        ));
        assert_eq!(Task::ContactChange.goal_count(), 4);
    }

    fn read(text: &[u8]) -> Result<Task, TaskError> {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("w.csv");
        std::fs::write(&p, text).unwrap();
        Task::waypoint_file(&p)
    }

    fn bad_line(text: &[u8]) -> (usize, String) {
        match read(text) {
            Err(TaskError::File { line, reason, .. }) => (line, reason),
            other => panic!("{:?}: {other:?}", String::from_utf8_lossy(text)),
        }
    }

    #[test]
    fn only_a_recognisable_header_is_taken_as_one() {
        for header in [
            "x,y,z",
            "X, Y, Z",
            "x_m,y_m,z_m",
            "x (m),y (m),z (m)",
            "\"x [m]\",\"y [m]\",\"z [m]\"",
            "pom_x,pom_y,pom_z",
        ] {
            let Ok(Task::Waypoints { goals, .. }) = read(format!("{header}\n0,0,0.1\n").as_bytes())
            else {
                panic!("{header:?} is a header");
            };
            assert_eq!(goals, [[0.0, 0.0, 0.1]], "{header:?}");
        }
        // The file: a mistyped first row is an error naming it, not a header dropped.
        let (line, reason) = bad_line(b"0.004,-0.029,0.18S4\n0.01,0.0,0.1\n");
        assert_eq!(line, 1);
        assert!(reason.contains("\"0.004,-0.029,0.18S4\""), "{reason}");
        for text in ["a,b,c\n0,0,0.1\n", "x,y\n0,0,0.1\n", "y,x,z\n0,0,0.1\n"] {
            assert_eq!(bad_line(text.as_bytes()).0, 1, "{text:?}");
        }
        let (line, reason) = bad_line(b"# mm\nx_mm,y_mm,z_mm\n4,-29,180\n");
        assert_eq!(line, 2);
        assert!(
            reason.contains("names mm") && reason.contains("metres"),
            "{reason}"
        );
        // A header after the first row is an error too.
        assert_eq!(bad_line(b"0,0,0.1\nx,y,z\n").0, 2);
    }

    #[test]
    fn waypoint_files_are_read_with_a_bound() {
        let (line, reason) = bad_line(&[0u8; 10_000]);
        assert_eq!(line, 1);
        assert!(reason.contains("NUL"), "{reason}");
        let long = format!("0,0,0.1 #{}\n", "-".repeat(MAX_WAYPOINT_LINE));
        let (line, reason) = bad_line(format!("0,0,0.1\n{long}").as_bytes());
        assert_eq!(line, 2);
        assert!(reason.contains(&MAX_WAYPOINT_LINE.to_string()), "{reason}");
        assert_eq!(bad_line(b"0,0,0.1\n\xff\xfe,0,0\n").0, 2);
        // A regular file over the bound is refused from its size, unread.
        let big = vec![b'\n'; MAX_WAYPOINT_FILE as usize + 1];
        let (line, reason) = bad_line(&big);
        assert_eq!(line, 0);
        assert!(reason.contains("more than"), "{reason}");
        let rows: String = "0,0,0.1\n".repeat(MAX_GOALS + 1);
        assert_eq!(bad_line(rows.as_bytes()).0, MAX_GOALS + 1);
        let Ok(Task::Waypoints { goals, .. }) = read(&rows.as_bytes()[8..]) else {
            panic!("MAX_GOALS rows are fine")
        };
        assert_eq!(goals.len(), MAX_GOALS);
    }
}
