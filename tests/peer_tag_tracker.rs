//! tag-tracker against its peers on the same pixels and corners: pyapriltags 3.4.3.1 and
//! pupil-apriltags 1.0.4.post11 (`tests/peers/apriltag_detect.py`) for detection, OpenCV 4.14 (`tests/peers/opencv_camera.py`)
//! for the camera model and single-camera IPPE poses. The frames are rendered by tag-tracker and
//! written as PNG, so both sides read the same pixels.

use dexmanip::peers;
use nalgebra::{Isometry3, Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use tag_tracker::pose::{ippe_square, single_camera_pose};
use tag_tracker::render::{RenderSettings, render_rig};
use tag_tracker::synthetic::{model_o_rig, random_hand_scene};
use tag_tracker::{CameraModel, Detector, DetectorConfig, HandMarkers, TagFamily};

fn rig() -> tag_tracker::Rig {
    model_o_rig().unwrap()
}

fn k_of(c: &CameraModel) -> Value {
    let [fx, fy] = c.focal();
    let [cx, cy] = c.principal();
    json!({"K": [[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]], "dist": c.distortion()})
}

/// Rendered frames of random hand scenes, written as PNG for the peer.
fn frames(
    dir: &std::path::Path,
    n: usize,
    seed: u64,
) -> Vec<(std::path::PathBuf, tag_tracker::GrayImage)> {
    let rig = rig();
    let markers = HandMarkers::model_o();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    for k in 0..n {
        let scene = random_hand_scene(&markers, &mut rng);
        let images = render_rig(
            &rig,
            &scene.tags,
            &RenderSettings::realistic(),
            seed,
            k as u64,
        )
        .unwrap();
        for (ci, im) in images.into_iter().enumerate() {
            let p = dir.join(format!("f{k}_c{ci}.png"));
            im.save(&p).unwrap();
            out.push((p, im));
        }
    }
    out
}

/// Corner differences between ours and a Python binding of the same C library, on the same
/// rendered frames, and each side's corner error against the renderer's exact corners.
struct CornerComparison {
    compared: usize,
    diffs: Vec<f64>,
    ours_truth: Vec<f64>,
    theirs_truth: Vec<f64>,
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

impl CornerComparison {
    fn largest(&self) -> f64 {
        self.diffs.iter().copied().fold(0.0, f64::max)
    }
}

/// Detects on six random hand scenes (four cameras each) with ours and with `module` of
/// `tests/peers/apriltag_detect.py`; asserts the same IDs in every image.
fn compare_corners(module: &str) -> CornerComparison {
    let dir = tempfile::tempdir().unwrap();
    let frames = frames(dir.path(), 6, 11);
    let paths: Vec<String> = frames
        .iter()
        .map(|(p, _)| p.display().to_string())
        .collect();
    let out = peers::run_json(
        "apriltag_detect.py",
        &json!({"images": paths, "module": module, "quad_decimate": 1.0}),
    )
    .unwrap();
    let mut det = Detector::new(
        TagFamily::Tag36h11,
        DetectorConfig {
            min_decision_margin: 0.0,
            ..DetectorConfig::default()
        },
    )
    .unwrap();
    let rig = rig();
    let markers = HandMarkers::model_o();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let truths: Vec<_> = (0..6)
        .flat_map(|_| {
            let scene = random_hand_scene(&markers, &mut rng);
            rig.cameras()
                .iter()
                .map(|c| tag_tracker::render::truth(&c.model, &c.camera_to_palm, &scene.tags))
                .collect::<Vec<_>>()
        })
        .collect();
    let mut cmp = CornerComparison {
        compared: 0,
        diffs: Vec::new(),
        ours_truth: Vec::new(),
        theirs_truth: Vec::new(),
    };
    for (((_, im), theirs), want) in frames
        .iter()
        .zip(out["images"].as_array().unwrap())
        .zip(&truths)
    {
        let ours = det.detect(im);
        let their_dets = theirs["detections"].as_array().unwrap();
        let mut our_ids: Vec<u32> = ours.iter().map(|d| d.id).collect();
        let mut their_ids: Vec<u32> = their_dets
            .iter()
            .map(|d| d["id"].as_u64().unwrap() as u32)
            .collect();
        our_ids.sort_unstable();
        their_ids.sort_unstable();
        assert_eq!(our_ids, their_ids, "{module}: the same tags found");
        for d in &ours {
            let t = their_dets
                .iter()
                .find(|t| t["id"].as_u64() == Some(u64::from(d.id)))
                .unwrap();
            for (k, c) in d.corners.iter().enumerate() {
                let (tx, ty) = (
                    t["corners"][k][0].as_f64().unwrap(),
                    t["corners"][k][1].as_f64().unwrap(),
                );
                cmp.diffs.push((c.x - tx).hypot(c.y - ty));
                if let Some(w) = want.iter().find(|w| w.id == d.id) {
                    let [wx, wy] = w.corners[k];
                    cmp.ours_truth.push((c.x - wx).hypot(c.y - wy));
                    cmp.theirs_truth.push((tx - wx).hypot(ty - wy));
                }
            }
            cmp.compared += 1;
        }
    }
    eprintln!(
        "{module}: {} detections; corner difference median {:.2e} px, largest {:.2e} px; \
         error against the truth: ours median {:.4} px, theirs {:.4} px",
        cmp.compared,
        median(&cmp.diffs),
        cmp.largest(),
        median(&cmp.ours_truth),
        median(&cmp.theirs_truth)
    );
    assert!(
        cmp.compared >= 40,
        "only {} detections compared",
        cmp.compared
    );
    cmp
}

/// The target, against the binding of the same library version (AprilTag 3.4.3 in
/// pyapriltags 3.4.3.1, 3.4.5 here): the same IDs and every corner within 0.05 px.
#[test]
#[ignore = "peer: needs tests/peers/setup.sh (pyapriltags); CI runs it with --include-ignored"]
fn detections_match_pyapriltags() {
    let cmp = compare_corners("pyapriltags");
    assert!(
        cmp.largest() <= 0.05,
        "corners differ by up to {} px (median {})",
        cmp.largest(),
        median(&cmp.diffs)
    );
}

/// pupil-apriltags bundles AprilTag 3.1, whose edge refinement differs from 3.4's on these
/// blurred, noisy frames: a median of 0.05 px and up to 0.3 px on the 30 mm tag, with ours (and
/// pyapriltags') the nearer to the renderer's truth (median 0.026 px against 0.068 px). What is
/// asserted is what holds against that older version: the same tags, corners within 0.35 px, a
/// median within 0.08 px, and ours no further from the truth than theirs.
#[test]
#[ignore = "peer: needs tests/peers/setup.sh (pupil-apriltags); CI runs it with --include-ignored"]
fn detections_match_pupil_apriltags() {
    let cmp = compare_corners("pupil_apriltags");
    let (dm, worst) = (median(&cmp.diffs), cmp.largest());
    assert!(
        worst <= 0.35 && dm <= 0.08,
        "corner differences: median {dm} px, largest {worst} px"
    );
    let (om, tm) = (median(&cmp.ours_truth), median(&cmp.theirs_truth));
    assert!(om <= tm, "ours {om} px from the truth, pupil's {tm} px");
}

#[test]
#[ignore = "peer: needs tests/peers/setup.sh (opencv-python-headless); CI runs it with --include-ignored"]
fn projection_matches_opencv() {
    let rig = rig();
    let cams: Vec<Value> = rig.cameras().iter().map(|c| k_of(&c.model)).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut jobs = Vec::new();
    let mut pts_all = Vec::new();
    for ci in 0..rig.cameras().len() {
        let pts: Vec<Point3<f64>> = (0..200)
            .map(|_| {
                let z = rng.random_range(0.1..1.0);
                Point3::new(
                    rng.random_range(-0.6..0.6) * z,
                    rng.random_range(-0.4..0.4) * z,
                    z,
                )
            })
            .collect();
        jobs.push(json!({"camera": ci, "points": pts.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>()}));
        pts_all.push(pts);
    }
    let out = peers::run_json(
        "opencv_camera.py",
        &json!({"cameras": cams, "project": jobs}),
    )
    .unwrap();
    let mut worst: f64 = 0.0;
    for (ci, pts) in pts_all.iter().enumerate() {
        let model = &rig.cameras()[ci].model;
        for (p, t) in pts.iter().zip(out["project"][ci].as_array().unwrap()) {
            let ours = model.project(p).unwrap();
            let e = ((ours.x - t[0].as_f64().unwrap()).powi(2)
                + (ours.y - t[1].as_f64().unwrap()).powi(2))
            .sqrt();
            worst = worst.max(e);
        }
    }
    eprintln!("projectPoints vs CameraModel::project: largest difference {worst:.2e} px");
    assert!(worst <= 1e-9, "largest projection difference {worst} px");
}

fn iso(p: &Value) -> Isometry3<f64> {
    let v = |k: &str| {
        Vector3::from_iterator(p[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
    };
    Isometry3::new(v("tvec"), v("rvec"))
}

#[test]
#[ignore = "peer: needs tests/peers/setup.sh (opencv-python-headless); CI runs it with --include-ignored"]
fn single_camera_poses_match_opencv_ippe_square() {
    let dir = tempfile::tempdir().unwrap();
    let rig = rig();
    let frames = frames(dir.path(), 6, 23);
    let mut det = Detector::new(TagFamily::Tag36h11, DetectorConfig::default()).unwrap();
    let cams: Vec<Value> = rig.cameras().iter().map(|c| k_of(&c.model)).collect();
    let mut jobs = Vec::new();
    let mut ours = Vec::new();
    for (i, (_, im)) in frames.iter().enumerate() {
        let ci = i % rig.cameras().len();
        let model = &rig.cameras()[ci].model;
        for d in det.detect(im) {
            let size = rig.tags().get(d.id).unwrap();
            let Ok(ippe) = ippe_square(model, &d.corners, size) else {
                continue;
            };
            let lm = single_camera_pose(model, &d.corners, size).unwrap().0;
            jobs.push(
                json!({"camera": ci, "size": size, "corners": d.corners.map(|c| [c.x, c.y])}),
            );
            ours.push((ippe[0], lm));
        }
    }
    assert!(jobs.len() >= 40);
    let out = peers::run_json("opencv_camera.py", &json!({"cameras": cams, "pnp": jobs})).unwrap();
    let (mut dt_ippe, mut da_ippe, mut dt_lm, mut da_lm) = (0f64, 0f64, 0f64, 0f64);
    for ((ippe, lm), t) in ours.iter().zip(out["pnp"].as_array().unwrap()) {
        let cv_ippe = iso(&t["ippe_exact"]);
        let cv_lm = iso(&t["lm"]);
        dt_ippe = dt_ippe.max((ippe.translation.vector - cv_ippe.translation.vector).norm());
        da_ippe = da_ippe.max(ippe.rotation.angle_to(&cv_ippe.rotation));
        dt_lm = dt_lm.max((lm.translation.vector - cv_lm.translation.vector).norm());
        da_lm = da_lm.max(lm.rotation.angle_to(&cv_lm.rotation));
    }
    eprintln!(
        "IPPE vs OpenCV: {:.2e} mm, {:.2e}°; LM vs solvePnPRefineLM: {:.2e} mm, {:.2e}°",
        dt_ippe * 1e3,
        da_ippe.to_degrees(),
        dt_lm * 1e3,
        da_lm.to_degrees()
    );
    assert!(
        dt_ippe <= 0.05e-3 && da_ippe.to_degrees() <= 0.02,
        "IPPE: {dt_ippe} m, {da_ippe} rad"
    );
    assert!(
        dt_lm <= 0.05e-3 && da_lm.to_degrees() <= 0.02,
        "LM: {dt_lm} m, {da_lm} rad"
    );
}

/// NOTES.md: pupil-apriltags 1.0.4.post11 corrupts the heap when its Detector is destroyed (a
/// random abort at exit). The peer keeps it alive and leaves with `os._exit(0)`: its exit status
/// is 0 run after run, with either binding.
#[test]
#[ignore = "peer: needs tests/peers/setup.sh (pupil-apriltags); CI runs it with --include-ignored"]
fn the_pupil_peer_exits_cleanly_every_time() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("one.png");
    let (_, im) = frames(dir.path(), 1, 2).into_iter().next().unwrap();
    im.save(&p).unwrap();
    for run in 0..12 {
        let module = ["pupil_apriltags", "pyapriltags"][run % 2];
        let out = peers::run_json(
            "apriltag_detect.py",
            &json!({"images": [p.display().to_string()], "module": module}),
        );
        assert!(out.is_ok(), "run {run} ({module}): {:?}", out.err());
    }
}
