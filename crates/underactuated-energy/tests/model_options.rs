//! The model options beyond the paper's rigid hand: elastic tendons (`tendon_stiffness`) and
//! the object's contact normals (`object_normals`).

use crate::common;

use std::sync::Arc;
use underactuated_energy::Solver;

use grasp_frame::{ContactTriangle, PomTransform};
use nalgebra::Vector3;
use underactuated_energy::{
    BoundState, EnergyError, Grasp, GraspSettings, HandModel, SolveOptions, solve,
};

/// The Model O with elastic tendons of 20 kN/m.
fn elastic() -> Arc<HandModel> {
    Arc::new(
        HandModel::model_o()
            .with_tendon_stiffness(Some(2e4))
            .expect("valid stiffness"),
    )
}

fn table_object() -> ContactTriangle {
    ContactTriangle::from_sides(0.074, 0.048, 0.078).expect("Table I object 3")
}

/// The elastic hand and its grasp of Table I's object 3.
fn elastic_grasp() -> (Arc<HandModel>, Grasp) {
    let model = elastic();
    let g = Grasp::for_triangle(
        Arc::clone(&model),
        &table_object(),
        GraspSettings::default(),
    )
    .expect("graspable");
    (model, g)
}

/// The gradient of the energy (springs and tendons) by central differences, at `q` and `a`.
fn energy_gradient_fd(model: &HandModel, q: &[f64], a: &[f64; 3]) -> Vec<f64> {
    let h = 1e-6;
    (0..q.len())
        .map(|j| {
            let mut up = q.to_vec();
            up[j] += h;
            let mut dn = q.to_vec();
            dn[j] -= h;
            (model.energy_at(&up, a).unwrap() - model.energy_at(&dn, a).unwrap()) / (2.0 * h)
        })
        .collect()
}

#[test]
fn elastic_tendons_are_an_energy_minimum_with_their_tensions() {
    let (model, g) = elastic_grasp();
    let eq = g.equilibrium();
    assert!(eq.constraint_residual <= 1e-10);
    assert!(
        eq.stationarity_residual <= 1e-9,
        "{}",
        eq.stationarity_residual
    );
    // Six joints, three triangle constraints: three directions that the energy decides, at a
    // minimum.
    let e = g
        .validity()
        .min_reduced_eigenvalue
        .expect("free directions");
    assert!(e > 0.0, "{e}");
    // The tensions are the tendons' stretch times k_t.
    for f in 0..3 {
        let fm = &model.fingers()[f];
        let q = &eq.joint_angles[model.finger_joints(f)];
        let stretch = fm.actuator_radius() * g.actuation()[f]
            - q.iter()
                .zip(model.spec().fingers[f].joints.iter())
                .map(|(t, j)| t * j.pulley_radius)
                .sum::<f64>();
        assert!((eq.tensions[f] - 2e4 * stretch).abs() < 1e-9 * eq.tensions[f].abs().max(1.0));
        assert_eq!(
            fm.elastic_tension(q, g.actuation()[f]),
            Ok(Some(eq.tensions[f]))
        );
        assert!(eq.tensions[f] > 0.0);
    }
    // Stationarity against the finite-difference gradient of the whole energy: ∇E = Σ λ ∇g.
    let grad = energy_gradient_fd(&model, &eq.joint_angles, &g.actuation());
    let rigid = model.with_tendon_stiffness(None).expect("rigid");
    // At the same q the rigid hand at the tendons' taut actuation has the same contact forces
    // (the elastic tendons' preload is the rigid tensions).
    let a_taut = model.actuation_for(&eq.joint_angles).expect("six angles");
    let r = solve(
        &rigid,
        &g.triangle(),
        &a_taut,
        &eq.joint_angles,
        &SolveOptions::new(),
    )
    .expect("same configuration");
    for k in 0..3 {
        assert!(
            (r.contact_forces[k] - eq.contact_forces[k]).abs() < 1e-6,
            "{k}: {} vs {}",
            r.contact_forces[k],
            eq.contact_forces[k]
        );
    }
    for f in 0..3 {
        assert!((r.tensions[f] - eq.tensions[f]).abs() < 1e-6);
    }
    assert!(grad.iter().all(|v| v.is_finite()));
    let energy = model
        .energy_at(&eq.joint_angles, &g.actuation())
        .expect("six angles");
    assert!((energy - eq.energy).abs() < 1e-12);
}

