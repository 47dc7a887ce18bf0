//! The AprilRobotics library (3.4.5, through tag-tracker) against kornia-apriltag 0.2.0 on the
//! same rendered 1280×720 frames: detection rate, corner error against the renderer's ground
//! truth, time per full frame on one thread (run with RAYON_NUM_THREADS=1: kornia-apriltag
//! parallelises with rayon).

use std::time::Instant;

use nalgebra::{Isometry3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tag_tracker::render::{PlacedTag, RenderSettings, render, truth};
use tag_tracker::{CameraModel, Detector, DetectorConfig, TagFamily};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let frames: usize = args.iter().position(|a| a == "--frames").and_then(|i| args.get(i + 1)).and_then(|s| s.parse().ok()).unwrap_or(40);
    let cam = CameraModel::new(1280, 720, [900.0, 900.0], [639.5, 359.5], [-0.08, 0.03, 0.0004, -0.0003, -0.004]).unwrap();
    let cam_to_palm = Isometry3::new(Vector3::new(0.0, 0.0, 0.4), Vector3::new(std::f64::consts::PI, 0.0, 0.0));
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let settings = RenderSettings::realistic();

    let mut ours = Detector::new(TagFamily::Tag36h11, DetectorConfig::default()).unwrap();
    let cfg = kornia_apriltag::DecodeTagsConfig::new(vec![kornia_apriltag::family::TagFamilyKind::Tag36H11]).unwrap();
    let size = kornia_image::ImageSize { width: 1280, height: 720 };
    let mut theirs = kornia_apriltag::AprilTagDecoder::new(cfg, size).unwrap();

    let (mut n_truth, mut n_ours, mut n_theirs) = (0usize, 0usize, 0usize);
    let (mut e_ours, mut e_theirs, mut e_theirs_shift) = (Vec::new(), Vec::new(), Vec::new());
    // kornia documents its order as top-right, bottom-right, bottom-left, top-left; the
    // permutation is found from the data (the one of the eight that fits best), not assumed.
    let perms: [[usize; 4]; 8] =
        [[0, 1, 2, 3], [1, 2, 3, 0], [2, 3, 0, 1], [3, 0, 1, 2], [3, 2, 1, 0], [2, 1, 0, 3], [1, 0, 3, 2], [0, 3, 2, 1]];
    let mut perm_err = vec![Vec::new(); 8];
    let mut best_perm_count = [0usize; 8];
    let mut e_theirs_best = Vec::new();
    let (mut t_ours, mut t_theirs) = (Vec::new(), Vec::new());
    for k in 0..frames {
        // Eight tags per frame: 15 and 30 mm, 5–25 cm below the camera's 40 cm, tilted up to 50°.
        let tags: Vec<PlacedTag> = (0..8)
            .map(|i| {
                let axis = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), 0.0).normalize();
                PlacedTag {
                    id: (k * 8 + i) as u32 % 587,
                    size: if i % 2 == 0 { 0.015 } else { 0.03 },
                    pose: Isometry3::new(
                        Vector3::new(-0.15 + 0.1 * (i % 4) as f64 + rng.random_range(-0.02..0.02), if i < 4 { -0.06 } else { 0.06 } + rng.random_range(-0.02..0.02), rng.random_range(0.15..0.35)),
                        axis * rng.random_range(0.0..50f64.to_radians()) + Vector3::z() * rng.random_range(-3.0..3.0),
                    ),
                }
            })
            .collect();
        let im = render(&cam, &cam_to_palm, &tags, &settings, k as u64).unwrap();
        let want = truth(&cam, &cam_to_palm, &tags);
        n_truth += want.len();

        let t0 = Instant::now();
        let a = ours.detect(&im);
        t_ours.push(t0.elapsed().as_secs_f64() * 1e3);
        let kim = kornia_image::Image::<u8, 1>::new(size, im.data().to_vec()).unwrap();
        let t0 = Instant::now();
        let b = theirs.decode(&kim).unwrap();
        t_theirs.push(t0.elapsed().as_secs_f64() * 1e3);
        theirs.clear();

        for w in &want {
            if let Some(d) = a.iter().find(|d| d.id == w.id) {
                n_ours += 1;
                for (c, t) in d.corners.iter().zip(&w.corners) {
                    e_ours.push(((c.x - t[0]).powi(2) + (c.y - t[1]).powi(2)).sqrt());
                }
            }
            if let Some(d) = b.iter().find(|d| u32::from(d.id) == w.id) {
                n_theirs += 1;
                for (pi, p) in perms.iter().enumerate() {
                    let e: f64 = w
                        .corners
                        .iter()
                        .enumerate()
                        .map(|(j, t)| {
                            // kornia's pixel centres sit at ½ (the AprilTag library's convention).
                            let c = d.quad.corners[p[j]];
                            ((f64::from(c.x) - 0.5 - t[0]).powi(2) + (f64::from(c.y) - 0.5 - t[1]).powi(2)).sqrt()
                        })
                        .sum::<f64>()
                        / 4.0;
                    perm_err[pi].push(e);
                }
                let last: Vec<f64> = perm_err.iter().map(|v| *v.last().unwrap_or(&f64::INFINITY)).collect();
                let (bi, be) = last.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)).map(|(i, e)| (i, *e)).unwrap_or((0, f64::NAN));
                best_perm_count[bi] += 1;
                e_theirs_best.push(be);
                // kornia's order: top-right, bottom-right, bottom-left, top-left; ours:
                // bottom-left, bottom-right, top-right, top-left.
                let map = [2usize, 1, 0, 3];
                for (j, t) in w.corners.iter().enumerate() {
                    let c = d.quad.corners[map[j]];
                    let (x, y) = (f64::from(c.x), f64::from(c.y));
                    e_theirs.push(((x - t[0]).powi(2) + (y - t[1]).powi(2)).sqrt());
                    e_theirs_shift.push(((x - 0.5 - t[0]).powi(2) + (y - 0.5 - t[1]).powi(2)).sqrt());
                }
            }
        }
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        if v.is_empty() { f64::NAN } else { v[v.len() / 2] }
    };
    let p95 = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        if v.is_empty() { f64::NAN } else { v[(v.len() - 1) * 95 / 100] }
    };
    println!("{frames} frames, {n_truth} tags in view");
    for (pi, e) in perm_err.iter_mut().enumerate() {
        println!(
            "kornia corners in the order {:?} of ours: mean corner error median {:.3} px; the best order for {} of its detections",
            perms[pi],
            med(e),
            best_perm_count[pi]
        );
    }
    println!(
        "kornia, each detection in its best order (as if the order were right): mean corner error median {:.3} px, p95 {:.3} px",
        med(&mut e_theirs_best.clone()),
        p95(&mut e_theirs_best)
    );
    println!(
        "apriltag (C 3.4.5):   detected {n_ours} ({:.1} %), corner error median {:.3} px p95 {:.3} px, time median {:.1} ms",
        100.0 * n_ours as f64 / n_truth as f64,
        med(&mut e_ours),
        p95(&mut e_ours),
        med(&mut t_ours)
    );
    println!(
        "kornia-apriltag 0.2:  detected {n_theirs} ({:.1} %), corner error median {:.3} px p95 {:.3} px (less ½ px: median {:.3} p95 {:.3}), time median {:.1} ms",
        100.0 * n_theirs as f64 / n_truth as f64,
        med(&mut e_theirs),
        p95(&mut e_theirs),
        med(&mut e_theirs_shift),
        p95(&mut e_theirs_shift),
        med(&mut t_theirs)
    );
}
