//! Per rig frame: detection in every camera (in regions of interest around the tags' last
//! corners, the whole frame on loss) and each tag's pose fused over the cameras that see it.

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::{Isometry3, Point2};
use serde::{Deserialize, Serialize};

use crate::detect::{Detection, Detector, DetectorConfig};
use crate::error::{Result, TagError};
use crate::image::GrayImage;
use crate::pose::{
    View, corner_sigma_px, ippe_square, refine_weighted, reprojection_rms, view_angle,
};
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

/// How tags are searched for and accepted.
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
    /// A tag seen since the last reset but lost by every camera is searched for over the whole
    /// image of every camera, one of this many horizontal bands per camera and frame, so that it
    /// is found within this many frames of coming back into view (0: never).
    pub sweep_bands: u32,
    /// A view whose tag border scores below this ([`crate::Detection::border`]) is partly covered
    /// and not used: its corners are biased. The default 0.5 is measured
    /// (`examples/view_errors.rs`, 300 poses, seed 11): it drops 13 of 1598 whole views (0.8 %,
    /// the steepest) and 157 of the 170 decodes of tags with a disc over part of their border;
    /// of the 13 covered decodes it keeps, 4 give single-view poses more than 20° off, 2 of which
    /// the ambiguity test below passes too (0.6 keeps 9 and drops 26 whole views, with the same
    /// 2 past both tests).
    pub min_border: f32,
    /// A pose is ambiguous when the best pose more than 20° away from it (IPPE's other solution,
    /// refined) fits the corners within this factor of its (weighted) RMS; an ambiguous pose is
    /// reported only when the tag's pose of the last 3 frames picks one of the two (within 15°
    /// of it, the other at least twice as far), and that pose picks the branch near it even when
    /// the ratio is passed (a tag does not flip between frames). The default 2 is
    /// measured (`examples/view_errors.rs`): every whole single view whose better solution was
    /// the flipped one (4 of 1598, all at 74–76°) had a ratio below 1.6, and 1 % of the correct
    /// ones a ratio below 1.99.
    pub ambiguity_ratio: f64,
    /// Weight each view by its expected corner error ([`corner_sigma_px`]) rather than equally.
    pub weight_views: bool,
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
            sweep_bands: 3,
            min_border: 0.5,
            ambiguity_ratio: 2.0,
            weight_views: true,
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
        if self.sweep_bands > 64 {
            return bad("sweep_bands", f64::from(self.sweep_bands));
        }
        if !(self.min_border.is_finite() && self.min_border <= 1.0) {
            return bad("min_border", f64::from(self.min_border));
        }
        if !(self.ambiguity_ratio.is_finite() && self.ambiguity_ratio >= 1.0) {
            return bad("ambiguity_ratio", self.ambiguity_ratio);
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
    /// Every usable view of the tag has part of its border covered (its corners would be biased).
    #[error(
        "tag {id} partly covered in every view ({cameras} camera(s), border score {border:.2} < {limit:.2})"
    )]
    Occluded {
        /// The tag.
        id: u32,
        /// Cameras whose view was partly covered.
        cameras: usize,
        /// The best border score among them.
        border: f32,
        /// The least accepted score ([`TrackConfig::min_border`]).
        limit: f32,
    },
    /// Two poses fit the corners nearly equally well (IPPE's two solutions of a square, seen
    /// by one camera or at steep angles) and no recent pose of the tag picks one.
    #[error(
        "tag {id}: ambiguous pose, two poses {apart_deg:.0}° apart fit with RMS {rms_px:.3} and {alternative_rms_px:.3} px"
    )]
    Ambiguous {
        /// The tag.
        id: u32,
        /// The better pose's RMS, px.
        rms_px: f64,
        /// The other pose's RMS, px.
        alternative_rms_px: f64,
        /// The rotation between the two, degrees.
        apart_deg: f64,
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
///
/// Each camera searches regions of interest around its tags' last corners; a tag one camera
/// lost but another sees is searched for where the fused pose puts it; a tag every camera lost
/// is swept for over the whole images ([`TrackConfig::sweep_bands`]); a detection that touches
/// the edge of the region it was found in is searched for again in a region grown around it
/// (see `docs/tracking.md`).
#[derive(Debug)]
pub struct RigTracker {
    pub(crate) rig: Rig,
    pub(crate) config: TrackConfig,
    pub(crate) detector: Detector,
    /// Per camera: each tag's last corners and the frames since it was last seen.
    pub(crate) tracks: Vec<BTreeMap<u32, Track>>,
    /// The tags seen (or predicted) since the last reset.
    pub(crate) known: BTreeSet<u32>,
    /// Each tag's last accepted pose and the frame it was accepted in.
    pub(crate) poses: BTreeMap<u32, (Isometry3<f64>, u64)>,
    pub(crate) frames: u64,
    pub(crate) stats: SearchStats,
}

/// One camera's memory of one tag.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Track {
    pub(crate) corners: [Point2<f64>; 4],
    pub(crate) misses: u32,
}

