//! Frame sources: where rig frames come from. Image files here; the synthetic renderer's
//! `SyntheticSource` in `render` (feature `render`), V4L2 cameras in `v4l2` (feature `v4l2`).

use std::path::{Path, PathBuf};

use crate::error::{Result, TagError, io_err};
use crate::fuse::RigFrame;
use crate::image::GrayImage;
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