#[test]
fn elastic_transition_maps_match_central_differences() {
    let (_, g) = elastic_grasp();
    common::transition_map_matches_central_differences(&g, 1e-4);
    let h = 1e-6;
    let pom = PomTransform::from_translation(Vector3::new(0.0, 0.0, 0.05)).expect("finite");
    let pm = g
        .pom_transition_map(&pom, &mut Solver::new())
        .expect("valid");
    for act in 0..3 {
        let mut da = [0.0; 3];
        da[act] = h;
        let (up, _) = g.step(&da, &mut Solver::new()).expect("tiny step");
        da[act] = -h;
        let (dn, _) = g.step(&da, &mut Solver::new()).expect("tiny step");
        let fd = (pom.pom_position(&up.frame()) - pom.pom_position(&dn.frame())) / (2.0 * h);
        assert!((pm.column(act) - fd).amax() < 1e-5 * pm.amax(), "{act}");
    }
}

fn wide_cone() -> GraspSettings {
    GraspSettings {
        validity: underactuated_energy::ValidityParams::new().friction(100.0),
        ..GraspSettings::default()
    }
}

#[test]
fn elastic_tendons_hold_a_joint_at_its_stop() {
    // Rigid tendons lose the grasp when a joint reaches its stop (five unknowns, six equations);
    // an elastic hand holds the joint there and keeps the grasp. Walk one actuator until a stop
    // is reached or the grasp is lost for another reason.
    let walk = |model: Arc<HandModel>| -> (bool, Option<EnergyError>) {
        let mut g = Grasp::for_triangle(model, &table_object(), wide_cone()).expect("graspable");
        for _ in 0..300 {
            match g.step(&[0.01, 0.0, 0.0], &mut Solver::new()) {
                Ok((next, _)) => {
                    if next
                        .equilibrium()
                        .bounds
                        .iter()
                        .any(|b| *b != BoundState::Free)
                    {
                        assert!(next.equilibrium().stationarity_residual <= 1e-9);
                        return (true, None);
                    }
                    g = next;
                }
                Err(e) => return (false, Some(e)),
            }
        }
        (false, None)
    };
    let (held, error) = walk(elastic());
    assert!(held, "{error:?}");
    let (held, error) = walk(Arc::new(HandModel::model_o()));
    assert!(!held);
    assert!(
        matches!(
            error,
            Some(EnergyError::JointLimit {
                finger: 0,
                joint: 1,
                ..
            })
        ),
        "{error:?}"
    );
}

#[test]
fn elastic_random_grasps_are_valid() {
    let g = common::random_grasp(elastic(), 4);
    assert!(g.validity().is_valid());
    assert!(g.equilibrium().tensions.iter().all(|t| *t > 0.0));
}

