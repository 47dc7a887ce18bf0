//! AprilTag detection through the AprilRobotics library (3.4.5, built from source and linked
//! statically by `apriltag-sys`).
//!
//! [`Detector`], [`DetectorConfig`] and [`Detection`] are also at the crate's root; this module
//! adds what a caller searching its own regions needs: [`Roi`] for [`Detector::detect_roi`],
//! [`MIN_SEARCH_SIDE`], and [`border_score`], the measure of a partly covered tag.

use std::ptr::NonNull;

use apriltag_sys as sys;
use nalgebra::Point2;
use serde::{Deserialize, Serialize};

use crate::error::{Result, TagError};
use crate::family::TagFamily;
use crate::image::GrayImage;

/// The detector's parameters (the library's `apriltag_detector_t` fields).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DetectorConfig {
    /// Quad detection on an image decimated by this factor (1: full resolution). Decoding and the
    /// corner refinement use the full image.
    pub quad_decimate: f32,
    /// Gaussian blur (px) before quad detection.
    pub quad_sigma: f32,
    /// Snap edges to strong gradients (recommended).
    pub refine_edges: bool,
    /// Sharpening of the decoded samples.
    pub decode_sharpening: f64,
    /// Bit errors corrected (≤ 3 for tag36h11; the library's tables grow with it).
    pub max_hamming: u32,
    /// Threads the library uses per image.
    pub threads: u32,
    /// Detections with a smaller decision margin are dropped.
    pub min_decision_margin: f32,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            quad_decimate: 1.0,
            quad_sigma: 0.0,
            refine_edges: true,
            decode_sharpening: 0.25,
            max_hamming: 1,
            threads: 1,
            min_decision_margin: 20.0,
        }
    }
}

/// One tag found in an image.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// The tag's ID.
    pub id: u32,
    /// Bits corrected.
    pub hamming: u32,
    /// The library's decision margin (the mean difference of the bits from the threshold).
    pub decision_margin: f32,
    /// The corners in pixels, OpenCV's convention (the library's coordinates less ½ px), in
    /// [`crate::pose::tag_corners`]' order: the upright tag's bottom-left, bottom-right, top-right,
    /// top-left.
    pub corners: [Point2<f64>; 4],
    /// How whole the tag's black border looks: the smallest contrast across the border (the
    /// white quiet zone half a cell outside it less the black border half a cell inside), over
    /// 16 samples per edge, divided by the edge's median; 1 for a clean tag, near 0 or below where
    /// something covers part of the border (a finger, the object, the region's or the image's
    /// edge). See [`border_score`].
    pub border: f32,
}

/// Samples per edge of [`border_score`].
const BORDER_SAMPLES: usize = 16;

