//! The tracker over sequences of rendered frames, as a real rig sees them: a tag hidden for a
//! while and back, hidden from one camera, a jump, a tag crossing its region's edge, a partly
//! covered tag, a steep single view whose pose is ambiguous, and the fusion's weighting.

use nalgebra::{Isometry3, Point2, Translation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tag_tracker::pose::single_camera_pose;
use tag_tracker::render::{PlacedTag, RenderSettings, render, render_rig, truth};
use tag_tracker::synthetic::{HandScene, model_o_rig, random_hand_scene};
use tag_tracker::{
    Detector, DetectorConfig, GrayImage, HandMarkers, Rig, RigFrame, RigTracker, TagFamily,
    TagRejection, TrackConfig,
};

fn scene(seed: u64) -> HandScene {
    random_hand_scene(
        &HandMarkers::model_o(),
        &mut ChaCha8Rng::seed_from_u64(seed),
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

fn frame(rig: &Rig, tags: &[PlacedTag], k: u64) -> RigFrame {
    RigFrame {
        timestamp: k as f64 / 30.0,
        images: render_rig(rig, tags, &RenderSettings::realistic(), 5, k).unwrap(),
    }
}

/// A finger tag hidden from every camera for 4 frames, back for 6, hidden for 12 (while the hand
/// moves 0.5 mm per frame), back for 6: each time it is reported again within 3 frames of
/// coming back, and in every frame after. Before the sweep it was never found again: after 3
/// frames a camera forgot it, and only a camera that lost every tag searched its whole image.
#[test]
fn a_hidden_tag_is_found_within_3_frames_of_coming_back_however_long_it_was_hidden() {
    let rig = model_o_rig().unwrap();
    let s = scene(21);
    let hidden = |k: u64| (2..6).contains(&k) || (11..23).contains(&k);
    let mut tracker = RigTracker::new(rig.clone(), TrackConfig::default()).unwrap();
    let mut back_since = None;
    for k in 0..29u64 {
        let tags: Vec<PlacedTag> = moved(&s.tags, Vector3::x() * 0.0005 * k as f64)
            .into_iter()
            .filter(|t| !(hidden(k) && t.id == 2))
            .collect();
        let report = tracker.process(&frame(&rig, &tags, k)).unwrap();
        let seen = report.tags.contains_key(&2);
        if hidden(k) {
            assert!(!seen, "frame {k}: tag 2 reported while hidden");
            back_since = None;
            continue;
        }
        let since = *back_since.get_or_insert(k);
        if k >= since + 2 {
            assert!(seen, "frame {k}: tag 2 back since frame {since}, not found");
        }
        for id in [0, 1, 3] {
            assert!(report.tags.contains_key(&id), "frame {k}: tag {id} lost");
        }
    }
    let st = tracker.search_stats();
    assert!(st.bands > 0, "{st:?}");
}

/// A finger tag hidden from one camera only (the object in front of it) for 8 frames: on the
/// first frame it shows again, that camera finds it where the other cameras' pose puts it.
#[test]
fn a_tag_hidden_from_one_camera_is_found_again_where_the_other_cameras_put_it() {
    let rig = model_o_rig().unwrap();
    let s = scene(22);
    let settings = RenderSettings::realistic();
    let mut tracker = RigTracker::new(rig.clone(), TrackConfig::default()).unwrap();
    // A camera that sees tag 3 at all.
    let cam = rig
        .cameras()
        .iter()
        .position(|c| {
            truth(&c.model, &c.camera_to_palm, &s.tags)
                .iter()
                .any(|t| t.id == 3 && t.view_angle < 60f64.to_radians())
        })
        .unwrap();
    for k in 0..14u64 {
        let tags = moved(&s.tags, Vector3::y() * 0.0005 * k as f64);
        let hide = (2..10).contains(&k);
        let images: Vec<GrayImage> = rig
            .cameras()
            .iter()
            .enumerate()
            .map(|(ci, c)| {
                let shown: Vec<PlacedTag> = tags
                    .iter()
                    .copied()
                    .filter(|t| !(hide && ci == cam && t.id == 3))
                    .collect();
                let seed = tag_tracker::render::frame_seed(5, k, ci);
                render(&c.model, &c.camera_to_palm, &shown, &settings, seed).unwrap()
            })
            .collect();
        let report = tracker
            .process(&RigFrame {
                timestamp: k as f64 / 30.0,
                images,
            })
            .unwrap();
        let in_cam = report.detections[cam].iter().any(|d| d.id == 3);
        assert_eq!(in_cam, !hide, "frame {k}: tag 3 in camera {cam}: {in_cam}");
        assert!(report.tags.contains_key(&3), "frame {k}");
    }
    assert!(tracker.search_stats().predicted > 0);
}

/// Every tag jumps 25 mm (beyond every region of interest) between two frames: each is found
/// again within 3 frames.
#[test]
fn a_jump_beyond_the_regions_is_found_within_3_frames() {
    let rig = model_o_rig().unwrap();
    let s = scene(23);
    let mut tracker = RigTracker::new(rig.clone(), TrackConfig::default()).unwrap();
    let mut found_at = None;
    for k in 0..7u64 {
        let shift = if k >= 2 {
            Vector3::new(0.025, -0.01, 0.0)
        } else {
            Vector3::zeros()
        };
        let report = tracker
            .process(&frame(&rig, &moved(&s.tags, shift), k))
            .unwrap();
        if k >= 2 && found_at.is_none() && report.tags.len() == 4 {
            found_at = Some(k);
        }
        if let Some(f) = found_at {
            assert_eq!(report.tags.len(), 4, "frame {k}, all found at {f}");
        }
    }
    let f = found_at.expect("found again");
    assert!(f <= 4, "found again at frame {f}, the jump at 2");
}

fn corner_rms(a: &[Point2<f64>; 4], b: &[Point2<f64>; 4]) -> f64 {
    (a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).norm_squared())
        .sum::<f64>()
        / 4.0)
        .sqrt()
}

/// The object tag's region of interest cut through its border (the predicted corners shifted
/// sideways so that the region's edge falls from 6 px outside the black square to 3 px inside
/// it): the library, given that region, decodes the tag with biased corners; the tracker never
/// reports those, it searches again around the detection and reports the tag's whole corners.
///
/// The bound 0.1 px is about 3 times the p90 of the corner error of whole views of this tag
/// (0.036 px, `examples/view_errors.rs`).
#[test]
fn a_decode_clipped_by_its_region_is_never_accepted() {
    let rig = model_o_rig().unwrap();
    let s = scene(24);
    let images = render_rig(&rig, &s.tags, &RenderSettings::realistic(), 5, 0).unwrap();
    let mut raw = Detector::new(TagFamily::Tag36h11, DetectorConfig::default()).unwrap();
    let mut tracker = RigTracker::new(rig.clone(), TrackConfig::default()).unwrap();
    let mut worst_raw: f64 = 0.0;
    let mut cases = 0;
    for (ci, c) in rig.cameras().iter().enumerate() {
        let Some(t) = truth(&c.model, &c.camera_to_palm, &s.tags)
            .into_iter()
            .find(|t| t.id == 0)
        else {
            continue;
        };
        let exact = t.corners.map(|p| Point2::new(p[0], p[1]));
        let x0 = exact.iter().map(|p| p.x).fold(f64::INFINITY, f64::min);
        let x1 = exact.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max);
        let y0 = exact.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
        let y1 = exact.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max);
        let ext = (x1 - x0).max(y1 - y0);
        for cut in [-6.0, -4.0, -2.0, 0.0, 1.5, 3.0] {
            // The region the tracker searches around corners shifted by `shift` starts at
            // x0 + shift − (0.3 · ext + 10): the cut is `cut` px right of the tag's left edge.
            let shift = 0.3 * ext + 10.0 + cut;
            let predicted = exact.map(|p| p + nalgebra::Vector2::new(shift, 0.0));
            let left = (x0 + cut).max(0.0) as u32;
            let roi = tag_tracker::detect::Roi {
                x: left,
                y: (y0 - 0.3 * ext - 10.0).max(0.0) as u32,
                width: (x1 + shift + 0.3 * ext + 11.0) as u32 - left,
                height: (y1 - y0 + 0.6 * ext + 21.0) as u32,
            };
            if let Some(d) = raw.detect_roi(&images[ci], roi).iter().find(|d| d.id == 0) {
                worst_raw = worst_raw.max(corner_rms(&d.corners, &exact));
            }
            tracker.reset();
            tracker.predict(ci, 0, predicted);
            let dets = tracker
                .detect(&RigFrame {
                    timestamp: 0.0,
                    images: images.clone(),
                })
                .unwrap();
            if let Some(d) = dets[ci].iter().find(|d| d.id == 0) {
                let e = corner_rms(&d.corners, &exact);
                assert!(
                    e < 0.1,
                    "camera {ci}, cut {cut} px: corners off by {e:.3} px RMS"
                );
                cases += 1;
            }
        }
    }
    // The premise: the clipped region alone gives biased corners.
    assert!(
        worst_raw > 0.1,
        "clipped decodes off by at most {worst_raw:.3} px"
    );
    assert!(cases > 0);
    assert!(tracker.search_stats().regrown > 0);
}

