//! The synthetic renderer (feature `render`): tags drawn into a calibrated camera by exact inverse
//! mapping, with anti-aliasing, blur, noise and gain ([`render`], a whole rig with
//! [`render_rig`]), the ground truth of what it drew ([`truth`]), and [`SyntheticSource`], the
//! renderer as a frame source.
//!
//! Every frame's noise comes from a seed, so the same seed gives the same bytes; a rig frame's
//! cameras draw from [`frame_seed`]'s mix of the run's seed, the frame and the camera.

use nalgebra::{Isometry3, Point2, Point3, Vector2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::camera::CameraModel;
use crate::error::{Result, TagError};
use crate::family::TagFamily;
use crate::fuse::RigFrame;
use crate::image::GrayImage;
use crate::pose::tag_corners;
use crate::rig::Rig;
use crate::source::FrameSource;

/// A tag in the scene: its ID, size (the black square's edge, m) and pose in the world (palm)
/// frame. The tag frame has its origin at the tag's centre, x to the right and y up on the
/// upright printed tag, z out of the printed face.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlacedTag {
    /// The tag's ID in the family.
    pub id: u32,
    /// The black square's edge, m.
    pub size: f64,
    /// Tag frame → palm frame; in files `{"translation": [x, y, z], "quaternion_wxyz": [w, x,
    /// y, z]}`, as in scene and rig files (the unlabelled `{"rotation": [x, y, z, w],
    /// "translation": …}` of older truth files is read too).
    #[serde(with = "labelled_pose")]
    pub pose: Isometry3<f64>,
}

/// Poses in files as scene and rig files write them: `{"translation": [x, y, z],
/// "quaternion_wxyz": [w, x, y, z]}`; reading also takes nalgebra's unlabelled form
/// `{"rotation": [x, y, z, w], "translation": [x, y, z]}` (truth files written before).
pub(crate) mod labelled_pose {
    use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    struct Labelled {
        translation: [f64; 3],
        #[serde(default)]
        quaternion_wxyz: Option<[f64; 4]>,
        /// nalgebra's `[x, y, z, w]`, in older files.
        #[serde(default, skip_serializing)]
        rotation: Option<[f64; 4]>,
    }

    pub(crate) fn serialize<S: Serializer>(p: &Isometry3<f64>, s: S) -> Result<S::Ok, S::Error> {
        let q = p.rotation.quaternion();
        let t = p.translation.vector;
        Labelled {
            translation: [t.x, t.y, t.z],
            quaternion_wxyz: Some([q.w, q.i, q.j, q.k]),
            rotation: None,
        }
        .serialize(s)
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Isometry3<f64>, D::Error> {
        let l = Labelled::deserialize(d)?;
        let q = match (l.quaternion_wxyz, l.rotation) {
            (Some([w, x, y, z]), _) | (None, Some([x, y, z, w])) => Quaternion::new(w, x, y, z),
            (None, None) => {
                return Err(serde::de::Error::missing_field("quaternion_wxyz"));
            }
        };
        let n = q.norm();
        if !(n.is_finite() && n > 0.5 && n < 2.0 && l.translation.iter().all(|v| v.is_finite())) {
            return Err(serde::de::Error::custom(
                "not a pose: a unit quaternion and a finite translation",
            ));
        }
        let [x, y, z] = l.translation;
        Ok(Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_quaternion(q),
        ))
    }
}

/// How frames are drawn: supersampling, grey levels, blur, noise and gain.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RenderSettings {
    /// Samples per pixel along each axis on pixels that an edge crosses (a box filter): 4 gives
    /// 16 samples.
    pub supersample: u32,
    /// Grey level of the tags' white cells before gain.
    pub white: f64,
    /// Grey level of the black cells before gain.
    pub black: f64,
    /// Grey level of the background (palm, links, object) before gain.
    pub background: f64,
    /// Standard deviation of the Gaussian blur, px (0: none).
    pub blur_sigma: f64,
    /// Standard deviation of the additive Gaussian pixel noise, grey levels (0: none).
    pub noise_sigma: f64,
    /// Multiplies every grey level (exposure).
    pub gain: f64,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            supersample: 4,
            white: 235.0,
            black: 20.0,
            background: 120.0,
            blur_sigma: 0.0,
            noise_sigma: 0.0,
            gain: 1.0,
        }
    }
}

