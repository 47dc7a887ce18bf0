//! Issue #22, item 3 on the command line: counts past the documented bounds are bad input
//! (exit code 2) before anything large is allocated, and SIGINT during `dexmanip forest fit` or
//! `dexmanip train` stops the fit within a second with exit code 130 and no model file.

use std::fmt::Write as _;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The binary under test: cargo's, or `$DEXMANIP_BIN` (a copy of it, where a shared target
/// directory may be rebuilt by others while the test runs).
fn bin() -> String {
    std::env::var("DEXMANIP_BIN").unwrap_or_else(|_| env!("CARGO_BIN_EXE_dexmanip").to_owned())
}

fn run(args: &[&str]) -> Output {
    Command::new(bin())
        .args(args)
        .output()
        .expect("dexmanip runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A CSV of `n` rows: 15 features and 3 targets of the forest crate's synthetic set.
fn training_csv(path: &Path, n: usize) {
    let d = forest::synthetic::regression_15x3(n, 1).expect("synthetic data");
    let mut text: String = (0..15).map(|j| format!("x{j},")).collect();
    text.push_str("y0,y1,y2\n");
    for (x, y) in d.x().iter_rows().zip(d.y().iter_rows()) {
        let cells: Vec<String> = x.iter().chain(y).map(f64::to_string).collect();
        let _ = writeln!(text, "{}", cells.join(","));
    }
    std::fs::write(path, text).expect("write the CSV");
}

fn collect_pairs(dir: &Path, pairs: usize) -> String {
    let out = dir.join("pairs.bin");
    let o = run(&[
        "collect",
        "--pairs",
        &pairs.to_string(),
        "--triangles",
        &(pairs / 50).to_string(),
        "--quiet",
        "--out",
        out.to_str().expect("utf-8 path"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    out.to_str().expect("utf-8 path").to_owned()
}

#[test]
fn counts_past_the_bounds_are_bad_input_before_any_work() {
    let dir = tempfile::tempdir().expect("tempdir");
    let csv = dir.path().join("t.csv");
    training_csv(&csv, 200);
    let model = dir.path().join("m.bin");
    let m = model.to_str().expect("utf-8 path");
    // 2^24 trees, the old documented maximum, allocated 1.9 GB of bookkeeping up front.
    let start = Instant::now();
    let o = run(&[
        "forest",
        "fit",
        "--csv",
        csv.to_str().expect("utf-8 path"),
        "--targets",
        "y0,y1,y2",
        "--trees",
        "16777216",
        "--out",
        m,
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("n_trees = 16777216 is invalid: expected at most 65536 trees"),
        "{}",
        stderr(&o)
    );
    let pairs = collect_pairs(dir.path(), 100);
    let o = run(&["train", &pairs, "--trees", "16777216", "--out", m]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("at most 65536 trees"), "{}", stderr(&o));
    assert!(!model.exists());
    // 2·10^7 pairs (10.6 GB by the command's own memory check, which may or may not refuse it
    // on this machine) are past the collection's bound (10^7); 10^6 pairs on 10 triangles pass
    // the total but not the per-triangle bound (10^4).
    for (pairs, triangles, says) in [
        ("20000000", "100000", "MAX_PAIRS"),
        ("1000000", "10", "per triangle"),
    ] {
        let o = run(&[
            "collect",
            "--pairs",
            pairs,
            "--triangles",
            triangles,
            "--quiet",
            "--out",
            dir.path().join("p.bin").to_str().expect("utf-8 path"),
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains(says) || e.contains("more than this machine can hold"),
            "{e}"
        );
    }
    // Refused at once, not after a long fit or collection (a loose bound: debug builds, a
    // loaded machine).
    assert!(start.elapsed() < Duration::from_secs(120));
}

/// Whether process `pid` has a handler for SIGINT (its `SigCgt` mask in `/proc`): the command
/// installs it just before the fit starts.
fn catches_sigint(pid: u32) -> bool {
    let Ok(status) = std::fs::read_to_string(format!("/proc/{pid}/status")) else {
        return false;
    };
    status
        .lines()
        .find_map(|l| l.strip_prefix("SigCgt:"))
        .and_then(|mask| u64::from_str_radix(mask.trim(), 16).ok())
        .is_some_and(|mask| mask & (1 << (libc::SIGINT - 1)) != 0)
}

/// Starts `args`, waits (generously) until the fit is under way, sends SIGINT and returns the
/// exit code and the time from the signal to the exit.
fn interrupt(args: &[&str]) -> (Option<i32>, Duration) {
    let mut child = Command::new(bin())
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("dexmanip starts");
    let pid = child.id();
    let deadline = Instant::now() + Duration::from_secs(300);
    while !catches_sigint(pid) {
        assert!(
            child.try_wait().expect("wait").is_none(),
            "dexmanip ended before its fit started"
        );
        assert!(Instant::now() < deadline, "the fit never started");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(1500)); // well inside the fit
    let sent = Instant::now();
    // SAFETY: kill(2) on our own child's pid, which has not been waited for yet.
    let rc = unsafe { libc::kill(pid as libc::pid_t, libc::SIGINT) };
    assert_eq!(rc, 0);
    let deadline = sent + Duration::from_secs(60);
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("still running 60 s after SIGINT");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let latency = sent.elapsed();
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut e, &mut err);
    }
    assert!(err.contains("stopped by a signal"), "{err}");
    eprintln!(
        "{}: exit {:?} {latency:?} after SIGINT",
        args[0],
        status.code()
    );
    (status.code(), latency)
}

#[test]
fn sigint_stops_forest_fit_and_train_within_a_second_without_a_model() {
    let dir = tempfile::tempdir().expect("tempdir");
    let csv = dir.path().join("big.csv");
    training_csv(&csv, 20_000);
    let model = dir.path().join("m.bin");
    let m = model.to_str().expect("utf-8 path");
    let csv = csv.to_str().expect("utf-8 path");
    // 65 536 trees on 20 000 rows: hours, so the signal always lands inside the fit.
    for cv in [None, Some("3")] {
        let mut args = vec![
            "forest",
            "fit",
            "--csv",
            csv,
            "--targets",
            "y0,y1,y2",
            "--trees",
            "65536",
            "--quiet",
            "--out",
            m,
        ];
        if let Some(k) = cv {
            args.extend(["--cv", k]);
        }
        let (code, latency) = interrupt(&args);
        assert_eq!(code, Some(130));
        assert!(latency < Duration::from_secs(1), "{latency:?}");
        assert!(!model.exists());
    }
    let pairs = collect_pairs(dir.path(), 5000);
    for cv in ["0", "5"] {
        let (code, latency) = interrupt(&[
            "train", &pairs, "--trees", "65536", "--cv", cv, "--quiet", "--out", m,
        ]);
        assert_eq!(code, Some(130));
        assert!(latency < Duration::from_secs(1), "{latency:?}");
        assert!(!model.exists());
    }
}
