//! Bad input never panics: random bytes and random images into the decoders, the detector and
//! the pose solver; random text into the file readers.

use std::path::Path;

use nalgebra::Point2;
use proptest::prelude::*;
use tag_tracker::pose::{ippe_square, single_camera_pose};
use tag_tracker::{CameraModel, Detector, DetectorConfig, GrayImage, HandMarkers, Rig, TagFamily};

fn camera() -> CameraModel {
    CameraModel::new(
        1280,
        720,
        [900.0, 900.0],
        [640.0, 360.0],
        [-0.1, 0.05, 0.001, 0.0, -0.01],
    )
    .unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_decode_to_an_image_or_a_typed_error(bytes in proptest::collection::vec(any::<u8>(), 0..2048), magic in 0usize..4) {
        let mut b = match magic {
            0 => b"\x89PNG\r\n\x1a\n".to_vec(),
            1 => vec![0xFF, 0xD8, 0xFF, 0xE0],
            2 => b"P5\n".to_vec(),
            _ => Vec::new(),
        };
        b.extend_from_slice(&bytes);
        if let Ok(im) = GrayImage::decode(&b, "random") {
            prop_assert_eq!(im.data().len(), im.width() as usize * im.height() as usize);
        }
    }

    #[test]
    fn random_images_detect_without_panicking(w in 1u32..96, h in 1u32..96, seed in any::<u64>()) {
        let mut s = seed;
        let data: Vec<u8> = (0..w * h).map(|_| { s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); (s >> 56) as u8 }).collect();
        let im = GrayImage::new(w, h, data).unwrap();
        let mut det = Detector::new(TagFamily::Tag36h11, DetectorConfig::default()).unwrap();
        for d in det.detect(&im) {
            prop_assert!(d.corners.iter().all(|c| c.x.is_finite() && c.y.is_finite()));
        }
    }

    #[test]
    fn random_corners_give_a_pose_or_a_typed_error(c in proptest::array::uniform8(-2000.0f64..3000.0), size in -0.1f64..0.2) {
        let corners = [Point2::new(c[0], c[1]), Point2::new(c[2], c[3]), Point2::new(c[4], c[5]), Point2::new(c[6], c[7])];
        if let Ok(p) = ippe_square(&camera(), &corners, size) {
            prop_assert!(p.iter().all(|q| q.translation.vector.iter().all(|x| x.is_finite())));
        }
        if let Ok((p, rms)) = single_camera_pose(&camera(), &corners, size) {
            prop_assert!(rms.is_finite() && p.translation.vector.iter().all(|x| x.is_finite()));
        }
    }

    #[test]
    fn random_text_reads_or_fails_typed(text in "[ -~\n]{0,300}") {
        let _ = Rig::parse(&text, "r.yaml", Path::new("."));
        let _ = CameraModel::parse(&text, "i.yaml");
        let _ = HandMarkers::parse(&text, "m.yaml");
    }
}

#[test]
fn non_finite_corners_are_degenerate() {
    let p = [
        Point2::new(f64::NAN, 0.0),
        Point2::new(10.0, 0.0),
        Point2::new(10.0, 10.0),
        Point2::new(0.0, 10.0),
    ];
    assert!(matches!(
        ippe_square(&camera(), &p, 0.03),
        Err(tag_tracker::TagError::Degenerate { .. })
    ));
}

#[test]
fn jpeg_files_decode_to_luma() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    // 32 × 16, columns 0, 8, 16, … 248 (written by OpenCV at quality 95).
    let g = GrayImage::open(&dir.join("gradient.jpg")).unwrap();
    assert_eq!((g.width(), g.height()), (32, 16));
    for x in [2u32, 10, 20, 29] {
        let v = i32::from(g.get(x, 8).unwrap());
        assert!((v - 8 * x as i32).abs() <= 6, "column {x}: {v}");
    }
    // A colour JPEG reads as its luma.
    let c = GrayImage::open(&dir.join("colour.jpg")).unwrap();
    assert_eq!((c.width(), c.height()), (32, 16));
    // A truncated JPEG is a typed error.
    let bytes = std::fs::read(dir.join("gradient.jpg")).unwrap();
    assert!(matches!(
        GrayImage::decode(&bytes[..bytes.len() / 3], "cut.jpg"),
        Err(tag_tracker::TagError::Image { .. })
    ));
}
