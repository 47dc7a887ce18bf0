//! Per rig frame: detection in every camera (in regions of interest around the tags' last
//! corners, the whole frame on loss) and each tag's pose fused over the cameras that see it.

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Point2};
use serde::{Deserialize, Serialize};

use crate::detect::{Detection, Detector, DetectorConfig, Roi};
use crate::error::{Result, TagError};
use crate::image::GrayImage;
use crate::pose::{View, ippe_square, refine, reprojection_rms, view_angle};
use crate::rig::Rig;

/// The images of one rig frame, taken together: one per camera in the rig's order, and one
/// timestamp (s).
#[derive(Debug, Clone)]
pub struct RigFrame {
    /// When the frame was taken, s.
    pub timestamp: f64,
    /// One image per camera, in the rig's order.
    pub images: Vec<GrayImage>,
}

/// How tags are accepted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackConfig {
    /// The detector's parameters.
    pub detector: DetectorConfig,
    /// Cameras that must see a tag for its pose to count.
    pub min_cameras: usize,
    /// The largest accepted reprojection RMS of a fused pose, px.
    pub max_rms_px: f64,
    /// A view whose line of sight is further than this from the tag's normal is not used
    /// (grazing: its corners are poorly conditioned), rad.
    pub max_view_angle: f64,
    /// Search around each tag's last corners (margin below) rather than the whole frame.
    pub roi: bool,
    /// The margin of a region of interest around the last corners, in tag widths.
    pub roi_margin: f64,
    /// Tags wider than this (px) are searched for at quad decimation 2 in their region.
    pub roi_decimate_above_px: f64,
    /// A full-frame search every this many frames, to find tags that came into view (0: never).
    pub full_search_every: u32,
}

impl Default for TrackConfig {
    fn default() -> Self {
        Self {
            detector: DetectorConfig::default(),
            min_cameras: 1,
            max_rms_px: 1.5,
            max_view_angle: 75f64.to_radians(),
            roi: true,
            roi_margin: 0.3,
            roi_decimate_above_px: 90.0,
            full_search_every: 0,
        }
    }
}

impl TrackConfig {
    fn check(&self) -> Result<()> {
        let bad = |name, value: f64| {
            Err(TagError::Parameter {
                name,
                value,
                reason: "out of range",
            })
        };
        if self.min_cameras == 0 {
            return bad("min_cameras", 0.0);
        }
        if !(self.max_rms_px.is_finite() && self.max_rms_px > 0.0) {
            return bad("max_rms_px", self.max_rms_px);
        }
        if !(self.max_view_angle > 0.0 && self.max_view_angle <= std::f64::consts::FRAC_PI_2) {
            return bad("max_view_angle", self.max_view_angle);
        }
        if !(self.roi_margin.is_finite() && self.roi_margin >= 0.0) {
            return bad("roi_margin", self.roi_margin);
        }
        Ok(())
    }
}

/// A tag's pose in the palm frame, fused over the cameras that see it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TagEstimate {
    /// The tag's ID.
    pub id: u32,
    /// Tag frame → palm frame.
    pub tag_to_palm: Isometry3<f64>,
    /// The reprojection RMS over every corner in every camera used, px.
    pub rms_px: f64,
    /// The cameras used (indices into the rig).
    pub cameras: Vec<usize>,
}