/// Counts of the searches a [`RigTracker`] ran since it was made: what the search strategy
/// costs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct SearchStats {
    /// Rig frames detected.
    pub frames: u64,
    /// Regions searched around a tag's last corners.
    pub roi: u64,
    /// Regions searched where another camera's fused pose puts a tag.
    pub predicted: u64,
    /// Bands of the image searched for tags every camera lost.
    pub bands: u64,
    /// Pixels searched in those bands.
    pub band_pixels: u64,
    /// Whole images searched.
    pub full: u64,
    /// Detections that touched their region's edge and were searched for again around them.
    pub regrown: u64,
    /// Of those, the ones not found whole again (dropped).
    pub clipped_dropped: u64,
}

/// Frames a tag's pose is remembered to resolve an ambiguous pose.
const PRIOR_FRAMES: u64 = 3;
/// A remembered pose picks one of two ambiguous poses when that one is within this angle of it
/// and the other at least twice as far.
const PRIOR_MAX_ANGLE: f64 = 15.0 * std::f64::consts::PI / 180.0;
/// Poses further apart than this are the two branches of an ambiguity, not one minimum.
const BRANCH_ANGLE: f64 = 20.0 * std::f64::consts::PI / 180.0;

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
            tracks: vec![BTreeMap::new(); n],
            known: BTreeSet::new(),
            poses: BTreeMap::new(),
            frames: 0,
            stats: SearchStats::default(),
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

    /// The searches run so far.
    #[must_use]
    pub fn search_stats(&self) -> SearchStats {
        self.stats
    }

    /// Sets where tag `id` is expected in camera `camera` (its predicted corners): the next frame
    /// searches around them first. Out-of-range cameras are ignored.
    pub fn predict(&mut self, camera: usize, id: u32, corners: [Point2<f64>; 4]) {
        if let Some(m) = self.tracks.get_mut(camera) {
            m.insert(id, Track { corners, misses: 0 });
            self.known.insert(id);
        }
    }

    /// Forgets every tag (the next frame is searched whole).
    pub fn reset(&mut self) {
        self.tracks.iter_mut().for_each(BTreeMap::clear);
        self.known.clear();
        self.poses.clear();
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

    /// Fuses each tag's detections (one list per camera, in the rig's order) into its pose, and
    /// remembers the accepted poses (to resolve an ambiguous pose in the next frames).
    pub fn fuse_detections(
        &mut self,
        timestamp: f64,
        detections: Vec<Vec<Detection>>,
    ) -> FrameReport {
        let mut ids: Vec<u32> = detections.iter().flatten().map(|d| d.id).collect();
        ids.sort_unstable();
        ids.dedup();
        let mut tags = BTreeMap::new();
        let mut rejected = BTreeMap::new();
        for id in ids {
            match self.fuse(id, &detections) {
                Ok(t) => {
                    self.poses.insert(id, (t.tag_to_palm, self.frames));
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

    /// Fuses tag `id` over every camera's detections.
    pub(crate) fn fuse(
        &self,
        id: u32,
        detections: &[Vec<Detection>],
    ) -> std::result::Result<TagEstimate, TagRejection> {
        let Some(size) = self.rig.tags().get(id) else {
            return Err(TagRejection::NoSize { id });
        };
        let cams = self.rig.cameras();
        let mut views = Vec::new();
        let mut weights = Vec::new();
        let mut used = Vec::new();
        let mut candidates = Vec::new();
        let mut min_angle = f64::INFINITY;
        let mut last_err = None;
        let (mut covered, mut best_border) = (0usize, f32::NEG_INFINITY);
        for (ci, dets) in detections.iter().enumerate() {
            let Some(d) = dets.iter().find(|d| d.id == id) else {
                continue;
            };
            if d.border < self.config.min_border {
                covered += 1;
                best_border = best_border.max(d.border);
                continue;
            }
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
            weights.push(if self.config.weight_views {
                1.0 / corner_sigma_px(&d.corners)
            } else {
                1.0
            });
            used.push(ci);
            for s in sols {
                candidates.push(cam.camera_to_palm * s);
            }
        }
        if views.is_empty() {
            if covered > 0 {
                return Err(TagRejection::Occluded {
                    id,
                    cameras: covered,
                    border: best_border,
                    limit: self.config.min_border,
                });
            }
            if min_angle.is_finite() {
                return Err(TagRejection::Grazing {
                    id,
                    angle_deg: min_angle.to_degrees(),
                    limit_deg: self.config.max_view_angle.to_degrees(),
                });
            }
            return Err(TagRejection::Degenerate {
                id,
                reason: last_err.unwrap_or_else(|| "no usable view".into()),
            });
        }
        if views.len() < self.config.min_cameras {
            return Err(TagRejection::TooFewCameras {
                id,
                seen: views.len(),
                required: self.config.min_cameras,
            });
        }
        // Weights scale the residuals; normalised to a mean of 1 so the weighted RMS stays in px.
        let mean_w = weights.iter().sum::<f64>() / weights.len() as f64;
        weights.iter_mut().for_each(|w| *w /= mean_w);
        let degenerate = |e: TagError| TagRejection::Degenerate {
            id,
            reason: e.to_string(),
        };
        let score = |c: &Isometry3<f64>| weighted_rms(&views, &weights, size, c);
        let mut scored: Vec<(f64, Isometry3<f64>)> = candidates
            .iter()
            .filter_map(|c| score(c).map(|e| (e, *c)))
            .collect();
        scored.sort_by(|a, b| a.0.total_cmp(&b.0));
        let Some(&(_, init)) = scored.first() else {
            return Err(TagRejection::Degenerate {
                id,
                reason: "no start pose in front of every camera".into(),
            });
        };
        let (mut pose, mut wrms) =
            refine_weighted(&views, &weights, size, &init).map_err(degenerate)?;
        // The other branch: the best start on the other side of the ambiguity, refined.
        let other = scored
            .iter()
            .find(|(_, c)| c.rotation.angle_to(&pose.rotation) > BRANCH_ANGLE)
            .and_then(|(_, c)| refine_weighted(&views, &weights, size, c).ok())
            .filter(|(p, _)| p.rotation.angle_to(&pose.rotation) > BRANCH_ANGLE);
        if let Some((mut alt, mut alt_wrms)) = other {
            if alt_wrms < wrms {
                std::mem::swap(&mut pose, &mut alt);
                std::mem::swap(&mut wrms, &mut alt_wrms);
            }
            // The tag's pose of the last frames, when one of the two is near it and the other
            // far: a tag does not turn by IPPE's flip between two frames.
            let prior = self
                .poses
                .get(&id)
                .filter(|(_, f)| self.frames.saturating_sub(*f) <= PRIOR_FRAMES)
                .map(|(p, _)| p.rotation);
            let pick = prior.and_then(|r| {
                let (da, db) = (pose.rotation.angle_to(&r), alt.rotation.angle_to(&r));
                if da <= PRIOR_MAX_ANGLE && db >= 2.0 * da {
                    Some((pose, wrms))
                } else if db <= PRIOR_MAX_ANGLE && da >= 2.0 * db {
                    Some((alt, alt_wrms))
                } else {
                    None
                }
            });
            if pick.is_some() || alt_wrms < self.config.ambiguity_ratio * wrms.max(1e-9) {
                match pick {
                    Some((p, _)) => pose = p,
                    None => {
                        let rms = |p: &Isometry3<f64>| {
                            reprojection_rms(&views, size, p).unwrap_or(f64::NAN)
                        };
                        return Err(TagRejection::Ambiguous {
                            id,
                            rms_px: rms(&pose),
                            alternative_rms_px: rms(&alt),
                            apart_deg: pose.rotation.angle_to(&alt.rotation).to_degrees(),
                        });
                    }
                }
            }
        }
        let rms = reprojection_rms(&views, size, &pose).unwrap_or(f64::NAN);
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

/// The weighted RMS of [`refine_weighted`] at `pose`: `None` when a corner is behind a camera.
fn weighted_rms(
    views: &[View<'_>],
    weights: &[f64],
    size: f64,
    pose: &Isometry3<f64>,
) -> Option<f64> {
    let mut sum = 0.0;
    for (v, w) in views.iter().zip(weights) {
        let e = reprojection_rms(std::slice::from_ref(v), size, pose)?;
        sum += w * w * e * e;
    }
    Some((sum / views.len() as f64).sqrt())
}
