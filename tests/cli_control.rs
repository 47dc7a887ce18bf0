//! `dexmanip train`, `eval` and `write` as a user runs them, at small sizes.

mod common;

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
        assert!(o["traveled_100_cm"].as_f64().is_some_and(f64::is_finite));
        assert!(o["traveled_300_cm"].as_f64().is_some_and(f64::is_finite));
    }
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
