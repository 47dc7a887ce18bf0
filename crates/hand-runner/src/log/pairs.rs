//! Action–reaction pairs observed on a hand, read back from its run log: the state X and T seen
//! before a step, the step ȧ sent, and the grasp-frame motion Ẋ seen after it — the rows the
//! collection of Sec. IV-B draws from the energy model, here drawn from the hand itself.
//!
//! Iteration i ≥ 1 of a goal logs the step sent at i (`a_dot_sent`) and the observation after it
//! (`x`, `triangle`); iteration i − 1 logs the observation before it. A pair is therefore
//! `features::encode(X_{i−1}, Twist::between(X_{i−1}, X_i), T_{i−1}) → ȧ_i`, exactly as
//! `underactuated_energy::collect` encodes `Grasp::step`'s twist from the grasp before the step
//! (`Twist::between`, palm frame: the one definition of Ẋ).
//!
//! # Lag
//!
//! That holds only when an observation shows the plant as it is at its iteration. A camera that
//! delivers frames L iterations old (the twin's `latency_frames`, any real rig) shows the effect
//! of step i between the observations of iterations i − 1 + L and i + L, so the pair at lag L
//! ([`Lag::Fixed`]) is `features::encode(X_{i−1+L}, Twist::between(X_{i−1+L}, X_{i+L}),
//! T_{i−1+L}) → ȧ_i`. Lag 0 is the pair above ([`pairs`]). [`Lag::Auto`] estimates L from the
//! log itself ([`LagEstimate`]: the lag whose pairs a linear model Ẋ ≈ A·ȧ + b fits best).
//!
//! # Skipped steps
//!
//! A step is skipped, and counted by why ([`Skipped`]), when its observations are not what the
//! pair says they are. "The window" of step i is its iterations i − 1 … i + L, which must all be
//! logged, one after another, in the step's goal; "the observations used" are those of
//! iterations i − 1 + L and i + L (at lag 0: i − 1 and i).
//!
//! - `missing`: the window is not all logged (the first iteration of a goal has nothing before
//!   it in the goal; a cut log; at lag L the last L steps of a goal, whose effect is seen after the
//!   goal ended), or a value is not finite;
//! - `stale`: either observation used is not newer than the one before it (the same frame time,
//!   or the same pose bit for bit although a step was sent): a camera that repeated a frame — the
//!   step after a repeated frame starts from an old observation, so it is stale too;
//! - `contact_change`: a contact change happened anywhere in the window (from the observation
//!   before the step to the last observation used), or T moved by more than [`TRIANGLE_JUMP`]
//!   between the observations used (the contacts moved on the object), or the log's `mode` of
//!   the last observation used calls it a slip;
//! - `regrasp`: any other event in the window (a regrasp, a mode change);
//! - `drop`: the grasp moved by more than [`MAX_STEP_MOTION`] between the observations used (a
//!   drop or a tracking jump), or the last observation used is the last of a goal that ended
//!   because the grasp was lost or the hand or tracker failed or the object dropped (it may be of
//!   the object falling), or it is at or after a `drop` event or a step whose `mode` is `drop`;
//! - `no_step`: nothing was sent (every component of ȧ is 0).

use grasp_frame::{ContactTriangle, FEATURE_COUNT, GraspFrame, Twist, features};
use nalgebra::{Isometry3, Vector3};
use pom_control::TerminationKind;
use serde::Serialize;

use super::{Header, Iteration, Record, RunEvent, RunLog};

mod lag;
#[cfg(test)]
mod tests;

pub use lag::{LagEstimate, LagFit, MIN_FIT_PAIRS, SHARP_MARGIN};

/// The largest change of a side of T between two observations that still counts as the same
/// contacts, m. The contacts of a rigid object are fixed, so T is constant up to tracking noise
/// (the rendered cameras': about 0.1 mm a side); 1 mm is ten times that and a tenth of the
/// smallest contact change the paper makes (Fig. 7: the object pushed 1–2 cm down).
pub const TRIANGLE_JUMP: f64 = 1e-3;

