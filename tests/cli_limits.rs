//! Absurd, empty and impossible requests are refused with a clear message and exit 2: counts the
//! machine cannot hold, step ranges that cannot produce pairs, empty inputs, binary files, and
//! messages that used to mislead.

use crate::common;

use common::{dexmanip, s, text};

/// Runs `args`, expects exit 2 and an error starting with `says`; returns stderr.
fn refused(args: &[&str], says: &str) -> String {
    let start = std::time::Instant::now();
    let out = dexmanip(args);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    assert!(
        stderr.starts_with(&format!("error: {says}")),
        "{args:?}: {stderr}"
    );
    assert!(
        start.elapsed().as_secs() < 30,
        "{args:?} took {:?}",
        start.elapsed()
    );
    stderr
}

#[test]
fn counts_beyond_the_machine_are_refused_before_any_allocation() {
    let dir = tempfile::tempdir().unwrap();
    let demo = dir.path().join("demo");
    refused(
        &[
            "collect",
            "--pairs",
            "1000000000000",
            "--out",
            s(&dir.path().join("p.bin")),
        ],
        "--pairs 1000000000000 is more than this machine can hold: about ",
    );
    refused(
        &["demo", "--pairs", "1000000000000", "--out", s(&demo)],
        "--pairs 1000000000000 is more than this machine can hold",
    );
    assert!(!demo.exists(), "demo left a half-made output folder");
    refused(
        &[
            "eval",
            "table1",
            "--controller",
            "model",
            "--waypoints",
            "1000000000000",
        ],
        "--waypoints 1000000000000 is more than this machine can hold",
    );
}

#[test]
fn impossible_step_ranges_end_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.bin");
    // Larger than the whole actuator range: refused before collecting.
    refused(
        &[
            "collect",
            "--pairs",
            "20",
            "--triangles",
            "2",
            "--step",
            "6",
            "10",
            "--out",
            s(&out),
        ],
        "invalid parameter step_size = 6: exceeds the actuators' whole range",
    );
    // Within the range (its diagonal is about 4.8 rad for the Model O) but never valid: the
    // bounded loop ends with the last check that failed (it used to run for ever at 0/N).
    let stderr = refused(
        &[
            "collect",
            "--pairs",
            "20",
            "--triangles",
            "2",
            "--step",
            "4",
            "4.2",
            "--out",
            s(&out),
        ],
        "triangle 0: no valid step of 4–4.2 rad in 5000 attempts from 100 grasps; last rejection: actuator ",
    );
    assert!(
        stderr.trim_end().ends_with("(try a smaller --step)"),
        "{stderr}"
    );
    assert!(!out.exists());
}

#[test]
fn empty_and_absurd_requests_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let csv = d.join("t.csv");
    std::fs::write(&csv, "a,b,y\n1,2,3\n2,3,4\n3,5,6\n").unwrap();
    let random = d.join("random.csv");
    // Bytes without NUL that are not UTF-8.
    std::fs::write(&random, [0x61u8, 0x2C, 0xFF, 0xFE, 0x0A, 0x31, 0x2C, 0x80]).unwrap();
    let out = d.join("f.bin");
    refused(
        &[
            "eval",
            "table1",
            "--controller",
            "model",
            "--waypoints",
            "0",
        ],
        "--waypoints must be at least 1",
    );
    refused(
        &[
            "eval",
            "robustness",
            "--controller",
            "model",
            "--waypoints",
            "0",
        ],
        "--waypoints must be at least 1",
    );
    refused(
        &["write", "", "--controller", "model"],
        "nothing to write: give at least one letter A–Z",
    );
    refused(
        &[
            "forest",
            "fit",
            "--csv",
            s(&csv),
            "--targets",
            "y,y",
            "--out",
            s(&out),
        ],
        "--targets names column \"y\" twice",
    );
    refused(
        &[
            "forest",
            "fit",
            "--csv",
            s(&csv),
            "--targets",
            "y",
            "--features",
            "a,a",
            "--out",
            s(&out),
        ],
        "--features names column \"a\" twice",
    );
    refused(
        &[
            "forest",
            "fit",
            "--csv",
            "/dev/zero",
            "--targets",
            "y",
            "--out",
            s(&out),
        ],
        "/dev/zero: not a CSV text file: binary data (a NUL byte at offset 0)",
    );
    refused(
        &[
            "forest",
            "fit",
            "--csv",
            s(&random),
            "--targets",
            "y",
            "--out",
            s(&out),
        ],
        &format!(
            "{}: not a CSV text file: invalid UTF-8 at offset 2",
            s(&random)
        ),
    );
    refused(
        &[
            "collect",
            "--model",
            "/dev/zero",
            "--pairs",
            "10",
            "--out",
            s(&d.join("p.bin")),
        ],
        "--model /dev/zero: larger than 1048576 bytes: not a hand model file",
    );
    refused(
        &[
            "forest",
            "fit",
            "--csv",
            s(&csv),
            "--targets",
            "y",
            "--threads",
            "0",
            "--out",
            s(&out),
        ],
        "invalid value '0' for '--threads <THREADS>': 0 threads cannot train",
    );
    assert!(!out.exists());
}

