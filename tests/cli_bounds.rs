//! Issue #22: every size a task can ask for is checked before anything moves, inputs are read
//! with a bound (a waypoint file, a run log — `/dev/zero` ends in exit 2, it does not grow), a
//! malformed row is an error naming its line, `workspace`'s lengths carry their unit and its
//! messages say the flag's own unit, and `report` reads a damaged log up to the damage and says
//! so, and refuses a log with no iterations rather than print an empty table.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use dexmanip::run::log::{
    End, EndKind, Event, Goal, Header, Iteration, LogWriter, Record, RunEvent, TaskInfo,
    WaypointEnd,
};
use pom_control::TerminationKind;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_dexmanip")
}

/// A tiny map, trained once per test process: these tests must be refused before a map matters,
/// but a real map makes sure that nothing else refuses them first.
fn map() -> &'static Path {
    static MAP: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &MAP.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let pairs = dir.path().join("pairs.bin");
        let map = dir.path().join("map.bin");
        let ok = |o: Output| assert!(o.status.success(), "{}", text(&o.stderr));
        ok(Command::new(bin())
            .args([
                "collect",
                "--pairs",
                "80",
                "--triangles",
                "4",
                "--seed",
                "1",
            ])
            .args(["--rule", "paper", "--quiet", "--out"])
            .arg(&pairs)
            .output()
            .unwrap());
        ok(Command::new(bin())
            .args([
                "train", "--trees", "3", "--depth", "6", "--cv", "0", "--quiet",
            ])
            .arg("--out")
            .arg(&map)
            .arg(&pairs)
            .output()
            .unwrap());
        (dir, map)
    })
    .1
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Runs `dexmanip args…` with stdin closed; a hang guard only (60 s, far above the milliseconds
/// each of these takes), not a timing assertion.
fn run(dir: &Path, args: &[&str]) -> Output {
    let out = dir.join("stdout.txt");
    let err = dir.join("stderr.txt");
    let mut child = Command::new(bin())
        .args(args)
        .stdin(Stdio::null())
        .stdout(File::create(&out).unwrap())
        .stderr(File::create(&err).unwrap())
        .spawn()
        .unwrap();
    let started = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if started.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("dexmanip {args:?} did not end within 60 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    Output {
        status,
        stdout: std::fs::read(&out).unwrap(),
        stderr: std::fs::read(&err).unwrap(),
    }
}

/// `dexmanip run TASK… --hand twin --dry-run` with the test map and a log in `dir`.
fn run_task(dir: &Path, task: &[&str]) -> (Output, PathBuf) {
    let log = dir.join("run.jsonl");
    let mut args: Vec<&str> = vec!["run"];
    args.extend_from_slice(task);
    let map = map().to_str().unwrap();
    let log_s = log.to_str().unwrap();
    args.extend_from_slice(&[
        "--hand",
        "twin",
        "--camera",
        "ideal",
        "--dry-run",
        "--map",
        map,
        "--log",
        log_s,
    ]);
    (run(dir, &args), log)
}

fn assert_bad_input(out: &Output, needles: &[&str]) {
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} not in stderr: {err}");
    }
}

#[test]
fn a_random_task_beyond_the_goal_bound_is_refused_before_anything_starts() {
    let dir = tempfile::tempdir().unwrap();
    let (out, log) = run_task(dir.path(), &["random", "--n", "100000000000"]);
    assert_bad_input(&out, &["--n 100000000000", "10000"]);
    assert!(!log.exists(), "refused before the log is started");
}

#[test]
fn letters_beyond_the_goal_bound_are_refused_before_anything_starts() {
    let dir = tempfile::tempdir().unwrap();
    let letters = "A".repeat(2000);
    let (out, log) = run_task(dir.path(), &["write", &letters]);
    assert_bad_input(&out, &["2000 letters", "10000"]);
    assert!(!log.exists());
}

#[test]
fn a_waypoint_file_beyond_the_goal_bound_is_refused_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("w.csv");
    let rows: String = (0..10_001)
        .map(|i| format!("{:.4},0.0,0.1\n", (i % 20) as f64 * 1e-4))
        .collect();
    std::fs::write(&csv, rows).unwrap();
    let (out, log) = run_task(dir.path(), &["waypoints", csv.to_str().unwrap()]);
    assert_bad_input(&out, &["w.csv:10001:", "10000"]);
    assert!(!log.exists());
}

#[test]
fn dev_zero_as_a_waypoint_file_ends_in_a_typed_error() {
    let dir = tempfile::tempdir().unwrap();
    let (out, log) = run_task(dir.path(), &["waypoints", "/dev/zero"]);
    assert_bad_input(&out, &["/dev/zero:1:", "not a text file"]);
    assert!(!log.exists());
}