/// The largest grasp-frame motion of one step that is still a step, m of origin travel (or
/// rad of rotation times [`STEP_LEVER`]): 5 mm, more than three times the POM motion
/// of the collection's largest step (0.03 rad: about 1.5 mm) and the paper's per-iteration
/// motion. More is a drop or a tracking jump, not the step's effect.
pub const MAX_STEP_MOTION: f64 = 5e-3;

/// The lever of a rotation in [`MAX_STEP_MOTION`], m: the learned map's (`pom_control`'s
/// `STEP_LEVER`, Table I's POM height).
pub const STEP_LEVER: f64 = 0.05;

fn motion(step: &Twist) -> f64 {
    (step.translation.norm_squared() + (STEP_LEVER * step.rotation.norm()).powi(2)).sqrt()
}

/// Why steps of a log were not made pairs, counted by reason (see the module docs).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Skipped {
    /// The observation before the step is not logged, or a value is not finite.
    pub missing: usize,
    /// The observation after the step is no newer than the one before.
    pub stale: usize,
    /// Across a contact change (an event, or T moved by more than [`TRIANGLE_JUMP`]).
    pub contact_change: usize,
    /// Across another event (a regrasp, a mode change).
    pub regrasp: usize,
    /// A drop or a jump, or the last step before a goal ended with the grasp lost.
    pub drop: usize,
    /// Nothing was sent.
    pub no_step: usize,
}

impl Skipped {
    /// All skipped steps.
    #[must_use]
    pub fn total(&self) -> usize {
        self.missing + self.stale + self.contact_change + self.regrasp + self.drop + self.no_step
    }
}

impl std::fmt::Display for Skipped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} missing, {} stale, {} across a contact change, {} across a regrasp or other \
             event, {} at a drop, {} without a step",
            self.missing, self.stale, self.contact_change, self.regrasp, self.drop, self.no_step
        )
    }
}

/// The pairs of one log: row k is `features[k]` → `targets[k]` (ȧ sent, rad, one per actuator).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LogPairs {
    /// `features::encode(X, Ẋ, T)` of each kept step.
    pub features: Vec<[f64; FEATURE_COUNT]>,
    /// ȧ as sent, rad, one value per actuator.
    pub targets: Vec<Vec<f64>>,
    /// The steps with a step sent that were not kept, by reason.
    pub skipped: Skipped,
    /// The number of actuators of the log's steps (`None`: no step was logged).
    pub actuators: Option<usize>,
    /// The lag the pairs were made at, iterations of the log (one observation, a camera frame at
    /// the loop rate, each): given, or estimated.
    pub lag: usize,
    /// How the lag was estimated ([`Lag::Auto`]); `None` when it was given.
    pub estimate: Option<LagEstimate>,
}

impl LogPairs {
    /// Pairs kept.
    #[must_use]
    pub fn kept(&self) -> usize {
        self.features.len()
    }
}

/// Why a log's steps cannot be made pairs at all.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum PairsError {
    /// Steps of different lengths in one log.
    #[error("iteration {goal}.{i} sent {found} actuator values, earlier steps {expected}")]
    Actuators {
        /// The goal of the odd step.
        goal: usize,
        /// Its iteration.
        i: usize,
        /// The count of the earlier steps.
        expected: usize,
        /// Its count.
        found: usize,
    },
    /// A lag above [`MAX_LAG`].
    #[error("a lag of {lag} frames: at most {max} (a third of a second at 30 Hz)")]
    LagTooLarge {
        /// The lag asked for.
        lag: usize,
        /// [`MAX_LAG`].
        max: usize,
    },
    /// A lag that is neither `auto` nor a whole number.
    #[error("lag {given:?}: give `auto` or a whole number of frames from 0 to {max}")]
    NotALag {
        /// What was given.
        given: String,
        /// [`MAX_LAG`].
        max: usize,
    },
    /// Too few usable steps at every lag to estimate one ([`Lag::Auto`]).
    #[error(
        "too few usable steps to estimate the camera lag: at most {most} pairs at any lag of 0 to \
         {max_lag}, {needed} needed; give the lag (--lag N)"
    )]
    TooShortToEstimate {
        /// The most pairs any lag gave.
        most: usize,
        /// [`MIN_FIT_PAIRS`].
        needed: usize,
        /// [`MAX_LAG`].
        max_lag: usize,
    },
}