/// How whole a tag's border looks in `image` given its corners (pixels, OpenCV's convention,
/// in [`crate::pose::tag_corners`]' order).
///
/// At 16 points along each edge (corner to corner) and along each corner's diagonal, the
/// contrast between the point half a cell outside the black square (the white quiet zone) and
/// half a cell inside (the black border). The score is the least, over the edges, of the
/// smallest contrast on the edge divided by the edge's median (an edge whose median is below
/// half the tag's counts as that ratio), and of each corner's contrast divided by its edges'.
/// A tag partly covered has samples whose two sides are the same occluder, so its score falls
/// towards 0 (or below); a steep view blurs a whole edge alike and keeps its score. Samples off
/// the image count as 0 contrast. Returns 0 for corners that give no homography.
///
/// Measured on rendered frames (`examples/view_errors.rs`, 300 poses, seed 11): whole views
/// median 0.91, 1st percentile 0.54; views with a disc over part of the border that the
/// library still decodes median 0.00, 95th percentile 0.67.
#[must_use]
pub fn border_score(image: &GrayImage, corners: &[Point2<f64>; 4]) -> f32 {
    // The black square spans cells −4..4 in the tag plane (x right, y up).
    let tag = [(-4.0, -4.0), (4.0, -4.0), (4.0, 4.0), (-4.0, 4.0)];
    let Some(h) = homography(&tag, corners) else {
        return 0.0;
    };
    let map = |x: f64, y: f64| {
        let w = h[6] * x + h[7] * y + 1.0;
        (
            (h[0] * x + h[1] * y + h[2]) / w,
            (h[3] * x + h[4] * y + h[5]) / w,
        )
    };
    let sample = |(x, y): (f64, f64)| -> Option<f64> {
        if !(x.is_finite() && y.is_finite()) || x < 0.0 || y < 0.0 {
            return None;
        }
        let (x0, y0) = (x.floor() as u32, y.floor() as u32);
        if x0 + 1 >= image.width() || y0 + 1 >= image.height() {
            return None;
        }
        let (fx, fy) = (x - f64::from(x0), y - f64::from(y0));
        let g = |dx, dy| f64::from(image.get(x0 + dx, y0 + dy).unwrap_or(0));
        Some(
            g(0, 0) * (1.0 - fx) * (1.0 - fy)
                + g(1, 0) * fx * (1.0 - fy)
                + g(0, 1) * (1.0 - fx) * fy
                + g(1, 1) * fx * fy,
        )
    };
    let mut contrast = [0f64; 4 * BORDER_SAMPLES + 4];
    for e in 0..4 {
        let (a, b) = (tag[e], tag[(e + 1) % 4]);
        // The outward normal of a counter-clockwise square's edge a → b is (dy, −dx) / |ab|.
        let (nx, ny) = ((b.1 - a.1) / 8.0, -(b.0 - a.0) / 8.0);
        for k in 0..BORDER_SAMPLES {
            let t = (k as f64 + 0.5) / BORDER_SAMPLES as f64;
            let (px, py) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            let out = sample(map(px + 0.5 * nx, py + 0.5 * ny));
            let inn = sample(map(px - 0.5 * nx, py - 0.5 * ny));
            contrast[e * BORDER_SAMPLES + k] = match (out, inn) {
                (Some(o), Some(i)) => o - i,
                _ => 0.0,
            };
        }
    }
    // Each corner along its diagonal: the quiet zone's corner cell and the black corner cell.
    for (e, &(x, y)) in tag.iter().enumerate() {
        let (sx, sy) = (x.signum() * 0.5, y.signum() * 0.5);
        let out = sample(map(x + sx, y + sy));
        let inn = sample(map(x - sx, y - sy));
        contrast[4 * BORDER_SAMPLES + e] = match (out, inn) {
            (Some(o), Some(i)) => o - i,
            _ => 0.0,
        };
    }
    // Each edge against its own median: a steep view blurs its foreshortened edges' contrast
    // alike along the edge, a cover only where it lies. An edge covered for more than half its
    // length counts by its median against the tag's.
    let median = |v: &mut [f64]| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let mut all = contrast;
    let overall = median(&mut all[..4 * BORDER_SAMPLES]);
    if overall <= 0.0 {
        return 0.0;
    }
    let mut score = f64::INFINITY;
    let mut edge_median = [0f64; 4];
    for e in 0..4 {
        let mut v = [0f64; BORDER_SAMPLES];
        v.copy_from_slice(&contrast[e * BORDER_SAMPLES..(e + 1) * BORDER_SAMPLES]);
        let m = median(&mut v);
        edge_median[e] = m;
        let min = v[0];
        score = score.min(if m > 0.5 * overall {
            min / m
        } else {
            m / overall
        });
    }
    // A corner's diagonal against the smaller median of its two edges.
    for e in 0..4 {
        let m = edge_median[e]
            .min(edge_median[(e + 3) % 4])
            .max(0.5 * overall);
        score = score.min(contrast[4 * BORDER_SAMPLES + e] / m);
    }
    score as f32
}