impl RenderSettings {
    /// The settings of the accuracy target: mild blur (σ = 0.6 px) and pixel noise
    /// (σ = 2 grey levels).
    #[must_use]
    pub fn realistic() -> Self {
        Self {
            blur_sigma: 0.6,
            noise_sigma: 2.0,
            ..Self::default()
        }
    }

    fn check(&self) -> Result<()> {
        let p = |name, value: f64, ok: bool| {
            if ok {
                Ok(())
            } else {
                Err(TagError::Parameter {
                    name,
                    value,
                    reason: "out of range",
                })
            }
        };
        p(
            "supersample",
            f64::from(self.supersample),
            (1..=16).contains(&self.supersample),
        )?;
        p(
            "blur_sigma",
            self.blur_sigma,
            self.blur_sigma.is_finite() && (0.0..=20.0).contains(&self.blur_sigma),
        )?;
        p(
            "noise_sigma",
            self.noise_sigma,
            self.noise_sigma.is_finite() && self.noise_sigma >= 0.0,
        )?;
        p("gain", self.gain, self.gain.is_finite() && self.gain >= 0.0)?;
        for (n, v) in [
            ("white", self.white),
            ("black", self.black),
            ("background", self.background),
        ] {
            p(n, v, v.is_finite())?;
        }
        Ok(())
    }
}

/// A tag as one camera sees it: its plane in the camera frame and its texture.
struct CamTag {
    origin: Vector3<f64>,
    normal: Vector3<f64>,
    ex: Vector3<f64>,
    ey: Vector3<f64>,
    cell: f64,
    bitmap: Vec<bool>,
}

/// What one ray sees: `None` for background, or (tag index, cell index) with the cell
/// index 100 for a tag's back face.
type Hit = Option<(usize, usize)>;

impl CamTag {
    /// The ray parameter and cell hit by the ray through normalised coordinates `n`.
    fn hit(&self, d: &Vector3<f64>) -> Option<(f64, usize)> {
        let den = self.normal.dot(d);
        if den.abs() < 1e-12 {
            return None;
        }
        let t = self.normal.dot(&self.origin) / den;
        if t <= 0.0 {
            return None;
        }
        let rel = d * t - self.origin;
        let u = rel.dot(&self.ex) / self.cell + 5.0;
        let v = 5.0 - rel.dot(&self.ey) / self.cell;
        if !(0.0..10.0).contains(&u) || !(0.0..10.0).contains(&v) {
            return None;
        }
        if den > 0.0 {
            return Some((t, 100)); // the back of the tag
        }
        Some((t, v as usize * 10 + u as usize))
    }
}

fn trace(tags: &[CamTag], d: &Vector3<f64>) -> Hit {
    let mut best: Option<(f64, usize, usize)> = None;
    for (i, tag) in tags.iter().enumerate() {
        if let Some((t, c)) = tag.hit(d)
            && best.is_none_or(|b| t < b.0)
        {
            best = Some((t, i, c));
        }
    }
    best.map(|(_, i, c)| (i, c))
}

fn level(tags: &[CamTag], hit: Hit, s: &RenderSettings) -> f64 {
    match hit {
        None => s.background,
        Some((_, 100)) => s.background,
        Some((i, c)) => {
            if tags[i].bitmap[c] {
                s.white
            } else {
                s.black
            }
        }
    }
}

fn ray(camera: &CameraModel, x: f64, y: f64) -> Option<Vector3<f64>> {
    camera
        .undistort(&Point2::new(x, y))
        .map(|n: Vector2<f64>| Vector3::new(n.x, n.y, 1.0))
}

