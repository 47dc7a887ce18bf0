//! Learning from the hand end to end (docs/transfer.md, "Learning from the hand"): `dexmanip
//! pairs` on run logs (the pairs reproduce the energy model's exact steps; each kind of bad input
//! is refused with exit 2 and nothing written), `dexmanip train --real` and `refit` (the map
//! changes and says what it was trained on), and `dexmanip run explore` on the twin (within the
//! limits, and its log gives pairs).

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::OnceLock;

use dexmanip::run::{
    End, EndKind, Event, Goal, Header, Iteration, LogWriter, Record, RunEvent, RunLog, TaskInfo,
};
use grasp_frame::{GraspFrame, Twist};
use pom_control::LearnedMap;
use pom_control::experiments::{Plant, start_grasp, triangle};
use serde_json::json;
use underactuated_energy::{Pairs, Solver, ValidityRule};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_dexmanip")
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Simulated pairs and a small map trained on them, once per test process (as `run_twin.rs`).
fn sim() -> &'static (tempfile::TempDir, PathBuf, PathBuf) {
    static SIM: OnceLock<(tempfile::TempDir, PathBuf, PathBuf)> = OnceLock::new();
    SIM.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let pairs = dir.path().join("sim.bin");
        let map = dir.path().join("map.bin");
        ok(&Command::new(bin())
            .args([
                "collect",
                "--pairs",
                "2900",
                "--triangles",
                "50",
                "--seed",
                "1",
            ])
            .args(["--rule", "paper", "--quiet", "--out"])
            .arg(&pairs)
            .output()
            .unwrap());
        ok(&Command::new(bin())
            .args([
                "train", "--trees", "20", "--seed", "0", "--cv", "0", "--quiet",
            ])
            .arg("--out")
            .arg(&map)
            .arg(&pairs)
            .output()
            .unwrap());
        (dir, pairs, map)
    })
}

fn x_of(g: &GraspFrame) -> [f64; 6] {
    let p = g.pose();
    let (t, r) = (p.translation.vector, p.rotation.scaled_axis());
    [t.x, t.y, t.z, r.x, r.y, r.z]
}

fn header(plant_hand: &str, rule: &str) -> Header {
    Header {
        version: 2,
        program: "test".into(),
        started_unix: 0.0,
        task: TaskInfo {
            kind: "explore".into(),
            description: "synthetic".into(),
            triangle_sides: [0.075, 0.08, 0.078],
            pom_height: 0.075,
        },
        map: json!({"path": "map.bin", "info": {"hand": "Yale OpenHand Model O"}}),
        hand: json!({"kind": "twin", "rule": rule, "plant_hand": plant_hand, "plant_file": null}),
        tracker: json!({"kind": "twin ideal"}),
        settings: serde_json::Value::Null,
    }
}

fn iteration(
    goal: usize,
    i: usize,
    t: f64,
    x: [f64; 6],
    tri: [f64; 3],
    sent: Option<[f64; 3]>,
) -> Record {
    Record::Iteration(Iteration {
        t,
        goal,
        i,
        a: sent.map(|_| vec![1.0; 3]),
        a_dot_requested: sent.map(|s| s.to_vec()),
        a_dot_sent: sent.map(|s| s.to_vec()),
        x,
        triangle: tri,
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
    })
}

/// The exact steps of the energy model from the writing grasp, and a log of them as the runner
/// writes one: iteration i's observation is after step i.
struct Walk {
    steps: Vec<[f64; 3]>,
    twists: Vec<Twist>,
    frames: Vec<[f64; 6]>,
    triangle: [f64; 3],
}

fn walk(n: usize) -> Walk {
    let plant = Plant::with_rule(ValidityRule::paper());
    let t = triangle([0.075, 0.08, 0.078]).unwrap();
    let mut g = start_grasp(&plant, &t).unwrap();
    let mut solver = Solver::new();
    let mut w = Walk {
        steps: Vec::new(),
        twists: Vec::new(),
        frames: vec![x_of(&g.frame())],
        triangle: g.triangle().sides(),
    };
    for k in 0..n {
        let s = 0.02 * (k as f64 + 1.0);
        let da = [0.015 * s.sin(), -0.012 * (2.0 * s).cos(), 0.01];
        let (next, twist) = g.step(&da, &mut solver).unwrap();
        w.steps.push(da);
        w.twists.push(twist);
        w.frames.push(x_of(&next.frame()));
        g = next;
    }
    w
}