/// The homography (h33 = 1, row-major, 8 values) taking the plane points `from` to `to`.
fn homography(from: &[(f64, f64); 4], to: &[Point2<f64>; 4]) -> Option<[f64; 8]> {
    let mut a = nalgebra::SMatrix::<f64, 8, 8>::zeros();
    let mut b = nalgebra::SVector::<f64, 8>::zeros();
    for i in 0..4 {
        let ((x, y), (p, q)) = (from[i], (to[i].x, to[i].y));
        a.row_mut(2 * i)
            .copy_from_slice(&[x, y, 1.0, 0.0, 0.0, 0.0, -p * x, -p * y]);
        a.row_mut(2 * i + 1)
            .copy_from_slice(&[0.0, 0.0, 0.0, x, y, 1.0, -q * x, -q * y]);
        b[2 * i] = p;
        b[2 * i + 1] = q;
    }
    let h = a.lu().solve(&b)?;
    h.iter()
        .all(|v| v.is_finite())
        .then(|| std::array::from_fn(|i| h[i]))
}

/// A rectangle of an image, px: `x, y` its top-left pixel, `width × height` its size.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Roi {
    /// Left column.
    pub x: u32,
    /// Top row.
    pub y: u32,
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
}

/// Images smaller than this on a side are not searched (no tag fits; the library asserts on
/// images below its threshold tile).
pub const MIN_SEARCH_SIDE: u32 = 16;

/// The AprilTag detector for one family.
///
/// Owns the library's detector and family; drops them in the order the library needs (detector
/// first: pupil-apriltags' opposite order corrupts the heap).
#[derive(Debug)]
pub struct Detector {
    td: NonNull<sys::apriltag_detector_t>,
    family: NonNull<sys::apriltag_family_t>,
    config: DetectorConfig,
}

// SAFETY: the detector and family are owned by this value alone and the library keeps no
// thread-local state; `&mut self` serialises every call.
unsafe impl Send for Detector {}

