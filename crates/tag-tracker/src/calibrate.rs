//! Rig calibration: each camera's extrinsics from tags fixed at known poses on the palm.

use std::path::Path;

use nalgebra::{Isometry3, Point2, Point3};
use serde::Serialize;
use serde_json::json;

use crate::detect::Detector;
use crate::doc;
use crate::error::{Result, TagError, io_err};
use crate::fuse::RigFrame;
use crate::pose::{ippe_square, refine_camera, tag_corners};
use crate::rig::{Rig, parse_pose, pose_value};

/// A calibration tag at a known pose in the palm frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BoardTag {
    /// The tag's ID.
    pub id: u32,
    /// Its size, m.
    pub size: f64,
    /// Tag frame → palm frame.
    pub tag_to_palm: Isometry3<f64>,
}

/// A calibration board: one tag or several, at known poses on the palm (distinct IDs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Board {
    tags: Vec<BoardTag>,
}

impl Board {
    /// A board of `tags`.
    ///
    /// # Errors
    /// [`TagError::DuplicateTag`], [`TagError::TagSize`], [`TagError::UnknownTag`], or
    /// [`TagError::Field`] for no tag.
    pub fn new(tags: Vec<BoardTag>) -> Result<Self> {
        if tags.is_empty() {
            return Err(TagError::Field {
                file: "board".into(),
                field: "tags".into(),
                reason: "no tag".into(),
            });
        }
        for (i, t) in tags.iter().enumerate() {
            crate::TagFamily::Tag36h11.check(t.id)?;
            if !(t.size.is_finite() && t.size > 0.0) {
                return Err(TagError::TagSize {
                    id: t.id,
                    size: t.size,
                });
            }
            if tags[..i].iter().any(|u| u.id == t.id) {
                return Err(TagError::DuplicateTag {
                    id: t.id,
                    context: "the calibration board".into(),
                });
            }
        }
        Ok(Self { tags })
    }

    /// The tags.
    #[must_use]
    pub fn tags(&self) -> &[BoardTag] {
        &self.tags
    }

    /// Reads a board file (YAML or JSON):
    ///
    /// ```yaml
    /// tags:
    ///   - id: 10
    ///     size: 0.05
    ///     tag_to_palm: {translation: [0, 0, 0.001], quaternion_wxyz: [1, 0, 0, 0]}
    /// ```
    ///
    /// # Errors
    /// [`TagError::Io`], [`TagError::Parse`], [`TagError::Field`] naming the field, and as
    /// [`Board::new`].
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(io_err(path))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// As [`Board::load`] from text.
    ///
    /// # Errors
    /// As [`Board::load`].
    pub fn parse(text: &str, file: &str) -> Result<Self> {
        let v = doc::parse(text, file)?;
        let root = doc::root(file, &v);
        let mut tags = Vec::new();
        for t in root.key("tags")?.array()? {
            tags.push(BoardTag {
                id: t.key("id")?.u32()?,
                size: t.key("size")?.f64()?,
                tag_to_palm: parse_pose(&t.key("tag_to_palm")?)?,
            });
        }
        Self::new(tags)
    }

    /// The board as YAML (the format of [`Board::load`]).
    #[must_use]
    pub fn to_yaml(&self) -> String {
        let tags: Vec<_> = self
            .tags
            .iter()
            .map(|t| json!({"id": t.id, "size": t.size, "tag_to_palm": pose_value(&t.tag_to_palm)}))
            .collect();
        doc::to_yaml(&json!({ "tags": tags }))
    }
}

/// One camera's calibrated extrinsics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CameraCalibration {
    /// The camera's name.
    pub camera: String,
    /// Camera frame → palm frame.
    pub camera_to_palm: Isometry3<f64>,
    /// The reprojection RMS over every board corner used, px.
    pub rms_px: f64,
    /// The corners used.
    pub corners: usize,
}

/// Finds every camera's extrinsics from the board's tags in `frames` (the board still; several
/// frames pool their corners) and writes them into `rig`.
///
/// # Errors
/// [`TagError::Calibration`] for a camera that sees no board tag or fits them worse than
/// `max_rms_px`; as [`RigFrame`] checks.
pub fn calibrate_rig(
    rig: &mut Rig,
    board: &Board,
    frames: &[RigFrame],
    detector: &mut Detector,
    max_rms_px: f64,
) -> Result<Vec<CameraCalibration>> {
    let n = rig.cameras().len();
    let mut pts: Vec<Vec<Point3<f64>>> = vec![Vec::new(); n];
    let mut pix: Vec<Vec<Point2<f64>>> = vec![Vec::new(); n];
    let mut starts: Vec<Vec<Isometry3<f64>>> = vec![Vec::new(); n];
    for f in frames {
        if f.images.len() != n {
            return Err(TagError::FrameCount {
                expected: n,
                found: f.images.len(),
            });
        }
        for (ci, im) in f.images.iter().enumerate() {
            let model = rig.cameras()[ci].model;
            if im.width() != model.width() || im.height() != model.height() {
                return Err(TagError::FrameSize {
                    camera: rig.cameras()[ci].name.clone(),
                    width: model.width(),
                    height: model.height(),
                    found_width: im.width(),
                    found_height: im.height(),
                });
            }
            for d in detector.detect(im) {
                let Some(bt) = board.tags.iter().find(|t| t.id == d.id) else {
                    continue;
                };
                for (o, c) in tag_corners(bt.size).iter().zip(&d.corners) {
                    pts[ci].push(bt.tag_to_palm * o);
                    pix[ci].push(*c);
                }
                if let Ok(sols) = ippe_square(&model, &d.corners, bt.size) {
                    for s in sols {
                        starts[ci].push(s * bt.tag_to_palm.inverse());
                    }
                }
            }
        }
    }
    let mut out = Vec::with_capacity(n);
    for ci in 0..n {
        let cam = &rig.cameras()[ci];
        let fail = |reason: String| TagError::Calibration {
            camera: cam.name.clone(),
            reason,
        };
        if pts[ci].is_empty() {
            return Err(fail("no tag of the board seen".into()));
        }
        let mut best: Option<(f64, Isometry3<f64>)> = None;
        for s in &starts[ci] {
            if let Ok((p, rms)) = refine_camera(&cam.model, &pts[ci], &pix[ci], s)
                && best.is_none_or(|b| rms < b.0)
            {
                best = Some((rms, p));
            }
        }
        let (rms, palm_to_cam) =
            best.ok_or_else(|| fail("no camera pose fits the board's corners".into()))?;
        if rms.is_nan() || rms > max_rms_px {
            return Err(fail(format!(
                "reprojection RMS {rms:.3} px over {max_rms_px} px"
            )));
        }
        out.push(CameraCalibration {
            camera: cam.name.clone(),
            camera_to_palm: palm_to_cam.inverse(),
            rms_px: rms,
            corners: pts[ci].len(),
        });
    }
    for (c, cal) in rig.cameras_mut().iter_mut().zip(&out) {
        c.camera_to_palm = cal.camera_to_palm;
    }
    Ok(out)
}