/// Draws `tags` into `camera`, whose pose in the palm frame is `camera_to_palm`, with `settings`;
/// the noise is drawn from `seed`.
///
/// Each pixel is the mean of the scene over its square: pixels whose four corners see one cell
/// of one tag (or the background) take that cell's level; the others are supersampled on a
/// `supersample²` grid, each sample's ray found by inverting the camera's distortion exactly.
/// Then the blur, the gain, the noise, and rounding to 8 bits.
///
/// # Errors
/// [`TagError::Parameter`] for settings out of range, [`TagError::UnknownTag`] for an ID outside
/// tag36h11, [`TagError::TagSize`] for a non-positive size.
pub fn render(
    camera: &CameraModel,
    camera_to_palm: &Isometry3<f64>,
    tags: &[PlacedTag],
    settings: &RenderSettings,
    seed: u64,
) -> Result<GrayImage> {
    settings.check()?;
    let palm_to_cam = camera_to_palm.inverse();
    let mut cam_tags = Vec::with_capacity(tags.len());
    for t in tags {
        if !(t.size.is_finite() && t.size > 0.0) {
            return Err(TagError::TagSize {
                id: t.id,
                size: t.size,
            });
        }
        let pose = palm_to_cam * t.pose;
        let r = pose.rotation;
        cam_tags.push(CamTag {
            origin: pose.translation.vector,
            normal: r * Vector3::z(),
            ex: r * Vector3::x(),
            ey: r * Vector3::y(),
            cell: t.size / 8.0,
            bitmap: TagFamily::Tag36h11.bitmap(t.id)?,
        });
    }
    let (w, h) = (camera.width() as usize, camera.height() as usize);
    let mut img = vec![settings.background as f32; w * h];

    for t in tags {
        let Some((x0, y0, x1, y1)) = bbox(camera, &(palm_to_cam * t.pose), t.size * 10.0 / 8.0)
        else {
            continue;
        };
        // The hits at the pixel corners (x − ½, y − ½) of the box.
        let gw = x1 - x0 + 2;
        let mut grid: Vec<Hit> = Vec::with_capacity(gw * (y1 - y0 + 2));
        for gy in y0..=y1 + 1 {
            for gx in x0..=x1 + 1 {
                grid.push(
                    ray(camera, gx as f64 - 0.5, gy as f64 - 0.5)
                        .and_then(|d| trace(&cam_tags, &d)),
                );
            }
        }
        let n = settings.supersample as usize;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let g = (y - y0) * gw + (x - x0);
                let c = [grid[g], grid[g + 1], grid[g + gw], grid[g + gw + 1]];
                // Background at all four corners: left as the background already drawn.
                if c.iter().all(Option::is_none) {
                    continue;
                }
                let v = if c.iter().all(|h| *h == c[0]) && c[0].is_some() {
                    level(&cam_tags, c[0], settings)
                } else {
                    let mut sum = 0.0;
                    for sy in 0..n {
                        for sx in 0..n {
                            let px = x as f64 - 0.5 + (sx as f64 + 0.5) / n as f64;
                            let py = y as f64 - 0.5 + (sy as f64 + 0.5) / n as f64;
                            let hit = ray(camera, px, py).and_then(|d| trace(&cam_tags, &d));
                            sum += level(&cam_tags, hit, settings);
                        }
                    }
                    sum / (n * n) as f64
                };
                img[y * w + x] = v as f32;
            }
        }
    }
    if settings.blur_sigma > 0.0 {
        gaussian_blur(&mut img, w, h, settings.blur_sigma);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise =
        Normal::new(0.0, settings.noise_sigma.max(0.0)).map_err(|_| TagError::Parameter {
            name: "noise_sigma",
            value: settings.noise_sigma,
            reason: "not a standard deviation",
        })?;
    let data = img
        .iter()
        .map(|&v| {
            let mut g = f64::from(v) * settings.gain;
            if settings.noise_sigma > 0.0 {
                g += noise.sample(&mut rng);
            }
            g.round().clamp(0.0, 255.0) as u8
        })
        .collect();
    GrayImage::new(camera.width(), camera.height(), data)
}