impl Detector {
    /// A detector of `family` with `config`.
    ///
    /// # Errors
    /// [`TagError::Parameter`] for a decimation below 1, a negative sigma, more than 3 bits
    /// corrected or 0 or more than 64 threads; [`TagError::Detector`] when the library cannot
    /// allocate.
    pub fn new(family: TagFamily, config: DetectorConfig) -> Result<Self> {
        let bad = |name, value: f64, reason| {
            Err(TagError::Parameter {
                name,
                value,
                reason,
            })
        };
        if !(config.quad_decimate.is_finite() && (1.0..=8.0).contains(&config.quad_decimate)) {
            return bad(
                "quad_decimate",
                f64::from(config.quad_decimate),
                "must be in 1..=8",
            );
        }
        if !(config.quad_sigma.is_finite() && (0.0..=10.0).contains(&config.quad_sigma)) {
            return bad(
                "quad_sigma",
                f64::from(config.quad_sigma),
                "must be in 0..=10",
            );
        }
        if config.max_hamming > 3 {
            return bad(
                "max_hamming",
                f64::from(config.max_hamming),
                "must be at most 3",
            );
        }
        if !(1..=64).contains(&config.threads) {
            return bad("threads", f64::from(config.threads), "must be in 1..=64");
        }
        if !config.decode_sharpening.is_finite() || !config.min_decision_margin.is_finite() {
            return bad(
                "decode_sharpening",
                config.decode_sharpening,
                "must be finite",
            );
        }
        let TagFamily::Tag36h11 = family;
        // SAFETY: plain constructors; null is checked.
        let fam =
            NonNull::new(unsafe { sys::tag36h11_create() }).ok_or_else(|| TagError::Detector {
                reason: "tag36h11_create failed".into(),
            })?;
        let Some(td) = NonNull::new(unsafe { sys::apriltag_detector_create() }) else {
            // SAFETY: `fam` came from tag36h11_create and is not used again.
            unsafe { sys::tag36h11_destroy(fam.as_ptr()) };
            return Err(TagError::Detector {
                reason: "apriltag_detector_create failed".into(),
            });
        };
        // SAFETY: both pointers are live; the detector keeps `fam`, which outlives it (Drop).
        unsafe {
            sys::apriltag_detector_add_family_bits(
                td.as_ptr(),
                fam.as_ptr(),
                config.max_hamming as i32,
            );
            let d = &mut *td.as_ptr();
            d.quad_decimate = config.quad_decimate;
            d.quad_sigma = config.quad_sigma;
            d.refine_edges = config.refine_edges;
            d.decode_sharpening = config.decode_sharpening;
            d.nthreads = config.threads as i32;
        }
        Ok(Self {
            td,
            family: fam,
            config,
        })
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &DetectorConfig {
        &self.config
    }

    /// Sets the quad decimation (1..=8) for the following calls.
    ///
    /// # Errors
    /// [`TagError::Parameter`] out of range.
    pub fn set_quad_decimate(&mut self, decimate: f32) -> Result<()> {
        if !(decimate.is_finite() && (1.0..=8.0).contains(&decimate)) {
            return Err(TagError::Parameter {
                name: "quad_decimate",
                value: f64::from(decimate),
                reason: "must be in 1..=8",
            });
        }
        self.config.quad_decimate = decimate;
        // SAFETY: the detector is live and owned; a plain field write between calls.
        unsafe { (*self.td.as_ptr()).quad_decimate = decimate };
        Ok(())
    }

    /// Every tag in the image.
    pub fn detect(&mut self, image: &GrayImage) -> Vec<Detection> {
        let full = Roi {
            x: 0,
            y: 0,
            width: image.width(),
            height: image.height(),
        };
        self.detect_roi(image, full)
    }

    /// Every tag inside `roi` (clipped to the image), in the whole image's pixel coordinates.
    pub fn detect_roi(&mut self, image: &GrayImage, roi: Roi) -> Vec<Detection> {
        let x0 = roi.x.min(image.width());
        let y0 = roi.y.min(image.height());
        let w = roi.width.min(image.width() - x0);
        let h = roi.height.min(image.height() - y0);
        if w < MIN_SEARCH_SIDE || h < MIN_SEARCH_SIDE {
            return Vec::new();
        }
        let stride = image.width() as usize;
        let offset = y0 as usize * stride + x0 as usize;
        // A view into the caller's pixels: the library only reads through `buf`.
        let mut im = sys::image_u8 {
            width: w as i32,
            height: h as i32,
            stride: stride as i32,
            buf: image.data()[offset..].as_ptr().cast_mut(),
        };
        let mut out = Vec::new();
        // SAFETY: `im` describes `h` rows of `stride` bytes from `offset`, all inside the image's
        // buffer (x0 + w ≤ width, y0 + h ≤ height); the detector is live; the returned array
        // and its detections are read, then freed once.
        unsafe {
            let zs = sys::apriltag_detector_detect(self.td.as_ptr(), &mut im);
            if zs.is_null() {
                return out;
            }
            let z = &*zs;
            let dets = z.data.cast::<*mut sys::apriltag_detection_t>();
            for i in 0..usize::try_from(z.size).unwrap_or(0) {
                let d = &**dets.add(i);
                if d.decision_margin < self.config.min_decision_margin || d.id < 0 {
                    continue;
                }
                let c = |k: usize| {
                    Point2::new(
                        d.p[k][0] - 0.5 + f64::from(x0),
                        d.p[k][1] - 0.5 + f64::from(y0),
                    )
                };
                let corners = [c(0), c(1), c(2), c(3)];
                out.push(Detection {
                    id: d.id as u32,
                    hamming: d.hamming.max(0) as u32,
                    decision_margin: d.decision_margin,
                    corners,
                    border: border_score(image, &corners),
                });
            }
            sys::apriltag_detections_destroy(zs);
        }
        out
    }
}

impl Drop for Detector {
    fn drop(&mut self) {
        // SAFETY: both came from their constructors and are freed once, the detector (which
        // refers to the family) first.
        unsafe {
            sys::apriltag_detector_destroy(self.td.as_ptr());
            sys::tag36h11_destroy(self.family.as_ptr());
        }
    }
}