/// A walk of `n` steps as `run explore` takes them (directions uniform on the sphere, sizes
/// 0.01–0.03 rad; a component that would carry its actuator more than 0.1 rad from the start is
/// turned back), seeded.
fn random_walk(n: usize, seed: u64) -> Walk {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let plant = Plant::with_rule(ValidityRule::paper());
    let t = triangle([0.075, 0.08, 0.078]).unwrap();
    let mut g = start_grasp(&plant, &t).unwrap();
    let mut solver = Solver::new();
    let mut w = Walk {
        steps: Vec::new(),
        twists: Vec::new(),
        frames: vec![x_of(&g.frame())],
        triangle: g.triangle().sides(),
    };
    let mut offset = [0.0f64; 3];
    let mut tries = 0;
    while w.steps.len() < n {
        tries += 1;
        assert!(tries < 10 * n, "the walk keeps failing");
        let d: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let norm = d.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-9);
        let size = rng.random_range(0.01..0.03);
        let mut da = d.map(|v| v / norm * size);
        for k in 0..3 {
            if (offset[k] + da[k]).abs() > 0.1 {
                da[k] = -da[k];
            }
        }
        let Ok((next, twist)) = g.step(&da, &mut solver) else {
            continue;
        };
        for k in 0..3 {
            offset[k] += da[k];
        }
        w.steps.push(da);
        w.twists.push(twist);
        w.frames.push(x_of(&next.frame()));
        g = next;
    }
    w
}

/// The log of a walk seen through cameras `lag` frames late: iteration j observes the plant
/// after walk step j, and sends walk step j − 1 + lag (the walk began `lag` steps before the
/// log's first step), so step i's effect is seen between iterations i − 1 + lag and i + lag.
fn late_records(w: &Walk, lag: usize) -> Vec<Record> {
    let mut r = vec![Record::Event(Event {
        t: 0.0,
        event: RunEvent::Goals(vec![Goal {
            segment: "explore".into(),
            index: 0,
            position: [0.0, 0.0, 0.3],
            change_before: false,
        }]),
    })];
    r.push(iteration(0, 0, 0.0, w.frames[0], w.triangle, None));
    for i in 1..=w.steps.len() - lag {
        r.push(iteration(
            0,
            i,
            i as f64 / 30.0,
            w.frames[i],
            w.triangle,
            Some(w.steps[i - 1 + lag]),
        ));
    }
    r
}

fn write_log(path: &Path, header: Header, records: &[Record]) {
    let mut log = LogWriter::create(path).unwrap();
    log.write(&Record::Header(header)).unwrap();
    for r in records {
        log.write(r).unwrap();
    }
    log.write(&Record::End(End::early(
        9.0,
        "completed".into(),
        EndKind::Completed,
        None,
    )))
    .unwrap();
}

fn walk_records(w: &Walk) -> Vec<Record> {
    let mut r = vec![Record::Event(Event {
        t: 0.0,
        event: RunEvent::Goals(vec![Goal {
            segment: "explore".into(),
            index: 0,
            position: [0.0, 0.0, 0.3],
            change_before: false,
        }]),
    })];
    r.push(iteration(0, 0, 0.0, w.frames[0], w.triangle, None));
    for (k, s) in w.steps.iter().enumerate() {
        r.push(iteration(
            0,
            k + 1,
            (k + 1) as f64 / 30.0,
            w.frames[k + 1],
            w.triangle,
            Some(*s),
        ));
    }
    r
}