/// What a log says of where its pairs come from: the hand it drove, the rule of that hand's
/// physics, and the map that drove it (from its [`Header`]).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct LogSource {
    /// The hand: `twin of <plant hand>` (with its plant file and its reality's name, when the
    /// header names them: `…, reality nominal`) or `physical Model O` with its calibration.
    pub hand: String,
    /// The rule of the hand's physics by name: the twin plant's; for a physical hand the rule of
    /// the map that drove it (`None`: the header records none).
    pub rule: Option<String>,
    /// The map: its file and the hand it was trained on.
    pub map: String,
}

impl LogSource {
    /// The source a log's header names.
    #[must_use]
    pub fn of(header: &Header) -> Self {
        let h = &header.hand;
        let text = |v: &serde_json::Value| match v {
            serde_json::Value::String(s) => s.clone(),
            serde_json::Value::Null => String::new(),
            other => other.to_string(),
        };
        let info = &header.map["info"];
        let map_rule = info["rule"]
            .as_str()
            .map(str::to_owned)
            .or_else(|| info["rule"]["name"].as_str().map(str::to_owned));
        let (hand, rule) = if h["kind"].as_str() == Some("twin") {
            let mut hand = format!("twin of {}", text(&h["plant_hand"]));
            if !h["plant_file"].is_null() {
                hand.push_str(&format!(", plant_file {}", text(&h["plant_file"])));
            }
            // The twin's reality by its name (a preset's, or its file's), else as written.
            match &h["reality"] {
                serde_json::Value::Null => {}
                r => hand.push_str(&format!(
                    ", reality {}",
                    r["name"].as_str().map_or_else(|| text(r), str::to_owned)
                )),
            }
            (hand, h["rule"].as_str().map(str::to_owned))
        } else {
            (
                format!(
                    "{} Model O, calibration {}",
                    h["kind"].as_str().unwrap_or("physical"),
                    text(&h["calibration"])
                ),
                map_rule,
            )
        };
        Self {
            hand,
            rule,
            map: format!(
                "{} (trained on {})",
                text(&header.map["path"]),
                info["hand"].as_str().unwrap_or("an unrecorded hand")
            ),
        }
    }
}

/// Logs of different hands or rules: which differs, and how.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "log {log} is of the {what} {other:?}, log 1 of {first:?}: pairs of different hands or rules \
     are not mixed unless asked for"
)]
pub struct MixedSources {
    /// `hand` or `rule`.
    pub what: &'static str,
    /// The first log's.
    pub first: String,
    /// The other log's.
    pub other: String,
    /// The other log, from 1.
    pub log: usize,
}

/// Checks that every source is of the same hand and rule as the first.
///
/// # Errors
/// [`MixedSources`] naming the first that differs.
pub fn same_source(sources: &[LogSource]) -> Result<(), MixedSources> {
    let Some(first) = sources.first() else {
        return Ok(());
    };
    let name = |r: &Option<String>| r.clone().unwrap_or_else(|| "unrecorded".into());
    for (k, s) in sources.iter().enumerate().skip(1) {
        if s.hand != first.hand {
            return Err(MixedSources {
                what: "hand",
                first: first.hand.clone(),
                other: s.hand.clone(),
                log: k + 1,
            });
        }
        if s.rule != first.rule {
            return Err(MixedSources {
                what: "rule",
                first: name(&first.rule),
                other: name(&s.rule),
                log: k + 1,
            });
        }
    }
    Ok(())
}

