//! Reading YAML and JSON files into one tree, with typed access that names the field's path.

use std::path::Path;

use serde_json::Value;

use crate::error::{Result, TagError, io_err};

/// Parses YAML (1.2, and OpenCV FileStorage's `%YAML:1.0` files, whose header and `!!opencv-matrix`
/// tags are accepted) or JSON (by the `.json` extension, or a first character `{`).
pub(crate) fn parse(text: &str, file: &str) -> Result<Value> {
    let trimmed = text.trim_start();
    if file.to_ascii_lowercase().ends_with(".json") || trimmed.starts_with('{') {
        return serde_json::from_str(text).map_err(|e| TagError::Parse {
            file: file.to_owned(),
            format: "JSON",
            reason: e.to_string(),
        });
    }
    // OpenCV writes `%YAML:1.0`, which YAML parsers reject (the directive has no colon).
    let body: String = text
        .lines()
        .map(|l| if l.starts_with("%YAML") { "" } else { l })
        .collect::<Vec<_>>()
        .join("\n");
    let docs = yaml_rust2::YamlLoader::load_from_str(&body).map_err(|e| TagError::Parse {
        file: file.to_owned(),
        format: "YAML",
        reason: e.to_string(),
    })?;
    let Some(first) = docs.into_iter().next() else {
        return Err(TagError::Parse {
            file: file.to_owned(),
            format: "YAML",
            reason: "empty document".into(),
        });
    };
    Ok(to_json(first))
}

/// Reads and parses a file.
pub(crate) fn load(path: &Path) -> Result<Value> {
    let text = std::fs::read_to_string(path).map_err(io_err(path))?;
    parse(&text, &path.display().to_string())
}

fn to_json(y: yaml_rust2::Yaml) -> Value {
    use yaml_rust2::Yaml;
    match y {
        Yaml::Real(s) => s
            .parse::<f64>()
            .ok()
            .and_then(serde_json::Number::from_f64)
            .map_or(Value::String(s), Value::Number),
        Yaml::Integer(i) => Value::Number(i.into()),
        Yaml::String(s) => Value::String(s),
        Yaml::Boolean(b) => Value::Bool(b),
        Yaml::Array(a) => Value::Array(a.into_iter().map(to_json).collect()),
        Yaml::Hash(h) => Value::Object(
            h.into_iter()
                .map(|(k, v)| {
                    let key = match k {
                        Yaml::String(s) | Yaml::Real(s) => s,
                        Yaml::Integer(i) => i.to_string(),
                        Yaml::Boolean(b) => b.to_string(),
                        _ => String::from("?"),
                    };
                    (key, to_json(v))
                })
                .collect(),
        ),
        _ => Value::Null,
    }
}

/// A node with an owned path (children of children).
#[derive(Debug, Clone)]
pub(crate) struct Node<'a> {
    pub(crate) file: &'a str,
    pub(crate) v: &'a Value,
    pub(crate) path: String,
}

/// The root node of a parsed file.
pub(crate) fn root<'a>(file: &'a str, v: &'a Value) -> Node<'a> {
    Node {
        file,
        v,
        path: String::new(),
    }
}

impl<'a> Node<'a> {
    pub(crate) fn err(&self, reason: impl Into<String>) -> TagError {
        TagError::Field {
            file: self.file.to_owned(),
            field: if self.path.is_empty() {
                "(top level)".into()
            } else {
                self.path.clone()
            },
            reason: reason.into(),
        }
    }

    fn child_path(&self, key: &str) -> String {
        if self.path.is_empty() {
            key.to_owned()
        } else {
            format!("{}.{key}", self.path)
        }
    }

    /// The member `key`, which must exist.
    pub(crate) fn key(&self, key: &str) -> Result<Node<'a>> {
        self.opt(key).ok_or_else(|| {
            Node {
                path: self.child_path(key),
                ..self.clone()
            }
            .err("missing")
        })
    }

    /// The member `key`, if present and not null.
    pub(crate) fn opt(&self, key: &str) -> Option<Node<'a>> {
        match self.v.get(key) {
            None | Some(Value::Null) => None,
            Some(v) => Some(Node {
                file: self.file,
                v,
                path: self.child_path(key),
            }),
        }
    }

    pub(crate) fn f64(&self) -> Result<f64> {
        let x = match self.v {
            Value::Number(n) => n.as_f64(),
            // Some YAML writers leave `1e-05` a string (YAML 1.1 needs a dot): accept it.
            Value::String(s) => s.trim().parse::<f64>().ok(),
            _ => None,
        };
        match x {
            Some(x) if x.is_finite() => Ok(x),
            Some(_) => Err(self.err("not a finite number")),
            None => Err(self.err(format!("expected a number, found {}", kind(self.v)))),
        }
    }

    pub(crate) fn u32(&self) -> Result<u32> {
        self.v
            .as_u64()
            .and_then(|u| u32::try_from(u).ok())
            .ok_or_else(|| {
                self.err(format!(
                    "expected a non-negative integer, found {}",
                    kind(self.v)
                ))
            })
    }

    pub(crate) fn str(&self) -> Result<&'a str> {
        self.v
            .as_str()
            .ok_or_else(|| self.err(format!("expected a string, found {}", kind(self.v))))
    }

    pub(crate) fn array(&self) -> Result<Vec<Node<'a>>> {
        let a = self
            .v
            .as_array()
            .ok_or_else(|| self.err(format!("expected a list, found {}", kind(self.v))))?;
        Ok(a.iter()
            .enumerate()
            .map(|(i, v)| Node {
                file: self.file,
                v,
                path: format!("{}[{i}]", self.path),
            })
            .collect())
    }

    pub(crate) fn entries(&self) -> Result<Vec<(&'a str, Node<'a>)>> {
        let m = self
            .v
            .as_object()
            .ok_or_else(|| self.err(format!("expected a mapping, found {}", kind(self.v))))?;
        Ok(m.iter()
            .map(|(k, v)| {
                (
                    k.as_str(),
                    Node {
                        file: self.file,
                        v,
                        path: self.child_path(k),
                    },
                )
            })
            .collect())
    }

    /// A list of numbers, of length `n` when given.
    pub(crate) fn f64s(&self, n: Option<usize>) -> Result<Vec<f64>> {
        let items = self.array()?;
        if let Some(n) = n
            && items.len() != n
        {
            return Err(self.err(format!("expected {n} numbers, found {}", items.len())));
        }
        items.iter().map(Node::f64).collect()
    }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "nothing",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "a list",
        Value::Object(_) => "a mapping",
    }
}