fn pairs_cmd(logs: &[&Path], out: &Path, extra: &[&str]) -> Output {
    Command::new(bin())
        .arg("pairs")
        .args(logs)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn pairs_from_a_log_reproduce_the_models_exact_steps() {
    let dir = tempfile::tempdir().unwrap();
    let w = walk(12);
    let log = dir.path().join("walk.jsonl");
    write_log(
        &log,
        header("Yale OpenHand Model O", "paper"),
        &walk_records(&w),
    );
    let out = dir.path().join("real.bin");
    // Lag 0: a camera with no latency (the walk's observations are its own).
    let o = pairs_cmd(&[&log], &out, &["--lag", "0"]);
    ok(&o);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("12 pairs kept of 12 steps"), "{stdout}");
    assert!(
        stdout.contains("walk.jsonl: lag 0 frames (--lag)"),
        "{stdout}"
    );
    let p = Pairs::load(&out).unwrap();
    assert_eq!(p.len(), 12);
    for k in 0..12 {
        let (f, t) = p.row(k).unwrap();
        // ȧ is the step sent; Ẋ is Grasp::step's own twist (the collection's), to rounding of
        // the rotation vector's round trip through the log.
        assert_eq!(t, w.steps[k].as_slice());
        let exact = w.twists[k].to_array();
        for c in 0..6 {
            assert!(
                (f[9 + c] - exact[c]).abs() < 1e-9,
                "pair {k}: {:?} vs {exact:?}",
                &f[9..15]
            );
        }
        assert!(
            (f[0] - w.frames[k][0]).abs() < 1e-12,
            "X is the state before the step"
        );
        assert_eq!(&f[15..18], w.triangle.as_slice());
    }
    let prov = p.provenance().unwrap();
    assert_eq!(
        prov.hand,
        "observed: twin of Yale OpenHand Model O; lag 0 frames (given)"
    );
    assert_eq!(prov.rule, ValidityRule::paper());
    let obs = p.observed().unwrap();
    assert_eq!(
        (obs.logs.len(), obs.logs[0].kept, obs.warning.as_deref()),
        (1, 12, None)
    );
}

#[test]
fn steps_across_events_stale_frames_and_drops_are_skipped_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    let w = walk(8);
    let mut r = walk_records(&w);
    // A stale frame: iteration 3 repeats iteration 2's observation (same t and pose).
    if let (Record::Iteration(two), Record::Iteration(three)) = (r[3].clone(), &mut r[4]) {
        three.t = two.t;
        three.x = two.x;
    }
    // A contact change between iterations 5 and 6.
    r.insert(
        7,
        Record::Event(Event {
            t: 0.2,
            event: RunEvent::ContactChangeRequested { k: 0 },
        }),
    );
    let log = dir.path().join("log.jsonl");
    write_log(&log, header("Yale OpenHand Model O", "paper"), &r);
    let out = dir.path().join("real.bin");
    let o = pairs_cmd(&[&log], &out, &["--lag", "0"]);
    ok(&o);
    let stdout = String::from_utf8_lossy(&o.stdout);
    // Step 3's observation is stale, and so is step 4's start (the repeated frame); step 6 is
    // across the change.
    assert!(stdout.contains("2 stale"), "{stdout}");
    assert!(stdout.contains("1 across a contact change"), "{stdout}");
    assert!(stdout.contains("5 pairs kept of 8 steps"), "{stdout}");
    assert_eq!(Pairs::load(&out).unwrap().len(), 5);
}

/// The executor's modes in the log: a step it called a slip is no pair of this grasp, and from a
/// step it called a drop on nothing is.
#[test]
fn steps_the_log_calls_a_slip_or_a_drop_are_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let w = walk(8);
    let mut r = walk_records(&w);
    let mut set = |k: usize, mode| {
        if let Record::Iteration(it) = &mut r[k] {
            it.mode = Some(mode);
        }
    };
    // Iterations 2 (a slip) and 6 (a drop): record i + 1 (record 0 is the goals event).
    set(3, pom_control::Mode::Slip);
    set(7, pom_control::Mode::Drop);
    let log = dir.path().join("log.jsonl");
    write_log(&log, header("Yale OpenHand Model O", "paper"), &r);
    let out = dir.path().join("real.bin");
    let o = pairs_cmd(&[&log], &out, &["--lag", "0"]);
    ok(&o);
    let stdout = String::from_utf8_lossy(&o.stdout);
    // Step 2 slid; steps 6, 7 and 8 are from the drop on.
    assert!(stdout.contains("1 across a contact change"), "{stdout}");
    assert!(stdout.contains("3 at a drop"), "{stdout}");
    assert!(stdout.contains("4 pairs kept of 8 steps"), "{stdout}");
    assert_eq!(Pairs::load(&out).unwrap().len(), 4);
}