/// Covers part of tag `id`'s border in `image` with a disc of grey `level` (a fingertip):
/// centred at fraction `at` along edge `edge` of its exact corners, radius `r` px.
fn cover(image: &mut GrayImage, exact: &[Point2<f64>; 4], edge: usize, at: f64, r: f64, level: u8) {
    let centre = exact[edge] + (exact[(edge + 1) % 4] - exact[edge]) * at;
    let w = image.width();
    for y in (centre.y - r).floor().max(0.0) as u32..=(centre.y + r).ceil() as u32 {
        for x in (centre.x - r).floor().max(0.0) as u32..=(centre.x + r).ceil() as u32 {
            if x < w
                && y < image.height()
                && (Point2::new(f64::from(x), f64::from(y)) - centre).norm() <= r
            {
                image.data_mut()[(y * w + x) as usize] = level;
            }
        }
    }
}

/// One camera, finger tags partly covered by discs (3–30 % of the tag's width in radius, dark,
/// grey or white) on their border: a view the library still decodes is not used for a pose when
/// its border is broken, so it is rejected as occluded; no accepted pose is more than 10° off.
/// The raw single-view poses of the same decodes (what the tracker reported before) include
/// poses more than 20° off.
#[test]
fn a_partly_covered_single_view_is_rejected_not_reported_wrong() {
    let full = model_o_rig().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(25);
    let (mut decoded, mut occluded, mut raw_wrong) = (0, 0, 0);
    for k in 0..12u64 {
        let s = scene(100 + k);
        for ci in 0..4 {
            let cam = full.cameras()[ci].clone();
            let rig = Rig::new(vec![cam.clone()], full.tags().clone()).unwrap();
            let mut im = render(
                &cam.model,
                &cam.camera_to_palm,
                &s.tags,
                &RenderSettings::realistic(),
                k * 4 + ci as u64,
            )
            .unwrap();
            let seen = truth(&cam.model, &cam.camera_to_palm, &s.tags);
            for t in seen.iter().filter(|t| t.id != 0) {
                let exact = t.corners.map(|p| Point2::new(p[0], p[1]));
                let ext = (exact[0] - exact[2])
                    .norm()
                    .max((exact[1] - exact[3]).norm());
                let level = [20u8, 120, 235][rng.random_range(0..3)];
                cover(
                    &mut im,
                    &exact,
                    rng.random_range(0..4),
                    rng.random_range(0.0..1.0),
                    rng.random_range(0.03..0.3) * ext,
                    level,
                );
            }
            let mut tracker = RigTracker::new(rig, TrackConfig::default()).unwrap();
            let report = tracker
                .process(&RigFrame {
                    timestamp: 0.0,
                    images: vec![im],
                })
                .unwrap();
            for t in seen.iter().filter(|t| t.id != 0) {
                let Some(d) = report.detections[0].iter().find(|d| d.id == t.id) else {
                    continue;
                };
                decoded += 1;
                if let Ok((p, _)) = single_camera_pose(&cam.model, &d.corners, 0.015)
                    && p.rotation.angle_to(&t.tag_to_camera.rotation).to_degrees() > 20.0
                {
                    raw_wrong += 1;
                }
                match (report.tags.get(&t.id), report.rejected.get(&t.id)) {
                    (Some(e), _) => {
                        let truth_palm: Isometry3<f64> = cam.camera_to_palm * t.tag_to_camera;
                        let err = e.tag_to_palm.rotation.angle_to(&truth_palm.rotation);
                        assert!(
                            err.to_degrees() < 10.0,
                            "scene {k}, camera {ci}, tag {}: accepted {:.1}° off (border {:.2})",
                            t.id,
                            err.to_degrees(),
                            d.border
                        );
                    }
                    (None, Some(TagRejection::Occluded { .. })) => occluded += 1,
                    (None, _) => {}
                }
            }
        }
    }
    assert!(
        occluded > 0 && raw_wrong > 0,
        "decoded {decoded}, occluded {occluded}, raw wrong {raw_wrong}"
    );
}