/// The pixel box (inclusive) that the square of edge `extent` centred on the tag covers, with a
/// margin; `None` when it is off the image.
fn bbox(
    camera: &CameraModel,
    tag_to_cam: &Isometry3<f64>,
    extent: f64,
) -> Option<(usize, usize, usize, usize)> {
    let (w, h) = (f64::from(camera.width()), f64::from(camera.height()));
    let mut lo = Point2::new(f64::INFINITY, f64::INFINITY);
    let mut hi = Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
    let half = extent / 2.0;
    let steps = 16;
    for k in 0..4 * steps {
        let s = (k % steps) as f64 / steps as f64 * 2.0 - 1.0;
        let (u, v) = match k / steps {
            0 => (s, -1.0),
            1 => (1.0, s),
            2 => (-s, 1.0),
            _ => (-1.0, -s),
        };
        let p = tag_to_cam * Point3::new(u * half, v * half, 0.0);
        match camera.project(&p) {
            Some(px) => {
                lo = Point2::new(lo.x.min(px.x), lo.y.min(px.y));
                hi = Point2::new(hi.x.max(px.x), hi.y.max(px.y));
            }
            // Part of the tag is behind the camera: search the whole image.
            None => {
                lo = Point2::new(0.0, 0.0);
                hi = Point2::new(w, h);
            }
        }
    }
    let x0 = (lo.x - 3.0).floor().max(0.0);
    let y0 = (lo.y - 3.0).floor().max(0.0);
    let x1 = (hi.x + 3.0).ceil().min(w - 1.0);
    let y1 = (hi.y + 3.0).ceil().min(h - 1.0);
    (x0 <= x1 && y0 <= y1).then_some((x0 as usize, y0 as usize, x1 as usize, y1 as usize))
}

fn gaussian_blur(img: &mut [f32], w: usize, h: usize, sigma: f64) {
    let r = (3.0 * sigma).ceil() as isize;
    let k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
        .collect();
    let sum: f32 = k.iter().sum();
    let k: Vec<f32> = k.iter().map(|v| v / sum).collect();
    let mut tmp = vec![0f32; w * h];
    let clampi = |v: isize, n: usize| v.clamp(0, n as isize - 1) as usize;
    for y in 0..h {
        for x in 0..w {
            let mut acc = 0.0;
            for (j, kv) in k.iter().enumerate() {
                acc += kv * img[y * w + clampi(x as isize + j as isize - r, w)];
            }
            tmp[y * w + x] = acc;
        }
    }
    for y in 0..h {
        for x in 0..w {
            let mut acc = 0.0;
            for (j, kv) in k.iter().enumerate() {
                acc += kv * tmp[clampi(y as isize + j as isize - r, h) * w + x];
            }
            img[y * w + x] = acc;
        }
    }
}

/// Where a tag's corners fall in one camera: the ground truth of a rendered frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TagTruth {
    /// The tag's ID.
    pub id: u32,
    /// Its corners in pixels (OpenCV's convention), in the AprilTag library's order: the upright
    /// tag's bottom-left, bottom-right, top-right, top-left.
    pub corners: [[f64; 2]; 4],
    /// Tag frame → camera frame (in files labelled as [`PlacedTag::pose`]).
    #[serde(with = "labelled_pose")]
    pub tag_to_camera: Isometry3<f64>,
    /// The angle between the tag's normal and the line of sight to its centre, rad.
    pub view_angle: f64,
}

/// The tags whose four corners project inside `camera` (facing it), with their exact corners.
#[must_use]
pub fn truth(
    camera: &CameraModel,
    camera_to_palm: &Isometry3<f64>,
    tags: &[PlacedTag],
) -> Vec<TagTruth> {
    let palm_to_cam = camera_to_palm.inverse();
    let mut out = Vec::new();
    for t in tags {
        let pose = palm_to_cam * t.pose;
        let normal = pose.rotation * Vector3::z();
        let to_tag = pose.translation.vector;
        if normal.dot(&to_tag) >= 0.0 {
            continue; // seen from behind
        }
        let view_angle = (-normal.dot(&to_tag) / to_tag.norm())
            .clamp(-1.0, 1.0)
            .acos();
        let corners: Option<Vec<[f64; 2]>> = tag_corners(t.size)
            .iter()
            .map(|c| {
                camera
                    .project(&(pose * c))
                    .filter(|p| camera.contains(p))
                    .map(|p| [p.x, p.y])
            })
            .collect();
        if let Some(c) = corners {
            out.push(TagTruth {
                id: t.id,
                corners: [c[0], c[1], c[2], c[3]],
                tag_to_camera: pose,
                view_angle,
            });
        }
    }
    out
}

