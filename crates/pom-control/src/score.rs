//! Scoring a written letter as the paper's letter table does (the table under Fig. 5, Sec. V-B):
//! [`score_letter`] over the POM paths of its waypoints, and [`WaypointRecorder`], the observer
//! that records those paths from Alg. 1.
//!
//! One definition serves every caller: the simulated experiments, which time a letter by its
//! iterations at the paper's loop rate, and a report of a run on a hand, which times it by the
//! clock. The time is therefore an input; everything else is computed here.
//!
//! # What the paper's columns mean
//!
//! The table records for each letter "the number of waypoints, time, expected point-to-point
//! (PTP) distance, actual distance traveled, and waypoint error" (Fig. 5's caption):
//!
//! - **Time** is the time the letter took on the physical hand. The paper's loop runs at 30 Hz —
//!   "300 iterations (10 seconds)", "100 iterations (3.3 seconds)" (Sec. V-A, V-B) — so on a
//!   hand the time is the wall-clock time of the letter's iterations, and in a simulation (which
//!   has no clock of its own) its equivalent is the iterations at that rate,
//!   [`PAPER_LOOP_RATE_HZ`] ([`iterations_time`]).
//! - **PTP distance** is the *expected* length of the letter: the sum of the straight segments
//!   between consecutive waypoints. The letters are written "in a top-down view" (Fig. 5) in a
//!   plane parallel to the palm, so the segments are measured in the palm's x–y plane. For a letter
//!   in one such plane (every letter of the table) this is its length in space; for the letter C
//!   of Fig. 7A, whose later waypoints move to the POM's new height when the object is pushed
//!   down in the grasp, the height change is no stroke and does not count.
//! - **Distance traveled** is the length of the path the tracked POM actually took while writing,
//!   from the first waypoint on (the run to the first waypoint brings the POM to the start of the
//!   letter and is not writing): the sum of the distances between consecutive observed POM
//!   positions within each waypoint's run, in space, as Alg. 1's [`Outcome::traveled`] counts
//!   them. A jump between one waypoint's last observation and the next one's first (a re-grasp,
//!   Fig. 7A) is not counted.
//! - **Waypoint error** is mean ± standard deviation of the final distance ε from the POM to each
//!   waypoint (Alg. 1 line 13, in space) — "the object was manipulated until the POM reached
//!   within d = 2 mm" — the standard deviation of the population (divided by n; the paper does not
//!   say which).

use std::time::Duration;

use nalgebra::Point3;

use crate::error::{ControlError, Result};
use crate::observe::ControlObserver;
use crate::outcome::Outcome;
#[cfg(doc)]
use crate::outcome::Termination;

/// The paper's loop rate, Hz: 300 iterations are 10 s (Sec. V-A, V-B).
pub const PAPER_LOOP_RATE_HZ: f64 = 30.0;

/// The time `iterations` commands take at the paper's loop rate ([`PAPER_LOOP_RATE_HZ`]): a
/// simulation's equivalent of a hand's wall-clock time.
#[must_use]
pub fn iterations_time(iterations: usize) -> Duration {
    Duration::from_secs_f64(iterations as f64 / PAPER_LOOP_RATE_HZ)
}

/// One waypoint's run of Alg. 1, as [`score_letter`] reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaypointRun<'a> {
    /// Every POM position observed while this waypoint was the goal, in order, palm frame, m: the
    /// goal's first observation (Alg. 1 lines 1–3), then one per iteration (lines 10–12). Empty
    /// when the run ended before it saw the POM.
    pub path: &'a [Point3<f64>],
    /// Whether the run reached its waypoint ([`Termination::Reached`]).
    pub reached: bool,
}

/// The waypoint error of a letter: mean and standard deviation of the final distances, m.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ErrorSpread {
    /// The mean, m.
    pub mean: f64,
    /// The population standard deviation, m.
    pub sd: f64,
}

/// A letter's row of the paper's letter table (see the [module docs](self) for what each column
/// means). Lengths in metres.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LetterScore {
    /// The letter's waypoints.
    pub waypoints: usize,
    /// Waypoints whose run started (the runs given).
    pub started: usize,
    /// Waypoints reached.
    pub reached: usize,
    /// The time the caller measured.
    pub time: Duration,
    /// The expected point-to-point length: the waypoints' polyline in the palm's x–y plane, m.
    pub ptp: f64,
    /// The POM's path length from the first waypoint on, m.
    pub traveled: f64,
    /// The final distance to each waypoint whose run observed the POM; `None` when none did.
    pub error: Option<ErrorSpread>,
}

