//! Rigs: the cameras, their intrinsics and extrinsics (camera → palm frame), and the tags' sizes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde_json::{Value, json};

use crate::camera::CameraModel;
use crate::doc::{self, Node};
use crate::error::{Result, TagError, io_err};
use crate::family::TagFamily;
use crate::intrinsics;

/// One camera of a rig.
#[derive(Debug, Clone, PartialEq)]
pub struct RigCamera {
    /// Its name (and the sub-directory of its frames in an image directory).
    pub name: String,
    /// Its intrinsics.
    pub model: CameraModel,
    /// Camera frame → palm frame (the camera's pose in the palm frame).
    pub camera_to_palm: Isometry3<f64>,
    /// Where its intrinsics came from, if from a file (kept when the rig is written back).
    pub intrinsics_file: Option<PathBuf>,
}

/// The sizes of the tags (the black square's edge, m), per ID with a default.
#[derive(Debug, Clone, PartialEq)]
pub struct TagSizes {
    default: Option<f64>,
    by_id: BTreeMap<u32, f64>,
}

impl TagSizes {
    /// Sizes with an optional default and per-ID sizes.
    ///
    /// # Errors
    /// [`TagError::TagSize`] for a non-positive or non-finite size, [`TagError::UnknownTag`] for
    /// an ID outside tag36h11.
    pub fn new(default: Option<f64>, by_id: BTreeMap<u32, f64>) -> Result<Self> {
        for (&id, &size) in by_id.iter().chain(default.as_ref().map(|d| (&u32::MAX, d))) {
            if !(size.is_finite() && size > 0.0 && size < 10.0) {
                return Err(TagError::TagSize { id, size });
            }
            if id != u32::MAX {
                TagFamily::Tag36h11.check(id)?;
            }
        }
        Ok(Self { default, by_id })
    }

    /// The size of tag `id`, if known.
    #[must_use]
    pub fn get(&self, id: u32) -> Option<f64> {
        self.by_id.get(&id).copied().or(self.default)
    }

    /// The per-ID sizes.
    #[must_use]
    pub fn by_id(&self) -> &BTreeMap<u32, f64> {
        &self.by_id
    }

    /// The default size.
    #[must_use]
    pub fn default_size(&self) -> Option<f64> {
        self.default
    }
}

/// A calibrated multi-camera rig.
#[derive(Debug, Clone, PartialEq)]
pub struct Rig {
    cameras: Vec<RigCamera>,
    tags: TagSizes,
    family: TagFamily,
}

impl Rig {
    /// A rig of `cameras` (unique names, at least one) and tag sizes.
    ///
    /// # Errors
    /// [`TagError::Field`] for no camera or a repeated name.
    pub fn new(cameras: Vec<RigCamera>, tags: TagSizes) -> Result<Self> {
        if cameras.is_empty() {
            return Err(TagError::Field {
                file: "rig".into(),
                field: "cameras".into(),
                reason: "no camera".into(),
            });
        }
        for (i, c) in cameras.iter().enumerate() {
            if cameras[..i].iter().any(|d| d.name == c.name) {
                return Err(TagError::Field {
                    file: "rig".into(),
                    field: format!("cameras[{i}].name"),
                    reason: format!("camera name `{}` used twice", c.name),
                });
            }
        }
        Ok(Self {
            cameras,
            tags,
            family: TagFamily::Tag36h11,
        })
    }

    /// The cameras.
    #[must_use]
    pub fn cameras(&self) -> &[RigCamera] {
        &self.cameras
    }

    /// The cameras, mutable (rig calibration sets their extrinsics).
    pub fn cameras_mut(&mut self) -> &mut [RigCamera] {
        &mut self.cameras
    }

    /// The tags' sizes.
    #[must_use]
    pub fn tags(&self) -> &TagSizes {
        &self.tags
    }

    /// The tag family.
    #[must_use]
    pub fn family(&self) -> TagFamily {
        self.family
    }

    /// Reads a rig file (YAML, or JSON by its `.json` extension):
    ///
    /// ```yaml
    /// family: tag36h11            # optional, the only family
    /// tags:
    ///   default_size: 0.03        # m, optional
    ///   sizes: {0: 0.03, 1: 0.015, 2: 0.015, 3: 0.015}
    /// cameras:
    ///   - name: cam0
    ///     intrinsics: cam0.yaml   # ROS camera_info or OpenCV YAML, relative to this file
    ///     camera_to_palm:         # the camera's pose in the palm frame
    ///       translation: [0.0, 0.0, 0.4]               # m
    ///       quaternion_wxyz: [0.0, 1.0, 0.0, 0.0]      # or rotation_vector: [rx, ry, rz] (rad)
    /// ```
    ///
    /// `intrinsics` may also be a mapping with the intrinsics file's fields inline.
    ///
    /// # Errors
    /// [`TagError::Io`] and [`TagError::Parse`] for the rig or an intrinsics file,
    /// [`TagError::Field`] naming a missing or wrong-typed field, [`TagError::DuplicateTag`],
    /// [`TagError::TagSize`], [`TagError::Intrinsics`].
    pub fn load(path: &Path) -> Result<Self> {
        let v = doc::load(path)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Self::from_value(&path.display().to_string(), &v, dir)
    }

