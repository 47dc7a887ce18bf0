//! The pairing at a lag against the pairing before lags existed, and the lag estimate on
//! synthetic logs of a linear plant seen through a late camera.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::log::{End, EndKind, Event, TaskInfo, WaypointEnd};

/// `pairs` as it was before lags existed (commit b3d1db1), word for word: lag 0 must give
/// exactly its pairs.
fn reference(log: &RunLog) -> Result<LogPairs, PairsError> {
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

/// The plant's Jacobian: the twist (Δp m, Δφ rad) of a step ȧ rad.
fn jacobian(a: &[f64; 3]) -> [f64; 6] {
    [
        0.05 * a[0] - 0.02 * a[1],
        0.03 * a[1] + 0.01 * a[2],
        -0.02 * a[0] + 0.04 * a[2],
        0.3 * a[0],
        -0.2 * a[1] + 0.1 * a[2],
        0.25 * a[2] - 0.1 * a[0],
    ]
}

fn x_of(p: &Isometry3<f64>) -> [f64; 6] {
    let (t, r) = (p.translation.vector, p.rotation.scaled_axis());
    [t.x, t.y, t.z, r.x, r.y, r.z]
}

const TRIANGLE: [f64; 3] = [0.075, 0.08, 0.078];

/// How the steps of a synthetic log are drawn.
#[derive(Debug, Clone, Copy)]
enum Steps {
    /// Random directions, sizes 0.01–0.03 rad (as `run explore`'s).
    Random,
    /// A smooth curve, 0.02 rad a step, turning by `turn` rad an iteration (a stroke of a
    /// letter: Alg. 1's steps along it change little between iterations).
    Smooth { turn: f64 },
}

/// A walk of the linear plant and its log as a camera `lag` frames late logs it: the observation
/// of iteration j is the plant after step j − lag (the plant walked `lag` steps before the log's
/// first iteration). `noise` is the tracking noise's standard deviation, m (and 10 times it in
/// rad for the rotation).
struct Synthetic {
    log: RunLog,
    /// The step sent at iteration i (i from 1), and the plant's twist of it.
    steps: Vec<([f64; 3], [f64; 6])>,
    /// The plant before step i (i from 1).
    before: Vec<Isometry3<f64>>,
}

fn header() -> Header {
    Header {
        version: crate::log::LOG_VERSION,
        program: "test".into(),
        started_unix: 0.0,
        task: TaskInfo {
            kind: "explore".into(),
            description: "synthetic".into(),
            triangle_sides: TRIANGLE,
            pom_height: 0.075,
        },
        map: serde_json::Value::Null,
        hand: serde_json::Value::Null,
        tracker: serde_json::Value::Null,
        settings: serde_json::Value::Null,
    }
}

fn iteration(goal: usize, i: usize, t: f64, x: [f64; 6], sent: Option<[f64; 3]>) -> Iteration {
    Iteration {
        t,
        goal,
        i,
        a: sent.map(|_| vec![1.0; 3]),
        a_dot_requested: sent.map(|s| s.to_vec()),
        a_dot_sent: sent.map(|s| s.to_vec()),
        x,
        triangle: TRIANGLE,
        pom: [0.0; 3],
        goal_position: [0.0; 3],
        distance: 0.1,
        quality: None,
        late: false,
        work_s: 0.0,
        sim_s: 0.0,
        bus_s: 0.0,
        track_s: 0.0,
        map_s: 0.0,
        mode: None,
    }
}

fn synthetic(n: usize, lag: usize, steps: Steps, noise: f64, seed: u64) -> Synthetic {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut plant = Isometry3::new(Vector3::new(0.0, 0.0, 0.12), Vector3::new(0.1, -0.05, 0.2));
    let mut walk = vec![plant];
    let mut drawn = Vec::new();
    for k in 0..n + lag {
        let a = match steps {
            Steps::Random => {
                let d: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
                let norm = d.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-9);
                let size = rng.random_range(0.01..0.03);
                d.map(|v| v / norm * size)
            }
            Steps::Smooth { turn } => {
                let s = turn * k as f64;
                [
                    0.02 * s.cos(),
                    0.02 * (0.7 * s).sin(),
                    0.01 * (1.3 * s + 0.5).cos(),
                ]
            }
        };
        let tw = jacobian(&a);
        plant = Isometry3::from_parts(
            Translation3::from(plant.translation.vector + Vector3::new(tw[0], tw[1], tw[2])),
            UnitQuaternion::from_scaled_axis(Vector3::new(tw[3], tw[4], tw[5])) * plant.rotation,
        );
        walk.push(plant);
        drawn.push((a, tw));
    }
    // Uniform noise of the standard deviation asked for.
    let mut jitter = |scale: f64| scale * 3f64.sqrt() * rng.random_range(-1.0..1.0);
    let mut records = vec![Record::Event(Event {
        t: 0.0,
        event: RunEvent::Other {
            what: "test".into(),
            detail: serde_json::Value::Null,
        },
    })];
    for j in 0..=n {
        let mut x = x_of(&walk[j]);
        for (c, v) in x.iter_mut().enumerate() {
            *v += jitter(if c < 3 { noise } else { 10.0 * noise });
        }
        // The step sent at iteration i is the walk's step i − 1 + lag.
        let sent = (j > 0).then(|| drawn[j - 1 + lag].0);
        records.push(Record::Iteration(iteration(0, j, j as f64 / 30.0, x, sent)));
    }
    records.push(Record::End(End::early(
        n as f64,
        "completed".into(),
        EndKind::Completed,
        None,
    )));
    Synthetic {
        log: RunLog {
            header: header(),
            records,
        },
        steps: (1..=n).map(|i| drawn[i - 1 + lag]).collect(),
        before: (1..=n).map(|i| walk[i - 1 + lag]).collect(),
    }
}

