//! A plant other than the map's model: `--plant FILE` on `write`, `eval table1` and `workspace`,
//! `--twin-hand FILE` on `run --hand twin`. The nominal model's own file changes nothing, a hand
//! with other pulleys changes the run, the JSON names both hands, and a bad plant file is refused
//! with exit code 2 before anything is written.

use crate::common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use common::{dexmanip, s, text};
use serde_json::Value;
use underactuated_energy::HandModel;

/// The name of the mismatched hand.
const MISMATCHED: &str = "Model O, proximal pulleys x1.15";

/// A temp dir holding a small map (trained on the built-in Model O under the paper's rule), the
/// Model O's own model file and a hand whose proximal pulleys are 15 % larger.
fn fixtures() -> &'static (tempfile::TempDir, PathBuf, PathBuf, PathBuf) {
    static F: OnceLock<(tempfile::TempDir, PathBuf, PathBuf, PathBuf)> = OnceLock::new();
    F.get_or_init(|| {
        let dir = tempfile::tempdir().expect("temp dir");
        let d = dir.path();
        common::ok(&[
            "collect",
            "--pairs",
            "1200",
            "--triangles",
            "20",
            "--seed",
            "1",
            "--rule",
            "paper",
            "--quiet",
            "--out",
            s(&d.join("pairs.bin")),
        ]);
        common::ok(&[
            "train",
            s(&d.join("pairs.bin")),
            "--out",
            s(&d.join("map.bin")),
            "--trees",
            "10",
            "--cv",
            "0",
            "--quiet",
        ]);
        let nominal = d.join("model_o.json");
        std::fs::write(&nominal, HandModel::model_o().to_json()).expect("write");
        let mut spec = HandModel::model_o().spec().clone();
        spec.name = MISMATCHED.into();
        for f in &mut spec.fingers {
            f.joints[0].pulley_radius *= 1.15;
        }
        let mismatched = d.join("mismatched.json");
        let model = spec.build().expect("a valid hand");
        std::fs::write(&mismatched, model.to_json()).expect("write");
        let map = d.join("map.bin");
        (dir, map, nominal, mismatched)
    })
}

fn read_json(p: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(p).expect("the JSON was written")).expect("JSON")
}

/// `write C` with the small map and `extra` flags; its JSON.
fn write_c(name: &str, extra: &[&str]) -> Value {
    let (dir, map, _, _) = fixtures();
    let json = dir.path().join(name);
    let mut args = vec!["write", "C", "--map", s(map), "--json", s(&json)];
    args.extend_from_slice(extra);
    common::ok(&args);
    read_json(&json)
}

#[test]
fn the_nominal_file_changes_nothing_and_other_pulleys_change_the_run() {
    let (_, _, nominal, mismatched) = fixtures();
    let default = write_c("default.json", &[]);
    let same = write_c("same.json", &["--plant", s(nominal)]);
    let other = write_c("other.json", &["--plant", s(mismatched)]);
    // Bit for bit: the letters' serialisations are the same text.
    let letters = |v: &Value| serde_json::to_string(&v["letters"]).expect("JSON");
    assert_eq!(letters(&default), letters(&same));
    assert_ne!(letters(&default), letters(&other), "the plant file is used");
    // The run as it was without `--plant`: no plant file in the JSON.
    let run = &default["run"];
    assert!(run.get("plant_file").is_none(), "{run}");
    assert_eq!(run["plant_hand"], "Yale OpenHand Model O");
    assert_eq!(run["map_hand"], "Yale OpenHand Model O");
    assert_eq!(run["hand_mismatch"], false);
    assert_eq!(same["run"]["plant_file"], s(nominal));
    // Both hands named.
    let run = &other["run"];
    assert_eq!(run["map_hand"], "Yale OpenHand Model O");
    assert_eq!(run["plant_hand"], MISMATCHED);
    assert_eq!(run["plant_file"], s(mismatched));
    assert_eq!(run["hand_mismatch"], true);
    // The same letter takes another POM path on the other hand.
    let path = |v: &Value| v["letters"][0]["path_xy"].clone();
    assert!(path(&default).as_array().is_some_and(|p| !p.is_empty()));
    assert_ne!(path(&default), path(&other));
}

#[test]
fn the_rule_applies_to_the_plant_file() {
    let (_, _, nominal, _) = fixtures();
    let paper = write_c("paper.json", &["--plant", s(nominal), "--rule", "paper"]);
    let physical = write_c(
        "physical.json",
        &["--plant", s(nominal), "--rule", "physical"],
    );
    assert_eq!(paper["run"]["plant_rule"]["name"], "paper");
    assert_eq!(physical["run"]["plant_rule"]["name"], "physical");
    assert_eq!(physical["run"]["rule_mismatch"], true);
}

