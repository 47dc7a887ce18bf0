//! `dexmanip eval transfer`: bad input (a hand file that is not a hand, of another actuator
//! count, unable to grasp; an `--adapted` count other than the hands') is refused with exit
//! code 2 and nothing written; a one-hand run's JSON names both hands and its fields agree with
//! one another and with the Markdown table.

use crate::common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use common::{dexmanip, s, text};
use serde_json::Value;
use underactuated_energy::HandModel;

const MISMATCHED: &str = "Model O, distal pulleys x0.9";

/// A temp dir with a small map (paper rule), a mismatched hand's file and bad hand files.
fn fixtures() -> &'static (tempfile::TempDir, PathBuf, PathBuf) {
    static F: OnceLock<(tempfile::TempDir, PathBuf, PathBuf)> = OnceLock::new();
    F.get_or_init(|| {
        let dir = tempfile::tempdir().expect("temp dir");
        let d = dir.path();
        common::ok(&[
            "collect",
            "--pairs",
            "600",
            "--triangles",
            "10",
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
            "5",
            "--cv",
            "0",
            "--quiet",
        ]);
        let mut spec = HandModel::model_o().spec().clone();
        spec.name = MISMATCHED.into();
        for f in &mut spec.fingers {
            f.joints[1].pulley_radius *= 0.9;
        }
        let hand = d.join("hand.json");
        std::fs::write(&hand, spec.build().expect("a valid hand").to_json()).expect("write");
        let map = d.join("map.bin");
        (dir, map, hand)
    })
}

/// Runs `eval transfer` on the fixture map with `extra`, writing `name`.json and `name`.md.
fn transfer(name: &str, extra: &[&str]) -> (std::process::Output, PathBuf, PathBuf) {
    let (dir, map, _) = fixtures();
    let (json, md) = (
        dir.path().join(format!("{name}.json")),
        dir.path().join(format!("{name}.md")),
    );
    let mut args = vec![
        "eval",
        "transfer",
        s(map),
        "--out-json",
        s(&json),
        "--out-md",
        s(&md),
    ];
    args.extend_from_slice(extra);
    (dexmanip(&args), json, md)
}

fn write_bad(d: &Path, name: &str, edit: impl FnOnce(&mut Value)) -> PathBuf {
    let mut v: Value = serde_json::from_str(&HandModel::model_o().to_json()).expect("JSON");
    edit(&mut v);
    let p = d.join(name);
    std::fs::write(&p, v.to_string()).expect("write");
    p
}

#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let (dir, map, hand) = fixtures();
    let d = dir.path();
    let junk = d.join("junk.json");
    std::fs::write(&junk, "not a hand").expect("write");
    let invalid = write_bad(d, "invalid.json", |v| {
        v["fingers"][1]["joints"][0]["stiffness"] = (-1.0).into();
    });
    let two = write_bad(d, "two.json", |v| {
        v["fingers"].as_array_mut().expect("fingers").pop();
    });
    // Bases ten times as far out: a valid hand whose fingers cannot reach the objects.
    let tiny = write_bad(d, "tiny.json", |v| {
        for f in v["fingers"].as_array_mut().expect("fingers") {
            for k in 0..2 {
                let b = f["base"][k].as_f64().expect("base");
                f["base"][k] = (10.0 * b).into();
            }
        }
    });
    let missing = d.join("no-such-hand.json");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--hands", s(&junk)], "not a valid hand model"),
        (vec!["--hands", s(&invalid)], "stiffness"),
        (vec!["--hands", s(&two)], "actuators"),
        (vec!["--hands", s(&missing)], "cannot read"),
        (
            vec!["--hands", s(&tiny)],
            "cannot grasp the paper's objects",
        ),
        (
            vec!["--hands", s(hand), "--adapted", s(map), s(map)],
            "2 maps for 1 plant hands",
        ),
        (
            vec!["--hands", s(hand), "--adapted", s(&missing)],
            "cannot load the map",
        ),
        (vec!["--mismatched", "0"], "--mismatched"),
        (vec!["--hands", s(hand), "--waypoints", "0"], "--waypoints"),
        // No plant hands at all: clap's usage error.
        (vec![], "required"),
    ];
    for (i, (extra, word)) in cases.iter().enumerate() {
        let (out, json, md) = transfer(&format!("bad{i}"), extra);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.contains(word), "{extra:?}: {word:?} not in {err}");
        assert!(!json.exists() && !md.exists(), "{extra:?}: nothing written");
    }
}

