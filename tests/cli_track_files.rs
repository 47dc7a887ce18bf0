//! `dexmanip track`'s files and exit codes (issue #22, section 6): `track render --out` that is
//! a file, rendering over an earlier rendering, `calibrate-rig --out` equal to `--rig` or in a
//! missing directory, camera directories with different frame counts, and truth.json's labelled
//! rotations.

use crate::common;

use common::{dexmanip, s, text};
use serde_json::Value;

fn render(dir: &std::path::Path, frames: &str) -> std::process::Output {
    dexmanip(&[
        "track",
        "render",
        "--out",
        s(dir),
        "--frames",
        frames,
        "--seed",
        "3",
    ])
}

fn frames_in(dir: &std::path::Path) -> usize {
    std::fs::read_dir(dir)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .starts_with("frame_")
        })
        .count()
}

#[test]
fn render_out_that_is_a_file_is_bad_input() {
    let d = tempfile::tempdir().unwrap();
    let f = d.path().join("file");
    std::fs::write(&f, b"x").unwrap();
    let out = render(&f, "1");
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("is a file"),
        "{}",
        text(&out.stderr)
    );
    assert_eq!(std::fs::read(&f).unwrap(), b"x");
}

#[test]
fn rendering_over_an_earlier_rendering_is_refused_and_overwrite_leaves_no_stale_frame() {
    let d = tempfile::tempdir().unwrap();
    assert!(render(d.path(), "3").status.success());
    let out = render(d.path(), "1");
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    let e = text(&out.stderr);
    assert!(
        e.contains("earlier rendering") && e.contains("--overwrite"),
        "{e}"
    );
    assert_eq!(frames_in(&d.path().join("cam0")), 3);
    let out = dexmanip(&[
        "track",
        "render",
        "--out",
        s(d.path()),
        "--frames",
        "1",
        "--seed",
        "3",
        "--overwrite",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    for c in 0..4 {
        assert_eq!(frames_in(&d.path().join(format!("cam{c}"))), 1);
    }
    let rig = d.path().join("rig.yaml");
    let out = dexmanip(&["track", "--rig", s(&rig), "--images", s(d.path()), "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["frames"].as_array().unwrap().len(), 1);
}

/// A rig, a board file and frames of the board: a valid calibration's inputs.
fn calibration_inputs(
    d: &std::path::Path,
) -> (std::path::PathBuf, std::path::PathBuf, std::path::PathBuf) {
    assert!(render(d, "1").status.success());
    let rig = d.join("rig.yaml");
    let board = d.join("board.yaml");
    std::fs::write(
        &board,
        "tags:\n  - {id: 10, size: 0.05, tag_to_palm: {translation: [0.0, 0.0, 0.001], quaternion_wxyz: [1.0, 0.0, 0.0, 0.0]}}\n",
    )
    .unwrap();
    let scene = d.join("board.json");
    std::fs::write(
        &scene,
        r#"{"frames": [{"tags": [{"id": 10, "size": 0.05, "pose": {"translation": [0, 0, 0.001], "quaternion_wxyz": [1, 0, 0, 0]}}]}]}"#,
    )
    .unwrap();
    let frames = d.join("board-frames");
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
    (rig, board, frames)
}

#[test]
fn calibrate_rig_refuses_to_overwrite_its_rig_and_checks_the_output_directory_first() {
    let d = tempfile::tempdir().unwrap();
    let (rig, board, frames) = calibration_inputs(d.path());
    let before = std::fs::read(&rig).unwrap();
    let cal = |out: &std::path::Path| {
        dexmanip(&[
            "track",
            "calibrate-rig",
            "--rig",
            s(&rig),
            "--board",
            s(&board),
            "--images",
            s(&frames),
            "--out",
            s(out),
        ])
    };
    // --out equal to --rig.
    let out = cal(&rig);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("--rig"), "{}", text(&out.stderr));
    assert_eq!(std::fs::read(&rig).unwrap(), before);
    // An output directory that does not exist: bad input, found before the fit (no camera's
    // result is printed).
    let out = cal(&d.path().join("missing/cal.yaml"));
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("--out"), "{}", text(&out.stderr));
    assert!(!text(&out.stdout).contains("RMS"), "{}", text(&out.stdout));
}

#[test]
fn camera_directories_with_different_frame_counts_name_the_cameras_and_counts() {
    let d = tempfile::tempdir().unwrap();
    assert!(render(d.path(), "2").status.success());
    std::fs::remove_file(d.path().join("cam2/frame_000001.png")).unwrap();
    let rig = d.path().join("rig.yaml");
    let out = dexmanip(&["track", "--rig", s(&rig), "--images", s(d.path())]);
    assert_eq!(out.status.code(), Some(2));
    let e = text(&out.stderr);
    assert!(
        e.contains("camera cam2 has 1 frame(s)") && e.contains("camera cam0 has 2"),
        "{e}"
    );
}

#[test]
fn truth_json_labels_its_rotations_as_scene_and_rig_files_do() {
    let d = tempfile::tempdir().unwrap();
    assert!(render(d.path(), "1").status.success());
    let truth: Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("truth.json")).unwrap())
            .unwrap();
    let f = &truth["frames"][0];
    for t in f["tags"].as_array().unwrap() {
        assert_eq!(
            t["pose"]["quaternion_wxyz"].as_array().unwrap().len(),
            4,
            "{t}"
        );
        assert!(t["pose"].get("rotation").is_none(), "{t}");
    }
    let cam = f["cameras"]["cam0"].as_array().unwrap();
    assert!(!cam.is_empty());
    for t in cam {
        assert_eq!(
            t["tag_to_camera"]["quaternion_wxyz"]
                .as_array()
                .unwrap()
                .len(),
            4
        );
    }
    // The labelled file reads back as the library's type.
    let tags: Vec<tag_tracker::render::PlacedTag> =
        serde_json::from_value(f["tags"].clone()).unwrap();
    assert_eq!(tags.len(), 4);
}
