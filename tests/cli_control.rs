//! `dexmanip train`, `eval` and `write` as a user runs them, at small sizes.

use crate::common;

use common::dexmanip;

#[test]
fn collect_train_and_evaluate_a_small_map() {
    let dir = tempfile::tempdir().expect("temp dir");
    let pairs = dir.path().join("pairs.bin");
    let map = dir.path().join("map.bin");
    let json = dir.path().join("table1.json");
    let p = pairs.to_str().expect("utf-8");
    let m = map.to_str().expect("utf-8");
    let j = json.to_str().expect("utf-8");
    let out = dexmanip(&[
        "collect",
        "--pairs",
        "600",
        "--triangles",
        "20",
        "--seed",
        "3",
        "--out",
        p,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = dexmanip(&[
        "train", p, "--out", m, "--trees", "10", "--depth", "12", "--cv", "3",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("3-fold cross-validated R²"), "{text}");
    let out = dexmanip(&[
        "eval",
        "table1",
        "--map",
        m,
        "--waypoints",
        "3",
        "--no-reachable",
        "--json",
        j,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json).expect("written")).expect("JSON");
    let objects = v["objects"].as_array().expect("objects");
    assert_eq!(objects.len(), 5);
    for (i, o) in objects.iter().enumerate() {
        assert_eq!(o["object"].as_u64(), Some(i as u64 + 1));
        let c100 = o["completed_100"].as_u64().expect("count");
        let c300 = o["completed_300"].as_u64().expect("count");
        assert!(c100 <= c300 && c300 <= 3, "{o}");
        assert!(o["traveled_100"].as_f64().is_some_and(f64::is_finite));
        assert!(o["traveled_300"].as_f64().is_some_and(f64::is_finite));
    }
}

/// Pairs collected under `physical` carry their lost steps; `train` fits the feasibility model
/// beside the map, prints its held-back scores and stores it in the map file (unless told not to).
#[test]
fn train_stores_a_feasibility_model_when_the_pairs_carry_lost_steps() {
    let dir = tempfile::tempdir().expect("temp dir");
    let pairs = dir.path().join("pairs.bin");
    let (with, without) = (dir.path().join("with.bin"), dir.path().join("without.bin"));
    let s = |p: &std::path::Path| p.to_str().expect("utf-8").to_owned();
    let out = dexmanip(&[
        "collect",
        "--pairs",
        "800",
        "--triangles",
        "20",
        "--seed",
        "2",
        "--rule",
        "physical",
        "--quiet",
        "--out",
        &s(&pairs),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("lost steps by reason: "), "{text}");
    assert!(text.contains("boundary walks: 3200 steps"), "{text}");
    let train = |out_path: &std::path::Path, extra: &[&str]| {
        let p = s(&pairs);
        let o = s(out_path);
        let mut args = vec![
            "train",
            &p,
            "--out",
            &o,
            "--trees",
            "4",
            "--depth",
            "8",
            "--cv",
            "0",
            "--quiet",
            "--feasibility-trees",
            "8",
            "--feasibility-depth",
            "10",
        ];
        args.extend_from_slice(extra);
        let out = dexmanip(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let text = train(&with, &[]);
    assert!(text.contains("feasibility held back ("), "{text}");
    assert!(text.contains("ROC AUC "), "{text}");
    assert!(
        text.contains("feasibility boundary walks: trained on 3200 steps"),
        "{text}"
    );
    let map = pom_control::LearnedMap::load(&with).expect("loads");
    let f = map.feasibility().expect("stored in the map file");
    assert_eq!(f.report().trees, 8);
    let text = train(&without, &["--no-feasibility"]);
    assert!(!text.contains("feasibility held back"), "{text}");
    let map = pom_control::LearnedMap::load(&without).expect("loads");
    assert!(map.feasibility().is_none());
    // Bad feasibility parameters are bad input.
    let p = s(&pairs);
    let o = s(&dir.path().join("never.bin"));
    let out = dexmanip(&[
        "train",
        &p,
        "--out",
        &o,
        "--trees",
        "2",
        "--cv",
        "0",
        "--quiet",
        "--feasibility-trees",
        "0",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("feasibility parameter trees"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn bad_input_to_the_experiments_exits_2() {
    let out = dexmanip(&["eval", "table1", "--waypoints", "2"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("needs --map"));
    let out = dexmanip(&["write", "AB1", "--controller", "model"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot write '1'"));
    let out = dexmanip(&["eval", "table1", "--map", "/nonexistent/map.bin"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot load the map"));
    let out = dexmanip(&["eval", "table1", "--controller", "model", "--speed-mm=-1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("--speed-mm: controller parameter speed")
    );
    let out = dexmanip(&["eval", "table1", "--controller", "model", "--friction=0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--friction 0"));
    let dir = tempfile::tempdir().expect("temp dir");
    let junk = dir.path().join("junk.bin");
    std::fs::write(&junk, b"not a dataset").expect("write");
    let out = dexmanip(&[
        "train",
        junk.to_str().expect("utf-8"),
        "--out",
        "/tmp/never.bin",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read pairs"));
}

fn ok(out: &std::process::Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn a_map_of_one_rule_on_a_plant_of_another_says_so_loudly() {
    let dir = tempfile::tempdir().expect("temp dir");
    let pairs = dir.path().join("pairs.bin");
    let map = dir.path().join("map.bin");
    let json = dir.path().join("t.json");
    let (p, m, j) = (
        pairs.to_str().expect("utf-8"),
        map.to_str().expect("utf-8"),
        json.to_str().expect("utf-8"),
    );
    let text = ok(&dexmanip(&[
        "collect",
        "--pairs",
        "300",
        "--triangles",
        "10",
        "--rule",
        "physical",
        "--out",
        p,
    ]));
    assert!(text.contains("rule: physical"), "{text}");
    // Asking train for another rule than the pairs' is refused.
    let out = dexmanip(&[
        "train", p, "--out", m, "--trees", "4", "--cv", "0", "--rule", "paper",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("collected under the physical"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    ok(&dexmanip(&[
        "train", p, "--out", m, "--trees", "4", "--cv", "0",
    ]));
    let base = [
        "eval",
        "table1",
        "--map",
        m,
        "--waypoints",
        "2",
        "--no-reachable",
        "--json",
        j,
    ];
    // Same rule: no warning.
    let out = dexmanip(&[&base[..], &["--rule", "physical"]].concat());
    ok(&out);
    assert!(!String::from_utf8_lossy(&out.stderr).contains("warning"));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json).expect("written")).expect("JSON");
    assert_eq!(v["run"]["rule_mismatch"], serde_json::Value::Bool(false));
    assert_eq!(v["run"]["map_rule"]["name"], "physical");
    // The paper's rule on the plant: a warning and the field.
    let out = dexmanip(&[&base[..], &["--rule", "paper"]].concat());
    ok(&out);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("warning: the map was trained on pairs collected under the physical rule"),
        "{stderr}"
    );
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json).expect("written")).expect("JSON");
    assert_eq!(v["run"]["rule_mismatch"], serde_json::Value::Bool(true));
    assert_eq!(v["run"]["plant_rule"]["name"], "paper");
}

#[test]
fn unknown_rules_and_impossible_workspaces_exit_2() {
    for args in [
        &[
            "eval",
            "table1",
            "--controller",
            "model",
            "--rule",
            "strict",
        ][..],
        &["collect", "--out", "/tmp/never.bin", "--rule", "Paper"][..],
        &["workspace", "--object", "1", "--rule", "lenient"][..],
    ] {
        let out = dexmanip(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("unknown validity rule") && stderr.contains("paper and physical"),
            "{args:?}: {stderr}"
        );
    }
    let out = dexmanip(&["workspace", "--object", "9"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("objects are 1–5"));
    let out = dexmanip(&["workspace", "--sides", "1,1,10"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--sides"));
    // A triangle the Model O cannot hold.
    let out = dexmanip(&["workspace", "--sides", "20,20,20"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("cannot form a grasp"), "{stderr}");
    let out = dexmanip(&["workspace", "--object", "1", "--spacing-mm", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("spacing"));
}

#[test]
fn the_workspace_command_reports_the_reachable_set() {
    let dir = tempfile::tempdir().expect("temp dir");
    let json = dir.path().join("w.json");
    let plot = dir.path().join("w.png");
    let text = ok(&dexmanip(&[
        "workspace",
        "--object",
        "4",
        "--rule",
        "physical",
        "--spacing-mm",
        "2",
        "--waypoints",
        "40",
        "--controller",
        "model",
        "--json",
        json.to_str().expect("utf-8"),
        "--plot",
        plot.to_str().expect("utf-8"),
    ]));
    assert!(text.contains("rule: physical"), "{text}");
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json).expect("written")).expect("JSON");
    let reached = v["reached"].as_u64().expect("count");
    assert_eq!(v["poms"].as_array().map(Vec::len), Some(reached as usize));
    let inside = v["waypoints_inside"].as_u64().expect("count");
    assert!(inside <= 40);
    let completed = v["completed_300"].as_u64().expect("count");
    let missed = v["missed_inside"].as_u64().expect("count");
    assert!(missed <= inside && completed <= 40, "{v}");
    // The controller's run is judged against the very set reported, and says its rules.
    assert_eq!(v["run"]["rule_mismatch"], serde_json::Value::Bool(false));
    assert_eq!(v["run"]["plant_rule"]["name"], "physical");
    let fraction = v["sphere_fraction"].as_f64().expect("fraction");
    assert!((0.0..=1.0).contains(&fraction));
    let png = std::fs::read(&plot).expect("plot");
    assert_eq!(&png[1..4], b"PNG");
}

#[test]
fn a_map_of_another_hand_says_so_loudly() {
    let dir = tempfile::tempdir().expect("temp dir");
    let pairs = dir.path().join("pairs.bin");
    let map = dir.path().join("map.bin");
    let json = dir.path().join("t.json");
    let (p, m, j) = (
        pairs.to_str().expect("utf-8"),
        map.to_str().expect("utf-8"),
        json.to_str().expect("utf-8"),
    );
    let hand = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/hands/long_fingers.json"
    );
    ok(&dexmanip(&[
        "collect",
        "--pairs",
        "300",
        "--triangles",
        "10",
        "--model",
        hand,
        "--out",
        p,
    ]));
    ok(&dexmanip(&[
        "train", p, "--out", m, "--trees", "4", "--cv", "0",
    ]));
    let out = dexmanip(&[
        "eval",
        "table1",
        "--map",
        m,
        "--waypoints",
        "2",
        "--no-reachable",
        "--json",
        j,
    ]);
    ok(&out);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("trained on pairs of the hand"), "{stderr}");
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json).expect("written")).expect("JSON");
    assert_eq!(v["run"]["hand_mismatch"], serde_json::Value::Bool(true));
    assert_eq!(v["run"]["plant_hand"], "Yale OpenHand Model O");
}

#[test]
fn a_model_file_names_its_rule_and_contradictory_parts_exit_2() {
    let dir = tempfile::tempdir().expect("temp dir");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/hands/long_fingers.json"
    ))
    .expect("example hand");
    let mut v: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    let write = |v: &serde_json::Value, name: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, serde_json::to_string(v).expect("JSON")).expect("write");
        p
    };
    v["rule"] = serde_json::json!({
        "name": "physical", "force_checks": "every_step", "joint_stops": true, "tension_at_steps": true
    });
    let good = write(&v, "good.json");
    let out_file = dir.path().join("pairs.bin");
    let args = |model: &std::path::Path| {
        vec![
            "collect".to_owned(),
            "--pairs".into(),
            "60".into(),
            "--triangles".into(),
            "2".into(),
            "--model".into(),
            model.to_str().expect("utf-8").into(),
            "--out".into(),
            out_file.to_str().expect("utf-8").into(),
        ]
    };
    let a = args(&good);
    let text = ok(&dexmanip(&a.iter().map(String::as_str).collect::<Vec<_>>()));
    assert!(text.contains("rule: physical"), "{text}");
    // --rule overrides the file's.
    let mut b = a.clone();
    b.extend(["--rule".to_owned(), "paper".to_owned()]);
    let text = ok(&dexmanip(&b.iter().map(String::as_str).collect::<Vec<_>>()));
    assert!(text.contains("rule: paper"), "{text}");
    // Parts that contradict the name.
    v["rule"]["joint_stops"] = serde_json::Value::Bool(false);
    let bad = write(&v, "bad.json");
    let c = args(&bad);
    let out = dexmanip(&c.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("rule") && stderr.contains("contradictory"),
        "{stderr}"
    );
}