    /// As [`Rig::load`] from parsed text; intrinsics paths are relative to `dir`.
    ///
    /// # Errors
    /// As [`Rig::load`].
    pub fn parse(text: &str, file: &str, dir: &Path) -> Result<Self> {
        let v = doc::parse(text, file)?;
        Self::from_value(file, &v, dir)
    }

    fn from_value(file: &str, v: &Value, dir: &Path) -> Result<Self> {
        let root = doc::root(file, v);
        if let Some(f) = root.opt("family") {
            let name = f.str()?;
            if name != "tag36h11" {
                return Err(f.err(format!("family `{name}` is not supported (tag36h11)")));
            }
        }
        let tags = match root.opt("tags") {
            Some(t) => parse_sizes(&t)?,
            None => TagSizes::new(None, BTreeMap::new())?,
        };
        let mut cameras = Vec::new();
        for c in root.key("cameras")?.array()? {
            let name = c.key("name")?.str()?.to_owned();
            let intr = c.key("intrinsics")?;
            let (model, intrinsics_file) = if let Ok(p) = intr.str() {
                let full = dir.join(p);
                (CameraModel::load(&full)?, Some(PathBuf::from(p)))
            } else if intr.v.is_object() {
                (intrinsics::from_node(&intr)?, None)
            } else {
                return Err(intr.err("expected a file name or a mapping of intrinsics"));
            };
            let camera_to_palm = parse_pose(&c.key("camera_to_palm")?)?;
            cameras.push(RigCamera {
                name,
                model,
                camera_to_palm,
                intrinsics_file,
            });
        }
        Self::new(cameras, tags).map_err(|e| match e {
            TagError::Field { field, reason, .. } => TagError::Field {
                file: file.to_owned(),
                field,
                reason,
            },
            other => other,
        })
    }

    /// The rig as a JSON tree (the file format of [`Rig::load`]); cameras whose intrinsics came
    /// from a file keep its name, the others are written inline.
    #[must_use]
    pub fn to_value(&self) -> Value {
        let cams: Vec<Value> = self
            .cameras
            .iter()
            .map(|c| {
                let intr = match &c.intrinsics_file {
                    Some(p) => Value::String(p.display().to_string()),
                    None => {
                        let [fx, fy] = c.model.focal();
                        let [cx, cy] = c.model.principal();
                        json!({"image_width": c.model.width(), "image_height": c.model.height(),
                            "camera_matrix": [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
                            "distortion_coefficients": c.model.distortion()})
                    }
                };
                json!({"name": c.name, "intrinsics": intr, "camera_to_palm": pose_value(&c.camera_to_palm)})
            })
            .collect();
        let sizes: serde_json::Map<String, Value> = self
            .tags
            .by_id
            .iter()
            .map(|(k, v)| (k.to_string(), json!(v)))
            .collect();
        let mut tags = serde_json::Map::new();
        if let Some(d) = self.tags.default {
            tags.insert("default_size".into(), json!(d));
        }
        tags.insert("sizes".into(), Value::Object(sizes));
        json!({"family": self.family.name(), "tags": tags, "cameras": cams})
    }

    /// Writes the rig file: JSON for a `.json` path, YAML otherwise.
    ///
    /// # Errors
    /// [`TagError::Io`].
    pub fn save(&self, path: &Path) -> Result<()> {
        let v = self.to_value();
        let text = if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"))
        {
            serde_json::to_string_pretty(&v).unwrap_or_default()
        } else {
            doc::to_yaml(&v)
        };
        std::fs::write(path, text).map_err(io_err(path))
    }
}

fn parse_sizes(t: &Node<'_>) -> Result<TagSizes> {
    let default = t.opt("default_size").map(|d| d.f64()).transpose()?;
    let mut by_id = BTreeMap::new();
    if let Some(s) = t.opt("sizes") {
        for (k, v) in s.entries()? {
            let id: u32 = k
                .trim()
                .parse()
                .map_err(|_| v.err(format!("tag ID `{k}` is not a number")))?;
            if by_id.insert(id, v.f64()?).is_some() {
                return Err(TagError::DuplicateTag {
                    id,
                    context: format!("{}: {}", t.file, t.path),
                });
            }
        }
    }
    TagSizes::new(default, by_id)
}

/// Reads `{translation: [x, y, z], quaternion_wxyz: [w, x, y, z] | rotation_vector: [rx, ry, rz]}`.
pub(crate) fn parse_pose(n: &Node<'_>) -> Result<Isometry3<f64>> {
    let t = n.key("translation")?.f64s(Some(3))?;
    let rot = if let Some(q) = n.opt("quaternion_wxyz") {
        let q4 = q.f64s(Some(4))?;
        let quat = Quaternion::new(q4[0], q4[1], q4[2], q4[3]);
        let norm = quat.norm();
        if !(norm > 0.5 && norm < 2.0) {
            return Err(q.err(format!("not a unit quaternion (norm {norm})")));
        }
        UnitQuaternion::from_quaternion(quat)
    } else if let Some(r) = n.opt("rotation_vector") {
        let r3 = r.f64s(Some(3))?;
        UnitQuaternion::from_scaled_axis(Vector3::new(r3[0], r3[1], r3[2]))
    } else {
        return Err(n.key("quaternion_wxyz").unwrap_err());
    };
    Ok(Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        rot,
    ))
}

