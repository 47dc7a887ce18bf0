//! Tests of the model types.

use nalgebra::Vector3;

use super::spec::build_finger;
use super::*;
use crate::error::EnergyError;

#[test]
fn model_o_round_trips_through_json() {
    let m = HandModel::model_o();
    let text = m.to_json();
    let back = HandModel::from_json(&text).expect("own output parses");
    assert_eq!(back, m);
    assert_eq!(m.joint_count(), 6);
    let (lo, hi) = m.actuator_limits()[0];
    assert!(lo.abs() < 1e-15);
    // The URDF's ranges: proximal 0–3.0 rad, distal 0–1.24 rad.
    assert!((hi - (0.00635 * 3.0 + 0.008 * 1.24) / 0.0105).abs() < 1e-12);
}

#[test]
fn model_files_may_name_their_rule_and_refuse_contradictory_parts() {
    let mut spec = HandModel::model_o().spec().clone();
    spec.rule = Some(crate::rule::ValidityRule::paper());
    let m = spec.build().expect("valid");
    let back = HandModel::from_json(&m.to_json()).expect("round trip");
    assert_eq!(back.rule(), Some(crate::rule::ValidityRule::paper()));
    let contradictory = m.to_json().replace(
        r#""tension_at_steps": false"#,
        r#""tension_at_steps": true"#,
    );
    assert_ne!(contradictory, m.to_json());
    match HandModel::from_json(&contradictory) {
        Err(EnergyError::ModelFile { field, message }) => {
            assert_eq!(field.as_deref(), Some("rule"));
            assert!(message.contains("contradictory"), "{message}");
        }
        other => panic!("expected a model file error, got {other:?}"),
    }
    let unknown = m
        .to_json()
        .replace(r#""name": "paper""#, r#""name": "strict""#);
    assert!(matches!(
        HandModel::from_json(&unknown),
        Err(EnergyError::ModelFile { field: Some(f), .. }) if f == "rule"
    ));
    assert_eq!(HandModel::model_o().rule(), None);
}

#[test]
fn bad_fields_are_named() {
    let mut spec = HandModel::model_o().spec().clone();
    spec.fingers[1].joints[0].stiffness = -1.0;
    assert_eq!(
        spec.build().unwrap_err(),
        EnergyError::InvalidModel {
            field: "fingers[1].joints[0].stiffness".into(),
            value: -1.0,
            reason: "must be finite and positive"
        }
    );
    let mut spec = HandModel::model_o().spec().clone();
    spec.fingers[2].joints[1].upper = -1.0;
    assert_eq!(
        spec.build().unwrap_err(),
        EnergyError::InvalidModel {
            field: "fingers[2].joints[1].upper".into(),
            value: -1.0,
            reason: "must be greater than lower"
        }
    );
    let mut spec = HandModel::model_o().spec().clone();
    spec.fingers.pop();
    assert_eq!(
        spec.build().unwrap_err(),
        EnergyError::InvalidModel {
            field: "fingers".into(),
            value: 2.0,
            reason: "a hand needs at least three fingers (one per contact of the grasp frame)"
        }
    );
    let mut spec = HandModel::model_o().spec().clone();
    spec.fingers[0].joints.clear();
    assert_eq!(
        spec.build().unwrap_err(),
        EnergyError::InvalidModel {
            field: "fingers[0].joints".into(),
            value: 0.0,
            reason: "a finger needs at least one joint"
        }
    );
}

/// The Model O's fingers and a fourth (a copy of the thumb moved to the palm's −y edge),
/// reordered as [+x finger, thumb, extra, −x finger] so that `holding = [1, 0, 3]` is
/// still physically the Model O.
fn four_fingers() -> HandSpec {
    let o = HandModel::model_o().spec().clone();
    let mut extra = o.fingers[0].clone();
    extra.base = [0.0, -0.045, 0.021];
    extra.closing_azimuth = std::f64::consts::FRAC_PI_2;
    HandSpec::new("Model O with an idle fourth finger")
        .finger(o.fingers[1].clone())
        .finger(o.fingers[0].clone())
        .finger(extra)
        .finger(o.fingers[2].clone())
        .holding([1, 0, 3])
}

#[test]
fn holding_fingers_are_the_solver_fingers() {
    let o = HandModel::model_o();
    assert_eq!(o.holding(), [0, 1, 2]);
    assert!(o.idle_fingers().is_empty());
    assert_eq!(o.spec().holding, None);
    let spec = four_fingers();
    let m = spec.build().expect("valid four-finger hand");
    assert_eq!(m.holding(), [1, 0, 3]);
    assert_eq!(m.fingers(), o.fingers());
    assert_eq!(m.idle_fingers().len(), 1);
    assert_eq!(
        m.idle_fingers()[0],
        build_finger(2, &spec.fingers[2]).expect("valid")
    );
    assert_eq!(m.offsets, o.offsets);
    assert_eq!(m.joint_count(), 6);
    assert_eq!(m.spec(), &spec);
    // The file form keeps every finger and `holding`; a three-finger file has no `holding`.
    let text = m.to_json();
    assert!(text.contains("\"holding\""), "{text}");
    assert!(!o.to_json().contains("holding"));
    let back = HandModel::from_json(&text).expect("own output parses");
    assert_eq!(back, m);
    let via_serde: HandModel =
        serde_json::from_str(&serde_json::to_string(&m).expect("ser")).expect("serde round trip");
    assert_eq!(via_serde, m);
    // Scaling keeps the holding fingers.
    let s = m.scaled(Scale::default()).expect("unit scale");
    assert_eq!(s, m);
    // Any three of four fingers, in any order.
    let m = four_fingers().holding([3, 2, 0]).build().expect("valid");
    assert_eq!(m.holding(), [3, 2, 0]);
    assert_eq!(m.idle_fingers(), &[o.fingers()[0].clone()][..]);
}

#[test]
fn holding_errors_are_named() {
    let err = |spec: HandSpec| spec.build().unwrap_err();
    assert_eq!(
        err(four_fingers().holding([1, 4, 3])),
        EnergyError::InvalidModel {
            field: "holding[1]".into(),
            value: 4.0,
            reason: "must be the index of a finger (less than the number of fingers)"
        }
    );
    assert_eq!(
        err(four_fingers().holding([1, 0, 1])),
        EnergyError::InvalidModel {
            field: "holding[2]".into(),
            value: 1.0,
            reason: "must differ from the other holding fingers (one finger per contact)"
        }
    );
    // Four fingers need `holding`.
    let mut spec = four_fingers();
    spec.holding = None;
    assert_eq!(
        err(spec),
        EnergyError::InvalidModel {
            field: "fingers".into(),
            value: 4.0,
            reason: "a hand with more than three fingers must name the three holding the object in `holding`"
        }
    );
    // Two fingers with `holding` (which cannot name three of them): too few fingers first.
    let mut spec = HandModel::model_o().spec().clone().holding([0, 1, 2]);
    spec.fingers.pop();
    assert_eq!(
        err(spec),
        EnergyError::InvalidModel {
            field: "fingers".into(),
            value: 2.0,
            reason: "a hand needs at least three fingers (one per contact of the grasp frame)"
        }
    );
    // Idle fingers are validated too, named by their index in the spec.
    let mut spec = four_fingers();
    spec.fingers[2].joints[1].stiffness = f64::INFINITY;
    assert_eq!(
        err(spec),
        EnergyError::InvalidModel {
            field: "fingers[2].joints[1].stiffness".into(),
            value: f64::INFINITY,
            reason: "must be finite and positive"
        }
    );
    // An explicit `holding` on three fingers may reorder them.
    let m = HandModel::model_o()
        .spec()
        .clone()
        .holding([2, 0, 1])
        .build()
        .expect("valid");
    assert_eq!(m.fingers()[0], HandModel::model_o().fingers()[2]);
    assert!(m.idle_fingers().is_empty());
}

#[test]
fn three_finger_files_without_holding_still_load() {
    // A model file written before `holding` existed (the Model O, compact).
    let joints = r#"[{"link_length": 0.062, "stiffness": 0.178, "pulley_radius": 0.00635,
        "lower": 0.0, "upper": 3.0, "nominal": 1.25},
        {"link_length": 0.0375, "stiffness": 0.49, "pulley_radius": 0.008,
        "lower": 0.0, "upper": 1.24, "nominal": 0.82}]"#;
    let o = HandModel::model_o();
    let tip = o.spec().fingers[0].tip_offset;
    let finger = |i: usize| {
        let f = &o.spec().fingers[i];
        format!(
            r#"{{"base": {:?}, "closing_azimuth": {:?}, "joints": {joints},
            "tip_offset": {:?}, "contact_normal_angle": {:?}, "actuator_radius": 0.0105}}"#,
            f.base, f.closing_azimuth, tip, f.contact_normal_angle
        )
    };
    let text = format!(
        r#"{{"name": "Yale OpenHand Model O", "fingers": [{}, {}, {}]}}"#,
        finger(0),
        finger(1),
        finger(2)
    );
    let m = HandModel::from_json(&text).expect("an old file loads");
    // Files written before `object_normals` existed keep the fingertip normals.
    let o = o.with_object_normals(false);
    assert_eq!(m, o);
    assert_eq!(m.holding(), [0, 1, 2]);
    assert_eq!(m.to_json(), o.to_json());
}