#[test]
fn messages_say_what_is_wrong() {
    // Huge coordinates are out of range, not "collinear … NaN".
    refused(
        &["grasp", "--contacts", "1e300,0,0; 0,1e300,0; 0,0,1e300"],
        "contact p1 = (1e300, 0e0, 0e0) m is out of range: coordinates must be within ±1e75 m",
    );
    // `train --depth 0` means unlimited, as for `forest fit` (it printed `Some(0)`).
    let dir = tempfile::tempdir().unwrap();
    let (pairs, map) = (dir.path().join("p.bin"), dir.path().join("m.bin"));
    let out = dexmanip(&[
        "collect",
        "--pairs",
        "60",
        "--triangles",
        "3",
        "--quiet",
        "--out",
        s(&pairs),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    // Re-drawn triangles are explained, not silently added to the count.
    let stdout = text(&out.stdout);
    let line = stdout
        .lines()
        .find(|l| l.starts_with("triangles: "))
        .unwrap();
    assert!(
        line == "triangles: 3"
            || (line.starts_with("triangles: ")
                && line.contains("(3 asked for + ")
                && line.ends_with(" re-drawn: a triangle whose grasp loses too many steps in a row is replaced by a new one)")),
        "{line}"
    );
    let out = dexmanip(&[
        "train",
        s(&pairs),
        "--out",
        s(&map),
        "--depth",
        "0",
        "--trees",
        "2",
        "--cv",
        "0",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(!text(&out.stderr).contains("Some("));
}

#[test]
fn the_triangle_index_of_pairs_csv_is_not_a_feature() {
    let dir = tempfile::tempdir().unwrap();
    let (pairs, csv, model) = (
        dir.path().join("p.bin"),
        dir.path().join("p.csv"),
        dir.path().join("f.bin"),
    );
    let out = dexmanip(&[
        "collect",
        "--pairs",
        "40",
        "--triangles",
        "2",
        "--quiet",
        "--out",
        s(&pairs),
        "--csv",
        s(&csv),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let out = dexmanip(&[
        "forest",
        "fit",
        "--csv",
        s(&csv),
        "--targets",
        "da_1,da_2,da_3",
        "--trees",
        "2",
        "--out",
        s(&model),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        text(&out.stdout).contains("40 rows, 18 features -> 3 targets"),
        "{}",
        text(&out.stdout)
    );
    assert!(
        text(&out.stderr).starts_with("note: column \"triangle\" numbers rows"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn forest_fit_depth_0_is_reported_as_unlimited() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("t.csv");
    std::fs::write(&csv, "a,b,y\n1,2,3\n2,3,4\n3,5,6\n4,1,2\n").unwrap();
    let out = dexmanip(&[
        "forest",
        "fit",
        "--csv",
        s(&csv),
        "--targets",
        "y",
        "--depth",
        "0",
        "--trees",
        "2",
        "--out",
        s(&dir.path().join("f.bin")),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(
        stdout.contains("fitted 2 trees (depth unlimited)"),
        "{stdout}"
    );
    assert!(!stdout.contains("≤ 0"), "{stdout}");
}