/// A 15 mm tag at the palm point (0, 0, 0.1) m, its normal `angle` from camera 0's line of sight
/// (turned about the axis perpendicular to the line of sight and to palm z), spun `spin` about
/// its normal.
fn steep_tag(rig: &Rig, angle: f64, spin: f64) -> PlacedTag {
    let c = &rig.cameras()[0];
    let at = Vector3::new(0.0, 0.0, 0.1);
    let to_cam = (c.camera_to_palm.translation.vector - at).normalize();
    let axis = nalgebra::Unit::new_normalize(to_cam.cross(&Vector3::z()));
    let n = nalgebra::UnitQuaternion::from_axis_angle(&axis, angle) * to_cam;
    let x = n.cross(&Vector3::z()).normalize();
    let y = n.cross(&x);
    let r = nalgebra::UnitQuaternion::from_rotation_matrix(
        &nalgebra::Rotation3::from_basis_unchecked(&[x, y, n]),
    ) * nalgebra::UnitQuaternion::from_axis_angle(&Vector3::z_axis(), spin);
    PlacedTag {
        id: 1,
        size: 0.015,
        pose: Isometry3::from_parts(Translation3::from(at), r),
    }
}

fn one_camera(full: &Rig) -> Rig {
    Rig::new(vec![full.cameras()[0].clone()], full.tags().clone()).unwrap()
}

