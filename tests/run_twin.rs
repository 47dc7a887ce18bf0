//! `dexmanip run` end to end on the digital twin: the servo emulator on a pseudo-terminal, the
//! energy-model plant, the runner's life cycle, its log and `dexmanip report` — the completed
//! run, bus faults, a port that is not a servo bus, missing servos, a wrong model, a calibration
//! that disagrees with the servos' limits, a map for another hand, cameras that never see the
//! tags, SIGINT during start-up and mid-run, and the port vanishing mid-run. Each failure must end
//! with a clear message, a valid log and (where the servos can still be reached) torque off.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use dexmanip::run::twin::{Twin, TwinCamera, TwinSettings};
use dexmanip::run::{
    End, EndKind, FormedGrasp, Record, RunEvent, RunLog, RunSettings, Runner, StopFlag, Task,
};
use pom_control::LearnedMap;
use pom_control::TerminationKind;
use pom_control::experiments::Plant;
use underactuated_energy::ValidityRule;

/// The goals a log lists (its `goals` event).
fn goals_of(log: &RunLog) -> Vec<dexmanip::run::Goal> {
    log.events()
        .find_map(|e| match &e.event {
            RunEvent::Goals(g) => Some(g.clone()),
            _ => None,
        })
        .unwrap()
}

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_dexmanip")
}

/// A small map trained once per test process (5,800 pairs under the paper's rule, 50 trees), as
/// `examples/python/learn_and_write.py` trains.
fn map() -> &'static Path {
    static MAP: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &MAP.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let pairs = dir.path().join("pairs.bin");
        let map = dir.path().join("map.bin");
        let ok = |o: Output| assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        ok(Command::new(bin())
            .args([
                "collect",
                "--pairs",
                "5800",
                "--triangles",
                "100",
                "--seed",
                "1",
            ])
            .args(["--rule", "paper", "--quiet", "--out"])
            .arg(&pairs)
            .output()
            .unwrap());
        ok(Command::new(bin())
            .args(["train", "--trees", "50", "--seed", "0", "--quiet", "--out"])
            .arg(&map)
            .arg(&pairs)
            .output()
            .unwrap());
        (dir, map)
    })
    .1
}

fn run_cli(dir: &Path, args: &[&str]) -> (Output, PathBuf) {
    let log = dir.join("run.jsonl");
    let out = Command::new(bin())
        .arg("run")
        .args(args)
        .args(["--hand", "twin", "--map"])
        .arg(map())
        .arg("--log")
        .arg(&log)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    (out, log)
}