#[test]
fn bad_logs_are_refused_with_exit_2_and_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    let w = walk(4);
    let a = dir.path().join("a.jsonl");
    let b = dir.path().join("b.jsonl");
    let c = dir.path().join("c.jsonl");
    write_log(
        &a,
        header("Yale OpenHand Model O", "paper"),
        &walk_records(&w),
    );
    write_log(
        &b,
        header("Model O, joint pulleys x1.15", "paper"),
        &walk_records(&w),
    );
    write_log(
        &c,
        header("Yale OpenHand Model O", "physical"),
        &walk_records(&w),
    );
    let out = dir.path().join("real.bin");
    // Another hand, another rule.
    for (other, what) in [(&b, "hand"), (&c, "rule")] {
        let o = pairs_cmd(&[&a, other], &out, &["--lag", "0"]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains(&format!("of the {what}")),
            "{}",
            stderr(&o)
        );
        assert!(!out.exists());
    }
    // Allowed on purpose: the warning is in the file.
    ok(&pairs_cmd(
        &[&a, &b],
        &out,
        &["--allow-mixed", "--lag", "0"],
    ));
    let mixed = Pairs::load(&out).unwrap();
    assert!(
        mixed
            .observed()
            .unwrap()
            .warning
            .as_deref()
            .unwrap()
            .contains("--allow-mixed")
    );
    assert!(
        mixed
            .provenance()
            .unwrap()
            .hand
            .starts_with("observed: MIXED")
    );
    std::fs::remove_file(&out).unwrap();
    // A log with no usable pairs: iteration 0s only.
    let empty = dir.path().join("empty.jsonl");
    let r: Vec<Record> = (0..3)
        .map(|g| iteration(g, 0, g as f64, w.frames[0], w.triangle, None))
        .collect();
    write_log(&empty, header("Yale OpenHand Model O", "paper"), &r);
    let o = pairs_cmd(&[&empty], &out, &["--lag", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no usable pairs"), "{}", stderr(&o));
    assert!(!out.exists());
    // Four actuators.
    let four = dir.path().join("four.jsonl");
    let mut r = walk_records(&w);
    if let Record::Iteration(it) = &mut r[2] {
        it.a_dot_sent = Some(vec![0.01; 4]);
    }
    write_log(&four, header("Yale OpenHand Model O", "paper"), &r);
    let o = pairs_cmd(&[&four], &out, &["--lag", "0"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!out.exists());
    // The output over an input.
    let before = std::fs::read(&a).unwrap();
    let o = pairs_cmd(&[&a], &a, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(std::fs::read(&a).unwrap(), before);
    // Not a log.
    let junk = dir.path().join("junk.jsonl");
    std::fs::write(&junk, "not json\n").unwrap();
    assert_eq!(pairs_cmd(&[&junk], &out, &[]).status.code(), Some(2));
    assert!(!out.exists());
}

#[test]
fn pairs_of_late_cameras_are_aligned_at_the_lag_estimated_from_the_log() {
    let dir = tempfile::tempdir().unwrap();
    let w = random_walk(62, 4);
    let late = dir.path().join("late.jsonl");
    write_log(
        &late,
        header("Yale OpenHand Model O", "paper"),
        &late_records(&w, 2),
    );
    let out = dir.path().join("real.bin");
    // `--lag auto` is the default.
    let o = pairs_cmd(&[&late], &out, &[]);
    ok(&o);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("late.jsonl: lag 2 frames (R² ")
            && stdout.contains("estimated from this log"),
        "{stdout}"
    );
    // 60 steps; the last 2 see their effect after the log ends.
    assert!(
        stdout.contains("58 pairs kept of 60 steps (2 missing"),
        "{stdout}"
    );
    let p = Pairs::load(&out).unwrap();
    assert_eq!(p.len(), 58);
    for k in 0..58 {
        // Pair k is log step k + 1: walk step k + 2, with the state before it and its own twist.
        let (f, t) = p.row(k).unwrap();
        assert_eq!(t, w.steps[k + 2].as_slice());
        let exact = w.twists[k + 2].to_array();
        for c in 0..6 {
            assert!(
                (f[9 + c] - exact[c]).abs() < 1e-9,
                "pair {k}: {:?} vs {exact:?}",
                &f[9..15]
            );
        }
        assert!((f[0] - w.frames[k + 2][0]).abs() < 1e-12);
    }
    assert_eq!(
        p.provenance().unwrap().hand,
        "observed: twin of Yale OpenHand Model O; lag 2 frames (estimated)"
    );
    std::fs::remove_file(&out).unwrap();

    // At lag 0 the same log pairs each step with the motion of the step two before it.
    let o = pairs_cmd(&[&late], &out, &["--lag", "0"]);
    ok(&o);
    assert!(String::from_utf8_lossy(&o.stdout).contains("late.jsonl: lag 0 frames (--lag)"));
    let p = Pairs::load(&out).unwrap();
    let (f, t) = p.row(10).unwrap();
    assert_eq!(t, w.steps[12].as_slice());
    assert!((f[9] - w.twists[12].to_array()[0]).abs() > 1e-6);
    std::fs::remove_file(&out).unwrap();

    // Each log's lag is its own; logs that disagree are warned of, and the file lists each.
    let on_time = dir.path().join("on-time.jsonl");
    write_log(
        &on_time,
        header("Yale OpenHand Model O", "paper"),
        &late_records(&random_walk(40, 5), 0),
    );
    let o = pairs_cmd(&[&late, &on_time], &out, &[]);
    ok(&o);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("on-time.jsonl: lag 0 frames (R² "),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(
        stderr(&o).contains("the logs' lags differ (2, 0)"),
        "{}",
        stderr(&o)
    );
    let p = Pairs::load(&out).unwrap();
    assert_eq!(p.len(), 58 + 40);
    assert_eq!(
        p.provenance().unwrap().hand,
        "observed: twin of Yale OpenHand Model O; lags 2, 0 frames (estimated per log, in order)"
    );
}

#[test]
fn bad_lags_and_logs_too_short_to_estimate_are_refused_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("walk.jsonl");
    write_log(
        &log,
        header("Yale OpenHand Model O", "paper"),
        &walk_records(&walk(12)),
    );
    let out = dir.path().join("real.bin");
    for (lag, want) in [
        ("11", "a lag of 11 frames: at most 10"),
        (
            "two",
            "give `auto` or a whole number of frames from 0 to 10",
        ),
        ("", "give `auto`"),
    ] {
        let o = pairs_cmd(&[&log], &out, &["--lag", lag]);
        assert_eq!(o.status.code(), Some(2), "{lag}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{lag}: {}", stderr(&o));
        assert!(!out.exists());
    }
    // 12 steps cannot tell a lag: the error says to give one, and giving one works.
    let o = pairs_cmd(&[&log], &out, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("too few usable steps to estimate the camera lag: at most 12 pairs")
            && stderr(&o).contains("(--lag N)"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
    ok(&pairs_cmd(&[&log], &out, &["--lag", "1"]));
    assert_eq!(Pairs::load(&out).unwrap().len(), 11);
}

/// The exact walk's steps follow a smooth curve: every lag fits about as well, and the estimate
/// says so (the pairs are still written).
#[test]
fn a_log_of_smooth_steps_is_paired_with_a_warning_that_its_lag_is_unsure() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("smooth.jsonl");
    write_log(
        &log,
        header("Yale OpenHand Model O", "paper"),
        &walk_records(&walk(60)),
    );
    let out = dir.path().join("real.bin");
    let o = pairs_cmd(&[&log], &out, &[]);
    ok(&o);
    assert!(stderr(&o).contains("is flat"), "{}", stderr(&o));
    assert!(stderr(&o).contains("give --lag"), "{}", stderr(&o));
    assert!(out.exists());
}

fn real_pairs(dir: &Path, rule: &str) -> PathBuf {
    let log = dir.join(format!("walk-{rule}.jsonl"));
    write_log(
        &log,
        header("Yale OpenHand Model O", rule),
        &walk_records(&walk(40)),
    );
    let out = dir.join(format!("real-{rule}.bin"));
    ok(&pairs_cmd(&[&log], &out, &["--lag", "0"]));
    out
}

#[test]
fn train_real_changes_the_map_and_records_what_it_was_trained_on() {
    let (_, sim_pairs, map) = sim();
    let dir = tempfile::tempdir().unwrap();
    let real = real_pairs(dir.path(), "paper");
    let adapted = dir.path().join("adapted.bin");
    let o = Command::new(bin())
        .args([
            "train", "--trees", "20", "--seed", "0", "--cv", "0", "--quiet", "--pairs",
        ])
        .arg(sim_pairs)
        .arg("--real")
        .arg(&real)
        .args(["--real-weight", "20", "--out"])
        .arg(&adapted)
        .output()
        .unwrap();
    ok(&o);
    let nominal = LearnedMap::load(map).unwrap();
    let a = LearnedMap::load(&adapted).unwrap();
    let info = a
        .info()
        .adapted
        .as_ref()
        .expect("the header says it was adapted");
    assert_eq!(
        (info.sim_pairs, info.real_pairs, info.real_weight),
        (2900, 40, 20)
    );
    assert_eq!(info.logs.len(), 1);
    assert_eq!(info.hands, ["twin of Yale OpenHand Model O"]);
    assert_eq!(a.info().pairs, 2940);
    assert_eq!(a.info().hand, nominal.info().hand);
    assert!(nominal.info().adapted.is_none());
    // The map changed where the hand was observed: its answer for an observed state and step.
    let p = Pairs::load(&real).unwrap();
    let (f, _) = p.row(5).unwrap();
    let x = forest::Matrix::new(1, 18, f.to_vec()).unwrap();
    let (y0, y1) = (
        nominal.forest().predict(&x).unwrap(),
        a.forest().predict(&x).unwrap(),
    );
    assert_ne!(y0.as_slice(), y1.as_slice());

    // refit: the same from the map, checked against its pairs.
    let refitted = dir.path().join("refit.bin");
    let o = Command::new(bin())
        .arg("refit")
        .arg(map)
        .arg(&real)
        .arg("--pairs")
        .arg(sim_pairs)
        .args(["--quiet", "--out"])
        .arg(&refitted)
        .output()
        .unwrap();
    ok(&o);
    let r = LearnedMap::load(&refitted).unwrap();
    assert_eq!(r.forest().n_trees(), 20);
    let ri = r.info().adapted.as_ref().unwrap();
    assert_eq!(
        (ri.real_pairs, ri.real_weight),
        (40, pom_control::DEFAULT_REAL_WEIGHT)
    );

    // Refused (exit 2, nothing written): simulated pairs as --real, observed pairs of another
    // rule, a refit on pairs that are not the map's, a zero weight.
    let bad = dir.path().join("bad.bin");
    let physical = real_pairs(dir.path(), "physical");
    let train = |real: &Path, weight: &str| {
        Command::new(bin())
            .args(["train", "--trees", "5", "--cv", "0", "--quiet", "--pairs"])
            .arg(sim_pairs)
            .arg("--real")
            .arg(real)
            .args(["--real-weight", weight, "--out"])
            .arg(&bad)
            .output()
            .unwrap()
    };
    for (o, want) in [
        (train(sim_pairs, "5"), "do not come from a hand"),
        (train(&physical, "5"), "observed ones under physical"),
        (train(&real, "0"), "need 1 to"),
    ] {
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(want), "{}", stderr(&o));
        assert!(!bad.exists());
    }
    let o = Command::new(bin())
        .arg("refit")
        .arg(map)
        .arg(&real)
        .arg("--pairs")
        .arg(&real)
        .arg("--out")
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!bad.exists());
}