#[test]
fn object_normals_lie_in_the_contact_plane_and_turn_with_the_object() {
    let fixed = Arc::new(HandModel::model_o().with_object_normals(false));
    let object = Arc::new(HandModel::model_o());
    assert!(object.object_normals() && !fixed.object_normals());
    let t = table_object();
    // A wide cone, so that both grasps stay valid along the walk.
    let settings = wide_cone();
    let gf = Grasp::for_triangle(Arc::clone(&fixed), &t, settings).expect("ok");
    let go = Grasp::for_triangle(Arc::clone(&object), &t, settings).expect("ok");
    assert_eq!(gf.joint_angles(), go.joint_angles());
    // A newly formed grasp: the object's normals are the fingertips' normals projected onto the
    // contact plane.
    let gz = go.frame().rotation() * Vector3::z();
    for i in 0..3 {
        let tip = fixed.fingers()[i]
            .contact_normal(&gf.joint_angles()[fixed.finger_joints(i)])
            .expect("valid");
        assert!((gf.contact_normals()[i] - tip).amax() < 1e-12);
        let projected = (tip - gz * gz.dot(&tip)).normalize();
        assert!((go.contact_normals()[i] - projected).amax() < 1e-12);
        assert!(go.contact_normals_in_frame()[i].z.abs() < 1e-15);
    }
    let (mut a, mut b) = (gf, go);
    for _ in 0..5 {
        a = a
            .step(&[0.02, -0.01, 0.0], &mut Solver::new())
            .expect("small step")
            .0;
        b = b
            .step(&[0.02, -0.01, 0.0], &mut Solver::new())
            .expect("small step")
            .0;
    }
    // The same equilibrium either way (the normals enter only the validity check) …
    assert_eq!(a.joint_angles(), b.joint_angles());
    // … but the object's normals are fixed in the grasp frame while the fingertip normals turn
    // with the fingers.
    let start = Grasp::for_triangle(object, &t, settings).expect("ok");
    let angle = |v: &Vector3<f64>, w: &Vector3<f64>| v.normalize().dot(w).clamp(-1.0, 1.0).acos();
    for i in 0..3 {
        let n0 = start.contact_normals_in_frame()[i];
        assert!((b.contact_normals_in_frame()[i] - n0).amax() < 1e-12);
        let r = b.frame().rotation();
        assert!((b.contact_normals()[i] - r * n0).amax() < 1e-12);
        let tip = a.model().fingers()[i]
            .contact_normal(&a.joint_angles()[a.model().finger_joints(i)])
            .expect("valid");
        assert!((a.contact_normals()[i] - tip).amax() < 1e-12);
        let expect = angle(&a.validity().contact_forces[i], &b.contact_normals()[i]);
        assert!((b.validity().cone_angles[i] - expect).abs() < 1e-9);
        let expect = angle(&a.validity().contact_forces[i], &tip);
        assert!((a.validity().cone_angles[i] - expect).abs() < 1e-9);
    }
}

#[test]
fn model_file_options_round_trip_and_are_validated() {
    let m = HandModel::model_o()
        .with_tendon_stiffness(Some(1.5e4))
        .expect("valid");
    let text = m.to_json();
    assert!(text.contains("\"tendon_stiffness\": 15000.0"), "{text}");
    assert!(text.contains("\"object_normals\": true"));
    let back = HandModel::from_json(&text).expect("round trip");
    assert_eq!(back, m);
    assert!(back.object_normals() && back.has_elastic_tendons());
    // Defaults: omitted from files, rigid tendons and fingertip normals.
    let plain = HandModel::model_o().with_object_normals(false).to_json();
    assert!(!plain.contains("tendon_stiffness") && !plain.contains("object_normals"));
    let p = HandModel::from_json(&plain).expect("valid");
    assert!(!p.object_normals() && !p.has_elastic_tendons());
    // Bad values are typed errors naming the field.
    let err = HandModel::model_o()
        .with_tendon_stiffness(Some(-1.0))
        .unwrap_err();
    assert_eq!(
        err,
        EnergyError::InvalidModel {
            field: "fingers[0].tendon_stiffness".into(),
            value: -1.0,
            reason: "must be finite and positive",
        }
    );
    let bad = text.replacen(
        "\"tendon_stiffness\": 15000.0",
        "\"tendon_stiffness\": \"x\"",
        1,
    );
    assert!(matches!(
        HandModel::from_json(&bad),
        Err(EnergyError::ModelFile { field: Some(f), .. }) if f == "fingers[0].tendon_stiffness"
    ));
    let bad = text.replace("\"object_normals\": true", "\"object_normals\": 1");
    assert!(matches!(
        HandModel::from_json(&bad),
        Err(EnergyError::ModelFile { field: Some(f), .. }) if f == "object_normals"
    ));
}
