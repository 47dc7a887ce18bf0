//! The speed target: detection + fused poses for one rig frame of four 1280×720 images on one
//! thread, in steady state (regions of interest around the last corners, as the 30 Hz loop runs:
//! the tags move 1 mm per frame), and full-frame detection of one image for reference.
//!
//! `cargo bench -p tag-tracker --bench rig_frame`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Translation3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tag_tracker::render::{PlacedTag, RenderSettings, render_rig};
use tag_tracker::synthetic::{model_o_rig, random_hand_scene};
use tag_tracker::{
    Detector, DetectorConfig, HandMarkers, RigFrame, RigTracker, TagFamily, TrackConfig, hand_state,
};

fn bench(c: &mut Criterion) {
    let markers = HandMarkers::model_o();
    let rig = model_o_rig().unwrap();
    let scene = random_hand_scene(&markers, &mut ChaCha8Rng::seed_from_u64(1));
    let n = 20;
    let frames: Vec<RigFrame> = (0..n)
        .map(|k| {
            // Back and forth, 1 mm per frame.
            let s = f64::from(if k < n / 2 { k } else { n - k }) * 0.001;
            let tags: Vec<PlacedTag> = scene
                .tags
                .iter()
                .map(|t| PlacedTag {
                    pose: Translation3::from(Vector3::new(s, 0.5 * s, 0.0)) * t.pose,
                    ..*t
                })
                .collect();
            RigFrame {
                timestamp: f64::from(k) / 30.0,
                images: render_rig(&rig, &tags, &RenderSettings::realistic(), 1, k as u64).unwrap(),
            }
        })
        .collect();
    let mut tracker = RigTracker::new(rig.clone(), TrackConfig::default()).unwrap();
    for f in &frames {
        assert!(hand_state(&markers, &tracker.process(f).unwrap()).is_ok());
    }
    let mut k = 0;
    c.bench_function(
        "rig frame (4 × 720p): detection + fused poses + hand state, ROI",
        |b| {
            b.iter(|| {
                let r = tracker.process(&frames[k % frames.len()]).unwrap();
                k += 1;
                black_box(hand_state(&markers, &r).is_ok())
            });
        },
    );
    let mut det = Detector::new(TagFamily::Tag36h11, DetectorConfig::default()).unwrap();
    let mut group = c.benchmark_group("full frame");
    group.sample_size(10);
    group.bench_function("one 720p image, full-frame detection, decimate 1", |b| {
        b.iter(|| black_box(det.detect(&frames[0].images[0]).len()))
    });
    let mut det2 = Detector::new(
        TagFamily::Tag36h11,
        DetectorConfig {
            quad_decimate: 2.0,
            ..DetectorConfig::default()
        },
    )
    .unwrap();
    group.bench_function("one 720p image, full-frame detection, decimate 2", |b| {
        b.iter(|| black_box(det2.detect(&frames[0].images[0]).len()))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
