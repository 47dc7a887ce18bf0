//! The hand state through the whole pipeline (renderer → detector → fused poses → contacts, T,
//! X, POM) as a `pom_control::Tracker`, and each typed failure.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use pom_control::Tracker;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tag_tracker::render::{PlacedTag, RenderSettings};
use tag_tracker::synthetic::{HandScene, model_o_rig, random_hand_scene};
use tag_tracker::{
    GrayImage, HandMarkers, RigFrame, RigTracker, SyntheticSource, TagError, TrackConfig,
    TrackFailure, VisionTracker,
};

fn rig() -> tag_tracker::Rig {
    model_o_rig().unwrap()
}

fn scene(seed: u64) -> HandScene {
    random_hand_scene(
        &HandMarkers::model_o(),
        &mut ChaCha8Rng::seed_from_u64(seed),
    )
}

/// A tracker over frames that show `tags(k)`.
fn tracker(
    config: TrackConfig,
    tags: impl FnMut(u64) -> Option<Vec<PlacedTag>>,
) -> VisionTracker<SyntheticSource<impl FnMut(u64) -> Option<Vec<PlacedTag>>>> {
    let rig = rig();
    let source = SyntheticSource::new(rig.clone(), RenderSettings::realistic(), 7, 30.0, tags);
    VisionTracker::new(
        source,
        RigTracker::new(rig, config).unwrap(),
        HandMarkers::model_o(),
        0.01,
    )
}

fn moved(tags: &[PlacedTag], by: Vector3<f64>) -> Vec<PlacedTag> {
    tags.iter()
        .map(|t| PlacedTag {
            pose: Translation3::from(by) * t.pose,
            ..*t
        })
        .collect()
}

#[test]
fn observes_the_true_contacts_and_pom() {
    let s = scene(3);
    let tags = s.tags.clone();
    let mut t = tracker(TrackConfig::default(), move |k| {
        (k < 4).then(|| moved(&tags, Vector3::x() * 0.001 * k as f64))
    });
    for k in 0..4 {
        let o = t.observe().unwrap();
        let shift = Vector3::x() * 0.001 * k as f64;
        let e_pom = (o.pom.translation.vector - s.pom.translation.vector - shift).norm();
        assert!(e_pom < 0.3e-3, "frame {k}: POM error {e_pom} m");
        for i in 0..3 {
            let e = (o.contacts[i] - s.contacts[i] - shift).norm();
            assert!(e < 0.8e-3, "frame {k}: contact {i} error {e} m");
        }
    }
    let st = t.last_state().unwrap();
    assert!(st.rms_px.iter().all(|r| *r < 0.5), "{:?}", st.rms_px);
    assert!(matches!(t.observe(), Err(TrackFailure::EndOfFrames)));
}

#[test]
fn a_missing_finger_tag_is_not_seen() {
    let s = scene(4);
    let tags: Vec<PlacedTag> = s.tags.iter().copied().filter(|t| t.id != 2).collect();
    let mut t = tracker(TrackConfig::default(), move |_| Some(tags.clone()));
    assert!(matches!(t.observe(), Err(TrackFailure::NotSeen { tag: 2 })));
}

#[test]
fn too_few_cameras_is_a_failure() {
    let s = scene(5);
    let tags = s.tags.clone();
    let config = TrackConfig {
        min_cameras: 5,
        ..TrackConfig::default()
    };
    let mut t = tracker(config, move |_| Some(tags.clone()));
    assert!(matches!(
        t.observe(),
        Err(TrackFailure::TooFewCameras { required: 5, .. })
    ));
}

#[test]
fn an_rms_over_the_limit_is_a_failure() {
    let s = scene(6);
    let tags = s.tags.clone();
    let config = TrackConfig {
        max_rms_px: 1e-6,
        ..TrackConfig::default()
    };
    let mut t = tracker(config, move |_| Some(tags.clone()));
    assert!(matches!(t.observe(), Err(TrackFailure::Rms { .. })));
}

#[test]
fn a_jump_is_an_outlier_and_the_state_stays() {
    let s = scene(8);
    let tags = s.tags.clone();
    let mut t = tracker(TrackConfig::default(), move |k| {
        Some(moved(&tags, Vector3::y() * if k == 1 { 0.03 } else { 0.0 }))
    });
    let first = t.observe().unwrap();
    assert!(matches!(t.observe(), Err(TrackFailure::Jump { .. })));
    // The last accepted state is still the first frame's.
    let kept = t.last_state().unwrap();
    assert!((kept.pom.translation.vector - first.pom.translation.vector).norm() < 1e-12);
    assert!(t.observe().is_ok());
}

#[test]
fn a_tag_seen_edge_on_is_grazing() {
    let s = scene(9);
    let mut tags = s.tags.clone();
    // Turn the object tag so that every camera sees it nearly edge-on: its normal horizontal,
    // along the line between two pairs of cameras.
    let obj = tags.iter_mut().find(|t| t.id == 0).unwrap();
    obj.pose = Isometry3::from_parts(
        obj.pose.translation,
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f64::consts::FRAC_PI_2 + 0.05)
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.0),
    );
    let config = TrackConfig {
        max_view_angle: 45f64.to_radians(),
        ..TrackConfig::default()
    };
    let mut t = tracker(config, move |_| Some(tags.clone()));
    match t.observe() {
        Err(TrackFailure::Grazing {
            tag: 0,
            angle_deg,
            limit_deg,
        }) => assert!(angle_deg > limit_deg),
        other => panic!("expected a grazing failure, got {other:?}"),
    }
}

#[test]
fn frames_of_the_wrong_size_are_source_errors() {
    let rig = rig();
    let mut rt = RigTracker::new(rig, TrackConfig::default()).unwrap();
    let small = GrayImage::filled(640, 480, 0).unwrap();
    let frame = RigFrame {
        timestamp: 0.0,
        images: vec![small.clone(); 4],
    };
    assert!(matches!(
        rt.process(&frame),
        Err(TagError::FrameSize {
            found_width: 640,
            ..
        })
    ));
    let frame = RigFrame {
        timestamp: 0.0,
        images: vec![small; 3],
    };
    assert!(matches!(
        rt.process(&frame),
        Err(TagError::FrameCount {
            expected: 4,
            found: 3
        })
    ));
}