#[test]
fn malformed_files_name_the_field() {
    let text = HandModel::model_o()
        .to_json()
        .replace("\"actuator_radius\"", "\"actuator_radios\"");
    let err = HandModel::from_json(&text).unwrap_err();
    assert!(
        matches!(&err, EnergyError::ModelFile { field: Some(f), message } if f == "fingers[0].actuator_radios" && message.contains("unknown field")),
        "{err}"
    );
    let text = HandModel::model_o()
        .to_json()
        .replacen("0.178", "\"soft\"", 1);
    let err = HandModel::from_json(&text).unwrap_err();
    assert!(
        matches!(&err, EnergyError::ModelFile { field: Some(f), message } if f == "fingers[0].joints[0].stiffness" && message.contains("line")),
        "{err}"
    );
    // Values are validated on deserialisation through serde too.
    let text = HandModel::model_o().to_json().replacen("0.178", "0.0", 1);
    let err = serde_json::from_str::<HandModel>(&text).unwrap_err();
    assert!(
        err.to_string().contains("fingers[0].joints[0].stiffness"),
        "{err}"
    );
}

#[test]
fn finger_planes_are_a_parameter() {
    let aimed = HandModel::model_o();
    // The thumb at (0, 40) mm closes towards −y, i.e. the palm centre.
    let x = aimed.fingers()[0].x_axis;
    assert!((x - Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-15);
    let half = std::f64::consts::FRAC_PI_2;
    let parallel = HandModel::model_o_with_planes([-half, half, half]).expect("finite");
    assert!((parallel.fingers()[1].x_axis - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-15);
    assert!(matches!(
        HandModel::model_o_with_planes([0.0, f64::NAN, 0.0]).unwrap_err(),
        EnergyError::InvalidModel { field, reason: "must be finite", .. } if field == "fingers[1].closing_azimuth"
    ));
}

#[test]
fn scaling_changes_the_plant() {
    let m = HandModel::model_o();
    let s = m
        .scaled(Scale {
            stiffness: 2.0,
            length: 1.1,
            pulley: 0.9,
        })
        .expect("valid factors");
    assert!((s.fingers[0].joints[0].stiffness - 0.356).abs() < 1e-15);
    assert!((s.fingers[0].joints[0].link_length - 0.062 * 1.1).abs() < 1e-15);
    assert_eq!(
        m.scaled(Scale {
            stiffness: 0.0,
            ..Scale::default()
        })
        .unwrap_err(),
        EnergyError::InvalidParameter {
            name: "scale.stiffness",
            value: 0.0,
            reason: "a scale factor must be finite and positive"
        }
    );
}
