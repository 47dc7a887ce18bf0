//! Action–reaction pairs observed on a hand, read back from its run log: the state X and T seen
//! before a step, the step ȧ sent, and the grasp-frame motion Ẋ seen after it — the rows the
//! collection of Sec. IV-B draws from the energy model, here drawn from the hand itself.
//!
//! Iteration i ≥ 1 of a goal logs the step sent at i (`a_dot_sent`) and the observation after it
//! (`x`, `triangle`); iteration i − 1 logs the observation before it. A pair is therefore
//! `features::encode(X_{i−1}, Twist::between(X_{i−1}, X_i), T_{i−1}) → ȧ_i`, exactly as
//! `underactuated_energy::collect` encodes `Grasp::step`'s twist from the grasp before the step
//! (`Twist::between`, palm frame: the one definition of Ẋ). A step is skipped, and counted by
//! why ([`Skipped`]), when its observations are not what the pair says they are:
//!
//! - `missing`: the observation before it is not logged (the first iteration of a goal has
//!   nothing before it in the goal; a cut log), or a value is not finite;
//! - `stale`: either observation is not newer than the one before it (the same frame time, or
//!   the same pose bit for bit although a step was sent): a camera that repeated a frame — the
//!   step after a repeated frame starts from an old observation, so it is stale too;
//! - `contact_change`: a contact change happened between the two observations, or T moved by
//!   more than [`TRIANGLE_JUMP`] (the contacts moved on the object), or the log's `mode` calls
//!   the step a slip;
//! - `regrasp`: any other event between the two observations (a regrasp, a mode change);
//! - `drop`: the grasp moved by more than [`MAX_STEP_MOTION`] in one step (a drop or a tracking
//!   jump), or the step is the last of a goal that ended because the grasp was lost or the hand or
//!   tracker failed or the object dropped (its observation may be of the object falling), or
//!   anything from a `drop` event or an iteration whose `mode` is `drop` on;
//! - `no_step`: nothing was sent (every component of ȧ is 0).

use grasp_frame::{ContactTriangle, FEATURE_COUNT, GraspFrame, Twist, features};
use nalgebra::{Isometry3, Vector3};
use pom_control::TerminationKind;
use serde::Serialize;

use super::{Header, Iteration, Record, RunEvent, RunLog};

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

/// The action–reaction pairs of a run log (see the module docs for what is kept).
///
/// # Errors
/// [`PairsError::Actuators`] for steps of different lengths.
pub fn pairs(log: &RunLog) -> Result<LogPairs, PairsError> {
    let ends = goal_ends(log);
    let mut out = LogPairs::default();
    // The last iteration seen, and what happened since it.
    let mut previous: Option<&Iteration> = None;
    let mut event_since: Option<bool> = None; // Some(true): a contact change; Some(false): other
    let mut dropped = false;
    // Whether the last iteration's observation repeated the one before it.
    let mut last_stale = false;
    let mut last = std::collections::HashMap::new();
    for (k, r) in log.records.iter().enumerate() {
        if let Record::Iteration(it) = r {
            last.insert(it.goal, k);
        }
    }
    for (k, record) in log.records.iter().enumerate() {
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
                event_since = Some(event_since == Some(true) || change);
                continue;
            }
            _ => continue,
        };
        let before = previous.replace(it);
        let since = event_since.take();
        // Bit for bit: a repeated frame gives the very same numbers.
        let same_pose = |b: &Iteration| it.x.map(f64::to_bits) == b.x.map(f64::to_bits);
        let repeated = before.is_some_and(|b| b.goal == it.goal && (it.t <= b.t || same_pose(b)));
        let before_stale = std::mem::replace(&mut last_stale, repeated);
        let Some(sent) = &it.a_dot_sent else {
            continue;
        };
        match out.actuators {
            None => out.actuators = Some(sent.len()),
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
        let skipped = &mut out.skipped;
        // The executor's own reading of the step (the log's `mode`): the object dropped, or its
        // contacts slid on it (T moved), is no action–reaction pair of this grasp.
        match it.mode {
            Some(pom_control::Mode::Drop) => dropped = true,
            Some(pom_control::Mode::Slip) => {
                skipped.contact_change += 1;
                continue;
            }
            _ => {}
        }
        if dropped {
            skipped.drop += 1;
            continue;
        }
        let Some(before) = before.filter(|b| b.goal == it.goal && b.i + 1 == it.i) else {
            skipped.missing += 1;
            continue;
        };
        match since {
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
        let (Some(x0), Some(x1), Ok(t0), Ok(t1)) = (
            pose(&before.x),
            pose(&it.x),
            ContactTriangle::from_sides(before.triangle[0], before.triangle[1], before.triangle[2]),
            ContactTriangle::from_sides(it.triangle[0], it.triangle[1], it.triangle[2]),
        ) else {
            skipped.missing += 1;
            continue;
        };
        if repeated || before_stale {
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
        let last_of_goal = last.get(&it.goal) == Some(&k);
        let lost = matches!(
            ends.get(&it.goal),
            Some(
                TerminationKind::GraspLost
                    | TerminationKind::Dropped
                    | TerminationKind::HandFault
                    | TerminationKind::TrackerFailure
            )
        );
        if motion(&step) > MAX_STEP_MOTION || (last_of_goal && lost) {
            skipped.drop += 1;
            continue;
        }
        out.features.push(features::encode(&x0, &step, &t0));
        out.targets.push(sent.clone());
    }
    Ok(out)
}
