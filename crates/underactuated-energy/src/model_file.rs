//! Reading model files: JSON into a [`HandSpec`], with errors that name the offending field.
//!
//! serde's own messages name a missing or unknown field but not where a value has the wrong type
//! ("invalid type: string, expected f64 at line 12 column 25"). When serde refuses a
//! syntactically valid file, the file is walked as a JSON value against the schema to find the
//! first bad field and report its path, e.g. `fingers[1].joints[0].stiffness`.

use serde_json::Value;

use crate::error::{EnergyError, Result};
use crate::model::HandSpec;

/// How a field of the schema is typed.
#[derive(Clone, Copy)]
enum Kind {
    Number,
    OptionalNumber,
    String,
    Numbers(usize),
    /// `null` or an array of this many non-negative integers (finger indices).
    OptionalIndices(usize),
    Bool,
}

const HAND_FIELDS: [(&str, bool); 5] = [
    ("name", false),
    ("fingers", true),
    ("holding", false),
    ("object_normals", false),
    ("rule", false),
];
const FINGER_FIELDS: [(&str, Kind, bool); 6] = [
    ("base", Kind::Numbers(3), true),
    ("closing_azimuth", Kind::Number, true),
    ("tip_offset", Kind::Numbers(2), false),
    ("contact_normal_angle", Kind::Number, false),
    ("actuator_radius", Kind::Number, true),
    ("tendon_stiffness", Kind::OptionalNumber, false),
];
const JOINT_FIELDS: [(&str, Kind, bool); 7] = [
    ("link_length", Kind::Number, true),
    ("stiffness", Kind::Number, true),
    ("rest_angle", Kind::Number, false),
    ("pulley_radius", Kind::Number, true),
    ("lower", Kind::Number, true),
    ("upper", Kind::Number, true),
    ("nominal", Kind::OptionalNumber, false),
];

/// Parses a model file.
pub(crate) fn parse(text: &str) -> Result<HandSpec> {
    match serde_json::from_str::<HandSpec>(text) {
        Ok(spec) => Ok(spec),
        Err(e) => {
            let located = serde_json::from_str::<Value>(text)
                .ok()
                .and_then(|v| first_problem(&v));
            Err(match located {
                Some((field, problem)) => EnergyError::ModelFile {
                    field: Some(field),
                    message: format!("{problem} ({e})"),
                },
                None => EnergyError::ModelFile {
                    field: None,
                    message: e.to_string(),
                },
            })
        }
    }
}

fn first_problem(v: &Value) -> Option<(String, String)> {
    let Value::Object(root) = v else {
        return Some(("(root)".into(), "must be an object".into()));
    };
    for key in root.keys() {
        if !HAND_FIELDS.iter().any(|(k, _)| k == key) {
            return Some((key.clone(), "unknown field".into()));
        }
    }
    if let Some(name) = root.get("name") {
        if let Some(p) = check(name, Kind::String) {
            return Some(("name".into(), p));
        }
    }
    if let Some(holding) = root.get("holding") {
        if let Some(p) = check(holding, Kind::OptionalIndices(3)) {
            return Some(("holding".into(), p));
        }
    }
    if let Some(object_normals) = root.get("object_normals") {
        if let Some(p) = check(object_normals, Kind::Bool) {
            return Some(("object_normals".into(), p));
        }
    }
    if let Some(rule) = root.get("rule") {
        if !rule.is_null() {
            if let Err(e) = serde_json::from_value::<crate::rule::ValidityRule>(rule.clone()) {
                return Some(("rule".into(), e.to_string()));
            }
        }
    }
    let Some(fingers) = root.get("fingers") else {
        return Some(("fingers".into(), "missing field".into()));
    };
    let Value::Array(fingers) = fingers else {
        return Some(("fingers".into(), "must be an array".into()));
    };
    for (i, f) in fingers.iter().enumerate() {
        let path = format!("fingers[{i}]");
        let Value::Object(f) = f else {
            return Some((path, "must be an object".into()));
        };
        if let Some(p) = check_object(f, &path, &FINGER_FIELDS, &["joints"]) {
            return Some(p);
        }
        let Some(joints) = f.get("joints") else {
            return Some((format!("{path}.joints"), "missing field".into()));
        };
        let Value::Array(joints) = joints else {
            return Some((format!("{path}.joints"), "must be an array".into()));
        };
        for (j, joint) in joints.iter().enumerate() {
            let jpath = format!("{path}.joints[{j}]");
            let Value::Object(joint) = joint else {
                return Some((jpath, "must be an object".into()));
            };
            if let Some(p) = check_object(joint, &jpath, &JOINT_FIELDS, &[]) {
                return Some(p);
            }
        }
    }
    None
}