/// One camera sees a finger tag at 73–77° (the grazing limit raised to 80°), over 40 noise
/// seeds: the single-view poses the tracker reported before (IPPE's better solution, refined)
/// include flipped ones; the tracker now reports each such view as ambiguous (or a pose within
/// 10° of the truth), never a flipped pose.
#[test]
fn a_steep_single_view_is_reported_ambiguous_never_flipped() {
    let full = model_o_rig().unwrap();
    let rig = one_camera(&full);
    let cam = rig.cameras()[0].clone();
    let config = TrackConfig {
        max_view_angle: 80f64.to_radians(),
        ..TrackConfig::default()
    };
    let (mut flipped_before, mut ambiguous, mut accepted) = (0, 0, 0);
    for k in 0..40u64 {
        let angle = (73.0 + (k % 5) as f64).to_radians();
        let tag = steep_tag(&rig, angle, 0.3 * k as f64);
        let im = render(
            &cam.model,
            &cam.camera_to_palm,
            &[tag],
            &RenderSettings::realistic(),
            k,
        )
        .unwrap();
        let mut tracker = RigTracker::new(rig.clone(), config).unwrap();
        let report = tracker
            .process(&RigFrame {
                timestamp: 0.0,
                images: vec![im],
            })
            .unwrap();
        let Some(d) = report.detections[0].iter().find(|d| d.id == 1) else {
            continue;
        };
        let truth_cam = cam.camera_to_palm.inverse() * tag.pose;
        if let Ok((p, _)) = single_camera_pose(&cam.model, &d.corners, 0.015)
            && p.rotation.angle_to(&truth_cam.rotation).to_degrees() > 20.0
        {
            flipped_before += 1;
        }
        match (report.tags.get(&1), report.rejected.get(&1)) {
            (Some(e), _) => {
                let err = e
                    .tag_to_palm
                    .rotation
                    .angle_to(&tag.pose.rotation)
                    .to_degrees();
                assert!(err < 10.0, "seed {k}: accepted {err:.1}° off");
                accepted += 1;
            }
            (None, Some(TagRejection::Ambiguous { .. })) => ambiguous += 1,
            (None, _) => {}
        }
    }
    assert!(
        flipped_before > 0 && ambiguous > 0,
        "flipped before {flipped_before}, ambiguous {ambiguous}, accepted {accepted}"
    );
}