/// Why a tag has no pose this frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, thiserror::Error)]
#[non_exhaustive]
pub enum TagRejection {
    /// Seen by fewer cameras than required.
    #[error("tag {id} seen by {seen} camera(s), {required} required")]
    TooFewCameras {
        /// The tag.
        id: u32,
        /// Cameras that saw it (at a usable angle).
        seen: usize,
        /// Cameras required.
        required: usize,
    },
    /// Seen only at grazing angles.
    #[error("tag {id} seen only at grazing angles ({angle_deg:.1}° > {limit_deg:.1}°)")]
    Grazing {
        /// The tag.
        id: u32,
        /// The smallest angle seen, degrees.
        angle_deg: f64,
        /// The limit, degrees.
        limit_deg: f64,
    },
    /// The fused pose does not fit the corners.
    #[error("tag {id}: reprojection RMS {rms_px:.3} px over the limit {limit_px:.3} px")]
    Rms {
        /// The tag.
        id: u32,
        /// The RMS, px.
        rms_px: f64,
        /// The limit, px.
        limit_px: f64,
    },
    /// No pose follows from the corners.
    #[error("tag {id}: {reason}")]
    Degenerate {
        /// The tag.
        id: u32,
        /// Why.
        reason: String,
    },
    /// Detected, but the rig gives no size for it.
    #[error("tag {id} has no size in the rig")]
    NoSize {
        /// The tag.
        id: u32,
    },
}

/// What one rig frame showed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameReport {
    /// The frame's timestamp, s.
    pub timestamp: f64,
    /// Each camera's detections.
    pub detections: Vec<Vec<Detection>>,
    /// The tags with a pose.
    pub tags: BTreeMap<u32, TagEstimate>,
    /// The tags detected but without a pose, and why.
    pub rejected: BTreeMap<u32, TagRejection>,
}

/// Tracks every tag of a rig's frames.
#[derive(Debug)]
pub struct RigTracker {
    rig: Rig,
    config: TrackConfig,
    detector: Detector,
    last: Vec<LastSeen>,
    frames: u64,
}

impl RigTracker {
    /// A tracker of `rig`'s frames.
    ///
    /// # Errors
    /// [`TagError::Parameter`] for a bad configuration; as [`Detector::new`].
    pub fn new(rig: Rig, config: TrackConfig) -> Result<Self> {
        config.check()?;
        let detector = Detector::new(rig.family(), config.detector)?;
        let n = rig.cameras().len();
        Ok(Self {
            rig,
            config,
            detector,
            last: vec![BTreeMap::new(); n],
            frames: 0,
        })
    }

