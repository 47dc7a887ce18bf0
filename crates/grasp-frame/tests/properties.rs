//! Properties of the grasp frame, the contact triangle, POM transforms and twists.

use grasp_frame::{ContactTriangle, GraspFrame, PomTransform, Twist, features};
use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;

/// A point in a 20 cm cube around the palm, m.
fn point() -> impl Strategy<Value = Point3<f64>> {
    (-0.1..0.1f64, -0.1..0.1f64, 0.0..0.2f64).prop_map(|(x, y, z)| Point3::new(x, y, z))
}

/// Three contacts forming a reasonably shaped triangle (flatness ≥ 1e-3, sides ≥ 1 mm).
fn contacts() -> impl Strategy<Value = [Point3<f64>; 3]> {
    (point(), point(), point())
        .prop_map(|(a, b, c)| [a, b, c])
        .prop_filter("well shaped", |p| {
            let sides = [
                (p[1] - p[0]).norm(),
                (p[2] - p[1]).norm(),
                (p[0] - p[2]).norm(),
            ];
            let longest = sides.iter().cloned().fold(0.0, f64::max);
            let twice_area = (p[1] - p[0]).cross(&(p[2] - p[1])).norm();
            sides.iter().all(|s| *s > 1e-3) && twice_area / (longest * longest) > 1e-3
        })
}

/// Any rigid motion: rotation vector of angle < π, translation within 0.5 m.
fn isometry() -> impl Strategy<Value = Isometry3<f64>> {
    (
        -0.5..0.5f64,
        -0.5..0.5f64,
        -0.5..0.5f64,
        -1.8..1.8f64,
        -1.8..1.8f64,
        -1.8..1.8f64,
    )
        .prop_map(|(x, y, z, a, b, c)| Isometry3::new(Vector3::new(x, y, z), Vector3::new(a, b, c)))
}

fn close(a: &Isometry3<f64>, b: &Isometry3<f64>, tol: f64) -> bool {
    (a.to_homogeneous() - b.to_homogeneous()).abs().max() < tol
}