#[test]
fn a_malformed_first_row_is_an_error_not_a_header() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("w.csv");
    std::fs::write(&csv, "0.004,-0.029,0.18S4\n0.01,0.0,0.1\n").unwrap();
    let (out, log) = run_task(dir.path(), &["waypoints", csv.to_str().unwrap()]);
    assert_bad_input(&out, &["w.csv:1:", "0.18S4"]);
    assert!(!log.exists());
    // A header that names the columns in another unit is refused too: goals are in metres.
    std::fs::write(&csv, "x_mm,y_mm,z_mm\n4,-29,180\n").unwrap();
    let (out, _) = run_task(dir.path(), &["waypoints", csv.to_str().unwrap()]);
    assert_bad_input(&out, &["w.csv:1:", "metres"]);
}

#[test]
fn workspace_spacing_is_checked_in_the_flags_unit() {
    let dir = tempfile::tempdir().unwrap();
    for value in ["100", "0.05", "NaN"] {
        let out = run(
            dir.path(),
            &["workspace", "--object", "1", "--spacing-mm", value],
        );
        assert_bad_input(&out, &[&format!("--spacing-mm {value}"), "[0.1, 10] mm"]);
    }
}

#[test]
fn workspace_sides_carry_their_unit_and_the_old_name_still_works_with_a_note() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("w.json");
    let args = |flag: &'static str| {
        [
            "workspace",
            flag,
            "7.5,8,7.8",
            "--spacing-mm",
            "5",
            "--waypoints",
            "5",
            "--json",
            json.to_str().unwrap(),
        ]
        .map(str::to_owned)
    };
    let new = args("--sides-cm");
    let out = run(
        dir.path(),
        &new.iter().map(String::as_str).collect::<Vec<_>>(),
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(!text(&out.stderr).contains("deprecated"));
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let sides: Vec<f64> = report["sides"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    for (s, want) in sides.iter().zip([0.075, 0.08, 0.078]) {
        assert!((s - want).abs() < 1e-12, "{sides:?}");
    }
    std::fs::remove_file(&json).unwrap();
    let old = args("--sides");
    let out = run(
        dir.path(),
        &old.iter().map(String::as_str).collect::<Vec<_>>(),
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    assert!(
        err.contains("--sides is deprecated") && err.contains("--sides-cm"),
        "{err}"
    );
    let again: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(again["sides"], report["sides"]);
    // Both at once is a usage error.
    let out = run(
        dir.path(),
        &[
            "workspace",
            "--sides",
            "7.5,8,7.8",
            "--sides-cm",
            "7.5,8,7.8",
        ],
    );
    assert_eq!(out.status.code(), Some(2));
}

// --- report ---------------------------------------------------------------------------------

fn header() -> Header {
    Header {
        version: dexmanip::run::log::LOG_VERSION,
        program: "test".into(),
        started_unix: 0.0,
        task: TaskInfo {
            kind: "write".into(),
            description: "C".into(),
            triangle_sides: [0.075, 0.08, 0.078],
            pom_height: 0.075,
        },
        map: serde_json::Value::Null,
        hand: serde_json::Value::Null,
        tracker: serde_json::Value::Null,
        settings: serde_json::Value::Null,
    }
}

fn goals_event() -> Record {
    let goals: Vec<Goal> = (0..4)
        .map(|i| Goal {
            segment: "C".into(),
            index: i,
            position: [0.001 * i as f64, 0.0, 0.1],
            change_before: false,
        })
        .collect();
    Record::Event(Event {
        t: 0.0,
        event: RunEvent::Goals(goals),
    })
}

fn iteration(t: f64, goal: usize, i: usize) -> Record {
    Record::Iteration(Iteration {
        t,
        goal,
        i,
        a: None,
        a_dot_requested: None,
        a_dot_sent: None,
        x: [0.0; 6],
        triangle: [0.075, 0.08, 0.078],
        pom: [0.001 * goal as f64, 0.0, 0.1],
        goal_position: [0.001 * goal as f64, 0.0, 0.1],
        distance: 0.0005,
        quality: None,
        mode: None,
        late: false,
        work_s: 0.004,
        sim_s: 0.0,
        bus_s: 0.002,
        track_s: 0.001,
        map_s: 0.0001,
    })
}

fn waypoint_end(t: f64, goal: usize) -> Record {
    Record::WaypointEnd(WaypointEnd {
        t,
        goal,
        error: Some(0.0005),
        iterations: 2,
        traveled: 0.001,
        termination: TerminationKind::Reached,
        message: "reached".into(),
    })
}

/// A log of the letter C's first two goals (lines 1–9), then two more iterations (10, 11).
fn write_log(path: &Path, tail: &[Record]) {
    let mut w = LogWriter::create(path).unwrap();
    w.write(&Record::Header(header())).unwrap();
    for r in [
        goals_event(),
        iteration(0.1, 0, 0),
        iteration(0.2, 0, 1),
        waypoint_end(0.2, 0),
        iteration(0.3, 1, 0),
        iteration(0.4, 1, 1),
        iteration(0.5, 1, 2),
        waypoint_end(0.5, 1),
        iteration(0.6, 2, 0),
        iteration(0.7, 2, 1),
    ] {
        w.write(&r).unwrap();
    }
    for r in tail {
        w.write(r).unwrap();
    }
}

#[test]
fn a_log_cut_mid_line_is_reported_up_to_the_cut_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.jsonl");
    write_log(&log, &[iteration(0.8, 2, 2)]);
    // Cut line 12 in its middle, as a killed writer or a full disk leaves it.
    let bytes = std::fs::read(&log).unwrap();
    let last = bytes[..bytes.len() - 1]
        .iter()
        .rposition(|b| *b == b'\n')
        .unwrap();
    std::fs::write(&log, &bytes[..last + 1 + (bytes.len() - last) / 2]).unwrap();
    let json = dir.path().join("r.json");
    let out = run(
        dir.path(),
        &[
            "report",
            log.to_str().unwrap(),
            "--json",
            json.to_str().unwrap(),
        ],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    assert!(err.contains("cut at line 12"), "{err}");
    assert!(err.contains("ignored"), "{err}");
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(r["log_cut"]["line"], 12);
    assert_eq!(
        r["loop_figures"]["iterations"], 4,
        "the 4 steps before the cut"
    );
    assert_eq!(r["segments"][0]["letter"], "C");
    assert_eq!(r["segments"][0]["reached"], false, "2 of 4 goals ended");
}

#[test]
fn a_damaged_line_inside_a_log_ends_the_reading_there() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.jsonl");
    write_log(&log, &[]);
    let mut bytes = std::fs::read(&log).unwrap();
    bytes.extend_from_slice(b"{\"type\":\"iteration\",\"t\":0.8,\"go\0\0\0\n");
    let after = serde_json::to_string(&iteration(0.9, 2, 2)).unwrap();
    bytes.extend_from_slice(after.as_bytes());
    bytes.push(b'\n');
    std::fs::write(&log, bytes).unwrap();
    let json = dir.path().join("r.json");
    let out = run(
        dir.path(),
        &[
            "report",
            log.to_str().unwrap(),
            "--json",
            json.to_str().unwrap(),
        ],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    assert!(err.contains("cut at line 12"), "{err}");
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(r["log_cut"]["line"], 12);
    assert_eq!(
        r["loop_figures"]["iterations"], 4,
        "nothing after the damage"
    );
    // A whole log has no cut.
    let whole = dir.path().join("whole.jsonl");
    write_log(&whole, &[]);
    let json2 = dir.path().join("r2.json");
    let out = run(
        dir.path(),
        &[
            "report",
            whole.to_str().unwrap(),
            "--json",
            json2.to_str().unwrap(),
        ],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(!text(&out.stderr).contains("cut at"));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&json2).unwrap()).unwrap();
    assert!(r["log_cut"].is_null());
}

#[test]
fn a_log_without_iterations_is_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("dry.jsonl");
    let mut w = LogWriter::create(&log).unwrap();
    w.write(&Record::Header(header())).unwrap();
    w.write(&Record::End(End::early(
        0.5,
        "dry run".into(),
        EndKind::Completed,
        None,
    )))
    .unwrap();
    drop(w);
    let json = dir.path().join("r.json");
    let plots = dir.path().join("plots");
    let out = run(
        dir.path(),
        &[
            "report",
            log.to_str().unwrap(),
            "--json",
            json.to_str().unwrap(),
            "--plots",
            plots.to_str().unwrap(),
        ],
    );
    assert_bad_input(&out, &["no iterations to report", "dry run"]);
    assert!(!json.exists() && !plots.exists(), "nothing written");
    assert!(!text(&out.stdout).contains("| letter |"), "no empty table");
}

#[test]
fn dev_zero_as_a_log_ends_in_a_typed_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(dir.path(), &["report", "/dev/zero"]);
    assert_bad_input(&out, &["/dev/zero:1:"]);
}