    /// The rig.
    #[must_use]
    pub fn rig(&self) -> &Rig {
        &self.rig
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &TrackConfig {
        &self.config
    }

    /// Sets where tag `id` is expected in camera `camera` (its predicted corners): the next frame
    /// searches around them first. Out-of-range cameras are ignored.
    pub fn predict(&mut self, camera: usize, id: u32, corners: [Point2<f64>; 4]) {
        if let Some(m) = self.last.get_mut(camera) {
            m.insert(id, (corners, 0));
        }
    }

    /// Forgets the last corners (the next frame is searched whole).
    pub fn reset(&mut self) {
        self.last.iter_mut().for_each(BTreeMap::clear);
    }

    /// Checks a frame against the rig: one image per camera, each of its camera's size.
    ///
    /// # Errors
    /// [`TagError::FrameCount`], [`TagError::FrameSize`].
    pub fn check_frame(&self, frame: &RigFrame) -> Result<()> {
        let cams = self.rig.cameras();
        if frame.images.len() != cams.len() {
            return Err(TagError::FrameCount {
                expected: cams.len(),
                found: frame.images.len(),
            });
        }
        for (c, im) in cams.iter().zip(&frame.images) {
            if im.width() != c.model.width() || im.height() != c.model.height() {
                return Err(TagError::FrameSize {
                    camera: c.name.clone(),
                    width: c.model.width(),
                    height: c.model.height(),
                    found_width: im.width(),
                    found_height: im.height(),
                });
            }
        }
        Ok(())
    }

    /// Detects and fuses every tag in a rig frame.
    ///
    /// # Errors
    /// As [`RigTracker::check_frame`]. Tags without a pose are in the report's `rejected`.
    pub fn process(&mut self, frame: &RigFrame) -> Result<FrameReport> {
        let detections = self.detect(frame)?;
        Ok(self.fuse_detections(frame.timestamp, detections))
    }

    /// Detects the tags of a rig frame in every camera (around the last corners where known).
    ///
    /// # Errors
    /// As [`RigTracker::check_frame`].
    pub fn detect(&mut self, frame: &RigFrame) -> Result<Vec<Vec<Detection>>> {
        self.check_frame(frame)?;
        let full_now = self.config.full_search_every > 0
            && self.frames % u64::from(self.config.full_search_every) == 0;
        self.frames += 1;
        let mut detections = Vec::with_capacity(frame.images.len());
        for (ci, im) in frame.images.iter().enumerate() {
            detections.push(self.detect_camera(ci, im, full_now));
        }
        Ok(detections)
    }

    /// Fuses each tag's detections (one list per camera, in the rig's order) into its pose.
    #[must_use]
    pub fn fuse_detections(&self, timestamp: f64, detections: Vec<Vec<Detection>>) -> FrameReport {
        let mut ids: Vec<u32> = detections.iter().flatten().map(|d| d.id).collect();
        ids.sort_unstable();
        ids.dedup();
        let mut tags = BTreeMap::new();
        let mut rejected = BTreeMap::new();
        for id in ids {
            match self.fuse(id, &detections) {
                Ok(t) => {
                    tags.insert(id, t);
                }
                Err(r) => {
                    rejected.insert(id, r);
                }
            }
        }
        FrameReport {
            timestamp,
            detections,
            tags,
            rejected,
        }
    }

    fn detect_camera(&mut self, ci: usize, im: &GrayImage, full_now: bool) -> Vec<Detection> {
        let last = &self.last[ci];
        if !self.config.roi || last.is_empty() || full_now {
            let found = dedup(self.detector.detect(im));
            self.last[ci] = found.iter().map(|d| (d.id, (d.corners, 0))).collect();
            return found;
        }
        let mut found: Vec<Detection> = Vec::new();
        let base = self.config.detector.quad_decimate;
        for (corners, misses) in last.values() {
            // A tag lost for a few frames is looked for in a wider region.
            let margin = self.config.roi_margin * f64::from(1 + misses);
            let roi = roi_around(corners, margin, im.width(), im.height());
            // Quads of a large tag are found as well at half resolution (its corners are then
            // refined on the full image), at a quarter of the cost.
            let wide = extent(corners) > self.config.roi_decimate_above_px;
            let d = if wide { base.max(2.0) } else { base };
            // Both values passed the configuration's checks.
            let _ = self.detector.set_quad_decimate(d);
            found.extend(self.detector.detect_roi(im, roi));
        }
        let _ = self.detector.set_quad_decimate(base);
        let found = dedup(found);
        if found.is_empty() {
            // Everything lost: search the whole frame.
            let found = dedup(self.detector.detect(im));
            self.last[ci] = found.iter().map(|d| (d.id, (d.corners, 0))).collect();
            return found;
        }
        let mut next: BTreeMap<u32, ([Point2<f64>; 4], u32)> =
            found.iter().map(|d| (d.id, (d.corners, 0))).collect();
        for (id, (corners, misses)) in last {
            if !next.contains_key(id) && *misses < LOST_FRAMES {
                next.insert(*id, (*corners, misses + 1));
            }
        }
        self.last[ci] = next;
        found
    }

    /// Fuses tag `id` over every camera's detections.
    fn fuse(
        &self,
        id: u32,
        detections: &[Vec<Detection>],
    ) -> std::result::Result<TagEstimate, TagRejection> {
        let Some(size) = self.rig.tags().get(id) else {
            return Err(TagRejection::NoSize { id });
        };
        let cams = self.rig.cameras();
        let mut views = Vec::new();
        let mut used = Vec::new();
        let mut candidates = Vec::new();
        let mut min_angle = f64::INFINITY;
        let mut last_err = None;
        for (ci, dets) in detections.iter().enumerate() {
            let Some(d) = dets.iter().find(|d| d.id == id) else {
                continue;
            };
            let cam = &cams[ci];
            let sols = match ippe_square(&cam.model, &d.corners, size) {
                Ok(s) => s,
                Err(e) => {
                    last_err = Some(e.to_string());
                    continue;
                }
            };
            let angle = view_angle(&sols[0]);
            min_angle = min_angle.min(angle);
            if angle > self.config.max_view_angle {
                continue;
            }
            views.push(View {
                camera: &cam.model,
                palm_to_camera: cam.camera_to_palm.inverse(),
                corners: d.corners,
            });
            used.push(ci);
            for s in sols {
                candidates.push(cam.camera_to_palm * s);
            }
        }
        if views.is_empty()
            && let Some(reason) = last_err
            && !min_angle.is_finite()
        {
            return Err(TagRejection::Degenerate { id, reason });
        }
        if views.is_empty() && min_angle.is_finite() {
            return Err(TagRejection::Grazing {
                id,
                angle_deg: min_angle.to_degrees(),
                limit_deg: self.config.max_view_angle.to_degrees(),
            });
        }
        if views.len() < self.config.min_cameras {
            return Err(TagRejection::TooFewCameras {
                id,
                seen: views.len(),
                required: self.config.min_cameras,
            });
        }
        let init = candidates
            .iter()
            .filter_map(|c| reprojection_rms(&views, size, c).map(|e| (e, c)))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, c)| *c)
            .ok_or_else(|| TagRejection::Degenerate {
                id,
                reason: "no start pose in front of every camera".into(),
            })?;
        let (pose, rms) = refine(&views, size, &init).map_err(|e| TagRejection::Degenerate {
            id,
            reason: e.to_string(),
        })?;
        if rms.is_nan() || rms > self.config.max_rms_px {
            return Err(TagRejection::Rms {
                id,
                rms_px: rms,
                limit_px: self.config.max_rms_px,
            });
        }
        Ok(TagEstimate {
            id,
            tag_to_palm: pose,
            rms_px: rms,
            cameras: used,
        })
    }
}