fn end_of(log: &Path) -> End {
    RunLog::read(log)
        .unwrap_or_else(|e| panic!("the log is valid: {e}"))
        .end()
        .cloned()
        .expect("the log has its end record")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn the_twin_writes_the_c_and_the_report_reads_the_log() {
    let dir = tempfile::tempdir().unwrap();
    let (out, log) = run_cli(dir.path(), &["write", "C", "--camera", "ideal"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let end = end_of(&log);
    assert_eq!(end.kind, EndKind::Completed);
    assert_eq!((end.reached, end.attempted), (4, 4));
    assert!(end.released && end.torque_off);
    let parsed = RunLog::read(&log).unwrap();
    let what: Vec<&str> = parsed.events().map(|e| e.event.what()).collect();
    assert_eq!(what, ["startup", "homed", "grasp_formed", "goals"]);
    // Every command sent is inside the hand's limits, and every iteration has a POM.
    let limits = &parsed.header.hand["limits"];
    for it in parsed.iterations() {
        if let (Some(a), Some(s)) = (&it.a, &it.a_dot_sent) {
            for k in 0..3 {
                let l = &limits[k];
                assert!(s[k].abs() <= l["max_step"].as_f64().unwrap() + 1e-12);
                let next = a[k] + s[k];
                assert!(next >= l["min"].as_f64().unwrap() - 1e-9);
                assert!(next <= l["max"].as_f64().unwrap() + 1e-9);
            }
        }
        assert!(it.pom.iter().all(|c| c.is_finite()));
        assert!(it.mode.is_some(), "every iteration's mode is logged");
    }
    let json = dir.path().join("report.json");
    let plots = dir.path().join("plots");
    let r = Command::new(bin())
        .arg("report")
        .arg(&log)
        .arg("--json")
        .arg(&json)
        .arg("--plots")
        .arg(&plots)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", stderr(&r));
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let c = &report["segments"][0];
    assert_eq!(c["letter"], "C");
    assert_eq!(c["reached"], true);
    let ends: Vec<f64> = parsed.waypoint_ends().map(|w| w.error.unwrap()).collect();
    let mean = ends.iter().sum::<f64>() / ends.len() as f64;
    assert!((c["error_mean"].as_f64().unwrap() - mean).abs() < 1e-12);
    let text = String::from_utf8_lossy(&r.stdout);
    assert!(text.contains(&format!("{:.2} ±", mean * 1e3)), "{text}");
    // The modes, counted per run: every stepped iteration classified.
    let f = &report["loop_figures"];
    let modes: u64 = ["normal", "slip", "stuck", "drop"]
        .iter()
        .map(|m| f["modes"][m].as_u64().unwrap())
        .sum();
    assert_eq!(Some(modes), f["iterations"].as_u64(), "{f}");
    assert_eq!(f["unclassified"], 0);
    eprintln!("modes on the twin's C: {}", f["modes"]);
    assert!(text.contains("modes: "), "{text}");
    assert!(plots.join("letters.png").exists() && plots.join("letters.svg").exists());
}

#[test]
fn react_to_modes_is_in_the_settings_and_a_clean_run_is_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let (out, log) = run_cli(
        dir.path(),
        &["write", "C", "--camera", "ideal", "--react-to-modes"],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let end = end_of(&log);
    assert_eq!(
        (end.kind, end.reached, end.attempted),
        (EndKind::Completed, 4, 4)
    );
    let parsed = RunLog::read(&log).unwrap();
    assert_eq!(parsed.header.settings["control"]["modes"]["react"], true);
    assert!(
        parsed
            .iterations()
            .all(|i| i.mode == Some(pom_control::Mode::Normal))
    );
}

#[test]
fn a_dry_run_forms_the_grasp_and_stops() {
    let dir = tempfile::tempdir().unwrap();
    let (out, log) = run_cli(
        dir.path(),
        &["write", "ABC", "--camera", "ideal", "--dry-run"],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let parsed = RunLog::read(&log).unwrap();
    assert_eq!(parsed.iterations().count(), 0, "nothing but forming");
    assert!(
        parsed
            .events()
            .any(|e| matches!(e.event, RunEvent::GraspFormed(_)))
    );
    let end = parsed.end().unwrap();
    assert_eq!(end.reason, "dry run");
    assert!(end.torque_off);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("contact triangle T sides 75.0, 80.0, 78.0 mm"),
        "{text}"
    );
}

#[test]
fn a_grasp_of_another_object_is_refused_and_released() {
    let dir = tempfile::tempdir().unwrap();
    let (out, log) = run_cli(
        dir.path(),
        &[
            "write",
            "C",
            "--camera",
            "ideal",
            "--object-mm",
            "60,60,60",
            "--twin-object-mm",
            "75,80,78",
        ],
    );
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let end = end_of(&log);
    assert_eq!(end.kind, EndKind::Grasp);
    assert!(end.reason.contains("60.0, 60.0, 60.0 mm"), "{}", end.reason);
    assert!(end.torque_off && end.released, "{end:?}");
    assert_eq!(RunLog::read(&log).unwrap().iterations().count(), 0);
}

#[test]
fn the_contact_change_c_reaches_every_waypoint() {
    let dir = tempfile::tempdir().unwrap();
    let (out, log) = run_cli(dir.path(), &["contact-change", "--camera", "ideal"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let end = end_of(&log);
    assert_eq!((end.reached, end.attempted), (4, 4), "{end:?}");
    let parsed = RunLog::read(&log).unwrap();
    assert_eq!(
        parsed
            .events()
            .filter(|e| matches!(e.event, RunEvent::ContactChanged { .. }))
            .count(),
        2
    );
}

/// Bus faults during the run, in-process so that the emulator's record of every goal it
/// accepted can be checked: the run completes or ends with a typed reason, no goal ever left
/// the limits, and torque is off at the end.
#[test]
fn bus_faults_never_make_a_wrong_command() {
    let plant = Plant::with_rule(ValidityRule::paper());
    let map = LearnedMap::load(map()).unwrap();
    let cal = model_o::Calibration::default();
    let task = Task::Write {
        text: "C".into(),
        scale: 1.0,
        origin: [0.0; 3],
    };
    let (sides, h) = task.object();
    let settings = TwinSettings {
        faults: Some((model_o::emulator::Faults::uniform(0.02).unwrap(), 7)),
        ..TwinSettings::default()
    };
    let twin = Twin::new(&plant, sides, h, cal, &settings).unwrap();
    let mut tracker = twin.tracker(TwinCamera::Ideal).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut log = dexmanip::run::LogWriter::create(&dir.path().join("f.jsonl")).unwrap();
    let header = dexmanip::run::Header {
        version: dexmanip::run::log::LOG_VERSION,
        program: "test".into(),
        started_unix: 0.0,
        task: dexmanip::run::log::TaskInfo {
            kind: "write".into(),
            description: "C".into(),
            triangle_sides: sides,
            pom_height: h,
        },
        map: serde_json::Value::Null,
        hand: serde_json::Value::Null,
        tracker: serde_json::Value::Null,
        settings: serde_json::Value::Null,
    };
    let settings = RunSettings {
        form_timeout: dexmanip::run::twin::TWIN_FORM_TIMEOUT,
        ..RunSettings::default()
    }
    .check()
    .unwrap();
    let runner = Runner::start(&mut log, header, settings, StopFlag::new()).unwrap();
    // The twin's transport, as `dexmanip run --hand twin` opens it: the emulator's time, a 2 ms
    // adapter latency.
    let config = model_o::SerialConfig::new(57_600).latency(Duration::from_millis(2));
    let transport = twin.transport(config).unwrap();
    let mut hand = model_o::ModelOParams::new()
        .calibration(cal)
        .limits(twin.limits())
        .current_based(0.15)
        .connect(model_o::Bus::new(transport))
        .unwrap();
    let mut operator = twin.operator();
    let end = runner
        .run(&mut hand, &mut tracker, &map, &task, &mut operator)
        .unwrap()
        .end;
    assert!(
        [
            EndKind::Completed,
            EndKind::Hand,
            EndKind::Tracker,
            EndKind::GraspLost
        ]
        .contains(&end.kind),
        "{end:?}"
    );
    let injected = twin.fault_counts().total();
    assert!(injected > 0, "faults were injected");
    for (i, (id, range)) in twin.goal_ranges().into_iter().enumerate().take(3) {
        let l = twin.limits()[i];
        let (lo, hi) = (
            cal.servos[i].to_ticks(l.min()),
            cal.servos[i].to_ticks(l.max()),
        );
        let (glo, ghi) = range.unwrap();
        assert!(
            glo >= lo.min(hi) && ghi <= lo.max(hi),
            "servo {id}: goals {glo}..{ghi} outside {lo}..{hi}"
        );
    }
    assert!(twin.torque_off(), "the hand ends torque-off ({end:?})");
}

#[test]
fn a_missing_servo_is_named_and_nothing_moves() {
    let dir = tempfile::tempdir().unwrap();
    let (out, log) = run_cli(
        dir.path(),
        &["write", "C", "--camera", "ideal", "--twin-ids", "1,2,4"],
    );
    assert_eq!(
        out.status.code(),
        Some(2),
        "a configuration refusal is bad input"
    );
    let end = end_of(&log);
    assert_eq!(end.kind, EndKind::Refused);
    assert!(end.reason.contains('3'), "{}", end.reason);
    assert!(String::from_utf8_lossy(&out.stdout).contains("nothing moved"));
    assert_eq!(RunLog::read(&log).unwrap().iterations().count(), 0);
}

#[test]
fn a_wrong_model_and_disagreeing_limits_refuse_to_start() {
    for (args, word) in [
        (&["--twin-model", "1060"][..], "model"),
        (&["--twin-max-position-limit", "2100"][..], "limit"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let mut all = vec!["write", "C", "--camera", "ideal"];
        all.extend_from_slice(args);
        let (out, log) = run_cli(dir.path(), &all);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let end = end_of(&log);
        assert_eq!(end.kind, EndKind::Refused, "{args:?}");
        assert!(
            end.reason.to_lowercase().contains(word),
            "{args:?}: {}",
            end.reason
        );
        assert!(stderr(&out).contains(&end.reason), "the message is printed");
    }
}

#[test]
fn bad_input_is_refused_before_anything_starts() {
    let dir = tempfile::tempdir().unwrap();
    // A map for another hand.
    let other = dir.path().join("other.bin");
    let mut m = LearnedMap::load(map()).unwrap();
    let mut info = m.info().clone();
    info.hand = Some("Robotiq 3-finger".into());
    m = LearnedMap::from_forest_with_info(m.forest().clone(), info).unwrap();
    m.save(&other).unwrap();
    let log = dir.path().join("x.jsonl");
    let out = Command::new(bin())
        .args(["run", "write", "C", "--hand", "twin", "--map"])
        .arg(&other)
        .arg("--log")
        .arg(&log)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("Robotiq"), "{}", stderr(&out));
    assert!(!log.exists(), "no log for a run that never started");
    // A letter that does not exist, an existing log, a physical hand without a port.
    for (args, word) in [
        (vec!["write", "C1", "--hand", "twin"], "letters are A–Z"),
        (
            vec![
                "write",
                "C",
                "--hand",
                "physical",
                "--calibration",
                "/nonexistent",
            ],
            "cannot read",
        ),
        (vec!["write", "C", "--hand", "twin", "--rate", "0"], "rate"),
    ] {
        let out = Command::new(bin())
            .arg("run")
            .args(&args)
            .arg("--map")
            .arg(map())
            .arg("--log")
            .arg(&log)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(stderr(&out).contains(word), "{args:?}: {}", stderr(&out));
    }
    std::fs::write(&log, "keep me").unwrap();
    let (out, _) = {
        let out = Command::new(bin())
            .args(["run", "write", "C", "--hand", "twin", "--map"])
            .arg(map())
            .arg("--log")
            .arg(&log)
            .output()
            .unwrap();
        (out, ())
    };
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        std::fs::read_to_string(&log).unwrap(),
        "keep me",
        "never overwritten"
    );
}

#[test]
fn a_port_that_is_not_a_servo_bus_is_named() {
    // An emulator with no servos: the port opens, nothing answers.
    let silent =
        model_o::emulator::PtyEmulator::spawn(model_o::emulator::Emulator::new(&[])).unwrap();
    let transport =
        model_o::SerialTransport::open(silent.path(), model_o::SerialConfig::new(57_600)).unwrap();
    let e = model_o::ModelOParams::new()
        .connect(model_o::Bus::new(transport))
        .unwrap_err();
    assert!(matches!(e, model_o::Error::NoServos { .. }), "{e}");
    assert!(e.to_string().contains("no servo"), "{e}");
}

#[test]
fn cameras_that_never_see_the_tags_end_the_forming_with_a_reason() {
    let dir = tempfile::tempdir().unwrap();
    // The simulated rig with every camera turned to look away from the hand (up).
    let mut rig = tag_tracker::synthetic::model_o_rig().unwrap();
    for c in rig.cameras_mut() {
        c.camera_to_palm = nalgebra::Isometry3::translation(0.0, 0.0, 0.4);
    }
    let rig_path = dir.path().join("rig.yaml");
    rig.save(&rig_path).unwrap();
    let rig_arg = rig_path.display().to_string();
    let (out, log) = run_cli(
        dir.path(),
        &[
            "write",
            "C",
            "--camera",
            "rendered",
            "--rig",
            &rig_arg,
            "--dry-run",
        ],
    );
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let end = end_of(&log);
    assert_eq!(end.kind, EndKind::Grasp);
    assert!(
        end.reason.contains("not seen") || end.reason.contains("did not see"),
        "{}",
        end.reason
    );
    assert!(end.torque_off);
}

#[test]
fn the_port_vanishing_mid_run_ends_the_run_with_a_valid_log() {
    let dir = tempfile::tempdir().unwrap();
    let (out, log) = run_cli(
        dir.path(),
        &[
            "write",
            "ABC",
            "--camera",
            "ideal",
            "--twin-vanish-after",
            "0.3",
        ],
    );
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let end = end_of(&log);
    assert_eq!(end.kind, EndKind::Hand, "{end:?}");
    assert!(
        !end.torque_off,
        "the servos cannot be reached: the log says so"
    );
    assert!(!end.stop_errors.is_empty());
}

fn sigint(child: &std::process::Child) {
    // SAFETY: sending a signal to our own child process.
    let rc = unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    assert_eq!(rc, 0);
}

/// Waits until the log has a record satisfying `f` (or 60 s pass, or the run ends).
fn wait_for(log: &Path, f: impl Fn(&str) -> bool) {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(60) {
        let text = std::fs::read_to_string(log).unwrap_or_default();
        if text.lines().any(&f) {
            return;
        }
        assert!(
            !text.contains("\"type\":\"end\""),
            "the run ended first: {}",
            text.lines().last().unwrap_or_default()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!(
        "the log never got there: {}",
        std::fs::read_to_string(log).unwrap_or_default()
    );
}

/// `dexmanip run write TEXT` on the twin's ideal cameras, in the background.
fn spawn_write(text: &str, log: &Path) -> std::process::Child {
    Command::new(bin())
        .args([
            "run", "write", text, "--hand", "twin", "--camera", "ideal", "--map",
        ])
        .arg(map())
        .arg("--log")
        .arg(log)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn sigint_mid_run_stops_safely() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.jsonl");
    let child = spawn_write("ABCDE", &log);
    wait_for(&log, |l| {
        l.contains("\"type\":\"iteration\"") && l.contains("\"i\":3,")
    });
    sigint(&child);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    let end = end_of(&log);
    assert_eq!(end.kind, EndKind::Interrupted);
    assert!(end.torque_off, "{end:?}");
    assert!(end.iterations >= 3);
    // The goal the signal cut short says so, not "tracker failure: stop requested".
    let parsed = RunLog::read(&log).unwrap();
    let last = parsed
        .waypoint_ends()
        .last()
        .expect("the cut goal is logged");
    assert_eq!(last.termination, TerminationKind::Interrupted, "{last:?}");
    assert!(
        parsed
            .waypoint_ends()
            .all(|w| !w.message.contains("stop requested")),
        "no goal ends as a failure of another kind"
    );
}

#[test]
fn sigint_during_start_up_stops_safely() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.jsonl");
    let child = spawn_write("C", &log);
    // As soon as the header is written: the hand is starting up, homing or closing.
    wait_for(&log, |l| l.contains("\"type\":\"header\""));
    sigint(&child);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    let parsed = RunLog::read(&log).unwrap();
    let end = parsed.end().unwrap();
    assert_eq!(end.kind, EndKind::Interrupted, "{end:?}");
    assert_eq!(parsed.iterations().count(), 0, "no goal was started");
}

#[test]
fn waypoint_files_and_random_goals_run_on_the_twin() {
    let dir = tempfile::tempdir().unwrap();
    // Where the twin's POM starts (from a dry run), then two goals 2 mm from it.
    let (out, log) = run_cli(
        dir.path(),
        &["write", "C", "--camera", "ideal", "--dry-run"],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let parsed = RunLog::read(&log).unwrap();
    let pom = parsed
        .events()
        .find_map(|e| match &e.event {
            RunEvent::GraspFormed(FormedGrasp { pom, .. }) => Some(*pom),
            _ => None,
        })
        .unwrap();
    let csv = dir.path().join("goals.csv");
    std::fs::write(
        &csv,
        format!(
            "x,y,z\n{},{},{}\n{},{},{}\n",
            pom[0] + 0.002,
            pom[1],
            pom[2],
            pom[0] + 0.002,
            pom[1] + 0.002,
            pom[2]
        ),
    )
    .unwrap();
    let sub = dir.path().join("w");
    std::fs::create_dir(&sub).unwrap();
    let csv_arg = csv.display().to_string();
    let (out, log) = run_cli(&sub, &["waypoints", &csv_arg, "--camera", "ideal"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let end = end_of(&log);
    assert_eq!((end.reached, end.attempted), (2, 2), "{end:?}");
    let goals = RunLog::read(&log).unwrap();
    let listed = goals_of(&goals);
    assert_eq!(listed[1].position[1].to_bits(), (pom[1] + 0.002).to_bits());

    let sub = dir.path().join("r");
    std::fs::create_dir(&sub).unwrap();
    let (out, log) = run_cli(
        &sub,
        &[
            "random",
            "--n",
            "3",
            "--radius-mm",
            "3",
            "--camera",
            "ideal",
        ],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let end = end_of(&log);
    assert_eq!(end.attempted, 3, "{end:?}");
    let parsed = RunLog::read(&log).unwrap();
    for g in goals_of(&parsed) {
        let p = g.position;
        let d =
            ((p[0] - pom[0]).powi(2) + (p[1] - pom[1]).powi(2) + (p[2] - pom[2]).powi(2)).sqrt();
        assert!(d <= 0.003 + 1e-4, "a random goal {d} m from the start POM");
    }
}

/// A fifth of the replies and unacknowledged writes lost once the grasp is formed: the release
/// goals are sent again until the hand is open, so every run ends released with torque off
/// (whether its goals completed or a read failed past its retries), and a run exits 0 only when
/// it completed and its safe stop did too.
#[test]
fn a_lossy_bus_still_ends_released_with_torque_off() {
    for seed in ["1", "3"] {
        let dir = tempfile::tempdir().unwrap();
        let (out, log) = run_cli(
            dir.path(),
            &[
                "write",
                "C",
                "--camera",
                "ideal",
                "--twin-faults",
                "drop=0.2",
                "--twin-fault-seed",
                seed,
            ],
        );
        let end = end_of(&log);
        assert!(
            end.released && end.torque_off,
            "seed {seed}: {end:?}\n{}",
            stderr(&out)
        );
        assert!(
            [EndKind::Completed, EndKind::Hand].contains(&end.kind),
            "seed {seed}: {end:?}"
        );
        assert_eq!(
            out.status.success(),
            end.kind == EndKind::Completed,
            "seed {seed}: {end:?}"
        );
    }
}

/// Friction that used to pass silently: a triangle tolerance given as if in millimetres (5 m
/// accepts any object), a rig without the size of a marker's tag (found only once the hand had
/// closed), and a twin whose plant runs under another rule than the map was trained under.
#[test]
fn settings_that_would_defeat_a_check_are_refused_or_said_before_anything_moves() {
    let dir = tempfile::tempdir().unwrap();
    let (out, log) = run_cli(
        dir.path(),
        &[
            "write",
            "C",
            "--camera",
            "ideal",
            "--triangle-tolerance",
            "5",
        ],
    );
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("at most 0.02 m"), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("--triangle-tolerance is deprecated: use --triangle-tolerance-mm"),
        "the old name (metres) still works, with a note: {}",
        stderr(&out)
    );
    assert!(!log.exists(), "nothing started");
    let (out, log) = run_cli(
        dir.path(),
        &[
            "write",
            "C",
            "--camera",
            "ideal",
            "--triangle-tolerance-mm",
            "50",
        ],
    );
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(!log.exists(), "nothing started");

    // The simulated rig, sized for every tag but the object's (tag 0).
    let rig = tag_tracker::synthetic::model_o_rig().unwrap();
    let sizes: std::collections::BTreeMap<u32, f64> = rig
        .tags()
        .by_id()
        .iter()
        .filter(|(id, _)| **id != 0)
        .map(|(id, s)| (*id, *s))
        .collect();
    let rig = tag_tracker::Rig::new(
        rig.cameras().to_vec(),
        tag_tracker::TagSizes::new(None, sizes).unwrap(),
    )
    .unwrap();
    let rig_path = dir.path().join("rig.yaml");
    rig.save(&rig_path).unwrap();
    let rig_arg = rig_path.display().to_string();
    let (out, log) = run_cli(dir.path(), &["write", "C", "--rig", &rig_arg]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("no size for the object tag 0"),
        "{}",
        stderr(&out)
    );
    assert!(!log.exists(), "nothing started");

    // The map is the paper rule's; the twin asked to run the physical rule says so.
    let (out, _) = run_cli(
        dir.path(),
        &[
            "write",
            "C",
            "--camera",
            "ideal",
            "--twin-rule",
            "physical",
            "--dry-run",
        ],
    );
    assert!(
        stderr(&out).contains("trained on pairs collected under the paper rule")
            && stderr(&out).contains("runs under the physical rule"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn the_twin_runs_the_mpc_planner_and_refuses_what_a_hand_run_cannot_plan() {
    let dir = tempfile::tempdir().unwrap();
    let (out, log) = run_cli(
        dir.path(),
        &["write", "C", "--camera", "ideal", "--planner", "mpc"],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let end = end_of(&log);
    assert_eq!(end.kind, EndKind::Completed);
    assert_eq!((end.reached, end.attempted), (4, 4));
    let parsed = RunLog::read(&log).unwrap();
    assert_eq!(parsed.header.map["planner"], "mpc");
    assert_eq!(parsed.header.map["mpc"]["horizon"], 4);
    // The graph planner needs the simulation's energy model; an MPC flag needs `--planner mpc`;
    // a horizon of 0 is no horizon: refused before anything starts, no log.
    for (args, word) in [
        (vec!["--planner", "graph"], "energy model"),
        (vec!["--horizon", "3"], "--planner mpc"),
        (vec!["--planner", "mpc", "--horizon", "0"], "horizon"),
        (
            vec!["--planner", "mpc", "--min-survival", "NaN"],
            "min_survival",
        ),
    ] {
        let d = tempfile::tempdir().unwrap();
        let mut all = vec!["write", "C", "--camera", "ideal"];
        all.extend(&args);
        let (out, log) = run_cli(d.path(), &all);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(word), "{args:?}: {}", stderr(&out));
        assert!(!log.exists(), "{args:?}: nothing started");
    }
    // A map file without a feasibility model (one from before they were stored): refused,
    // saying how to get one.
    let bare = dir.path().join("bare.bin");
    LearnedMap::load(map())
        .unwrap()
        .without_feasibility()
        .save(&bare)
        .unwrap();
    let log = dir.path().join("bare.jsonl");
    let out = Command::new(bin())
        .args([
            "run",
            "write",
            "C",
            "--hand",
            "twin",
            "--planner",
            "mpc",
            "--map",
        ])
        .arg(&bare)
        .arg("--log")
        .arg(&log)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("no feasibility model") && stderr(&out).contains("dexmanip collect"),
        "{}",
        stderr(&out)
    );
    assert!(!log.exists());
}

/// The `realistic` twin (compliant servos, backlash, tendon friction, two frames of camera
/// latency, 1.5 % dropped frames; ideal cameras) writes a letter to the end, and its log's
/// header says which reality it ran on.
#[test]
fn the_realistic_twin_writes_a_letter_and_logs_its_reality() {
    let dir = tempfile::tempdir().unwrap();
    let (out, log) = run_cli(
        dir.path(),
        &[
            "write",
            "C",
            "--camera",
            "ideal",
            "--twin-reality",
            "realistic",
        ],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let end = end_of(&log);
    assert_eq!(end.kind, EndKind::Completed, "{end:?}");
    assert_eq!((end.reached, end.attempted), (4, 4));
    assert!(end.released && end.torque_off);
    let parsed = RunLog::read(&log).unwrap();
    let reality = &parsed.header.hand["reality"];
    assert_eq!(reality["name"], "realistic", "{reality}");
    assert_eq!(reality["latency_frames"], 2);
    assert_eq!(reality["servo_compliance"], true);
    // The nominal twin says so too.
    std::fs::create_dir(dir.path().join("n")).unwrap();
    let (out, log) = run_cli(
        &dir.path().join("n"),
        &["write", "C", "--camera", "ideal", "--dry-run"],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let parsed = RunLog::read(&log).unwrap();
    assert_eq!(parsed.header.hand["reality"]["name"], "nominal");
}

#[test]
fn a_bad_twin_reality_is_refused_before_anything_starts() {
    let dir = tempfile::tempdir().unwrap();
    let typo = dir.path().join("typo.json");
    std::fs::write(&typo, r#"{"backlassh": 0.003}"#).unwrap();
    let range = dir.path().join("range.json");
    std::fs::write(&range, r#"{"drop_rate": 0.9}"#).unwrap();
    let missing = dir.path().join("missing.json");
    for (file, word) in [
        (&typo, "unknown field `backlassh`"),
        (&range, "drop_rate = 0.9 must be in [0, 0.5]"),
        (&missing, "No such file"),
    ] {
        let (out, log) = run_cli(
            dir.path(),
            &["write", "C", "--twin-reality", file.to_str().unwrap()],
        );
        assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
        assert!(stderr(&out).contains("--twin-reality"), "{}", stderr(&out));
        assert!(stderr(&out).contains(word), "{word}: {}", stderr(&out));
        assert!(!log.exists(), "no log for a run that never started");
    }
}

/// Cameras two frames late, the executor told so (`--camera-latency 2`): the contact-change C
/// reaches every waypoint, and after each change the segment's goals are put at the height of
/// the object *after* the push — the frames that still show it before are set aside — so the
/// event's POM height is the one the next iterations observe.
#[test]
fn late_cameras_told_to_the_executor_follow_the_contact_change() {
    let dir = tempfile::tempdir().unwrap();
    let reality = dir.path().join("late.json");
    std::fs::write(&reality, r#"{"latency_frames": 2}"#).unwrap();
    let (out, log) = run_cli(
        dir.path(),
        &[
            "contact-change",
            "--camera",
            "ideal",
            "--twin-reality",
            reality.to_str().unwrap(),
            "--camera-latency",
            "2",
        ],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let end = end_of(&log);
    assert_eq!((end.reached, end.attempted), (4, 4), "{end:?}");
    let parsed = RunLog::read(&log).unwrap();
    assert_eq!(parsed.header.settings["control"]["latency"], 2);
    let mut changed_to = None;
    let mut checked = 0;
    for r in &parsed.records {
        match r {
            Record::Event(e) => {
                if let RunEvent::ContactChanged { pom_z, .. } = e.event {
                    changed_to = Some(pom_z);
                }
            }
            Record::Iteration(it) if it.i == 0 => {
                if let Some(z) = changed_to.take() {
                    assert!(
                        (it.pom[2] - z).abs() < 1e-3,
                        "goals at {z}, POM seen at {}",
                        it.pom[2]
                    );
                    checked += 1;
                }
            }
            _ => {}
        }
    }
    assert_eq!(checked, 2);
    // A latency above the largest is bad input.
    std::fs::create_dir(dir.path().join("x")).unwrap();
    let (out, _) = run_cli(
        &dir.path().join("x"),
        &["write", "C", "--camera", "ideal", "--camera-latency", "31"],
    );
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("latency"), "{}", stderr(&out));
}
