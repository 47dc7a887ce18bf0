//! A grasp frame from marker positions (`grasp-frame`), as the paper's camera rig computes it
//! (Sec. V, Fig. 6): an AprilTag on the back of each finger gives the finger's pose, a fixed
//! offset from tag to fingertip gives the contact, and a tag on the object gives the POM.
//!
//! ```sh
//! cargo run --release --example grasp_frame
//! ```

use grasp_frame::{ContactTriangle, GraspFrame, PomTransform, Twist, features};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

/// The contact in the tag's frame: 12 mm in front of the tag, 20 mm along the finger (measured
/// once per finger from the CAD or by touching a known point).
const TAG_TO_CONTACT: Vector3<f64> = Vector3::new(0.0, 0.020, -0.012);

fn tag(x: f64, y: f64, z: f64, yaw_deg: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_deg.to_radians()),
    )
}

fn contacts(tags: &[Isometry3<f64>; 3]) -> [Point3<f64>; 3] {
    tags.map(|t| t * Point3::from(TAG_TO_CONTACT))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Finger tags as the cameras see them, palm frame (m): thumb at +y, two fingers at −y.
    let tags = [
        tag(0.0, 0.030, 0.110, 180.0),
        tag(-0.030, -0.030, 0.105, 30.0),
        tag(0.030, -0.030, 0.105, -30.0),
    ];
    let [p1, p2, p3] = contacts(&tags);
    // Eq. 7: origin at the contacts' centroid, axes from the contact triangle.
    let x = GraspFrame::from_contacts(p1, p2, p3)?;
    let t = ContactTriangle::from_contacts(p1, p2, p3)?;
    let [a, b, c] = t.sides();
    println!(
        "T = {{{:.1}, {:.1}, {:.1}}} cm, virtual radius {:.2} cm",
        a * 100.0,
        b * 100.0,
        c * 100.0,
        t.virtual_radius() * 100.0
    );
    println!(
        "X origin {:.4?} m, z axis {:.3?}",
        x.origin().coords.as_slice(),
        x.z_axis().as_slice()
    );

    // The object's tag is the POM; t = calcTrans(X, M) is rigid on the object (Alg. 1, line 3).
    let pom = Isometry3::translation(0.002, -0.004, 0.160);
    let trans = PomTransform::calc_trans(&x, &pom)?;
    println!(
        "POM in grasp-frame coordinates {:.4?} m",
        trans.isometry().translation.vector.as_slice()
    );

    // The fingers move: the object turns 3° about the palm's x axis and rises 2 mm.
    let motion = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 0.002),
        UnitQuaternion::from_euler_angles(3f64.to_radians(), 0.0, 0.0),
    );
    let [q1, q2, q3] = contacts(&tags).map(|p| motion * p);
    let moved = GraspFrame::from_contacts(q1, q2, q3)?;
    // Ẋ as the learned map sees it: the origin's displacement and the rotation vector.
    let step = Twist::between(x.pose(), moved.pose());
    println!(
        "Ẋ: Δp = {:.3?} mm, Δφ = {:.3?}°",
        (step.translation * 1000.0).as_slice(),
        step.rotation.map(f64::to_degrees).as_slice()
    );
    // Where the POM went, from the new grasp frame and the rigid t.
    let m = trans.pom_position(&moved);
    println!("POM now at {:.4?} m", m.coords.as_slice());
    // The 18 features of (X, Ẋ, T) that the forest takes.
    let f = features::encode(&x, &step, &t);
    println!("{} features: {:.4?}", f.len(), &f[..6]);
    Ok(())
}