fn assert_same(a: &LogPairs, b: &LogPairs) {
    let bits = |p: &LogPairs| -> Vec<Vec<u64>> {
        p.features
            .iter()
            .map(|f| f.iter().map(|v| v.to_bits()).collect())
            .collect()
    };
    assert_eq!(bits(a), bits(b));
    assert_eq!(a.targets, b.targets);
    assert_eq!(a.skipped, b.skipped);
    assert_eq!(a.actuators, b.actuators);
}

#[test]
fn lag_zero_is_the_pairing_before_lags_on_a_clean_log() {
    let s = synthetic(60, 0, Steps::Random, 0.0, 1);
    let before = reference(&s.log).unwrap();
    assert_eq!(before.kept(), 60);
    assert_same(&pairs(&s.log).unwrap(), &before);
    let fixed = pairs_with_lag(&s.log, Lag::Fixed(0)).unwrap();
    assert_same(&fixed, &before);
    assert_eq!((fixed.lag, fixed.estimate), (0, None));
}

/// Edits of a clean log, each meant to trip one skip rule (or none).
#[derive(Debug, Clone, Copy)]
enum Edit {
    ContactChange,
    OtherEvent,
    DropEvent,
    Slip,
    DropMode,
    Stuck,
    Repeat,
    SameTime,
    Cut,
    ZeroStep,
    NanStep,
    NanPose,
    TriangleJump,
    Jump,
    NewGoal,
    LostGoal,
}

const EDITS: [Edit; 16] = [
    Edit::ContactChange,
    Edit::OtherEvent,
    Edit::DropEvent,
    Edit::Slip,
    Edit::DropMode,
    Edit::Stuck,
    Edit::Repeat,
    Edit::SameTime,
    Edit::Cut,
    Edit::ZeroStep,
    Edit::NanStep,
    Edit::NanPose,
    Edit::TriangleJump,
    Edit::Jump,
    Edit::NewGoal,
    Edit::LostGoal,
];

