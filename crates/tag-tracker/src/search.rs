//! Where each camera looks for its tags in a rig frame: regions of interest around the last
//! corners, regions where another camera's pose puts a tag, bands of the image swept for tags
//! every camera lost, the whole image when nothing is known; and the rule that a detection
//! touching its region's edge is searched for again in a region grown around it.

use std::collections::BTreeSet;

use nalgebra::Point2;

use crate::detect::{Detection, Roi};
use crate::error::Result;
use crate::fuse::{RigFrame, RigTracker, Track};
use crate::image::GrayImage;
use crate::pose::{tag_corners, view_angle};

/// Frames a lost tag is still searched for around its last corners (in a growing region);
/// after that only where another camera's pose puts it, or by the sweep.
const LOST_FRAMES: u32 = 3;

/// A detection counts only if the region it was found in holds its corners' bounding box grown
/// by this many tag widths + 10 px: the white quiet zone (one cell, 1/8 of the black square)
/// and the pixels the library's edge refinement and the blur reach beyond it.
const GUARD: f64 = 0.125;

impl RigTracker {
    /// Detects the tags of a rig frame in every camera.
    ///
    /// In order: each camera searches around its tags' last corners (a tag lost for up to 3
    /// frames in a region widening by [`crate::TrackConfig::roi_margin`] per frame), or its
    /// whole image when that finds nothing, when the tracker knows no tag yet, or every
    /// [`crate::TrackConfig::full_search_every`] frames; then a tag seen by some camera but not
    /// by another is searched for in that other camera where its fused pose projects; then a tag
    /// that no camera found, but that was seen since the last reset, is swept for: every camera
    /// searches one of [`crate::TrackConfig::sweep_bands`] horizontal bands of its image, the
    /// next band each frame. A detection whose corners' own region of interest does not fit in
    /// the region it was found in (it touches the edge, so the library saw part of its border)
    /// is searched for again in a region grown around it, and dropped if it still touches.
    ///
    /// # Errors
    /// As [`RigTracker::check_frame`].
    pub fn detect(&mut self, frame: &RigFrame) -> Result<Vec<Vec<Detection>>> {
        self.check_frame(frame)?;
        let full_now = !self.config.roi
            || self.known.is_empty()
            || (self.config.full_search_every > 0
                && self.frames % u64::from(self.config.full_search_every) == 0);
        let band = self.frames;
        self.frames += 1;
        self.stats.frames += 1;
        let mut detections: Vec<Vec<Detection>> = Vec::with_capacity(frame.images.len());
        let mut whole = vec![full_now; frame.images.len()];
        for (ci, im) in frame.images.iter().enumerate() {
            let mut found = if full_now {
                Vec::new()
            } else {
                self.around_last(ci, im)
            };
            if found.is_empty() {
                // Nothing around the last corners (or nothing known): the whole image.
                self.stats.full += 1;
                whole[ci] = true;
                found = self.detector.detect(im);
            }
            detections.push(dedup(found));
        }
        if self.config.roi && !full_now {
            self.search_where_others_see(&frame.images, &mut detections);
            self.sweep(&frame.images, band, &whole, &mut detections);
        }
        for (ci, dets) in detections.iter().enumerate() {
            let tracks = &mut self.tracks[ci];
            for t in tracks.values_mut() {
                t.misses = t.misses.saturating_add(1);
            }
            for d in dets {
                tracks.insert(
                    d.id,
                    Track {
                        corners: d.corners,
                        misses: 0,
                    },
                );
                self.known.insert(d.id);
            }
        }
        Ok(detections)
    }

    /// Camera `ci`'s search around its tags' last corners.
    fn around_last(&mut self, ci: usize, im: &GrayImage) -> Vec<Detection> {
        let regions: Vec<([Point2<f64>; 4], u32)> = self.tracks[ci]
            .values()
            .filter(|t| t.misses <= LOST_FRAMES)
            .map(|t| (t.corners, t.misses))
            .collect();
        let mut found = Vec::new();
        for (corners, misses) in regions {
            // A tag lost for a few frames is looked for in a wider region.
            let margin = self.config.roi_margin * f64::from(1 + misses);
            let roi = roi_around(&corners, margin, im.width(), im.height());
            self.stats.roi += 1;
            found.extend(self.search(im, roi, extent(&corners)));
        }
        found
    }