/// The circumradius from coordinates: the centre c = p1 + α·u + β·v solves the two bisector
/// equations (c − p1)·u = |u|²/2 and (c − p1)·v = |v|²/2 in the triangle's plane.
fn circumradius(p: &[Point3<f64>; 3]) -> f64 {
    let u = p[1] - p[0];
    let v = p[2] - p[0];
    let (uu, uv, vv) = (u.dot(&u), u.dot(&v), v.dot(&v));
    let det = uu * vv - uv * uv;
    let alpha = (0.5 * uu * vv - 0.5 * vv * uv) / det;
    let beta = (0.5 * vv * uu - 0.5 * uu * uv) / det;
    (u * alpha + v * beta).norm()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn frame_is_orthonormal_and_right_handed(p in contacts()) {
        let x = GraspFrame::from_contacts(p[0], p[1], p[2]).unwrap();
        let r: Matrix3<f64> = Matrix3::from_columns(&[x.x_axis(), x.y_axis(), x.z_axis()]);
        prop_assert!((r.transpose() * r - Matrix3::identity()).abs().max() < 1e-12);
        prop_assert!((r.determinant() - 1.0).abs() < 1e-12);
        // Eq. 7 term by term.
        let gx = (p[1] - p[0]).normalize();
        let gz = (p[2] - p[1]).cross(&gx).normalize();
        prop_assert!((x.x_axis() - gx).norm() < 1e-12);
        prop_assert!((x.z_axis() - gz).norm() < 1e-12);
        prop_assert!((x.y_axis() - gz.cross(&gx)).norm() < 1e-12);
        let centroid = Point3::from((p[0].coords + p[1].coords + p[2].coords) / 3.0);
        prop_assert!((x.origin() - centroid).norm() < 1e-15);
    }

    #[test]
    fn frame_of_moved_contacts_is_moved_frame(p in contacts(), g in isometry()) {
        let x = GraspFrame::from_contacts(p[0], p[1], p[2]).unwrap();
        let moved = GraspFrame::from_contacts(g * p[0], g * p[1], g * p[2]).unwrap();
        prop_assert!(close(moved.pose(), &(g * x.pose()), 1e-11));
    }

    #[test]
    fn triangle_is_invariant_under_rigid_motion(p in contacts(), g in isometry()) {
        let t = ContactTriangle::from_contacts(p[0], p[1], p[2]).unwrap();
        let moved = ContactTriangle::from_contacts(g * p[0], g * p[1], g * p[2]).unwrap();
        for (a, b) in t.sides().iter().zip(moved.sides()) {
            prop_assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn virtual_radius_is_the_circumradius(p in contacts()) {
        let t = ContactTriangle::from_contacts(p[0], p[1], p[2]).unwrap();
        let r = circumradius(&p);
        prop_assert!((t.virtual_radius() - r).abs() <= 1e-9 * r.max(1.0), "{} vs {}", t.virtual_radius(), r);
    }

    #[test]
    fn canonical_placement_realises_the_triangle(p in contacts(), g in isometry()) {
        let t = ContactTriangle::from_contacts(p[0], p[1], p[2]).unwrap();
        let q = t.canonical_contacts();
        let frame = GraspFrame::from_pose(g).unwrap();
        let placed = q.map(|c| frame.to_palm(&c));
        let t2 = ContactTriangle::from_contacts(placed[0], placed[1], placed[2]).unwrap();
        for (a, b) in t.sides().iter().zip(t2.sides()) {
            prop_assert!((a - b).abs() < 1e-12);
        }
        // Placed at pose g, the contacts have grasp frame g.
        let x = GraspFrame::from_contacts(placed[0], placed[1], placed[2]).unwrap();
        prop_assert!(close(x.pose(), &g, 1e-9));
    }

    #[test]
    fn inv_trans_undoes_calc_trans(p in contacts(), m in isometry(), goal in isometry()) {
        let x = GraspFrame::from_contacts(p[0], p[1], p[2]).unwrap();
        let t = PomTransform::calc_trans(&x, &m).unwrap();
        prop_assert!(close(&t.pom(&x), &m, 1e-12));
        prop_assert!(close(t.inv_trans(&m).unwrap().pose(), x.pose(), 1e-12));
        // For any POM goal, the goal grasp frame puts the POM there.
        let xg = t.inv_trans(&goal).unwrap();
        prop_assert!(close(&t.pom(&xg), &goal, 1e-12));
    }

    #[test]
    fn position_goal_keeps_orientation(p in contacts(), m in isometry(), goal in point()) {
        let x = GraspFrame::from_contacts(p[0], p[1], p[2]).unwrap();
        let t = PomTransform::calc_trans(&x, &m).unwrap();
        let xg = t.inv_trans_position(&goal, &x).unwrap();
        prop_assert!((t.pom_position(&xg) - goal).norm() < 1e-12);
        prop_assert!(xg.rotation().angle_to(&x.rotation()) < 1e-12);
    }

    #[test]
    fn pivoting_goal_puts_the_pom_on_the_goal(p in contacts(), m in isometry(), d in (-0.03..0.03f64, -0.03..0.03f64, -0.03..0.03f64)) {
        let x = GraspFrame::from_contacts(p[0], p[1], p[2]).unwrap();
        let t = PomTransform::calc_trans(&x, &m).unwrap();
        let goal = t.pom_position(&x) + Vector3::new(d.0, d.1, d.2);
        let xg = t.inv_trans_position_pivoting(&goal, &x).unwrap();
        prop_assert!((t.pom_position(&xg) - goal).norm() < 1e-12);
        // Motion across the lever is rotation: the grasp origin moves only along the old and new
        // lever directions, never further than the POM does.
        prop_assert!((xg.origin() - x.origin()).norm() <= Vector3::new(d.0, d.1, d.2).norm() + 1e-12);
    }

    #[test]
    fn applying_the_twist_between_a_and_b_to_a_gives_b(a in isometry(), b in isometry()) {
        let step = Twist::between(&a, &b);
        prop_assert!(close(&step.apply(&a), &b, 1e-10));
        prop_assert!(step.rotation.norm() <= std::f64::consts::PI + 1e-12);
    }

    #[test]
    fn features_round_trip(p in contacts(), a in isometry(), b in isometry()) {
        let x = GraspFrame::from_contacts(p[0], p[1], p[2]).unwrap();
        let t = ContactTriangle::from_contacts(p[0], p[1], p[2]).unwrap();
        let step = Twist::between(&a, &b);
        let f = features::encode(&x, &step, &t);
        let (x2, step2, t2) = features::decode(&f).unwrap();
        prop_assert!(close(x2.pose(), x.pose(), 1e-12));
        prop_assert!((step2.translation - step.translation).norm() < 1e-15);
        prop_assert!((step2.rotation - step.rotation).norm() < 1e-15);
        prop_assert_eq!(t2, t);
    }

    #[test]
    fn orientation_features_are_continuous(p in contacts(), axis in (-1.0..1.0f64, -1.0..1.0f64, 0.1..1.0f64), eps in 1e-6..1e-3f64) {
        // Rotating the contacts through angle π (where a rotation vector would jump) by a tiny
        // extra angle changes the orientation features by about that angle only.
        let axis = Vector3::new(axis.0, axis.1, axis.2).normalize();
        let t = ContactTriangle::from_contacts(p[0], p[1], p[2]).unwrap();
        let x = GraspFrame::from_contacts(p[0], p[1], p[2]).unwrap();
        let near_pi = |angle: f64| {
            let g = Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_scaled_axis(axis * angle));
            let moved = GraspFrame::from_pose(g * x.pose()).unwrap();
            features::encode(&moved, &Twist::zero(), &t)
        };
        let (f1, f2) = (near_pi(std::f64::consts::PI - eps), near_pi(std::f64::consts::PI + eps));
        let diff = f1[3..9].iter().zip(&f2[3..9]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        prop_assert!(diff <= 2.0 * eps + 1e-12, "{diff} for eps {eps}");
    }
}
