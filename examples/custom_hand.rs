//! A custom hand model from a file (`underactuated-energy`): load a JSON hand, grasp an object,
//! look at the equilibrium's validity and transition map, and collect a few action–reaction pairs.
//!
//! ```sh
//! cargo run --release --example custom_hand                  # examples/hands/long_fingers.json
//! cargo run --release --example custom_hand -- my_hand.json  # your own (docs/model.md)
//! ```

use grasp_frame::ContactTriangle;
use underactuated_energy::{CollectParams, Grasp, GraspSettings, HandModel, Solver, collect};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).unwrap_or_else(|| {
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/examples/hands/long_fingers.json"
        )
        .into()
    });
    // Every field is checked: a bad value names its path, e.g. `fingers[0].joints[1].stiffness`.
    let model = HandModel::from_json(&std::fs::read_to_string(&path)?)?;
    println!(
        "{} ({} joints) from {path}",
        model.spec().name,
        model.joint_count()
    );

    // Hold an object whose contacts are 7 cm apart (virtual radius ≈ 4 cm) near the nominal pose.
    let triangle = ContactTriangle::from_sides(0.07, 0.07, 0.07)?;
    let grasp = Grasp::for_triangle(model.clone(), &triangle, GraspSettings::default())?;
    let v = grasp.validity();
    println!("actuation a = {:.3?} rad", grasp.actuation());
    println!(
        "tendon tensions {:.3?} N, contact cone angles {:.3?} rad",
        v.tensions, v.cone_angles
    );
    println!(
        "grasp frame origin {:.4?} m",
        grasp.frame().origin().coords.as_slice()
    );
    // The solver's buffers, reused by every solve below (one per thread).
    let mut solver = Solver::new();
    // ∂X/∂a: how the grasp frame moves per radian of each actuator (implicit function theorem).
    println!(
        "transition map ∂X/∂a (6 × 3):{:.4}",
        grasp.transition_map(&mut solver)?
    );

    // One step of the first actuator, and the grasp-frame twist it causes.
    let (next, twist) = grasp.step(&[0.02, 0.0, 0.0], &mut solver)?;
    println!(
        "Δa = (0.02, 0, 0) rad moves the grasp frame by {:.3} mm and turns it {:.3}°",
        twist.translation.norm() * 1000.0,
        twist.rotation.norm().to_degrees()
    );
    assert_eq!(
        next.actuation()[1].to_bits(),
        grasp.actuation()[1].to_bits()
    );

    // A small dataset on this hand (the demo collects 29,000 pairs on the Model O).
    let params = CollectParams::new().pairs(200).triangles(10).seed(7);
    let (data, report) = collect(&model, &params, &mut ())?;
    println!(
        "collected {} pairs over {} triangles ({} initial grasps rejected, {} steps lost the grasp)",
        data.len(),
        report.triangles,
        report.rejected_grasps,
        report.lost_steps
    );
    Ok(())
}