/// One camera, a finger tag at 75°, its exact corners with Gaussian noise of σ = 0.16 px (the
/// median corner error measured at 60–75°, `examples/view_errors.rs`) over 60 seeds: a tracker
/// without the tag's history reports some of these views as ambiguous; a tracker that fused
/// the tag's exact corners the frame before reports each of those with a pose within 10° of the
/// truth (its last pose picks the right one of the two), and never a flipped one.
#[test]
fn the_last_pose_resolves_an_ambiguous_view() {
    let full = model_o_rig().unwrap();
    let rig = one_camera(&full);
    let cam = rig.cameras()[0].clone();
    let config = TrackConfig {
        max_view_angle: 80f64.to_radians(),
        ..TrackConfig::default()
    };
    let noise = rand_distr::Normal::new(0.0, 0.16).unwrap();
    let mut resolved = 0;
    for k in 0..60u64 {
        let tag = steep_tag(&rig, 75f64.to_radians(), 0.37 * k as f64);
        let exact: [Point2<f64>; 4] = truth(&cam.model, &cam.camera_to_palm, &[tag])[0]
            .corners
            .map(|p| Point2::new(p[0], p[1]));
        let mut rng = ChaCha8Rng::seed_from_u64(k);
        let noisy = exact.map(|p| {
            p + nalgebra::Vector2::new(
                rand_distr::Distribution::sample(&noise, &mut rng),
                rand_distr::Distribution::sample(&noise, &mut rng),
            )
        });
        let det = |corners| {
            vec![vec![tag_tracker::Detection {
                id: 1,
                hamming: 0,
                decision_margin: 100.0,
                corners,
                border: 1.0,
            }]]
        };
        let mut fresh = RigTracker::new(rig.clone(), config).unwrap();
        let alone = fresh.fuse_detections(0.0, det(noisy));
        let mut primed = RigTracker::new(rig.clone(), config).unwrap();
        assert!(
            primed
                .fuse_detections(0.0, det(exact))
                .tags
                .contains_key(&1)
        );
        let after = primed.fuse_detections(1.0 / 30.0, det(noisy));
        if let Some(e) = after.tags.get(&1) {
            let err = e
                .tag_to_palm
                .rotation
                .angle_to(&tag.pose.rotation)
                .to_degrees();
            assert!(err < 10.0, "seed {k}: {err:.1}° off");
        }
        if matches!(alone.rejected.get(&1), Some(TagRejection::Ambiguous { .. })) {
            assert!(
                after.tags.contains_key(&1),
                "seed {k}: {:?}",
                after.rejected
            );
            resolved += 1;
        }
    }
    assert!(resolved > 0);
}

/// Fusion weights each view by its expected corner error: over 16 seeded scenes of the four-
/// camera rig, the median rotation error of the fused finger-tag poses is below that of the
/// best single camera (the camera whose own single-view poses have the smallest median error).
#[test]
fn weighted_fusion_beats_the_best_single_camera() {
    let rig = model_o_rig().unwrap();
    let mut fused = Vec::new();
    let mut equal = Vec::new();
    let mut single: Vec<Vec<f64>> = vec![Vec::new(); 4];
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    for k in 0..16u64 {
        let s = scene(200 + k);
        let f = frame(&rig, &s.tags, k);
        let mut weighted = RigTracker::new(rig.clone(), TrackConfig::default()).unwrap();
        let mut unweighted = RigTracker::new(
            rig.clone(),
            TrackConfig {
                weight_views: false,
                ..TrackConfig::default()
            },
        )
        .unwrap();
        let rw = weighted.process(&f).unwrap();
        let ru = unweighted.process(&f).unwrap();
        for t in s.tags.iter().filter(|t| t.id != 0) {
            let (Some(a), Some(b)) = (rw.tags.get(&t.id), ru.tags.get(&t.id)) else {
                continue;
            };
            if a.cameras.len() < 2 {
                continue;
            }
            fused.push(
                a.tag_to_palm
                    .rotation
                    .angle_to(&t.pose.rotation)
                    .to_degrees(),
            );
            equal.push(
                b.tag_to_palm
                    .rotation
                    .angle_to(&t.pose.rotation)
                    .to_degrees(),
            );
            for &ci in &a.cameras {
                let c = &rig.cameras()[ci];
                let d = rw.detections[ci].iter().find(|d| d.id == t.id).unwrap();
                if let Ok((p, _)) = single_camera_pose(&c.model, &d.corners, t.size) {
                    let palm = c.camera_to_palm * p;
                    single[ci].push(palm.rotation.angle_to(&t.pose.rotation).to_degrees());
                }
            }
        }
    }
    let best = single
        .iter_mut()
        .filter(|v| v.len() >= 5)
        .map(&median)
        .fold(f64::INFINITY, f64::min);
    let (mf, me) = (median(&mut fused), median(&mut equal));
    println!(
        "finger tags seen by ≥ 2 cameras: {} poses; median rotation error: weighted {mf:.4}°, equal weights {me:.4}°, best single camera {best:.4}°",
        fused.len()
    );
    assert!(
        mf < best,
        "weighted {mf:.4}° vs best single camera {best:.4}°"
    );
}