#[test]
fn table1_and_workspace_run_on_the_plant_file() {
    let (dir, map, _, mismatched) = fixtures();
    let d = dir.path();
    let table = |name: &str, plant: Option<&Path>| {
        let json = d.join(name);
        let mut args = vec![
            "eval",
            "table1",
            "--map",
            s(map),
            "--waypoints",
            "2",
            "--no-reachable",
            "--json",
            s(&json),
        ];
        if let Some(p) = plant {
            args.extend(["--plant", s(p)]);
        }
        common::ok(&args);
        read_json(&json)
    };
    let nominal = table("t_nominal.json", None);
    let other = table("t_other.json", Some(mismatched));
    assert_eq!(other["run"]["plant_hand"], MISMATCHED);
    assert_eq!(other["run"]["map_hand"], "Yale OpenHand Model O");
    assert_ne!(
        serde_json::to_string(&nominal["objects"]).expect("JSON"),
        serde_json::to_string(&other["objects"]).expect("JSON")
    );
    let workspace = |name: &str, plant: Option<&Path>| {
        let json = d.join(name);
        let mut args = vec![
            "workspace",
            "--object",
            "1",
            "--spacing-mm",
            "4",
            "--waypoints",
            "5",
            "--json",
            s(&json),
        ];
        if let Some(p) = plant {
            args.extend(["--plant", s(p)]);
        }
        let out = dexmanip(&args);
        assert!(out.status.success(), "{}", text(&out.stderr));
        // The plant is printed when it is not the built-in Model O.
        assert_eq!(
            text(&out.stdout).contains(&format!("plant: {MISMATCHED}")),
            plant.is_some()
        );
        read_json(&json)
    };
    let nominal = workspace("w_nominal.json", None);
    let other = workspace("w_other.json", Some(mismatched));
    assert_eq!(nominal["plant_hand"], "Yale OpenHand Model O");
    assert!(nominal.get("plant_file").is_none());
    assert_eq!(other["plant_hand"], MISMATCHED);
    assert_eq!(other["plant_file"], s(mismatched));
    assert_ne!(
        nominal["start"], other["start"],
        "another hand, another start"
    );
}

/// Bad plant files, each refused with exit code 2 and `word` in the message, nothing written.
fn bad_plant_files(d: &Path) -> Vec<(PathBuf, &'static str)> {
    let mut v: Value = serde_json::from_str(&HandModel::model_o().to_json()).expect("JSON");
    v["fingers"][1]["joints"][0]["stiffness"] = (-1.0).into();
    let invalid = d.join("invalid.json");
    std::fs::write(&invalid, v.to_string()).expect("write");
    let junk = d.join("junk.json");
    std::fs::write(&junk, "not a hand").expect("write");
    let mut v: Value = serde_json::from_str(&HandModel::model_o().to_json()).expect("JSON");
    v["fingers"].as_array_mut().expect("fingers").pop();
    let two = d.join("two_fingers.json");
    std::fs::write(&two, v.to_string()).expect("write");
    vec![
        (invalid, "fingers[1].joints[0].stiffness"),
        (junk, "not a valid hand model"),
        (two, "the plant has 2 actuators"),
        (d.join("missing.json"), "cannot read the hand model file"),
    ]
}

#[test]
fn bad_plant_files_are_refused_with_exit_2_and_nothing_written() {
    let (_, map, _, _) = fixtures();
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    let json = d.join("out.json");
    for (file, word) in bad_plant_files(d) {
        let file = s(&file);
        for args in [
            vec!["write", "C", "--map", s(map)],
            vec!["eval", "table1", "--map", s(map), "--waypoints", "2"],
            vec![
                "eval",
                "table1",
                "--controller",
                "model",
                "--waypoints",
                "2",
            ],
            vec!["workspace", "--object", "1"],
        ] {
            let mut args = args.clone();
            args.extend(["--plant", file, "--json", s(&json)]);
            let out = dexmanip(&args);
            let err = text(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
            assert!(err.contains(word), "{args:?}: {err}");
            assert!(err.contains("--plant"), "{args:?}: {err}");
            assert!(!json.exists(), "{args:?}: nothing written");
        }
        let log = d.join("run.jsonl");
        let out = dexmanip(&[
            "run",
            "write",
            "C",
            "--hand",
            "twin",
            "--map",
            s(map),
            "--twin-hand",
            file,
            "--log",
            s(&log),
        ]);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(word) && err.contains("--twin-hand"), "{err}");
        assert!(!log.exists(), "no log for a run that never started");
    }
}

#[test]
fn the_twin_runs_on_the_plant_file_and_its_log_names_both_hands() {
    let (_, map, _, mismatched) = fixtures();
    let dir = tempfile::tempdir().expect("temp dir");
    let header = |name: &str, plant: Option<&Path>| {
        let log = dir.path().join(name);
        let mut args = vec![
            "run",
            "write",
            "C",
            "--hand",
            "twin",
            "--camera",
            "ideal",
            "--dry-run",
            "--map",
            s(map),
            "--log",
            s(&log),
        ];
        if let Some(p) = plant {
            args.extend(["--twin-hand", s(p)]);
        }
        let out = dexmanip(&args);
        assert!(out.status.success(), "{}", text(&out.stderr));
        let first = std::fs::read_to_string(&log).expect("the log");
        let first = first.lines().next().expect("a header").to_owned();
        serde_json::from_str::<Value>(&first).expect("JSON")
    };
    let nominal = header("nominal.jsonl", None);
    let hand = &nominal["hand"];
    assert_eq!(hand["map_hand"], "Yale OpenHand Model O", "{nominal}");
    assert_eq!(hand["plant_hand"], "Yale OpenHand Model O");
    assert!(hand["plant_file"].is_null());
    let other = header("other.jsonl", Some(mismatched));
    let hand = &other["hand"];
    assert_eq!(hand["map_hand"], "Yale OpenHand Model O", "{other}");
    assert_eq!(hand["plant_hand"], MISMATCHED);
    assert_eq!(hand["plant_file"], s(mismatched));
    // Another hand, other tendon limits (the plant's ranges through its pulleys).
    assert_ne!(nominal["hand"]["limits"], other["hand"]["limits"]);
}