/// Applies `edit` at iteration record `at` (of the log's iteration records, wrapped).
fn apply(log: &mut RunLog, edit: Edit, at: usize) {
    let positions: Vec<usize> = log
        .records
        .iter()
        .enumerate()
        .filter(|(_, r)| matches!(r, Record::Iteration(_)))
        .map(|(k, _)| k)
        .collect();
    if positions.len() < 2 {
        return;
    }
    let k = positions[at % positions.len()];
    let prev = positions[(at % positions.len()).saturating_sub(1)];
    let event = |what: &str| {
        Record::Event(Event {
            t: 0.0,
            event: RunEvent::Other {
                what: what.into(),
                detail: serde_json::Value::Null,
            },
        })
    };
    let previous = match &log.records[prev] {
        Record::Iteration(p) => p.clone(),
        _ => unreachable!("positions are iterations"),
    };
    let Record::Iteration(it) = &mut log.records[k] else {
        unreachable!("positions are iterations")
    };
    match edit {
        Edit::Slip => it.mode = Some(pom_control::Mode::Slip),
        Edit::DropMode => it.mode = Some(pom_control::Mode::Drop),
        Edit::Stuck => it.mode = Some(pom_control::Mode::Stuck),
        Edit::Repeat => {
            it.x = previous.x;
            it.t = previous.t;
        }
        Edit::SameTime => it.t = previous.t,
        Edit::ZeroStep => it.a_dot_sent = it.a_dot_sent.as_ref().map(|s| vec![0.0; s.len()]),
        Edit::NanStep => {
            if let Some(s) = &mut it.a_dot_sent {
                s[1] = f64::NAN;
            }
        }
        Edit::NanPose => it.x[4] = f64::NAN,
        Edit::TriangleJump => it.triangle[0] += 2e-3,
        Edit::Jump => it.x[0] += 0.01,
        Edit::NewGoal => {
            // From here on the iterations are of the next goal, numbered from 0.
            let goal = it.goal + 1;
            // Its first iteration is an observation only, as the runner logs one.
            it.a = None;
            it.a_dot_requested = None;
            it.a_dot_sent = None;
            let mut i = 0;
            for r in &mut log.records[k..] {
                if let Record::Iteration(it) = r {
                    it.goal = goal;
                    it.i = i;
                    i += 1;
                }
            }
        }
        Edit::LostGoal => {
            let goal = it.goal;
            log.records.push(Record::WaypointEnd(WaypointEnd {
                t: 0.0,
                goal,
                error: None,
                iterations: 0,
                traveled: 0.0,
                termination: TerminationKind::GraspLost,
                message: String::new(),
            }));
        }
        Edit::Cut => {
            log.records.remove(k);
        }
        Edit::ContactChange => log.records.insert(
            k,
            Record::Event(Event {
                t: 0.0,
                event: RunEvent::ContactChangeRequested { k: 0 },
            }),
        ),
        Edit::OtherEvent => log.records.insert(k, event("regrasp")),
        Edit::DropEvent => log.records.insert(k, event("drop")),
    }
}

