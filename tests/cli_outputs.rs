//! Outputs are written atomically, never over an input or another output, and their paths are
//! checked before the work starts.

use crate::common;

use std::path::Path;
use std::process::Command;

use common::{dexmanip, fixtures, s, text};

fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// Runs the binary with a file-size limit of 1 KiB and SIGXFSZ ignored, so an oversized write
/// fails with EFBIG (as a full disk fails with ENOSPC) instead of killing the process.
fn limited(args: &[&str]) -> std::process::Output {
    Command::new("sh")
        .arg("-c")
        .arg("trap '' XFSZ; ulimit -f 2; exec \"$@\"")
        .arg("sh")
        .arg(env!("CARGO_BIN_EXE_dexmanip"))
        .args(args)
        .output()
        .expect("sh runs")
}

#[test]
fn a_failed_write_keeps_the_previous_file_and_leaves_no_temporary() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fixtures(d);
    let before = listing(d);
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            [
                "collect",
                "--pairs",
                "80",
                "--triangles",
                "4",
                "--seed",
                "2",
                "--quiet",
                "--out",
            ]
            .iter()
            .map(|a| (*a).to_owned())
            .chain([s(&d.join("pairs.bin")).to_owned()])
            .collect(),
            "pairs.bin",
        ),
        (
            vec![
                "train".into(),
                s(&d.join("pairs.bin")).into(),
                "--out".into(),
                s(&d.join("map.bin")).into(),
                "--trees".into(),
                "8".into(),
                "--cv".into(),
                "0".into(),
            ],
            "map.bin",
        ),
        (
            vec![
                "forest".into(),
                "fit".into(),
                "--csv".into(),
                s(&d.join("t.csv")).into(),
                "--targets".into(),
                "y".into(),
                "--trees".into(),
                "8".into(),
                "--out".into(),
                s(&d.join("f.bin")).into(),
            ],
            "f.bin",
        ),
    ];
    for (args, file) in cases {
        let old = std::fs::read(d.join(file)).unwrap();
        // The new file is larger than the limit (1 KiB in 512-byte blocks): its write fails.
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = limited(&args);
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains("File too large"), "{args:?}: {stderr}");
        assert_eq!(
            std::fs::read(d.join(file)).unwrap(),
            old,
            "{file} was replaced"
        );
        assert_eq!(listing(d), before, "a temporary file was left");
    }
}

#[test]
fn an_output_may_not_be_an_input_or_another_output() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fixtures(d);
    let (pairs, map, csv, model) = (
        d.join("pairs.bin"),
        d.join("map.bin"),
        d.join("t.csv"),
        d.join("f.bin"),
    );
    let x = d.join("x.bin");
    let saved: Vec<Vec<u8>> = [&pairs, &map, &csv, &model]
        .iter()
        .map(|p| std::fs::read(p).unwrap())
        .collect();
    let cases: Vec<(Vec<&str>, String)> = vec![
        (
            vec![
                "collect",
                "--pairs",
                "40",
                "--triangles",
                "2",
                "--out",
                s(&x),
                "--csv",
                s(&x),
            ],
            format!("--csv {} is the same file as --out", s(&x)),
        ),
        (
            vec!["train", s(&pairs), "--out", s(&pairs)],
            format!("--out {} is the same file as PAIRS", s(&pairs)),
        ),
        (
            vec![
                "eval",
                "table1",
                "--map",
                s(&map),
                "--waypoints",
                "1",
                "--json",
                s(&map),
            ],
            format!("--json {} is the same file as --map", s(&map)),
        ),
        (
            vec!["write", "I", "--map", s(&map), "--json", s(&map)],
            format!("--json {} is the same file as --map", s(&map)),
        ),
        (
            vec![
                "forest",
                "fit",
                "--csv",
                s(&csv),
                "--targets",
                "y",
                "--out",
                s(&csv),
            ],
            format!("--out {} is the same file as --csv", s(&csv)),
        ),
        (
            vec![
                "forest",
                "predict",
                s(&model),
                "--csv",
                s(&csv),
                "--out",
                s(&model),
            ],
            format!("--out {} is the same file as MODEL", s(&model)),
        ),
    ];
    for (args, says) in cases {
        let out = dexmanip(&args);
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(&says), "{args:?}: {stderr}");
    }
    // The same file through another spelling of its path is the same file.
    let other = d.join(".").join("pairs.bin");
    let out = dexmanip(&["train", s(&pairs), "--out", s(&other)]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    for (p, old) in [&pairs, &map, &csv, &model].iter().zip(&saved) {
        assert_eq!(&std::fs::read(p).unwrap(), old, "{} changed", p.display());
    }
    assert!(!x.exists());
}

#[test]
fn output_paths_are_checked_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fixtures(d);
    let pairs = d.join("pairs.bin");
    let start = std::time::Instant::now();
    // Without the check, 500 trees with a 5-fold cross-validation would run first.
    let out = dexmanip(&[
        "train",
        s(&pairs),
        "--out",
        "/proc/x",
        "--trees",
        "500",
        "--cv",
        "5",
    ]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.starts_with("error: --out /proc/x: cannot create files in /proc"),
        "{stderr}"
    );
    assert!(text(&out.stdout).is_empty(), "no work was done");
    assert!(start.elapsed().as_secs() < 10);
    for args in [
        vec![
            "collect",
            "--pairs",
            "40",
            "--out",
            "/nonexistent/dir/p.bin",
        ],
        vec!["collect", "--pairs", "40", "--out", s(d)],
        vec![
            "forest",
            "fit",
            "--csv",
            s(&d.join("t.csv")),
            "--targets",
            "y",
            "--out",
            "/proc/f",
        ],
        vec![
            "eval",
            "table1",
            "--controller",
            "model",
            "--json",
            "/proc/j.json",
        ],
    ] {
        let out = dexmanip(&args);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            text(&out.stderr)
        );
        assert!(text(&out.stdout).is_empty(), "{args:?}");
    }
}