fn pose(x: &[f64; 6]) -> Option<GraspFrame> {
    if !x.iter().all(|v| v.is_finite()) {
        return None;
    }
    GraspFrame::from_pose(Isometry3::new(
        Vector3::new(x[0], x[1], x[2]),
        Vector3::new(x[3], x[4], x[5]),
    ))
    .ok()
}

/// How the goals of a log ended, by goal index.
fn goal_ends(log: &RunLog) -> std::collections::HashMap<usize, TerminationKind> {
    log.waypoint_ends()
        .map(|w| (w.goal, w.termination))
        .collect()
}

/// The largest lag [`Lag::Auto`] tries and [`Lag::Fixed`] accepts, iterations: 10, a third of a
/// second at 30 Hz. The twin's `realistic` cameras are 2 frames late; a real rig's USB cameras and
/// detection are 1–4 frames late at 30 Hz.
pub const MAX_LAG: usize = 10;

/// How many iterations the observations of a log lag behind the steps that caused them.
///
/// # Example
/// ```
/// use hand_runner::log::pairs::{Lag, PairsError};
///
/// assert_eq!("auto".parse::<Lag>(), Ok(Lag::Auto));
/// assert_eq!("2".parse::<Lag>(), Ok(Lag::Fixed(2)));
/// assert_eq!(
///     "11".parse::<Lag>(),
///     Err(PairsError::LagTooLarge { lag: 11, max: 10 })
/// );
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lag {
    /// This many iterations, 0 to [`MAX_LAG`]: step i is paired with the observations of
    /// iterations i − 1 + L and i + L.
    Fixed(usize),
    /// Estimated from the log: the lag of 0 to [`MAX_LAG`] whose pairs a linear model fits best
    /// ([`LagEstimate`]; of equal fits, the smaller lag).
    Auto,
}

impl std::str::FromStr for Lag {
    type Err = PairsError;

    /// `auto`, or a whole number of frames from 0 to [`MAX_LAG`].
    fn from_str(s: &str) -> Result<Self, PairsError> {
        let s = s.trim();
        if s.eq_ignore_ascii_case("auto") {
            return Ok(Self::Auto);
        }
        let lag: usize = s.parse().map_err(|_| PairsError::NotALag {
            given: s.to_owned(),
            max: MAX_LAG,
        })?;
        if lag > MAX_LAG {
            return Err(PairsError::LagTooLarge { lag, max: MAX_LAG });
        }
        Ok(Self::Fixed(lag))
    }
}

impl std::fmt::Display for Lag {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Fixed(l) => write!(f, "{l}"),
            Self::Auto => f.write_str("auto"),
        }
    }
}

/// One iteration of a log, with what its pairing needs from the records before it.
#[derive(Debug)]
struct Seen<'a> {
    it: &'a Iteration,
    /// Its observation repeats the one of the iteration record before it (same goal).
    repeated: bool,
    /// The events between the iteration record before it and it: `Some(true)` when one of them
    /// is a contact change, `Some(false)` for others only.
    events: Option<bool>,
    /// At or after a `drop` event, or a step whose mode is `drop`.
    dropped: bool,
    /// The last iteration of its goal.
    last_of_goal: bool,
}

/// A log read once for pairing at any lag.
#[derive(Debug)]
struct Prepared<'a> {
    seen: Vec<Seen<'a>>,
    actuators: Option<usize>,
    ends: std::collections::HashMap<usize, TerminationKind>,
}

