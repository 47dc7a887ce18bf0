//! Frame sources: where rig frames come from (image files, a synthetic renderer, V4L2 cameras).

use std::path::{Path, PathBuf};

use nalgebra::Isometry3;

use crate::error::{Result, TagError, io_err};
use crate::fuse::RigFrame;
use crate::image::GrayImage;
use crate::render::{PlacedTag, RenderSettings, render};
use crate::rig::Rig;

/// Something that yields rig frames, one image per camera taken together.
pub trait FrameSource {
    /// The next rig frame, or `None` when there are no more.
    ///
    /// # Errors
    /// The source's failure to produce a frame (an unreadable file, a camera error).
    fn next_frame(&mut self) -> Result<Option<RigFrame>>;
}

impl<T: FrameSource + ?Sized> FrameSource for &mut T {
    fn next_frame(&mut self) -> Result<Option<RigFrame>> {
        (**self).next_frame()
    }
}

impl<T: FrameSource + ?Sized> FrameSource for Box<T> {
    fn next_frame(&mut self) -> Result<Option<RigFrame>> {
        (**self).next_frame()
    }
}

/// Image files: a directory with one sub-directory per camera, named as the rig's cameras, each
/// holding that camera's frames (PNG, PGM or JPEG) in file-name order; frame k is the k-th file
/// of every camera. Timestamps are k / `rate_hz`.
#[derive(Debug)]
pub struct ImageDirSource {
    files: Vec<Vec<PathBuf>>,
    next: usize,
    rate_hz: f64,
}

fn is_image(p: &Path) -> bool {
    p.extension().and_then(|e| e.to_str()).is_some_and(|e| {
        matches!(
            e.to_ascii_lowercase().as_str(),
            "png" | "pgm" | "jpg" | "jpeg"
        )
    })
}

impl ImageDirSource {
    /// The frames under `dir` for `rig`'s cameras.
    ///
    /// # Errors
    /// [`TagError::Io`] for a missing camera directory; [`TagError::CameraFrames`] when the
    /// cameras hold different numbers of frames; [`TagError::Parameter`] for a rate that is not
    /// positive.
    pub fn open(dir: &Path, rig: &Rig, rate_hz: f64) -> Result<Self> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(TagError::Parameter {
                name: "rate_hz",
                value: rate_hz,
                reason: "must be positive",
            });
        }
        let mut files = Vec::new();
        for c in rig.cameras() {
            let d = dir.join(&c.name);
            let mut list: Vec<PathBuf> = std::fs::read_dir(&d)
                .map_err(io_err(&d))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| is_image(p))
                .collect();
            list.sort();
            files.push(list);
        }
        let n = files[0].len();
        if let Some(i) = files.iter().position(|f| f.len() != n) {
            let cams = rig.cameras();
            return Err(TagError::CameraFrames {
                camera: cams[i].name.clone(),
                frames: files[i].len(),
                dir: dir.join(&cams[i].name),
                first_camera: cams[0].name.clone(),
                first_frames: n,
            });
        }
        Ok(Self {
            files,
            next: 0,
            rate_hz,
        })
    }

    /// The number of rig frames.
    #[must_use]
    pub fn len(&self) -> usize {
        self.files[0].len()
    }

    /// Whether there are no frames.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl FrameSource for ImageDirSource {
    fn next_frame(&mut self) -> Result<Option<RigFrame>> {
        if self.next >= self.len() {
            return Ok(None);
        }
        let k = self.next;
        self.next += 1;
        let images = self
            .files
            .iter()
            .map(|f| GrayImage::open(&f[k]))
            .collect::<Result<Vec<_>>>()?;
        Ok(Some(RigFrame {
            timestamp: k as f64 / self.rate_hz,
            images,
        }))
    }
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

/// The four-camera rig of the paper's Fig. 6 as simulated here: cameras of `width × height` px
/// with focal length `focal` px and mild distortion, `height_m` above the palm at the corners of
/// a square of half-side `offset_m`, each looking at the point `target_z` above the palm centre.
///
/// # Errors
/// As [`crate::CameraModel::new`].
pub fn overhead_rig(
    width: u32,
    height: u32,
    focal: f64,
    height_m: f64,
    offset_m: f64,
    target_z: f64,
    tags: crate::TagSizes,
) -> Result<Rig> {
    let mut cams = Vec::new();
    let dist = [
        [-0.08, 0.03, 0.0004, -0.0003, -0.004],
        [-0.06, 0.02, -0.0002, 0.0005, 0.0],
        [-0.1, 0.05, 0.0003, 0.0002, -0.01],
        [-0.07, 0.025, -0.0004, -0.0001, 0.0],
    ];
    for (i, (sx, sy)) in [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
        .into_iter()
        .enumerate()
    {
        let model = crate::CameraModel::new(
            width,
            height,
            [focal, focal * 1.002],
            [
                f64::from(width) / 2.0 - 0.5 + 3.0 * sx,
                f64::from(height) / 2.0 - 0.5 - 2.0 * sy,
            ],
            dist[i],
        )?;
        let eye = nalgebra::Point3::new(sx * offset_m, sy * offset_m, height_m);
        let target = nalgebra::Point3::new(0.0, 0.0, target_z);
        // The camera looks along +z at the target; its y axis points down the image, as near
        // palm −y as the view allows.
        let z = (target - eye).normalize();
        let up_hint = nalgebra::Vector3::new(0.0, -1.0, 0.0);
        let x = up_hint.cross(&z).normalize();
        let y = z.cross(&x);
        let r = nalgebra::Rotation3::from_basis_unchecked(&[x, y, z]);
        let camera_to_palm = Isometry3::from_parts(
            eye.coords.into(),
            nalgebra::UnitQuaternion::from_rotation_matrix(&r),
        );
        cams.push(crate::RigCamera {
            name: format!("cam{i}"),
            model,
            camera_to_palm,
            intrinsics_file: None,
        });
    }
    Rig::new(cams, tags)
}