#[test]
fn a_one_hand_run_names_both_hands_and_its_fields_agree() {
    let (_, map, hand) = fixtures();
    let (out, json, md) = transfer(
        "one",
        &["--hands", s(hand), "--adapted", s(map), "--waypoints", "1"],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: Value = serde_json::from_slice(&std::fs::read(&json).expect("json")).expect("JSON");
    assert_eq!(v["map_hand"], "Yale OpenHand Model O");
    assert_eq!(v["plant_rule"]["name"], "paper");
    assert_eq!(v["hands"], "files");
    assert_eq!(v["plants"], 1);
    let row = &v["rows"][0];
    assert_eq!(row["plant_hand"], MISMATCHED);
    assert_eq!(row["plant_model"]["name"], MISMATCHED);
    assert_eq!(row["map_hand"], "Yale OpenHand Model O");
    assert_eq!(row["hand_mismatch"], true);
    assert_eq!(row["plant_file"], s(hand));
    assert_eq!(row["adapted_file"], s(map));
    let scores = row["scores"].as_array().expect("scores");
    let maps: Vec<&str> = scores.iter().map(|x| x["map"].as_str().unwrap()).collect();
    assert_eq!(maps, ["nominal", "adapted", "oracle"]);
    // The adapted map here is the nominal map's file: the same figures.
    let strip = |x: &Value| {
        let mut x = x.clone();
        x["map"] = Value::Null;
        x
    };
    assert_eq!(strip(&scores[0]), strip(&scores[1]));
    let oracle = scores[2]["table_one_completed"].as_u64().unwrap();
    for sc in scores {
        let done = sc["table_one_completed"].as_u64().unwrap();
        assert_eq!(sc["table_one_waypoints"], 5, "one waypoint per object");
        assert!(done <= 5);
        let pct = sc["table_one_percent"].as_f64().unwrap();
        assert!((pct - 20.0 * done as f64).abs() < 1e-9);
        if oracle > 0 {
            let r = sc["of_oracle"].as_f64().unwrap();
            assert!((r - done as f64 / oracle as f64).abs() < 1e-12);
        } else {
            assert!(sc["of_oracle"].is_null());
        }
        let letters = sc["letters"].as_array().unwrap();
        let names: String = letters
            .iter()
            .map(|l| l["letter"].as_str().unwrap())
            .collect();
        assert_eq!(names, "ABCDE");
        let all = letters.iter().all(|l| l["reached"] == true);
        assert_eq!(sc["letters_all_reached"], all);
    }
    let target = &row["nominal_target"];
    let met = target["letters_reached"] == true
        && target["letter_error"] == true
        && target["of_oracle"] == true;
    assert_eq!(row["nominal_target_met"], met);
    assert_eq!(v["nominal_target_met"], u64::from(met));
    // The Markdown table: the command, a line per map, the tally.
    let table = std::fs::read_to_string(&md).expect("md");
    assert!(
        table.starts_with("Made by `dexmanip eval transfer "),
        "{table}"
    );
    assert_eq!(table.matches("| nominal |").count(), 1, "{table}");
    assert_eq!(table.matches("| adapted |").count(), 1, "{table}");
    assert_eq!(table.matches("| oracle |").count(), 1, "{table}");
    assert!(table.contains(&format!("met on {} of 1 plants", u64::from(met))));
}
