//! Tags → poses from image files: writes a rig and two rendered frames of four cameras to a
//! directory (as a real rig's recordings would be laid out), then reads them back and prints each
//! tag's fused pose and the hand state.
//!
//! `cargo run --release -p tag-tracker --example poses_from_files [DIR]`

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tag_tracker::render::{RenderSettings, render_rig};
use tag_tracker::synthetic::{model_o_rig, random_hand_scene};
use tag_tracker::{
    FrameSource, HandMarkers, ImageDirSource, Rig, RigTracker, TrackConfig, hand_state,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args().nth(1).map_or_else(
        || std::env::temp_dir().join("tag-tracker-example"),
        Into::into,
    );
    // A recording: rig.yaml and cam0/ … cam3/ with one PNG per frame.
    let markers = HandMarkers::model_o();
    let rig = model_o_rig()?;
    std::fs::create_dir_all(&dir)?;
    rig.save(&dir.join("rig.yaml"))?;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for k in 0..2 {
        let scene = random_hand_scene(&markers, &mut rng);
        for (c, im) in rig.cameras().iter().zip(render_rig(
            &rig,
            &scene.tags,
            &RenderSettings::realistic(),
            1,
            k,
        )?) {
            std::fs::create_dir_all(dir.join(&c.name))?;
            im.save(&dir.join(&c.name).join(format!("frame_{k:06}.png")))?;
        }
        println!(
            "frame {k}: true POM {:.4?} m",
            scene.pom.translation.vector.as_slice()
        );
    }

    // Reading it back, as with a real rig's files.
    let rig = Rig::load(&dir.join("rig.yaml"))?;
    let mut source = ImageDirSource::open(&dir, &rig, 30.0)?;
    let mut tracker = RigTracker::new(rig, TrackConfig::default())?;
    while let Some(frame) = source.next_frame()? {
        let report = tracker.process(&frame)?;
        for t in report.tags.values() {
            println!(
                "  tag {}: {:.4?} m, RMS {:.3} px, cameras {:?}",
                t.id,
                t.tag_to_palm.translation.vector.as_slice(),
                t.rms_px,
                t.cameras
            );
        }
        match hand_state(&markers, &report) {
            Ok(s) => println!(
                "  POM {:.4?} m, T {:.4?} m",
                s.pom.translation.vector.as_slice(),
                s.triangle.sides()
            ),
            Err(e) => println!("  hand state: {e}"),
        }
    }
    Ok(())
}