/// The synthetic renderer as a frame source: each frame draws the tags that `scene` returns for
/// the frame's index (None ends the source) into every camera of the rig.
pub struct SyntheticSource<F> {
    rig: Rig,
    settings: RenderSettings,
    seed: u64,
    scene: F,
    frame: u64,
    rate_hz: f64,
}

impl<F> std::fmt::Debug for SyntheticSource<F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SyntheticSource")
            .field("frame", &self.frame)
            .field("seed", &self.seed)
            .finish()
    }
}

impl<F: FnMut(u64) -> Option<Vec<PlacedTag>>> SyntheticSource<F> {
    /// A source rendering `scene(k)` at frame k with `settings`; camera c of frame k draws its
    /// noise from a seed mixed from `seed`, k and c.
    pub fn new(rig: Rig, settings: RenderSettings, seed: u64, rate_hz: f64, scene: F) -> Self {
        Self {
            rig,
            settings,
            seed,
            scene,
            frame: 0,
            rate_hz,
        }
    }

    /// The rig.
    #[must_use]
    pub fn rig(&self) -> &Rig {
        &self.rig
    }
}

/// The seed of camera `camera` in frame `frame` of a run seeded `seed` (SplitMix64 mixing).
#[must_use]
pub fn frame_seed(seed: u64, frame: u64, camera: usize) -> u64 {
    let mut z = seed
        ^ frame.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (camera as u64).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Renders one rig frame of `tags`.
///
/// # Errors
/// As [`render`].
pub fn render_rig(
    rig: &Rig,
    tags: &[PlacedTag],
    settings: &RenderSettings,
    seed: u64,
    frame: u64,
) -> Result<Vec<GrayImage>> {
    rig.cameras()
        .iter()
        .enumerate()
        .map(|(ci, c)| {
            render(
                &c.model,
                &c.camera_to_palm,
                tags,
                settings,
                frame_seed(seed, frame, ci),
            )
        })
        .collect()
}

impl<F: FnMut(u64) -> Option<Vec<PlacedTag>>> FrameSource for SyntheticSource<F> {
    fn next_frame(&mut self) -> Result<Option<RigFrame>> {
        let Some(tags) = (self.scene)(self.frame) else {
            return Ok(None);
        };
        let images = render_rig(&self.rig, &tags, &self.settings, self.seed, self.frame)?;
        let timestamp = self.frame as f64 / self.rate_hz;
        self.frame += 1;
        Ok(Some(RigFrame { timestamp, images }))
    }
}

#[cfg(test)]
mod file_tests {
    use super::*;

    #[test]
    fn poses_are_written_labelled_and_old_unlabelled_ones_read() {
        let t = PlacedTag {
            id: 3,
            size: 0.015,
            pose: Isometry3::new(Vector3::new(0.01, -0.02, 0.1), Vector3::new(0.3, -0.2, 1.1)),
        };
        let v = serde_json::to_value(t).unwrap();
        let q = t.pose.rotation.quaternion();
        assert_eq!(
            v["pose"]["quaternion_wxyz"],
            serde_json::json!([q.w, q.i, q.j, q.k])
        );
        assert!(v["pose"].get("rotation").is_none());
        assert_eq!(serde_json::from_value::<PlacedTag>(v).unwrap(), t);
        // nalgebra's own form, as truth.json held it before.
        let old = serde_json::json!({"id": 3, "size": 0.015, "pose": serde_json::to_value(t.pose).unwrap()});
        assert!(old["pose"]["rotation"].is_array());
        let back: PlacedTag = serde_json::from_value(old).unwrap();
        assert!(back.pose.rotation.angle_to(&t.pose.rotation) < 1e-12);
        assert!((back.pose.translation.vector - t.pose.translation.vector).norm() < 1e-15);
    }
}
