//! Camera intrinsics files: ROS `camera_info` YAML and OpenCV calibration YAML (FileStorage).

use std::path::Path;

use serde_json::{Value, json};

use crate::camera::CameraModel;
use crate::doc::{self, Node};
use crate::error::Result;

impl CameraModel {
    /// Reads a camera's intrinsics from a ROS `camera_info` YAML file (`image_width`,
    /// `image_height`, `camera_matrix.data`, `distortion_model: plumb_bob`,
    /// `distortion_coefficients.data`) or an OpenCV calibration file (`%YAML:1.0`, `image_width`,
    /// `image_height`, `camera_matrix: !!opencv-matrix`, `distortion_coefficients:
    /// !!opencv-matrix`), or the same fields as JSON.
    ///
    /// # Errors
    /// [`crate::TagError::Io`] or [`crate::TagError::Parse`] for an unreadable file,
    /// [`crate::TagError::Field`] naming a missing or wrong-typed field (a skewed camera matrix, a
    /// distortion model other than plumb bob), [`crate::TagError::Intrinsics`] for a non-positive
    /// focal length.
    pub fn load(path: &Path) -> Result<Self> {
        let v = doc::load(path)?;
        intrinsics_from_value(&path.display().to_string(), &v)
    }

    /// As [`CameraModel::load`], from the file's text (`file` names it in errors; a `.json` name
    /// or a leading `{` reads JSON).
    ///
    /// # Errors
    /// As [`CameraModel::load`].
    pub fn parse(text: &str, file: &str) -> Result<Self> {
        let v = doc::parse(text, file)?;
        intrinsics_from_value(file, &v)
    }

    /// The intrinsics as a ROS `camera_info` YAML document for the camera `name` (monocular:
    /// rectification I, projection `[K | 0]`); [`CameraModel::parse`] reads it back.
    #[must_use]
    pub fn to_ros_yaml(&self, name: &str) -> String {
        let [fx, fy] = self.focal();
        let [cx, cy] = self.principal();
        let v = json!({
            "image_width": self.width(),
            "image_height": self.height(),
            "camera_name": name,
            "camera_matrix": {"rows": 3, "cols": 3, "data": [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0]},
            "distortion_model": "plumb_bob",
            "distortion_coefficients": {"rows": 1, "cols": 5, "data": self.distortion()},
            "rectification_matrix": {"rows": 3, "cols": 3, "data": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]},
            "projection_matrix": {"rows": 3, "cols": 4, "data": [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0]},
        });
        doc::to_yaml(&v)
    }
}

fn first<'a>(n: &Node<'a>, keys: &[&str]) -> Result<Node<'a>> {
    keys.iter()
        .find_map(|k| n.opt(k))
        .map_or_else(|| Err(n.key(keys[0]).unwrap_err()), Ok)
}

pub(crate) fn intrinsics_from_value(file: &str, v: &Value) -> Result<CameraModel> {
    let root = doc::root(file, v);
    from_node(&root)
}