    /// Tags found by some camera but not by another: searched for in the other where their fused
    /// pose puts them (facing it within the grazing limit, wholly inside its image).
    fn search_where_others_see(&mut self, images: &[GrayImage], detections: &mut [Vec<Detection>]) {
        let ids: BTreeSet<u32> = detections.iter().flatten().map(|d| d.id).collect();
        for id in ids {
            if detections.iter().all(|d| d.iter().any(|x| x.id == id)) {
                continue;
            }
            let Ok(est) = self.fuse(id, detections) else {
                continue;
            };
            let Some(size) = self.rig.tags().get(id) else {
                continue;
            };
            for (ci, im) in images.iter().enumerate() {
                if detections[ci].iter().any(|x| x.id == id) {
                    continue;
                }
                let cam = &self.rig.cameras()[ci];
                let tag_to_cam = cam.camera_to_palm.inverse() * est.tag_to_palm;
                if view_angle(&tag_to_cam) > self.config.max_view_angle {
                    continue;
                }
                let corners: Option<Vec<Point2<f64>>> = tag_corners(size)
                    .iter()
                    .map(|c| {
                        cam.model
                            .project(&(tag_to_cam * c))
                            .filter(|p| cam.model.contains(p))
                    })
                    .collect();
                let Some(c) = corners else {
                    continue;
                };
                let corners = [c[0], c[1], c[2], c[3]];
                let roi = roi_around(&corners, self.config.roi_margin, im.width(), im.height());
                self.stats.predicted += 1;
                let found = self.search(im, roi, extent(&corners));
                add_new(&mut detections[ci], found);
            }
        }
    }

    /// Tags seen since the last reset that no camera found this frame: every camera searches
    /// band `frame mod sweep_bands` of its image.
    fn sweep(
        &mut self,
        images: &[GrayImage],
        frame: u64,
        whole: &[bool],
        detections: &mut [Vec<Detection>],
    ) {
        let bands = self.config.sweep_bands;
        if bands == 0 {
            return;
        }
        let seen: BTreeSet<u32> = detections.iter().flatten().map(|d| d.id).collect();
        let lost: Vec<u32> = self.known.difference(&seen).copied().collect();
        if lost.is_empty() {
            return;
        }
        // The largest of the lost tags, as any camera last saw it: the bands overlap by its
        // region of interest, so that a tag wholly in the image lies whole in one band.
        let widest = self
            .tracks
            .iter()
            .flat_map(|t| lost.iter().filter_map(|id| t.get(id)))
            .map(|t| extent(&t.corners))
            .fold(0.0, f64::max);
        let k = (frame % u64::from(bands)) as u32;
        for (ci, im) in images.iter().enumerate() {
            if whole[ci] {
                continue;
            }
            let (w, h) = (im.width(), im.height());
            let overlap = (widest * (1.0 + 2.0 * self.config.roi_margin) + 22.0).ceil() as u32;
            let y0 = h * k / bands;
            let y1 = (h * (k + 1) / bands + overlap).min(h);
            let roi = Roi {
                x: 0,
                y: y0,
                width: w,
                height: y1 - y0,
            };
            self.stats.bands += 1;
            self.stats.band_pixels += u64::from(w) * u64::from(y1 - y0);
            let found = self.search(im, roi, widest);
            add_new(&mut detections[ci], found);
        }
    }