/// A pose as `{translation, quaternion_wxyz}`.
pub(crate) fn pose_value(p: &Isometry3<f64>) -> Value {
    let q = p.rotation.quaternion();
    json!({"translation": [p.translation.x, p.translation.y, p.translation.z],
        "quaternion_wxyz": [q.w, q.i, q.j, q.k]})
}

#[cfg(test)]
mod tests {
    use super::*;

    const RIG: &str = "tags:
  default_size: 0.03
  sizes: {1: 0.015, 2: 0.015}
cameras:
  - name: a
    intrinsics: {image_width: 1280, image_height: 720, camera_matrix: [900, 0, 640, 0, 900, 360, 0, 0, 1]}
    camera_to_palm: {translation: [0, 0, 0.4], quaternion_wxyz: [0, 1, 0, 0]}
  - name: b
    intrinsics: {image_width: 1280, image_height: 720, camera_matrix: [900, 0, 640, 0, 900, 360, 0, 0, 1],
      distortion_coefficients: [-0.1, 0.01, 0, 0, 0]}
    camera_to_palm: {translation: [0.1, 0, 0.4], rotation_vector: [3.0, 0, 0.3]}
";

    #[test]
    fn rig_reads_and_round_trips() {
        let rig = Rig::parse(RIG, "rig.yaml", Path::new(".")).unwrap();
        assert_eq!(rig.cameras().len(), 2);
        assert_eq!(rig.tags().get(1), Some(0.015));
        assert_eq!(rig.tags().get(7), Some(0.03));
        let y = doc::to_yaml(&rig.to_value());
        let back = Rig::parse(&y, "w.yaml", Path::new(".")).unwrap();
        for (a, b) in rig.cameras().iter().zip(back.cameras()) {
            assert_eq!(a.model, b.model);
            assert!(
                (a.camera_to_palm.translation.vector - b.camera_to_palm.translation.vector).norm()
                    < 1e-15
            );
            assert!(
                a.camera_to_palm
                    .rotation
                    .angle_to(&b.camera_to_palm.rotation)
                    < 1e-12
            );
        }
    }

    #[test]
    fn bad_rigs_are_named_errors() {
        let e = Rig::parse(
            &RIG.replace("translation: [0.1, 0, 0.4]", "translation: [0.1, 0]"),
            "r.yaml",
            Path::new("."),
        )
        .unwrap_err();
        assert!(
            matches!(&e, TagError::Field { field, .. } if field == "cameras[1].camera_to_palm.translation"),
            "{e}"
        );
        let e =
            Rig::parse(&RIG.replace("name: b", "name: a"), "r.yaml", Path::new(".")).unwrap_err();
        assert!(
            matches!(&e, TagError::Field { field, .. } if field == "cameras[1].name"),
            "{e}"
        );
        let e = Rig::parse(
            &RIG.replace("{1: 0.015, 2: 0.015}", "{1: 0.015, 1: 0.02}"),
            "r.yaml",
            Path::new("."),
        )
        .unwrap_err();
        assert!(
            matches!(
                &e,
                TagError::DuplicateTag { id: 1, .. } | TagError::Parse { .. }
            ),
            "{e}"
        );
        let e = Rig::parse(
            &RIG.replace(
                "[900, 0, 640, 0, 900, 360, 0, 0, 1]}",
                "[0, 0, 640, 0, 900, 360, 0, 0, 1]}",
            ),
            "r.yaml",
            Path::new("."),
        )
        .unwrap_err();
        assert!(
            matches!(
                e,
                TagError::Intrinsics {
                    parameter: "fx",
                    ..
                }
            ),
            "{e}"
        );
        let e = Rig::parse(
            &RIG.replace("intrinsics: {", "intrinsics: 7\n    x: {"),
            "r.yaml",
            Path::new("."),
        )
        .unwrap_err();
        assert!(
            matches!(&e, TagError::Field { field, .. } if field == "cameras[0].intrinsics"),
            "{e}"
        );
        let e = Rig::parse(&RIG.replace("intrinsics: {image_width: 1280, image_height: 720, camera_matrix: [900, 0, 640, 0, 900, 360, 0, 0, 1]}", "intrinsics: nofile.yaml"), "r.yaml", Path::new("/nonexistent")).unwrap_err();
        assert!(matches!(e, TagError::Io { .. }), "{e}");
    }
}