/// Per camera: each tag's last corners and the frames since it was last seen.
type LastSeen = BTreeMap<u32, ([Point2<f64>; 4], u32)>;

/// Frames a lost tag is still searched for around its last corners (in a growing region).
const LOST_FRAMES: u32 = 3;

/// One detection per ID (the largest decision margin): a tag seen twice in one image (two ROIs,
/// or two printed copies) is kept once.
fn dedup(mut d: Vec<Detection>) -> Vec<Detection> {
    d.sort_by(|a, b| {
        a.id.cmp(&b.id)
            .then(b.decision_margin.total_cmp(&a.decision_margin))
    });
    d.dedup_by_key(|x| x.id);
    d
}

fn extent(c: &[Point2<f64>; 4]) -> f64 {
    let xs = c.iter().map(|p| p.x);
    let ys = c.iter().map(|p| p.y);
    let span = |v: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
        hi - lo
    };
    span(&mut xs.clone()).max(span(&mut ys.clone()))
}

fn roi_around(c: &[Point2<f64>; 4], margin: f64, w: u32, h: u32) -> Roi {
    let (mut x0, mut y0, mut x1, mut y1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for p in c {
        x0 = x0.min(p.x);
        y0 = y0.min(p.y);
        x1 = x1.max(p.x);
        y1 = y1.max(p.y);
    }
    let m = margin * (x1 - x0).max(y1 - y0) + 10.0;
    let cl = |v: f64, hi: u32| v.clamp(0.0, f64::from(hi)) as u32;
    let (ax, ay) = (cl(x0 - m, w), cl(y0 - m, h));
    let (bx, by) = (cl(x1 + m + 1.0, w), cl(y1 + m + 1.0, h));
    Roi {
        x: ax,
        y: ay,
        width: bx.saturating_sub(ax),
        height: by.saturating_sub(ay),
    }
}