    /// The detections in `roi` of an image, at the decimation for tags `extent_px` wide, each
    /// whole: one whose corners with their guard (`GUARD`) do not fit in `roi` is searched for
    /// again in a region grown around it.
    fn search(&mut self, im: &GrayImage, roi: Roi, extent_px: f64) -> Vec<Detection> {
        let base = self.config.detector.quad_decimate;
        let (w, h) = (im.width(), im.height());
        let margin = self.config.roi_margin;
        let decimate = |e: f64| {
            // Quads of a large tag are found as well at half resolution (its corners are then
            // refined on the full image), at a quarter of the cost.
            if e > self.config.roi_decimate_above_px {
                base.max(2.0)
            } else {
                base
            }
        };
        let d = decimate(extent_px);
        // Both values passed the configuration's checks.
        let _ = self.detector.set_quad_decimate(d);
        let found = self.detector.detect_roi(im, roi);
        let mut out = Vec::with_capacity(found.len());
        for det in found {
            if contains(&roi, &roi_around(&det.corners, GUARD, w, h)) {
                out.push(det);
                continue;
            }
            // Part of the tag's border or quiet zone was outside the region: its corners are
            // biased. Search again around it, with twice the margin.
            self.stats.regrown += 1;
            let grown = roi_around(&det.corners, 2.0 * margin, w, h);
            let _ = self
                .detector
                .set_quad_decimate(decimate(extent(&det.corners)));
            let again = self
                .detector
                .detect_roi(im, grown)
                .into_iter()
                .find(|x| x.id == det.id)
                .filter(|x| contains(&grown, &roi_around(&x.corners, GUARD, w, h)));
            match again {
                Some(x) => out.push(x),
                None => self.stats.clipped_dropped += 1,
            }
        }
        let _ = self.detector.set_quad_decimate(base);
        out
    }
}

/// Adds the detections of tags not yet in `dets`.
fn add_new(dets: &mut Vec<Detection>, found: Vec<Detection>) {
    for d in dedup(found) {
        if !dets.iter().any(|x| x.id == d.id) {
            dets.push(d);
        }
    }
}

/// One detection per ID (the largest decision margin): a tag seen twice in one image (two ROIs,
/// or two printed copies) is kept once.
pub(crate) fn dedup(mut d: Vec<Detection>) -> Vec<Detection> {
    d.sort_by(|a, b| {
        a.id.cmp(&b.id)
            .then(b.decision_margin.total_cmp(&a.decision_margin))
    });
    d.dedup_by_key(|x| x.id);
    d
}

/// Whether `inner` lies inside `outer` (both already clipped to the image, so an edge of the
/// image never counts as touching).
fn contains(outer: &Roi, inner: &Roi) -> bool {
    inner.x >= outer.x
        && inner.y >= outer.y
        && inner.x + inner.width <= outer.x + outer.width
        && inner.y + inner.height <= outer.y + outer.height
}

/// The larger side of the corners' bounding box, px.
pub(crate) fn extent(c: &[Point2<f64>; 4]) -> f64 {
    let span = |f: fn(&Point2<f64>) -> f64| {
        let (lo, hi) = c
            .iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(x), b.max(x))
            });
        hi - lo
    };
    span(|p| p.x).max(span(|p| p.y))
}

/// The region of interest around corners `c`: their bounding box grown by `margin` of its larger
/// side + 10 px, clipped to a `w × h` image.
pub(crate) fn roi_around(c: &[Point2<f64>; 4], margin: f64, w: u32, h: u32) -> Roi {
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
    let cl = |v: f64, hi: u32| {
        if v.is_nan() {
            0
        } else {
            v.clamp(0.0, f64::from(hi)) as u32
        }
    };
    let (ax, ay) = (cl(x0 - m, w), cl(y0 - m, h));
    let (bx, by) = (cl(x1 + m + 1.0, w), cl(y1 + m + 1.0, h));
    Roi {
        x: ax,
        y: ay,
        width: bx.saturating_sub(ax),
        height: by.saturating_sub(ay),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_region_inside_another_touching_only_the_image_edge_is_contained() {
        let c = [
            Point2::new(2.0, 2.0),
            Point2::new(30.0, 2.0),
            Point2::new(30.0, 30.0),
            Point2::new(2.0, 30.0),
        ];
        let own = roi_around(&c, 0.3, 640, 480);
        assert_eq!((own.x, own.y), (0, 0));
        let band = Roi {
            x: 0,
            y: 0,
            width: 640,
            height: 100,
        };
        assert!(contains(&band, &own));
        let cut = Roi {
            x: 0,
            y: 0,
            width: 640,
            height: 30,
        };
        assert!(!contains(&cut, &own));
    }
}