impl LetterScore {
    /// Whether every waypoint was reached.
    #[must_use]
    pub fn all_reached(&self) -> bool {
        self.reached == self.waypoints
    }
}

/// Scores a letter: its `waypoints` (palm frame, in writing order), the `runs` of the waypoints
/// that were started (the first `runs.len()` waypoints, in order; a run that stopped the letter
/// early leaves the rest unstarted) and the `time` the letter took, as the caller measures it —
/// wall-clock time on a hand, [`iterations_time`] in a simulation. The [module docs](self) define
/// each figure.
///
/// # Errors
/// [`ControlError::TooManyRuns`] for more runs than waypoints,
/// [`ControlError::NonFiniteWaypoint`] and [`ControlError::NonFinitePath`] for a NaN or infinite
/// coordinate.
///
/// # Example
///
/// ```
/// use std::time::Duration;
/// use nalgebra::Point3;
/// use pom_control::score::{WaypointRun, score_letter};
///
/// // An L: down 3 cm, then right 4 cm.
/// let waypoints = [
///     Point3::new(0.0, 0.03, 0.1),
///     Point3::new(0.0, 0.0, 0.1),
///     Point3::new(0.04, 0.0, 0.1),
/// ];
/// // The POM starts on the first waypoint, then steps 1 cm at a time, ending 1 mm short of each.
/// let p = |x: f64, y: f64| Point3::new(x, y, 0.1);
/// let first = [p(0.0, 0.03)];
/// let down = [p(0.0, 0.03), p(0.0, 0.02), p(0.0, 0.011)];
/// let right = [p(0.0, 0.011), p(0.01, 0.0), p(0.039, 0.0)];
/// let runs = [
///     WaypointRun { path: &first, reached: true },
///     WaypointRun { path: &down, reached: true },
///     WaypointRun { path: &right, reached: true },
/// ];
/// let score = score_letter(&waypoints, &runs, Duration::from_secs(2))?;
/// assert!((score.ptp - 0.07).abs() < 1e-12);
/// assert!(score.all_reached());
/// let error = score.error.expect("every run saw the POM");
/// assert!((error.mean - (0.0 + 0.011 + 0.001) / 3.0).abs() < 1e-12);
/// # Ok::<(), pom_control::ControlError>(())
/// ```
pub fn score_letter(
    waypoints: &[Point3<f64>],
    runs: &[WaypointRun<'_>],
    time: Duration,
) -> Result<LetterScore> {
    if runs.len() > waypoints.len() {
        return Err(ControlError::TooManyRuns {
            waypoints: waypoints.len(),
            runs: runs.len(),
        });
    }
    let finite = |p: &Point3<f64>| p.coords.iter().all(|c| c.is_finite());
    if let Some(index) = waypoints.iter().position(|w| !finite(w)) {
        return Err(ControlError::NonFiniteWaypoint { index });
    }
    for (run, r) in runs.iter().enumerate() {
        if let Some(point) = r.path.iter().position(|p| !finite(p)) {
            return Err(ControlError::NonFinitePath { run, point });
        }
    }
    let ptp = waypoints
        .windows(2)
        .map(|w| (w[1].xy() - w[0].xy()).norm())
        .sum::<f64>();
    // `+ 0.0` turns an empty sum's −0.0 into 0.0.
    let traveled = runs
        .iter()
        .skip(1)
        .map(|r| path_length(r.path))
        .sum::<f64>()
        + 0.0;
    let errors = || {
        runs.iter()
            .zip(waypoints)
            .filter_map(|(r, w)| r.path.last().map(|p| (p - w).norm()))
    };
    let n = errors().count();
    let error = (n > 0).then(|| {
        let mean = errors().sum::<f64>() / n as f64;
        let sd = (errors().map(|e| (e - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        ErrorSpread { mean, sd }
    });
    Ok(LetterScore {
        waypoints: waypoints.len(),
        started: runs.len(),
        reached: runs.iter().filter(|r| r.reached).count(),
        time,
        ptp,
        traveled,
        error,
    })
}

/// The length of a polyline in space, m, summed in order as Alg. 1 sums [`Outcome::traveled`].
fn path_length(path: &[Point3<f64>]) -> f64 {
    let mut length = 0.0;
    for w in path.windows(2) {
        length += (w[1] - w[0]).norm();
    }
    length
}

/// An observer that records what [`score_letter`] needs of a waypoint sequence run by Alg. 1
/// ([`PomController::run_waypoints`](crate::PomController::run_waypoints) or one
/// [`reach`](crate::PomController::reach) per waypoint): every observed POM position, where each
/// goal's run ends in that path, whether it reached its goal, and the commands sent.
///
/// # Example
///
/// ```no_run
/// # fn run(
/// #     controller: &mut pom_control::PomController<
/// #         impl pom_control::Hand, impl pom_control::Tracker, impl pom_control::TransitionMap>,
/// #     waypoints: &[nalgebra::Point3<f64>],
/// # ) -> Result<(), pom_control::ControlError> {
/// use pom_control::score::{WaypointRecorder, iterations_time, score_letter};
///
/// let mut recorder = WaypointRecorder::default();
/// controller.run_waypoints(waypoints, &mut recorder)?;
/// let time = iterations_time(recorder.commands()); // a simulation's time; a hand's is the clock's
/// let score = score_letter(waypoints, &recorder.runs(), time)?;
/// # Ok(()) }
/// ```
#[derive(Debug, Clone, Default)]
pub struct WaypointRecorder {
    path: Vec<Point3<f64>>,
    /// Per finished goal: the end of its run in `path` and whether it was reached.
    ends: Vec<(usize, bool)>,
    commands: usize,
}

impl WaypointRecorder {
    /// Every POM position observed, palm frame, in order.
    #[must_use]
    pub fn path(&self) -> &[Point3<f64>] {
        &self.path
    }

    /// The commands sent to the hand (Alg. 1 iterations with a command).
    #[must_use]
    pub fn commands(&self) -> usize {
        self.commands
    }

    /// The finished goals' runs, in order.
    #[must_use]
    pub fn runs(&self) -> Vec<WaypointRun<'_>> {
        let mut start = 0;
        self.ends
            .iter()
            .map(|&(end, reached)| {
                let run = WaypointRun {
                    path: &self.path[start..end],
                    reached,
                };
                start = end;
                run
            })
            .collect()
    }
}

impl ControlObserver for WaypointRecorder {
    fn on_pom(&mut self, _iteration: usize, pom: &Point3<f64>, _error: f64) {
        self.path.push(*pom);
    }
    fn on_command(&mut self, _iteration: usize, _step: &[f64]) {
        self.commands += 1;
    }
    fn on_outcome(&mut self, _goal: &Point3<f64>, outcome: &Outcome) {
        self.ends.push((self.path.len(), outcome.reached()));
    }
}

/// One written letter, as the table under Fig. 5: its [`LetterScore`] (the
/// [`score`](crate::score) module defines each figure) and what a plot of it needs. Lengths in
/// metres.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LetterResult {
    /// The letter.
    pub letter: char,
    /// Its waypoints.
    pub waypoints: usize,
    /// Time, s: a simulation's iterations at 30 Hz ([`iterations_time`]), a hand's wall-clock
    /// time.
    pub time: f64,
    /// Point-to-point length of the waypoints in the palm's x–y plane, m.
    pub ptp: f64,
    /// Distance the POM travelled from the first waypoint on, m.
    pub traveled: f64,
    /// Final distance to each waypoint, mean, m (over the waypoints whose run saw the POM; 0
    /// when none did).
    pub error_mean: f64,
    /// Its population standard deviation, m.
    pub error_sd: f64,
    /// Whether every waypoint was reached.
    pub reached: bool,
    /// How many of the waypoints were reached ([`LetterScore::reached`]): with a planner that
    /// ends an unreachable waypoint and goes on to the next, a letter can be written in part.
    /// 0 in JSON written before the field existed.
    #[serde(default)]
    pub waypoints_reached: usize,
    /// The waypoints in the writing plane (palm x, y), m.
    pub target_xy: Vec<[f64; 2]>,
    /// The POM path in the writing plane (palm x, y), m.
    pub path_xy: Vec<[f64; 2]>,
    /// Indices into `path_xy` where the path jumps because the object was re-grasped (Fig. 7A):
    /// the path is the pieces between them, and the jump is no stroke.
    #[serde(default)]
    pub path_breaks: Vec<usize>,
    /// Indices into the waypoints at which the contacts changed (the POM had just reached that
    /// waypoint when the object was pushed down).
    #[serde(default)]
    pub changes: Vec<usize>,
    /// The reachable bound: waypoints within d of a POM the start grasp reaches by valid steps
    /// (`LetterResult::count_reachable`, feature `experiments`; `None` when not computed, and for a letter written
    /// across contact changes, whose grasps differ).
    #[serde(default)]
    pub reachable: Option<usize>,
}

impl LetterResult {
    /// The row of `letter` from its `score`, its `waypoints` and the POM's `path` (palm frame),
    /// with no path breaks, contact changes or reachable bound.
    #[must_use]
    pub fn from_score(
        letter: char,
        score: &LetterScore,
        waypoints: &[Point3<f64>],
        path: &[Point3<f64>],
    ) -> Self {
        let error = score.error.unwrap_or(ErrorSpread { mean: 0.0, sd: 0.0 });
        Self {
            letter,
            waypoints: score.waypoints,
            time: score.time.as_secs_f64(),
            ptp: score.ptp,
            traveled: score.traveled,
            error_mean: error.mean,
            error_sd: error.sd,
            reached: score.all_reached(),
            waypoints_reached: score.reached,
            target_xy: waypoints.iter().map(|p| [p.x, p.y]).collect(),
            path_xy: path.iter().map(|p| [p.x, p.y]).collect(),
            path_breaks: Vec::new(),
            changes: Vec::new(),
            reachable: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
        Point3::new(x, y, z)
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-15
    }

    #[test]
    fn a_letter_written_exactly_scores_its_own_length_and_no_error() {
        // A 3-4-5 triangle's two legs: PTP 0.003 + 0.004.
        let w = [p(0.0, 0.0, 0.1), p(0.003, 0.0, 0.1), p(0.003, 0.004, 0.1)];
        let (a, b, c) = ([w[0]], [w[0], w[1]], [w[1], w[2]]);
        let runs = [
            WaypointRun {
                path: &a,
                reached: true,
            },
            WaypointRun {
                path: &b,
                reached: true,
            },
            WaypointRun {
                path: &c,
                reached: true,
            },
        ];
        let s = score_letter(&w, &runs, Duration::from_millis(1500)).unwrap();
        assert!(close(s.ptp, 0.007), "{}", s.ptp);
        assert!(close(s.traveled, 0.007), "{}", s.traveled);
        assert_eq!(s.error, Some(ErrorSpread { mean: 0.0, sd: 0.0 }));
        assert_eq!((s.waypoints, s.started, s.reached), (3, 3, 3));
        assert!(s.all_reached());
        assert_eq!(s.time, Duration::from_millis(1500));
    }

    #[test]
    fn ptp_is_measured_in_the_palm_plane_and_traveled_in_space() {
        // The second waypoint is 3 mm across and 4 mm higher (a contact change's new height):
        // PTP counts the 3 mm only; the path climbs with it, and traveled counts 5 mm.
        let w = [p(0.0, 0.0, 0.1), p(0.003, 0.0, 0.104)];
        let (a, b) = ([w[0]], [w[0], w[1]]);
        let runs = [
            WaypointRun {
                path: &a,
                reached: true,
            },
            WaypointRun {
                path: &b,
                reached: true,
            },
        ];
        let s = score_letter(&w, &runs, Duration::ZERO).unwrap();
        assert!(close(s.ptp, 0.003), "{}", s.ptp);
        assert!(close(s.traveled, 0.005), "{}", s.traveled);
    }

    #[test]
    fn traveled_skips_the_approach_and_the_jumps_between_runs() {
        let w = [p(0.0, 0.0, 0.0), p(0.01, 0.0, 0.0)];
        // The approach (2 cm) does not count; the run to the second waypoint starts 5 cm away
        // (a re-grasp moved the POM between runs) and moves 1 mm + 2 mm.
        let a = [p(-0.02, 0.0, 0.0), p(0.0, 0.0, 0.0)];
        let b = [p(0.0, 0.05, 0.0), p(0.001, 0.05, 0.0), p(0.001, 0.048, 0.0)];
        let runs = [
            WaypointRun {
                path: &a,
                reached: true,
            },
            WaypointRun {
                path: &b,
                reached: false,
            },
        ];
        let s = score_letter(&w, &runs, Duration::ZERO).unwrap();
        assert!(close(s.traveled, 0.003), "{}", s.traveled);
        assert_eq!(s.reached, 1);
        assert!(!s.all_reached());
    }

    #[test]
    fn the_error_is_the_final_distances_mean_and_population_sd() {
        // Final distances 1 mm and 3 mm: mean 2 mm, population sd 1 mm.
        let w = [p(0.0, 0.0, 0.0), p(0.01, 0.0, 0.0)];
        let a = [p(0.005, 0.0, 0.0), p(0.0, 0.0, 0.001)];
        let b = [p(0.0, 0.0, 0.0), p(0.01, 0.003, 0.0)];
        let runs = [
            WaypointRun {
                path: &a,
                reached: true,
            },
            WaypointRun {
                path: &b,
                reached: false,
            },
        ];
        let e = score_letter(&w, &runs, Duration::ZERO)
            .unwrap()
            .error
            .unwrap();
        assert!(close(e.mean, 0.002) && close(e.sd, 0.001), "{e:?}");
    }

    #[test]
    fn unstarted_and_unobserved_waypoints_have_no_error_and_are_not_reached() {
        let w = [p(0.0, 0.0, 0.0), p(0.01, 0.0, 0.0), p(0.02, 0.0, 0.0)];
        let a = [p(0.0, 0.0, 0.002)];
        // The second run ended before its first observation; the third never started.
        let runs = [
            WaypointRun {
                path: &a,
                reached: false,
            },
            WaypointRun {
                path: &[],
                reached: false,
            },
        ];
        let s = score_letter(&w, &runs, Duration::ZERO).unwrap();
        assert_eq!((s.waypoints, s.started, s.reached), (3, 2, 0));
        assert_eq!(
            s.error,
            Some(ErrorSpread {
                mean: 0.002,
                sd: 0.0
            })
        );
        assert!(close(s.ptp, 0.02));
        assert_eq!(s.traveled.to_bits(), 0.0f64.to_bits(), "+0, not -0");
        let none = score_letter(&w, &[], Duration::ZERO).unwrap();
        assert_eq!(none.error, None);
        assert_eq!(none.started, 0);
    }

    #[test]
    fn bad_input_is_a_typed_error() {
        let w = [p(0.0, 0.0, 0.0)];
        let a = [p(0.0, 0.0, 0.0)];
        let run = WaypointRun {
            path: &a,
            reached: true,
        };
        assert_eq!(
            score_letter(&w, &[run, run], Duration::ZERO),
            Err(ControlError::TooManyRuns {
                waypoints: 1,
                runs: 2
            })
        );
        let nan = [p(0.0, f64::NAN, 0.0)];
        assert_eq!(
            score_letter(&nan, &[], Duration::ZERO),
            Err(ControlError::NonFiniteWaypoint { index: 0 })
        );
        let bad = [p(0.0, 0.0, 0.0), p(f64::INFINITY, 0.0, 0.0)];
        let run = WaypointRun {
            path: &bad,
            reached: false,
        };
        assert_eq!(
            score_letter(&w, &[run], Duration::ZERO),
            Err(ControlError::NonFinitePath { run: 0, point: 1 })
        );
    }

    #[test]
    fn the_recorder_splits_the_path_at_each_goals_end() {
        use crate::outcome::Termination;
        let outcome = |termination| Outcome {
            error: 0.0,
            iterations: 1,
            termination,
            traveled: 0.0,
            modes: crate::ModeCounts::default(),
        };
        let goal = p(0.0, 0.0, 0.0);
        let mut r = WaypointRecorder::default();
        r.on_pom(0, &p(1.0, 0.0, 0.0), 0.0);
        r.on_command(1, &[0.0; 3]);
        r.on_pom(1, &p(2.0, 0.0, 0.0), 0.0);
        r.on_outcome(&goal, &outcome(Termination::Reached));
        // A goal that ended before its first observation.
        r.on_outcome(&goal, &outcome(Termination::Interrupted));
        r.on_pom(0, &p(3.0, 0.0, 0.0), 0.0);
        r.on_outcome(&goal, &outcome(Termination::IterationLimit));
        let runs = r.runs();
        assert_eq!(runs.len(), 3);
        assert_eq!(runs[0].path, &[p(1.0, 0.0, 0.0), p(2.0, 0.0, 0.0)]);
        assert!(runs[0].reached);
        assert!(runs[1].path.is_empty() && !runs[1].reached);
        assert_eq!(runs[2].path, &[p(3.0, 0.0, 0.0)]);
        assert!(!runs[2].reached);
        assert_eq!(r.commands(), 1);
        assert_eq!(r.path().len(), 3);
    }

    #[test]
    fn iterations_time_is_at_thirty_hertz() {
        assert_eq!(iterations_time(300), Duration::from_secs(10));
        assert_eq!(iterations_time(0), Duration::ZERO);
    }
}