fn prepare(log: &RunLog) -> Result<Prepared<'_>, PairsError> {
    let mut seen: Vec<Seen<'_>> = Vec::new();
    let mut actuators = None;
    let mut events: Option<bool> = None;
    let mut dropped = false;
    for record in &log.records {
        let it = match record {
            Record::Iteration(it) => it,
            Record::Event(e) => {
                let change = matches!(
                    e.event,
                    RunEvent::ContactChangeRequested { .. } | RunEvent::ContactChanged { .. }
                );
                if matches!(&e.event, RunEvent::Other { what, .. } if what == "drop") {
                    dropped = true;
                }
                events = Some(events == Some(true) || change);
                continue;
            }
            _ => continue,
        };
        let before = seen.last().map(|s| s.it);
        // Bit for bit: a repeated frame gives the very same numbers.
        let same_pose = |b: &Iteration| it.x.map(f64::to_bits) == b.x.map(f64::to_bits);
        let repeated = before.is_some_and(|b| b.goal == it.goal && (it.t <= b.t || same_pose(b)));
        if let Some(sent) = &it.a_dot_sent {
            match actuators {
                None => actuators = Some(sent.len()),
                Some(n) if n != sent.len() => {
                    return Err(PairsError::Actuators {
                        goal: it.goal,
                        i: it.i,
                        expected: n,
                        found: sent.len(),
                    });
                }
                Some(_) => {}
            }
            // The executor's own reading of the step: from a drop on, nothing is a pair.
            if it.mode == Some(pom_control::Mode::Drop) {
                dropped = true;
            }
        }
        seen.push(Seen {
            it,
            repeated,
            events: events.take(),
            dropped,
            last_of_goal: false,
        });
    }
    // The last iteration of each goal: the goal's last iteration record (goals may repeat their
    // index only in a damaged log; the last record of the index counts then, as it always did).
    let mut last = std::collections::HashMap::new();
    for (k, s) in seen.iter().enumerate() {
        last.insert(s.it.goal, k);
    }
    for (k, s) in seen.iter_mut().enumerate() {
        s.last_of_goal = last.get(&s.it.goal) == Some(&k);
    }
    Ok(Prepared {
        seen,
        actuators,
        ends: goal_ends(log),
    })
}

/// The pairs of a prepared log at lag `lag`.
fn pair_at(prep: &Prepared<'_>, lag: usize) -> LogPairs {
    let seen = &prep.seen;
    let mut out = LogPairs {
        actuators: prep.actuators,
        lag,
        ..LogPairs::default()
    };
    for (e, s) in seen.iter().enumerate() {
        let it = s.it;
        let Some(sent) = &it.a_dot_sent else {
            continue;
        };
        let skipped = &mut out.skipped;
        // The window after the step: iterations i … i + L of its goal, one after another.
        let in_goal = |k: usize, i: Option<usize>| {
            seen.get(k)
                .is_some_and(|w| w.it.goal == it.goal && Some(w.it.i) == i)
        };
        if !(1..=lag).all(|m| in_goal(e + m, it.i.checked_add(m))) {
            skipped.missing += 1;
            continue;
        }
        let last = &seen[e + lag];
        // The executor's own reading of the observation (the log's `mode`): the contacts slid on
        // the object (T moved), or it dropped, is no action–reaction pair of this grasp.
        if last.it.mode == Some(pom_control::Mode::Slip) {
            skipped.contact_change += 1;
            continue;
        }
        if last.dropped {
            skipped.drop += 1;
            continue;
        }
        // The observation before the step, and the first used (the same at lag 0).
        if e == 0 || !in_goal(e - 1, it.i.checked_sub(1)) {
            skipped.missing += 1;
            continue;
        }
        let first = &seen[e - 1 + lag];
        match seen[e..=e + lag]
            .iter()
            .filter_map(|w| w.events)
            .reduce(|a, b| a || b)
        {
            Some(true) => {
                skipped.contact_change += 1;
                continue;
            }
            Some(false) => {
                skipped.regrasp += 1;
                continue;
            }
            None => {}
        }
        if !sent.iter().all(|v| v.is_finite()) {
            skipped.missing += 1;
            continue;
        }
        if sent.iter().all(|v| *v == 0.0) {
            skipped.no_step += 1;
            continue;
        }
        let (b, a) = (first.it, last.it);
        let (Some(x0), Some(x1), Ok(t0), Ok(t1)) = (
            pose(&b.x),
            pose(&a.x),
            ContactTriangle::from_sides(b.triangle[0], b.triangle[1], b.triangle[2]),
            ContactTriangle::from_sides(a.triangle[0], a.triangle[1], a.triangle[2]),
        ) else {
            skipped.missing += 1;
            continue;
        };
        if last.repeated || first.repeated {
            skipped.stale += 1;
            continue;
        }
        let jump = t0
            .sides()
            .iter()
            .zip(t1.sides())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        if jump > TRIANGLE_JUMP {
            skipped.contact_change += 1;
            continue;
        }
        let step = Twist::between(x0.pose(), x1.pose());
        let lost = matches!(
            prep.ends.get(&it.goal),
            Some(
                TerminationKind::GraspLost
                    | TerminationKind::Dropped
                    | TerminationKind::HandFault
                    | TerminationKind::TrackerFailure
            )
        );
        if motion(&step) > MAX_STEP_MOTION || (last.last_of_goal && lost) {
            skipped.drop += 1;
            continue;
        }
        out.features.push(features::encode(&x0, &step, &t0));
        out.targets.push(sent.clone());
    }
    out
}

