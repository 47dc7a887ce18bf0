//! Peer check: our Eq. 7 frames, T and virtual radii against numpy's on 1,000 random triples.

use grasp_frame::{ContactTriangle, GraspFrame};
use nalgebra::Point3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
#[ignore = "needs the peers venv: tests/peers/setup.sh"]
fn eq7_frames_match_numpy() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut triples = Vec::new();
    while triples.len() < 1000 {
        let mut p = || {
            Point3::new(
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.1..0.1),
                rng.random_range(0.0..0.2),
            )
        };
        let t = [p(), p(), p()];
        // Keep triangles that are not nearly flat, so both sides compute well-conditioned frames.
        if GraspFrame::from_contacts(t[0], t[1], t[2]).is_ok()
            && ContactTriangle::from_contacts(t[0], t[1], t[2])
                .is_ok_and(|tri| tri.virtual_radius() < 1.0)
        {
            triples.push(t);
        }
    }
    let input = serde_json::json!({
        "contacts": triples.iter().map(|t| t.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>()).collect::<Vec<_>>()
    });
    let answer = dexmanip::peers::run_json("grasp_frame.py", &input).expect("numpy peer runs");
    let frames = answer["frames"].as_array().expect("frames");
    assert_eq!(frames.len(), triples.len());
    let num = |v: &serde_json::Value| v.as_f64().expect("number");
    let mut worst: f64 = 0.0;
    for (t, peer) in triples.iter().zip(frames) {
        let x = GraspFrame::from_contacts(t[0], t[1], t[2]).expect("checked above");
        let tri = ContactTriangle::from_contacts(t[0], t[1], t[2]).expect("checked above");
        let ours_axes = [x.x_axis(), x.y_axis(), x.z_axis()];
        for k in 0..3 {
            worst = worst.max((x.origin()[k] - num(&peer["origin"][k])).abs());
            worst = worst.max((tri.sides()[k] - num(&peer["triangle"][k])).abs());
            for (axis, ours) in ours_axes.iter().enumerate() {
                worst = worst.max((ours[k] - num(&peer["axes"][axis][k])).abs());
            }
        }
        let r = num(&peer["virtual_radius"]);
        worst = worst.max((tri.virtual_radius() - r).abs() / r.max(1.0));
    }
    assert!(worst < 1e-12, "largest difference from numpy: {worst:e}");
}
