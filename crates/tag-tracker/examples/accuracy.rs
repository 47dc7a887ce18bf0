//! Accuracy of the hand state on rendered frames (the issue's accuracy target): four 1280×720
//! cameras 40 cm above the palm (f ≈ 900 px, OpenCV distortion), mild blur and pixel noise,
//! object tag 30 mm, finger tags 15 mm, over random poses of the Table I workspace.
//!
//! ```sh
//! cargo run --release -p tag-tracker --example accuracy -- --poses 1000 --seed 1
//! cargo run --release -p tag-tracker --example accuracy -- --poses 1000 --seed 1 --corner-noise 0.3
//! cargo run --release -p tag-tracker --example accuracy -- --poses 20 --write frames/   # frames + truth.json for the peers
//! cargo run --release -p tag-tracker --example accuracy -- --poses 300 --hide 2   # the cost of sweeping for a lost tag
//! ```
//!
//! Each pose is tracked as in steady state: the detector searches around the tags' corners
//! predicted from a pose 2 mm away (the ≤ 2 mm a tag moves per frame at 30 Hz), and the whole
//! frame when that fails.

use std::collections::BTreeMap;
use std::time::Instant;

use nalgebra::{Point2, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tag_tracker::render::{RenderSettings, render_rig, truth};
use tag_tracker::synthetic::{model_o_rig, random_hand_scene};
use tag_tracker::{HandMarkers, RigFrame, RigTracker, TrackConfig, hand_state};

/// This thread's CPU time, ms: the time on one core, whatever the machine's load.
fn thread_cpu_ms() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid clock id and a valid out-pointer.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 * 1e3 + ts.tv_nsec as f64 * 1e-6
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let poses: usize = arg("--poses").map_or(Ok(1000), |s| s.parse())?;
    let seed: u64 = arg("--seed").map_or(Ok(1), |s| s.parse())?;
    let write = arg("--write").map(std::path::PathBuf::from);
    let full = args.iter().any(|a| a == "--full-frame");
    // A tag predicted (so the tracker knows it) but not drawn: every camera lost it, and the
    // tracker sweeps its images for it; measures what that search costs.
    let hide: Option<u32> = arg("--hide").map(|s| s.parse()).transpose()?;
    // Extra Gaussian noise on every detected corner, px (a harsher reading of the target's
    // "0.3 px pixel noise" than the image noise alone).
    let corner_noise: f64 = arg("--corner-noise").map_or(Ok(0.0), |s| s.parse())?;
    let jitter = rand_distr::Normal::new(0.0, corner_noise.max(1e-300))?;

    let markers = HandMarkers::model_o();
    let rig = model_o_rig()?;
    let settings = RenderSettings::realistic();
    let config = TrackConfig {
        roi: !full,
        ..TrackConfig::default()
    };
    let mut tracker = RigTracker::new(rig.clone(), config)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    if let Some(dir) = &write {
        std::fs::create_dir_all(dir)?;
        for c in rig.cameras() {
            std::fs::create_dir_all(dir.join(&c.name))?;
        }
        rig.save(&dir.join("rig.yaml"))?;
    }

    let (mut pom_err, mut contact_err, mut t_err) = (Vec::new(), Vec::new(), Vec::new());
    let mut times = Vec::new();
    let mut cpu = Vec::new();
    let mut failures: BTreeMap<String, usize> = BTreeMap::new();
    let mut truth_out = Vec::new();
    for k in 0..poses {
        let scene = random_hand_scene(&markers, &mut rng);
        let drawn: Vec<_> = scene
            .tags
            .iter()
            .copied()
            .filter(|t| Some(t.id) != hide)
            .collect();
        let images = render_rig(&rig, &drawn, &settings, seed, k as u64)?;
        // Predicted corners: the tags 2 mm away in a random direction.
        tracker.reset();
        let shift = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
        .normalize()
            * 0.002;
        let mut moved = scene.tags.clone();
        for t in &mut moved {
            t.pose.translation.vector += shift;
        }
        for (ci, c) in rig.cameras().iter().enumerate() {
            for t in truth(&c.model, &c.camera_to_palm, &moved) {
                tracker.predict(ci, t.id, t.corners.map(|p| Point2::new(p[0], p[1])));
            }
        }
        if let Some(dir) = &write {
            for (c, im) in rig.cameras().iter().zip(&images) {
                im.save(&dir.join(&c.name).join(format!("frame_{k:06}.png")))?;
            }
            let per_cam: Vec<_> = rig
                .cameras()
                .iter()
                .map(|c| truth(&c.model, &c.camera_to_palm, &scene.tags))
                .collect();
            truth_out.push(serde_json::json!({"frame": k, "tags": scene.tags, "cameras": per_cam,
                "contacts": scene.contacts.map(|p| [p.x, p.y, p.z]),
                "pom": [scene.pom.translation.x, scene.pom.translation.y, scene.pom.translation.z]}));
        }
        let frame = RigFrame {
            timestamp: k as f64 / 30.0,
            images,
        };
        let t0 = Instant::now();
        let c0 = thread_cpu_ms();
        let report = if corner_noise > 0.0 {
            let mut dets = tracker.detect(&frame)?;
            for d in dets.iter_mut().flatten() {
                for c in &mut d.corners {
                    c.x += rand_distr::Distribution::sample(&jitter, &mut rng);
                    c.y += rand_distr::Distribution::sample(&jitter, &mut rng);
                }
            }
            tracker.fuse_detections(frame.timestamp, dets)
        } else {
            tracker.process(&frame)?
        };
        let state = hand_state(&markers, &report);
        times.push(t0.elapsed().as_secs_f64() * 1e3);
        cpu.push(thread_cpu_ms() - c0);
        match state {
            Ok(s) => {
                pom_err
                    .push((s.pom.translation.vector - scene.pom.translation.vector).norm() * 1e3);
                for i in 0..3 {
                    contact_err.push((s.contacts[i] - scene.contacts[i]).norm() * 1e3);
                }
                let true_t = grasp_frame::ContactTriangle::from_contacts(
                    scene.contacts[0],
                    scene.contacts[1],
                    scene.contacts[2],
                )?;
                let e = s
                    .triangle
                    .sides()
                    .iter()
                    .zip(true_t.sides())
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                t_err.push(e * 1e3);
            }
            Err(e) => {
                let key = format!("{e:?}");
                let key = key.split([' ', '{', '(']).next().unwrap_or("?").to_owned();
                *failures.entry(key).or_default() += 1;
            }
        }
    }
    if let Some(dir) = &write {
        std::fs::write(dir.join("truth.json"), serde_json::to_string(&truth_out)?)?;
    }
    let ok = pom_err.len();
    println!(
        "poses: {poses}, seed {seed}, hand state observed: {ok} ({:.1} %)",
        100.0 * ok as f64 / poses as f64
    );
    println!("failures: {failures:?}");
    println!(
        "POM position error, mm: median {:.3}, p95 {:.3}, max {:.3}",
        percentile(&mut pom_err, 0.5),
        percentile(&mut pom_err, 0.95),
        percentile(&mut pom_err, 1.0)
    );
    println!(
        "contact position error, mm: median {:.3}, p95 {:.3}",
        percentile(&mut contact_err, 0.5),
        percentile(&mut contact_err, 0.95)
    );
    println!(
        "T error (largest side error), mm: median {:.3}, p95 {:.3}",
        percentile(&mut t_err, 0.5),
        percentile(&mut t_err, 0.95)
    );
    println!(
        "detection + fusion + hand state per rig frame, one thread: CPU time median {:.2} ms, p95 {:.2} ms (wall clock median {:.2} ms under this machine's load)",
        percentile(&mut cpu, 0.5),
        percentile(&mut cpu, 0.95),
        percentile(&mut times, 0.5)
    );
    println!("searches: {:?}", tracker.search_stats());
    Ok(())
}
