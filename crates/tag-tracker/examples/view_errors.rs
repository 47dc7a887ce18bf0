//! How good one camera's view of one tag is, on rendered frames: the detector's corner error
//! against the renderer's exact corners by view angle (the evidence for weighting views in the
//! fusion), and how often one view's best IPPE pose is the flipped one, with the two refined
//! solutions' RMS ratio (the evidence for the ambiguity test), on clean views and on views with
//! part of the tag covered by a disc (a fingertip in front of it).
//!
//! ```sh
//! cargo run --release -p tag-tracker --example view_errors -- --poses 300 --seed 11
//! ```
//!
//! The rig, scenes and settings are the accuracy example's (`synthetic::model_o_rig`,
//! `random_hand_scene`, `RenderSettings::realistic`); each tag is searched in the region the
//! tracker would search around its exact corners.

use nalgebra::{Isometry3, Point2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tag_tracker::detect::Roi;
use tag_tracker::pose::{View, ippe_square, refine};
use tag_tracker::render::{RenderSettings, render_rig, truth};
use tag_tracker::synthetic::{model_o_rig, random_hand_scene};
use tag_tracker::{Detector, HandMarkers, TagFamily};

fn quantile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn roi(c: &[Point2<f64>; 4], w: u32, h: u32) -> Roi {
    let xs = c.iter().map(|p| p.x);
    let ys = c.iter().map(|p| p.y);
    let (x0, x1) = (
        xs.clone().fold(f64::MAX, f64::min),
        xs.fold(f64::MIN, f64::max),
    );
    let (y0, y1) = (
        ys.clone().fold(f64::MAX, f64::min),
        ys.fold(f64::MIN, f64::max),
    );
    let m = 0.3 * (x1 - x0).max(y1 - y0) + 10.0;
    let ax = (x0 - m).clamp(0.0, f64::from(w)) as u32;
    let ay = (y0 - m).clamp(0.0, f64::from(h)) as u32;
    let bx = (x1 + m + 1.0).clamp(0.0, f64::from(w)) as u32;
    let by = (y1 + m + 1.0).clamp(0.0, f64::from(h)) as u32;
    Roi {
        x: ax,
        y: ay,
        width: bx - ax,
        height: by - ay,
    }
}

fn inside(c: &[Point2<f64>; 4], p: Point2<f64>) -> bool {
    let s: Vec<f64> = (0..4)
        .map(|i| (c[(i + 1) % 4] - c[i]).perp(&(p - c[i])))
        .collect();
    s.iter().all(|&x| x >= 0.0) || s.iter().all(|&x| x <= 0.0)
}

struct Single {
    border: f32,
    angle_deg: f64,
    ratio: f64,
    flipped: bool,
    best_rms: f64,
    occluded: f64,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let poses: usize = arg("--poses").map_or(Ok(300), |s| s.parse())?;
    let seed: u64 = arg("--seed").map_or(Ok(11), |s| s.parse())?;
    let markers = HandMarkers::model_o();
    let rig = model_o_rig()?;
    let settings = RenderSettings::realistic();
    let mut det = Detector::new(TagFamily::Tag36h11, tag_tracker::DetectorConfig::default())?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let bins = [0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0];
    // Per bin: corner errors (px) of finger tags and object tag.
    let mut corner: Vec<[Vec<f64>; 2]> = vec![[Vec::new(), Vec::new()]; bins.len() - 1];
    let mut singles: Vec<Single> = Vec::new();
    // Per bin of the shortest edge's cell (edge / 8, px): corner errors, finger and object.
    let cells = [0.0, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 20.0];
    let mut by_cell: Vec<[Vec<f64>; 2]> = vec![[Vec::new(), Vec::new()]; cells.len() - 1];
    let (mut tried, mut decoded) = ([0usize; 3], [0usize; 3]);
    for k in 0..poses {
        let scene = random_hand_scene(&markers, &mut rng);
        let images = render_rig(&rig, &scene.tags, &settings, seed, k as u64)?;
        for (c, im) in rig.cameras().iter().zip(&images) {
            for t in truth(&c.model, &c.camera_to_palm, &scene.tags) {
                let exact = t.corners.map(|p| Point2::new(p[0], p[1]));
                let size = rig.tags().get(t.id).unwrap_or(0.015);
                // Half the views with part of the tag covered by a disc of the background's
                // grey at a random point of its border.
                let mut im = im.clone();
                let mut occluded = 0.0;
                let level = [20u8, 120, 235][rng.random_range(0..3)];
                if rng.random_bool(0.5) {
                    let e = rng.random_range(0..4);
                    let s: f64 = rng.random_range(0.0..1.0);
                    let centre = exact[e] + (exact[(e + 1) % 4] - exact[e]) * s;
                    let ext = (exact[0] - exact[2])
                        .norm()
                        .max((exact[1] - exact[3]).norm());
                    let r = rng.random_range(0.05..0.3) * ext;
                    let (w, h) = (im.width(), im.height());
                    let (mut covered, mut area) = (0usize, 0usize);
                    let r0 = roi(&exact, w, h);
                    for y in r0.y..r0.y + r0.height {
                        for x in r0.x..r0.x + r0.width {
                            let p = Point2::new(f64::from(x), f64::from(y));
                            let tag = inside(&exact, p);
                            area += usize::from(tag);
                            if (p - centre).norm() <= r {
                                covered += usize::from(tag);
                                im.data_mut()[(y * w + x) as usize] = level;
                            }
                        }
                    }
                    occluded = covered as f64 / area.max(1) as f64;
                }
                let found = det.detect_roi(&im, roi(&exact, im.width(), im.height()));
                let li = usize::from(level / 100);
                tried[li] += usize::from(occluded > 0.0);
                let Some(d) = found.iter().find(|d| d.id == t.id) else {
                    continue;
                };
                decoded[li] += usize::from(occluded > 0.0);
                let short = (0..4)
                    .map(|i| (exact[(i + 1) % 4] - exact[i]).norm())
                    .fold(f64::INFINITY, f64::min)
                    / 8.0;
                let angle = t.view_angle.to_degrees();
                let b = bins.iter().rposition(|&x| angle >= x).unwrap_or(0);
                let rms = (d
                    .corners
                    .iter()
                    .zip(&exact)
                    .map(|(a, b)| (a - b).norm_squared())
                    .sum::<f64>()
                    / 4.0)
                    .sqrt();
                if occluded == 0.0 {
                    corner[b.min(bins.len() - 2)][usize::from(t.id == 0)].push(rms);
                    let qb = cells.iter().rposition(|&x| short >= x).unwrap_or(0);
                    by_cell[qb.min(cells.len() - 2)][usize::from(t.id == 0)].push(rms);
                }
                let Ok(sols) = ippe_square(&c.model, &d.corners, size) else {
                    continue;
                };
                let view = View {
                    camera: &c.model,
                    palm_to_camera: Isometry3::identity(),
                    corners: d.corners,
                };
                let refined: Vec<(Isometry3<f64>, f64)> = sols
                    .iter()
                    .filter_map(|s| refine(&[view], size, s).ok())
                    .collect();
                if refined.len() < 2 {
                    continue;
                }
                let (a, b) = if refined[0].1 <= refined[1].1 {
                    (refined[0], refined[1])
                } else {
                    (refined[1], refined[0])
                };
                let err =
                    a.0.rotation
                        .angle_to(&t.tag_to_camera.rotation)
                        .to_degrees();
                singles.push(Single {
                    border: d.border,
                    angle_deg: angle,
                    ratio: b.1 / a.1.max(1e-12),
                    flipped: err > 20.0,
                    best_rms: a.1,
                    occluded,
                });
            }
        }
    }
    println!("corner RMS error against the exact corners, unoccluded views, px (finger | object)");
    println!("view angle  n     median  p90    | n     median  p90");
    for (i, c) in corner.iter_mut().enumerate() {
        let [f, o] = c;
        println!(
            "{:>2}–{:<2}°     {:<5} {:.3}   {:.3}  | {:<5} {:.3}   {:.3}",
            bins[i],
            bins[i + 1],
            f.len(),
            quantile(f, 0.5),
            quantile(f, 0.9),
            o.len(),
            quantile(o, 0.5),
            quantile(o, 0.9)
        );
    }
    println!("the same by the shortest edge's cell (edge / 8), px (finger | object)");
    for (i, c) in by_cell.iter_mut().enumerate() {
        let [f, o] = c;
        println!(
            "{:>4}–{:<4}   {:<5} {:.3}   {:.3}  | {:<5} {:.3}   {:.3}",
            cells[i],
            cells[i + 1],
            f.len(),
            quantile(f, 0.5),
            quantile(f, 0.9),
            o.len(),
            quantile(o, 0.5),
            quantile(o, 0.9)
        );
    }
    println!(
        "occluded views decoded, by the disc's grey level 20 / 120 / 235: {decoded:?} of {tried:?}"
    );
    for (label, occ) in [("unoccluded", false), ("occluded", true)] {
        let sel: Vec<&Single> = singles
            .iter()
            .filter(|s| (s.occluded > 0.0) == occ)
            .collect();
        let flipped: Vec<&&Single> = sel.iter().filter(|s| s.flipped).collect();
        println!(
            "single views, {label}: {} views, {} flipped (best IPPE + LM more than 20° off)",
            sel.len(),
            flipped.len()
        );
        for s in &flipped {
            println!(
                "  flipped: view angle {:.1}°, occluded {:.0} %, best RMS {:.3} px, ratio {:.2}, border {:.2}",
                s.angle_deg,
                s.occluded * 100.0,
                s.best_rms,
                s.ratio,
                s.border
            );
        }
        for th in [1.5, 2.0, 3.0, 4.0, 6.0, 8.0] {
            let kept = sel.iter().filter(|s| s.ratio >= th).count();
            let kept_flipped = flipped.iter().filter(|s| s.ratio >= th).count();
            println!(
                "  ratio ≥ {th}: {kept} of {} views kept ({:.1} %), flipped among them {kept_flipped}",
                sel.len(),
                100.0 * kept as f64 / sel.len().max(1) as f64
            );
        }
        let mut borders: Vec<f64> = sel.iter().map(|s| f64::from(s.border)).collect();
        println!(
            "  border score: p1 {:.3}, p5 {:.3}, median {:.3}, p95 {:.3}",
            quantile(&mut borders, 0.01),
            quantile(&mut borders, 0.05),
            quantile(&mut borders, 0.5),
            quantile(&mut borders, 0.95)
        );
        for th in [0.3f32, 0.5, 0.6, 0.7, 0.8] {
            let kept: Vec<&&Single> = sel.iter().filter(|s| s.border >= th).collect();
            let kf = kept.iter().filter(|s| s.flipped).count();
            let kr = kept.iter().filter(|s| s.flipped && s.ratio >= 2.0).count();
            let mut rms: Vec<f64> = kept.iter().map(|s| s.best_rms).collect();
            println!(
                "  border ≥ {th}: {} kept, flipped {kf} (of them ratio ≥ 2: {kr}), best RMS p95 {:.3}",
                kept.len(),
                quantile(&mut rms, 0.95)
            );
        }
        let mut ok_ratio: Vec<f64> = sel.iter().filter(|s| !s.flipped).map(|s| s.ratio).collect();
        println!(
            "  ratio of correct views: p1 {:.2}, p5 {:.2}, median {:.2}",
            quantile(&mut ok_ratio, 0.01),
            quantile(&mut ok_ratio, 0.05),
            quantile(&mut ok_ratio, 0.5)
        );
    }
    Ok(())
}