/// The action–reaction pairs of a run log at lag 0: each step with the observations of its own
/// iteration and the one before (see the module docs for what is kept). The same as
/// [`pairs_with_lag`]`(log, Lag::Fixed(0))`, and what this function gave before lags existed.
///
/// # Errors
/// [`PairsError::Actuators`] for steps of different lengths.
pub fn pairs(log: &RunLog) -> Result<LogPairs, PairsError> {
    Ok(pair_at(&prepare(log)?, 0))
}

/// The action–reaction pairs of a run log at a lag: given, or estimated from the log
/// ([`Lag::Auto`]; the estimate and the fit of every lag tried are in [`LogPairs::estimate`]).
///
/// # Errors
/// [`PairsError::Actuators`] for steps of different lengths; [`PairsError::LagTooLarge`] for a
/// lag above [`MAX_LAG`]; [`PairsError::TooShortToEstimate`] when no lag gives
/// [`MIN_FIT_PAIRS`] pairs to estimate from.
pub fn pairs_with_lag(log: &RunLog, lag: Lag) -> Result<LogPairs, PairsError> {
    if let Lag::Fixed(l) = lag
        && l > MAX_LAG
    {
        return Err(PairsError::LagTooLarge {
            lag: l,
            max: MAX_LAG,
        });
    }
    let prep = prepare(log)?;
    match lag {
        Lag::Fixed(l) => Ok(pair_at(&prep, l)),
        Lag::Auto => {
            let mut best: Option<LogPairs> = None;
            let mut fits = Vec::with_capacity(MAX_LAG + 1);
            for l in 0..=MAX_LAG {
                let p = pair_at(&prep, l);
                let fit = LagFit::of(&p);
                let better = match (&best, fit.r2) {
                    (_, None) => false,
                    (None, Some(_)) => true,
                    (Some(b), Some(r2)) => fits
                        .get(b.lag)
                        .and_then(|f: &LagFit| f.r2)
                        .is_none_or(|br2| r2 > br2),
                };
                fits.push(fit);
                if better {
                    best = Some(p);
                }
            }
            let mut best = best.ok_or(PairsError::TooShortToEstimate {
                most: fits.iter().map(|f| f.pairs).max().unwrap_or(0),
                needed: MIN_FIT_PAIRS,
                max_lag: MAX_LAG,
            })?;
            best.estimate = Some(LagEstimate {
                lag: best.lag,
                fits,
            });
            Ok(best)
        }
    }
}