/// Formats an f64 so that every YAML parser reads it back as the same float (a dot in the
/// mantissa, `1.0e-5` rather than `1e-5`).
pub(crate) fn yaml_f64(x: f64) -> String {
    let s = format!("{x:?}");
    if let Some((m, e)) = s.split_once('e') {
        if m.contains('.') {
            s
        } else {
            format!("{m}.0e{e}")
        }
    } else {
        s
    }
}

/// Writes a JSON tree as block YAML.
pub(crate) fn to_yaml(v: &Value) -> String {
    let mut out = String::new();
    write_yaml(v, 0, &mut out);
    out
}

fn scalar(v: &Value) -> String {
    match v {
        Value::Null => "null".into(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) if !n.is_f64() => i.to_string(),
            (_, Some(f)) => yaml_f64(f),
            _ => n.to_string(),
        },
        Value::String(s) => serde_json::to_string(s).unwrap_or_default(),
        Value::Array(a) => {
            format!("[{}]", a.iter().map(scalar).collect::<Vec<_>>().join(", "))
        }
        Value::Object(_) => String::new(),
    }
}

fn is_flat(v: &Value) -> bool {
    match v {
        Value::Array(a) => a.iter().all(|x| !x.is_array() && !x.is_object()),
        Value::Object(_) => false,
        _ => true,
    }
}

fn write_yaml(v: &Value, indent: usize, out: &mut String) {
    let pad = " ".repeat(indent);
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                if is_flat(x) {
                    out.push_str(&format!("{pad}{k}: {}\n", scalar(x)));
                } else if x.as_array().is_some_and(Vec::is_empty)
                    || x.as_object().is_some_and(serde_json::Map::is_empty)
                {
                    out.push_str(&format!(
                        "{pad}{k}: {}\n",
                        if x.is_array() { "[]" } else { "{}" }
                    ));
                } else {
                    out.push_str(&format!("{pad}{k}:\n"));
                    write_yaml(x, indent + 2, out);
                }
            }
        }
        Value::Array(a) => {
            for x in a {
                if is_flat(x) {
                    out.push_str(&format!("{pad}- {}\n", scalar(x)));
                } else {
                    let mut inner = String::new();
                    write_yaml(x, indent + 2, &mut inner);
                    let inner = inner.trim_start().to_owned();
                    out.push_str(&format!("{pad}- {inner}"));
                }
            }
        }
        other => out.push_str(&format!("{pad}{}\n", scalar(other))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaml_round_trip_keeps_floats() {
        let v = serde_json::json!({"a": [1.0e-5, 2.5, -3.0], "b": {"c": "x", "d": 7},
            "e": [{"f": 1.5, "g": [1, 2]}, {"f": 2.5, "g": [3, 4]}]});
        let y = to_yaml(&v);
        let back = parse(&y, "t.yaml").unwrap();
        assert_eq!(back, v, "{y}");
    }

    #[test]
    fn missing_and_wrong_fields_are_named() {
        let v = parse("a:\n  b: [1, x]\n", "f.yaml").unwrap();
        let root = root("f.yaml", &v);
        let e = root.key("a").unwrap().key("c").unwrap_err();
        assert!(
            matches!(&e, TagError::Field { field, .. } if field == "a.c"),
            "{e}"
        );
        let e = root
            .key("a")
            .unwrap()
            .key("b")
            .unwrap()
            .f64s(None)
            .unwrap_err();
        assert!(
            matches!(&e, TagError::Field { field, .. } if field == "a.b[1]"),
            "{e}"
        );
    }

    #[test]
    fn string_exponent_is_a_number() {
        let v = parse("k: '1e-05'\n", "f.yaml").unwrap();
        let k = root("f", &v).key("k").unwrap().f64().unwrap();
        assert!((k - 1e-5).abs() < 1e-20);
    }
}
