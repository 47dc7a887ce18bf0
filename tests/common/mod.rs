//! Helpers shared by the command-line integration tests.

use std::path::Path;
use std::process::{Command, Output};

/// Runs the built `dexmanip` binary with `args` and returns what it printed and its status.
pub(crate) fn dexmanip(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dexmanip"))
        .args(args)
        .output()
        .expect("the binary runs")
}

// Each test file uses part of this module.

/// A path as the `&str` a command line takes.
#[allow(dead_code)]
pub(crate) fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// Bytes a command printed, as text.
#[allow(dead_code)]
pub(crate) fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Runs `args` and asserts that the command succeeded.
#[allow(dead_code)]
pub(crate) fn ok(args: &[&str]) {
    let out = dexmanip(args);
    assert!(out.status.success(), "{args:?}: {}", text(&out.stderr));
}

/// Fixtures: pairs (+ CSV), a map, a forest CSV and a forest model in a fresh directory.
#[allow(dead_code)]
pub(crate) fn fixtures(d: &Path) {
    ok(&[
        "collect",
        "--pairs",
        "80",
        "--triangles",
        "4",
        "--seed",
        "1",
        "--quiet",
        "--out",
        s(&d.join("pairs.bin")),
        "--csv",
        s(&d.join("pairs.csv")),
    ]);
    ok(&[
        "train",
        s(&d.join("pairs.bin")),
        "--out",
        s(&d.join("map.bin")),
        "--trees",
        "3",
        "--depth",
        "6",
        "--cv",
        "0",
    ]);
    let rows: String = (0..60)
        .map(|i| format!("{},{},{}\n", i, i * 2 % 7, i % 5))
        .collect();
    std::fs::write(d.join("t.csv"), format!("a,b,y\n{rows}")).unwrap();
    ok(&[
        "forest",
        "fit",
        "--csv",
        s(&d.join("t.csv")),
        "--targets",
        "y",
        "--trees",
        "3",
        "--out",
        s(&d.join("f.bin")),
    ]);
}