#[test]
fn lag_zero_is_the_pairing_before_lags_across_every_skip_rule() {
    for (n, &edit) in EDITS.iter().enumerate() {
        let mut s = synthetic(40, 0, Steps::Random, 1e-4, n as u64);
        apply(&mut s.log, edit, 17);
        let before = reference(&s.log).unwrap();
        assert!(
            before.skipped.total() > 0 || matches!(edit, Edit::Stuck | Edit::NewGoal),
            "{edit:?} skipped nothing"
        );
        assert_same(&pairs(&s.log).unwrap(), &before);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// Any mix of the edits: lag 0 gives the old pairing's pairs and counts, bit for bit.
    #[test]
    fn lag_zero_is_the_pairing_before_lags_on_edited_logs(
        seed in 0u64..1000,
        edits in proptest::collection::vec((0..EDITS.len(), 0usize..60), 0..12),
    ) {
        let mut s = synthetic(30, 0, Steps::Random, 1e-4, seed);
        for (e, at) in edits {
            apply(&mut s.log, EDITS[e], at);
        }
        let before = reference(&s.log).unwrap();
        assert_same(&pairs(&s.log).unwrap(), &before);
    }

    /// However a log is edited, the pairing at any lag and the estimate return, and never pair
    /// a step with the observations of another goal.
    #[test]
    fn every_lag_takes_any_edited_log(
        seed in 0u64..1000,
        lag in 0usize..=MAX_LAG,
        edits in proptest::collection::vec((0..EDITS.len(), 0usize..60), 0..12),
    ) {
        let mut s = synthetic(50, 2, Steps::Random, 1e-4, seed);
        for (e, at) in edits {
            apply(&mut s.log, EDITS[e], at);
        }
        let p = pairs_with_lag(&s.log, Lag::Fixed(lag)).unwrap();
        let steps = s.log.iterations().filter(|i| i.a_dot_sent.is_some()).count();
        prop_assert_eq!(p.kept() + p.skipped.total(), steps);
        prop_assert!(p.features.iter().flatten().all(|v| v.is_finite()));
        match pairs_with_lag(&s.log, Lag::Auto) {
            Ok(a) => prop_assert!(a.estimate.is_some_and(|e| e.r2().is_finite())),
            Err(e) => {
                let short = matches!(e, PairsError::TooShortToEstimate { .. });
                prop_assert!(short, "{}", e);
            }
        }
    }
}

#[test]
fn auto_finds_the_cameras_lag_and_its_pairs_are_the_true_pairs() {
    for lag in [0, 2, 3] {
        let s = synthetic(300, lag, Steps::Random, 1e-4, 7 + lag as u64);
        let p = pairs_with_lag(&s.log, Lag::Auto).unwrap();
        let e = p.estimate.as_ref().unwrap();
        assert_eq!(e.lag, lag, "{e}");
        assert_eq!(p.lag, lag);
        assert_eq!(e.fits.len(), MAX_LAG + 1);
        assert!(e.is_sharp(), "{e}");
        assert!(e.r2() > 0.9, "{e}");
        // Every other lag fits nearly nothing: random steps are independent (measured: margins
        // of 0.89 and more, R² 0.92 and more at the true lag, under 0.04 elsewhere).
        assert!(e.margin().unwrap() > 0.8, "{e}");

        // Without noise, the pairs at the estimated lag are the plant's own: each step with the
        // plant before it and its twist, to the rounding of the rotation vector's round trip.
        let clean = synthetic(300, lag, Steps::Random, 0.0, 7 + lag as u64);
        let p = pairs_with_lag(&clean.log, Lag::Fixed(lag)).unwrap();
        // The last `lag` steps' effects are seen after the log ends.
        assert_eq!(p.kept(), 300 - lag);
        assert_eq!(
            p.skipped,
            Skipped {
                missing: lag,
                ..Skipped::default()
            }
        );
        for (k, (f, t)) in p.features.iter().zip(&p.targets).enumerate() {
            let (a, twist) = clean.steps[k];
            assert_eq!(t.as_slice(), a.as_slice(), "step {}", k + 1);
            for c in 0..6 {
                assert!((f[9 + c] - twist[c]).abs() < 1e-12, "step {}: {f:?}", k + 1);
            }
            let origin = clean.before[k].translation.vector;
            assert_eq!(&f[..3], origin.as_slice());
            assert_eq!(&f[15..], TRIANGLE.as_slice());
        }
        // At lag 0 a late camera's pairs are wrong: Ẋ is another step's.
        if lag > 0 {
            let wrong = pairs(&clean.log).unwrap();
            let (a, twist) = clean.steps[10];
            assert_eq!(wrong.targets[10].as_slice(), a.as_slice());
            assert!((wrong.features[10][9] - twist[0]).abs() > 1e-6);
        }
    }
}

/// A write run's steps change little between iterations: neighbouring lags fit almost as well,
/// the estimate is the true lag on clean tracking but it is not sharp, and with tracking noise
/// it may be a frame off.
#[test]
fn smooth_steps_give_a_flat_peak_that_is_not_called_sharp() {
    let clean = synthetic(300, 2, Steps::Smooth { turn: 0.05 }, 0.0, 3);
    let e = pairs_with_lag(&clean.log, Lag::Auto)
        .unwrap()
        .estimate
        .unwrap();
    assert_eq!(e.lag, 2, "{e}");
    assert!(!e.is_sharp(), "{e}");
    assert!(e.margin().unwrap() < 0.01, "{e}");
    let noisy = synthetic(300, 2, Steps::Smooth { turn: 0.05 }, 1e-4, 3);
    let e = pairs_with_lag(&noisy.log, Lag::Auto)
        .unwrap()
        .estimate
        .unwrap();
    assert!(!e.is_sharp(), "{e}");
    assert!(e.lag.abs_diff(2) <= 1, "{e}");
}

#[test]
fn an_event_anywhere_in_the_window_breaks_the_pair() {
    // Lag 2: step i uses the observations of iterations i + 1 and i + 2. A contact change
    // between iterations 10 and 11 breaks steps 9, 10 and 11 (their windows i − 1 … i + 2 hold
    // it) — at lag 0 only step 11.
    let mut s = synthetic(40, 2, Steps::Random, 0.0, 5);
    let k = s
        .log
        .records
        .iter()
        .position(|r| matches!(r, Record::Iteration(it) if it.i == 11))
        .unwrap();
    s.log.records.insert(
        k,
        Record::Event(Event {
            t: 0.0,
            event: RunEvent::ContactChangeRequested { k: 0 },
        }),
    );
    let p = pairs_with_lag(&s.log, Lag::Fixed(2)).unwrap();
    assert_eq!(
        p.skipped,
        Skipped {
            missing: 2,
            contact_change: 3,
            ..Skipped::default()
        }
    );
    assert_eq!(pairs(&s.log).unwrap().skipped.contact_change, 1);
    // The kept pairs are still the plant's own: steps 1–8 and 12–38.
    let kept: Vec<usize> = (1..=8).chain(12..=38).collect();
    assert_eq!(p.kept(), kept.len());
    for (f, i) in p.features.iter().zip(kept) {
        assert!((f[9] - s.steps[i - 1].1[0]).abs() < 1e-12, "step {i}");
    }
}

#[test]
fn a_repeated_frame_spoils_the_pairs_that_use_it_at_their_lag() {
    // Iteration 20 repeats iteration 19's frame. At lag 3 step i uses iterations i + 2 and
    // i + 3: steps 17 (ending at 20) and 18 (starting from 20) are stale.
    let mut s = synthetic(40, 3, Steps::Random, 0.0, 6);
    apply(&mut s.log, Edit::Repeat, 20);
    let p = pairs_with_lag(&s.log, Lag::Fixed(3)).unwrap();
    assert_eq!(
        p.skipped,
        Skipped {
            missing: 3,
            stale: 2,
            ..Skipped::default()
        }
    );
}

#[test]
fn a_slip_or_drop_is_read_at_the_observation_that_shows_it() {
    // The executor calls the observation of iteration 20 a slip: at lag 2 that is step 18's
    // motion; a drop at 30 ends the pairs of steps 28 on.
    let mut s = synthetic(40, 2, Steps::Random, 0.0, 8);
    apply(&mut s.log, Edit::Slip, 20);
    apply(&mut s.log, Edit::DropMode, 30);
    let p = pairs_with_lag(&s.log, Lag::Fixed(2)).unwrap();
    assert_eq!(
        p.skipped,
        Skipped {
            missing: 2,
            contact_change: 1,
            drop: 11,
            ..Skipped::default()
        }
    );
    assert_eq!(p.kept(), 40 - 14);
}

#[test]
fn goals_do_not_lend_their_observations_to_each_other() {
    // Two goals of 20 steps: at lag 2 the last 2 steps of each see their effect after the goal.
    let mut s = synthetic(41, 2, Steps::Random, 0.0, 9);
    apply(&mut s.log, Edit::NewGoal, 21);
    let p = pairs_with_lag(&s.log, Lag::Fixed(2)).unwrap();
    assert_eq!(p.skipped.missing, 4);
    assert_eq!(p.kept(), 36);
}

#[test]
fn bad_lags_and_short_logs_are_typed_errors() {
    let short = synthetic(25, 0, Steps::Random, 0.0, 1);
    assert_eq!(
        pairs_with_lag(&short.log, Lag::Auto),
        Err(PairsError::TooShortToEstimate {
            most: 25,
            needed: MIN_FIT_PAIRS,
            max_lag: MAX_LAG
        })
    );
    assert!(
        PairsError::TooShortToEstimate {
            most: 25,
            needed: 30,
            max_lag: 10
        }
        .to_string()
        .contains("--lag")
    );
    // A given lag needs no estimate.
    assert_eq!(
        pairs_with_lag(&short.log, Lag::Fixed(1)).unwrap().kept(),
        24
    );
    assert_eq!(
        pairs_with_lag(&short.log, Lag::Fixed(11)),
        Err(PairsError::LagTooLarge { lag: 11, max: 10 })
    );
    for (text, want) in [
        ("auto", Ok(Lag::Auto)),
        ("AUTO", Ok(Lag::Auto)),
        ("0", Ok(Lag::Fixed(0))),
        ("10", Ok(Lag::Fixed(10))),
        ("11", Err(PairsError::LagTooLarge { lag: 11, max: 10 })),
        (
            "-1",
            Err(PairsError::NotALag {
                given: "-1".into(),
                max: 10,
            }),
        ),
        (
            "two",
            Err(PairsError::NotALag {
                given: "two".into(),
                max: 10,
            }),
        ),
    ] {
        assert_eq!(text.parse::<Lag>(), want, "{text}");
    }
    assert_eq!(Lag::Fixed(3).to_string(), "3");
    assert_eq!(Lag::Auto.to_string(), "auto");
}

#[test]
fn the_estimate_reads_as_the_cli_prints_it() {
    let e = LagEstimate {
        lag: 2,
        fits: vec![
            LagFit {
                lag: 0,
                pairs: 40,
                r2: Some(0.41),
            },
            LagFit {
                lag: 1,
                pairs: 39,
                r2: Some(0.62),
            },
            LagFit {
                lag: 2,
                pairs: 38,
                r2: Some(0.93),
            },
            LagFit {
                lag: 3,
                pairs: 12,
                r2: None,
            },
        ],
    };
    assert_eq!(
        e.to_string(),
        "lag 2 frames (R² 0.930; lag 0: 0.410, lag 1: 0.620, lag 3: too few pairs (12))"
    );
    assert!((e.margin().unwrap() - 0.31).abs() < 1e-12);
    assert!(e.is_sharp());
}

#[test]
fn a_fit_of_steps_of_one_direction_is_still_a_number() {
    // Only actuator 0 moves: the steps span one direction and the pseudo-inverse fits it.
    let mut s = synthetic(60, 0, Steps::Random, 0.0, 2);
    for r in &mut s.log.records {
        if let Record::Iteration(it) = r
            && let Some(a) = &mut it.a_dot_sent
        {
            a[1] = 0.0;
            a[2] = 0.0;
        }
    }
    let e = pairs_with_lag(&s.log, Lag::Auto).unwrap().estimate.unwrap();
    assert!(
        e.fits.iter().filter_map(|f| f.r2).all(f64::is_finite),
        "{e}"
    );
}