/// Reads intrinsics from a node (a file's root, or a rig's inline `intrinsics` mapping).
pub(crate) fn from_node(root: &Node<'_>) -> Result<CameraModel> {
    let width = first(root, &["image_width", "width"])?.u32()?;
    let height = first(root, &["image_height", "height"])?.u32()?;
    let k_node = first(root, &["camera_matrix", "cameraMatrix", "K"])?;
    let k_data = match k_node.opt("data") {
        Some(d) => d,
        None => k_node.clone(),
    };
    let k = k_data.f64s(Some(9))?;
    if k[1].abs() > 1e-9 * k[0].abs().max(1.0) {
        return Err(k_data.err(format!("skew {} is not supported (expected 0)", k[1])));
    }
    if k[3].abs() > 1e-12 || k[6].abs() > 1e-12 || k[7].abs() > 1e-12 || (k[8] - 1.0).abs() > 1e-12
    {
        return Err(k_data.err("not a camera matrix [fx 0 cx; 0 fy cy; 0 0 1]"));
    }
    if let Some(model) = root.opt("distortion_model") {
        let m = model.str()?;
        if !matches!(m, "plumb_bob" | "radtan" | "rational_polynomial") {
            return Err(model.err(format!(
                "distortion model `{m}` is not supported (plumb_bob)"
            )));
        }
    }
    let mut dist = [0.0; 5];
    if let Some(d_node) = ["distortion_coefficients", "distCoeffs", "dist_coeffs", "D"]
        .iter()
        .find_map(|k| root.opt(k))
    {
        let d_data = match d_node.opt("data") {
            Some(d) => d,
            None => d_node.clone(),
        };
        let d = d_data.f64s(None)?;
        if d.len() < 4 {
            return Err(d_data.err(format!("expected 4 or 5 coefficients, found {}", d.len())));
        }
        if d.iter().skip(5).any(|c| c.abs() > 0.0) {
            return Err(d_data
                .err("coefficients beyond k3 (rational or thin-prism models) are not supported"));
        }
        for (i, c) in d.iter().take(5).enumerate() {
            dist[i] = *c;
        }
    }
    CameraModel::new(width, height, [k[0], k[4]], [k[2], k[5]], dist)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::TagError;

    const ROS: &str = "image_width: 1280
image_height: 720
camera_name: cam0
camera_matrix:
  rows: 3
  cols: 3
  data: [905.1, 0, 641.2, 0, 903.4, 362.5, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.11, 0.062, 0.0011, -0.0007, 1e-05]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [905.1, 0, 641.2, 0, 0, 903.4, 362.5, 0, 0, 0, 1, 0]
";

    const OPENCV: &str = "%YAML:1.0
---
calibration_time: \"Tue 15 Dec 2026\"
image_width: 1280
image_height: 720
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 9.0510000000000002e+02, 0., 6.4120000000000005e+02, 0.,
       9.0340000000000003e+02, 3.6250000000000000e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -1.1000000000000000e-01, 6.2e-02, 1.1e-03, -7.0e-04, 1.0e-05 ]
avg_reprojection_error: 2.1e-01
";

    #[test]
    fn ros_and_opencv_files_agree() {
        let a = CameraModel::parse(ROS, "ros.yaml").unwrap();
        let b = CameraModel::parse(OPENCV, "cv.yaml").unwrap();
        assert_eq!(a.width(), 1280);
        assert!((a.focal()[0] - 905.1).abs() < 1e-12 && (a.focal()[1] - 903.4).abs() < 1e-12);
        assert!(
            (a.principal()[0] - 641.2).abs() < 1e-12 && (a.principal()[1] - 362.5).abs() < 1e-12
        );
        for (x, y) in a.distortion().iter().zip(b.distortion()) {
            assert!((x - y).abs() < 1e-15);
        }
        assert!((a.focal()[0] - b.focal()[0]).abs() < 1e-12);
        assert!((a.distortion()[4] - 1e-5).abs() < 1e-18);
    }

    #[test]
    fn written_ros_yaml_reads_back() {
        let a = CameraModel::parse(ROS, "ros.yaml").unwrap();
        let b = CameraModel::parse(&a.to_ros_yaml("cam0"), "w.yaml").unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn errors_name_the_field() {
        let e = CameraModel::parse(&ROS.replace("image_width: 1280\n", ""), "r.yaml").unwrap_err();
        assert!(
            matches!(&e, TagError::Field { field, .. } if field == "image_width"),
            "{e}"
        );
        let e = CameraModel::parse(&ROS.replace("[905.1, 0, 641.2", "[905.1, 0, x"), "r.yaml")
            .unwrap_err();
        assert!(
            matches!(&e, TagError::Field { field, .. } if field == "camera_matrix.data[2]"),
            "{e}"
        );
        let e = CameraModel::parse(
            &ROS.replace("[905.1, 0, 641.2", "[-905.1, 0, 641.2"),
            "r.yaml",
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
        let e = CameraModel::parse(&ROS.replace("plumb_bob", "equidistant"), "r.yaml").unwrap_err();
        assert!(
            matches!(&e, TagError::Field { field, .. } if field == "distortion_model"),
            "{e}"
        );
        let e = CameraModel::parse("image_width: [1\n", "r.yaml").unwrap_err();
        assert!(matches!(e, TagError::Parse { format: "YAML", .. }), "{e}");
    }
}