#[test]
fn explore_on_the_twin_stays_within_the_limits_and_gives_pairs() {
    let (_, _, map) = sim();
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("explore.jsonl");
    let o = Command::new(bin())
        .args([
            "run", "explore", "--steps", "330", "--seed", "3", "--hand", "twin",
        ])
        .args(["--camera", "ideal", "--map"])
        .arg(map)
        .arg("--log")
        .arg(&log)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    ok(&o);
    let run = RunLog::read(&log).unwrap();
    assert_eq!(run.header.task.kind, "explore");
    let end = run.end().unwrap();
    assert!(end.safe_completion(), "{end:?}");
    // Two goals: 300 steps and the other 30.
    assert_eq!(end.iterations, 330);
    let limits: Vec<(f64, f64, f64)> = run.header.hand["limits"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| {
            let f = |k: &str| l[k].as_f64().unwrap();
            (f("min"), f("max"), f("max_step"))
        })
        .collect();
    let mut moved = 0.0f64;
    for it in run.iterations() {
        let (Some(a), Some(s)) = (&it.a, &it.a_dot_sent) else {
            continue;
        };
        let requested = it.a_dot_requested.as_ref().unwrap();
        for (r, s) in requested.iter().zip(s) {
            // Only the clamp's rounding: the explorer's steps are within the limits already.
            assert!((r - s).abs() < 1e-12, "{requested:?} clamped to {s:?}");
        }
        for k in 0..3 {
            let (min, max, max_step) = limits[k];
            assert!(s[k].abs() <= max_step + 1e-12);
            assert!(a[k] + s[k] >= min && a[k] + s[k] <= max, "{a:?} + {s:?}");
            moved = moved.max(s[k].abs());
        }
    }
    assert!(moved > 0.01, "the steps are of the collection's size");
    let out = dir.path().join("real.bin");
    let o = pairs_cmd(&[&log], &out, &[]);
    ok(&o);
    // The ideal camera is on time: the estimate is lag 0, sharp.
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("explore.jsonl: lag 0 frames (R² "),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(!stderr(&o).contains("flat"), "{}", stderr(&o));
    let p = Pairs::load(&out).unwrap();
    // Every step makes a pair unless a frame repeated (stale, with the step after it): 2–11 %
    // of the steps on a shared 2-core machine (docs/transfer.md), more under CI's two busy
    // loops; half is far below either.
    assert!(
        p.len() >= 165,
        "{} pairs\n{}",
        p.len(),
        String::from_utf8_lossy(&o.stdout)
    );
}

