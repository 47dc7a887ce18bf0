//! `dexmanip track`, `track render` and `track calibrate-rig` as a user runs them, and their bad
//! input (exit code 2).

use crate::common;

use common::{dexmanip, s, text};
use serde_json::Value;

fn render(dir: &std::path::Path, frames: &str) {
    let out = dexmanip(&[
        "track",
        "render",
        "--out",
        s(dir),
        "--frames",
        frames,
        "--seed",
        "3",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
}

#[test]
fn render_then_track_recovers_the_pom() {
    let d = tempfile::tempdir().unwrap();
    render(d.path(), "2");
    for c in 0..4 {
        assert!(d.path().join(format!("cam{c}/frame_000001.png")).exists());
    }
    let truth: Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("truth.json")).unwrap())
            .unwrap();
    let rig = d.path().join("rig.yaml");
    let out = dexmanip(&["track", "--rig", s(&rig), "--images", s(d.path()), "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 2);
    for (k, f) in frames.iter().enumerate() {
        let pom = &f["hand"]["pom"]["translation"];
        let want = truth["frames"][k]["tags"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["id"] == 0)
            .unwrap();
        let wt = &want["pose"]["translation"];
        let e: f64 = (0..3)
            .map(|i| (pom[i].as_f64().unwrap() - wt[i].as_f64().unwrap()).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(e < 0.5e-3, "frame {k}: POM error {e} m");
        assert_eq!(f["tags"].as_array().unwrap().len(), 4);
        assert!(f["hand"]["triangle"].as_array().is_some());
    }
    // The text output names T, X and the POM.
    let out = dexmanip(&["track", "--rig", s(&rig), "--images", s(d.path())]);
    let t = text(&out.stdout);
    assert!(
        t.contains("T = (") && t.contains("X origin") && t.contains("POM ("),
        "{t}"
    );
}

#[test]
fn calibrate_rig_recovers_the_extrinsics() {
    let d = tempfile::tempdir().unwrap();
    render(d.path(), "1");
    let rig = d.path().join("rig.yaml");
    let board = d.path().join("board.yaml");
    std::fs::write(
        &board,
        "tags:\n  - {id: 10, size: 0.05, tag_to_palm: {translation: [0.0, 0.0, 0.001], quaternion_wxyz: [1.0, 0.0, 0.0, 0.0]}}\n",
    )
    .unwrap();
    let scene = d.path().join("board.json");
    std::fs::write(
        &scene,
        r#"{"frames": [{"tags": [{"id": 10, "size": 0.05, "pose": {"translation": [0, 0, 0.001], "quaternion_wxyz": [1, 0, 0, 0]}}]}]}"#,
    )
    .unwrap();
    let frames = d.path().join("board-frames");
    let out = dexmanip(&[
        "track",
        "render",
        "--rig",
        s(&rig),
        "--scene",
        s(&scene),
        "--out",
        s(&frames),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let cal = d.path().join("calibrated.yaml");
    let out = dexmanip(&[
        "track",
        "calibrate-rig",
        "--rig",
        s(&rig),
        "--board",
        s(&board),
        "--images",
        s(&frames),
        "--out",
        s(&cal),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let a = tag_tracker::Rig::load(&rig).unwrap();
    let b = tag_tracker::Rig::load(&cal).unwrap();
    for (x, y) in a.cameras().iter().zip(b.cameras()) {
        let dt = (x.camera_to_palm.translation.vector - y.camera_to_palm.translation.vector).norm();
        assert!(dt < 2e-3, "camera {}: {dt} m", x.name);
    }
}

#[test]
fn bad_input_is_exit_code_2_naming_the_problem() {
    let d = tempfile::tempdir().unwrap();
    render(d.path(), "1");
    let rig = d.path().join("rig.yaml");
    let rig_text = std::fs::read_to_string(&rig).unwrap();
    // A rig with a missing field.
    let bad_rig = d.path().join("bad.yaml");
    std::fs::write(
        &bad_rig,
        rig_text.replacen("camera_to_palm:", "camera_to_palmX:", 1),
    )
    .unwrap();
    let out = dexmanip(&["track", "--rig", s(&bad_rig), "--images", s(d.path())]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("cameras[0].camera_to_palm"),
        "{}",
        text(&out.stderr)
    );
    // A garbage image.
    std::fs::write(
        d.path().join("cam2/frame_000000.png"),
        b"not an image at all",
    )
    .unwrap();
    let out = dexmanip(&["track", "--rig", s(&rig), "--images", s(d.path())]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("frame_000000.png"),
        "{}",
        text(&out.stderr)
    );
    // A frame of the wrong size.
    let small = tag_tracker::GrayImage::filled(640, 480, 128).unwrap();
    small.save(&d.path().join("cam2/frame_000000.png")).unwrap();
    let out = dexmanip(&["track", "--rig", s(&rig), "--images", s(d.path())]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("640×480"),
        "{}",
        text(&out.stderr)
    );
    // A non-positive focal length.
    let neg = d.path().join("neg.yaml");
    std::fs::write(
        &neg,
        rig_text.replacen("camera_matrix: [", "camera_matrix: [-", 1),
    )
    .unwrap();
    let out = dexmanip(&["track", "--rig", s(&neg), "--images", s(d.path())]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("fx"), "{}", text(&out.stderr));
    // No --images.
    let out = dexmanip(&["track", "--rig", s(&rig)]);
    assert_eq!(out.status.code(), Some(2));
}
