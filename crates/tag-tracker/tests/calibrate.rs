//! Rig calibration recovers the cameras' extrinsics from a tag board fixed on the palm.

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Vector3};
use tag_tracker::render::{PlacedTag, RenderSettings, render_rig};
use tag_tracker::synthetic::overhead_rig;
use tag_tracker::{
    Board, BoardTag, Detector, DetectorConfig, RigFrame, TagFamily, TagSizes, calibrate_rig,
};

#[test]
fn calibration_recovers_camera_poses_from_a_palm_board() {
    let truth_rig = overhead_rig(
        1280,
        720,
        900.0,
        0.40,
        0.15,
        0.10,
        TagSizes::new(Some(0.03), BTreeMap::new()).unwrap(),
    )
    .unwrap();
    let board = Board::new(vec![
        BoardTag {
            id: 10,
            size: 0.04,
            tag_to_palm: Isometry3::translation(-0.03, 0.0, 0.001),
        },
        BoardTag {
            id: 11,
            size: 0.04,
            tag_to_palm: Isometry3::new(Vector3::new(0.03, 0.0, 0.001), Vector3::z() * 0.3),
        },
    ])
    .unwrap();
    let placed: Vec<PlacedTag> = board
        .tags()
        .iter()
        .map(|t| PlacedTag {
            id: t.id,
            size: t.size,
            pose: t.tag_to_palm,
        })
        .collect();
    let images = render_rig(&truth_rig, &placed, &RenderSettings::realistic(), 3, 0).unwrap();
    let mut rig = truth_rig.clone();
    // Start from wrong extrinsics: the calibration must not depend on them.
    for c in rig.cameras_mut() {
        c.camera_to_palm = Isometry3::identity();
    }
    let mut det = Detector::new(TagFamily::Tag36h11, DetectorConfig::default()).unwrap();
    let cal = calibrate_rig(
        &mut rig,
        &board,
        &[RigFrame {
            timestamp: 0.0,
            images,
        }],
        &mut det,
        1.0,
    )
    .unwrap();
    assert_eq!(cal.len(), 4);
    for (c, t) in rig.cameras().iter().zip(truth_rig.cameras()) {
        let dt = (c.camera_to_palm.translation.vector - t.camera_to_palm.translation.vector).norm();
        let da = c
            .camera_to_palm
            .rotation
            .angle_to(&t.camera_to_palm.rotation)
            .to_degrees();
        assert!(dt < 1e-3 && da < 0.1, "camera {}: {dt} m, {da}°", c.name);
    }
    assert!(cal.iter().all(|c| c.rms_px < 0.5 && c.corners == 8));
    // Written and read back, the rig is the same.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("rig.yaml");
    rig.save(&p).unwrap();
    let back = tag_tracker::Rig::load(&p).unwrap();
    for (a, b) in rig.cameras().iter().zip(back.cameras()) {
        assert!(
            (a.camera_to_palm.translation.vector - b.camera_to_palm.translation.vector).norm()
                < 1e-12
        );
        assert_eq!(a.model, b.model);
    }
    // A board no camera sees is a typed error naming the camera.
    let other = Board::new(vec![BoardTag {
        id: 99,
        size: 0.04,
        tag_to_palm: Isometry3::identity(),
    }])
    .unwrap();
    let images = render_rig(&truth_rig, &placed, &RenderSettings::realistic(), 3, 0).unwrap();
    let e = calibrate_rig(
        &mut rig,
        &other,
        &[RigFrame {
            timestamp: 0.0,
            images,
        }],
        &mut det,
        1.0,
    )
    .unwrap_err();
    assert!(
        matches!(&e, tag_tracker::TagError::Calibration { camera, .. } if camera == "cam0"),
        "{e}"
    );
}