/// The twin's cameras two frames late (`latency_frames` alone, as `realistic` has it): the
/// estimate finds the two frames from the log, sharply.
#[test]
fn explore_on_a_twin_with_late_cameras_gives_pairs_at_their_lag() {
    let (_, _, map) = sim();
    let dir = tempfile::tempdir().unwrap();
    let reality = dir.path().join("late.json");
    std::fs::write(&reality, r#"{"latency_frames": 2}"#).unwrap();
    let log = dir.path().join("explore.jsonl");
    let o = Command::new(bin())
        .args([
            "run", "explore", "--steps", "150", "--seed", "5", "--hand", "twin",
        ])
        .args(["--camera", "ideal", "--twin-reality"])
        .arg(&reality)
        .arg("--map")
        .arg(map)
        .arg("--log")
        .arg(&log)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    ok(&o);
    let out = dir.path().join("real.bin");
    let o = pairs_cmd(&[&log], &out, &[]);
    ok(&o);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("explore.jsonl: lag 2 frames (R² "),
        "{stdout}"
    );
    assert!(!stderr(&o).contains("flat"), "{}", stderr(&o));
    assert!(
        Pairs::load(&out)
            .unwrap()
            .provenance()
            .unwrap()
            .hand
            .ends_with("late.json; lag 2 frames (estimated)"),
        "{stdout}"
    );
}

#[test]
fn explore_refuses_bad_settings_before_anything_moves() {
    let (_, _, map) = sim();
    let dir = tempfile::tempdir().unwrap();
    for (args, want) in [
        (&["--steps", "0"][..], "no goals"),
        (&["--step-rad", "0.5"][..], "--step-rad"),
        (&["--planner", "mpc"][..], "explore chooses its own steps"),
    ] {
        let log = dir.path().join("x.jsonl");
        let o = Command::new(bin())
            .args(["run", "explore", "--hand", "twin", "--camera", "ideal"])
            .args(args)
            .arg("--map")
            .arg(map)
            .arg("--log")
            .arg(&log)
            .stdin(Stdio::null())
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
        assert!(!log.exists());
    }
}
