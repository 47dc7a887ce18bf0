//! The renderer and the detector together: rendered tags are found with the right IDs and their
//! corners where the ground truth puts them.

use nalgebra::{Isometry3, Vector3};
use tag_tracker::render::{PlacedTag, RenderSettings, render, truth};
use tag_tracker::{CameraModel, Detector, DetectorConfig, TagFamily};

fn camera() -> CameraModel {
    CameraModel::new(
        1280,
        720,
        [900.0, 900.0],
        [639.5, 359.5],
        [-0.05, 0.01, 0.0002, -0.0003, 0.0],
    )
    .unwrap()
}

fn overhead() -> Isometry3<f64> {
    Isometry3::new(
        Vector3::new(0.0, 0.0, 0.4),
        Vector3::new(std::f64::consts::PI, 0.0, 0.0),
    )
}

#[test]
fn rendered_tags_are_detected_at_their_true_corners() {
    let cam = camera();
    let tags = [
        PlacedTag {
            id: 0,
            size: 0.03,
            pose: Isometry3::new(Vector3::new(0.0, 0.0, 0.075), Vector3::new(0.2, -0.1, 0.3)),
        },
        PlacedTag {
            id: 5,
            size: 0.015,
            pose: Isometry3::new(Vector3::new(0.06, 0.04, 0.05), Vector3::new(-0.3, 0.2, 1.0)),
        },
        PlacedTag {
            id: 17,
            size: 0.015,
            pose: Isometry3::new(
                Vector3::new(-0.07, -0.03, 0.04),
                Vector3::new(0.4, 0.1, -2.0),
            ),
        },
    ];
    let img = render(&cam, &overhead(), &tags, &RenderSettings::default(), 1).unwrap();
    let want = truth(&cam, &overhead(), &tags);
    assert_eq!(want.len(), 3);
    let mut det = Detector::new(TagFamily::Tag36h11, DetectorConfig::default()).unwrap();
    let found = det.detect(&img);
    let mut ids: Vec<u32> = found.iter().map(|d| d.id).collect();
    ids.sort_unstable();
    assert_eq!(ids, vec![0, 5, 17]);
    for t in &want {
        let d = found.iter().find(|d| d.id == t.id).unwrap();
        for (c, w) in d.corners.iter().zip(&t.corners) {
            let e = ((c.x - w[0]).powi(2) + (c.y - w[1]).powi(2)).sqrt();
            assert!(e < 0.15, "tag {} corner error {e} px", t.id);
        }
    }
}