fn check_object(
    obj: &serde_json::Map<String, Value>,
    path: &str,
    fields: &[(&str, Kind, bool)],
    other: &[&str],
) -> Option<(String, String)> {
    for key in obj.keys() {
        if !fields.iter().any(|(k, _, _)| k == key) && !other.contains(&key.as_str()) {
            return Some((format!("{path}.{key}"), "unknown field".into()));
        }
    }
    for (key, kind, required) in fields {
        match obj.get(*key) {
            None if *required => return Some((format!("{path}.{key}"), "missing field".into())),
            None => {}
            Some(v) => {
                if let Some(p) = check(v, *kind) {
                    return Some((format!("{path}.{key}"), p));
                }
            }
        }
    }
    None
}

fn check(v: &Value, kind: Kind) -> Option<String> {
    match kind {
        Kind::Number if !v.is_number() => Some("must be a number".into()),
        Kind::OptionalNumber if !(v.is_number() || v.is_null()) => {
            Some("must be a number or null".into())
        }
        Kind::String if !v.is_string() => Some("must be a string".into()),
        Kind::Bool if !v.is_boolean() => Some("must be true or false".into()),
        Kind::Numbers(n) => match v {
            Value::Array(items) if items.len() == n && items.iter().all(Value::is_number) => None,
            _ => Some(format!("must be an array of {n} numbers")),
        },
        Kind::OptionalIndices(n) => match v {
            Value::Null => None,
            Value::Array(items) if items.len() == n && items.iter().all(Value::is_u64) => None,
            _ => Some(format!(
                "must be null or an array of {n} finger indices (non-negative integers)"
            )),
        },
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::HandModel;

    fn field_of(text: &str) -> Option<String> {
        match parse(text).unwrap_err() {
            EnergyError::ModelFile { field, .. } => field,
            other => panic!("unexpected {other:?}"),
        }
    }

    #[test]
    fn wrong_types_name_their_field() {
        let good = HandModel::model_o().to_json();
        let text = good.replacen("0.178", "\"soft\"", 1);
        assert_eq!(
            field_of(&text).as_deref(),
            Some("fingers[0].joints[0].stiffness")
        );
        let text = good.replacen("\"actuator_radius\"", "\"actuator_radios\"", 1);
        assert_eq!(
            field_of(&text).as_deref(),
            Some("fingers[0].actuator_radios")
        );
        let text = good.replacen("\"closing_azimuth\"", "\"azimuth\"", 1);
        assert_eq!(field_of(&text).as_deref(), Some("fingers[0].azimuth"));
        let text = good.replacen("\"base\": [", "\"base\": [1.0, ", 1);
        assert_eq!(field_of(&text).as_deref(), Some("fingers[0].base"));
        assert_eq!(field_of("{\"name\": \"x\"}").as_deref(), Some("fingers"));
        assert_eq!(field_of("[1, 2]").as_deref(), Some("(root)"));
        // `holding` is three finger indices.
        for bad in ["[0, 1]", "[0, 1, -2]", "[0, 1.5, 2]", "\"all\""] {
            let text = good.replacen(
                "\"fingers\"",
                &format!("\"holding\": {bad}, \"fingers\""),
                1,
            );
            assert!(
                matches!(parse(&text).unwrap_err(), EnergyError::ModelFile { field: Some(f), message }
                    if f == "holding" && message.starts_with("must be null or an array of 3 finger indices")),
                "{bad}"
            );
        }
        let text = good.replacen("\"fingers\"", "\"holding\": null, \"fingers\"", 1);
        assert_eq!(parse(&text).expect("null is no holding").holding, None);
        let text = good.replacen("\"fingers\"", "\"holding\": [2, 0, 1], \"fingers\"", 1);
        assert_eq!(parse(&text).expect("indices").holding, Some([2, 0, 1]));
        // Malformed JSON has no field to name; serde's message gives the line and column.
        assert!(matches!(
            parse("{\"fingers\": [").unwrap_err(),
            EnergyError::ModelFile { field: None, message } if message.contains("line 1")
        ));
    }
}
