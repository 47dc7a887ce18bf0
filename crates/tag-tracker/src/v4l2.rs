//! Linux V4L2 cameras as a frame source (feature `v4l2`): one device per rig camera, captured by
//! memory-mapped streaming in 8-bit grey (`GREY`) or, failing that, YUYV (whose luma is used).

use std::path::{Path, PathBuf};
use std::time::Instant;

use v4l::buffer::Type;
use v4l::io::mmap::Stream;
use v4l::io::traits::CaptureStream;
use v4l::video::Capture;
use v4l::{Device, FourCC};

use crate::error::{Result, TagError};
use crate::fuse::RigFrame;
use crate::image::GrayImage;
use crate::rig::Rig;
use crate::source::FrameSource;

struct Camera {
    path: PathBuf,
    stream: Stream<'static>,
    width: u32,
    height: u32,
    stride: usize,
    yuyv: bool,
    // The device stays open while its stream runs.
    _device: Device,
}

/// V4L2 devices (`/dev/video0`, …), one per rig camera in the rig's order, set to each camera's
/// image size. A rig frame is one frame from each device, grabbed in turn; its timestamp is the
/// time of the first grab since the source opened.
pub struct V4l2Source {
    cameras: Vec<Camera>,
    start: Instant,
}

impl std::fmt::Debug for V4l2Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let paths: Vec<&Path> = self.cameras.iter().map(|c| c.path.as_path()).collect();
        f.debug_struct("V4l2Source")
            .field("devices", &paths)
            .finish()
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> TagError + '_ {
    move |source| TagError::Io {
        path: path.to_owned(),
        source,
    }
}

impl V4l2Source {
    /// Opens `devices` (one per camera of `rig`, in its order) at the cameras' image sizes.
    ///
    /// # Errors
    /// [`TagError::FrameCount`] for a device count other than the rig's cameras; [`TagError::Io`]
    /// for a device that cannot be opened, set or streamed; [`TagError::FrameSize`] when a device
    /// will not take its camera's size.
    pub fn open(devices: &[PathBuf], rig: &Rig) -> Result<Self> {
        if devices.len() != rig.cameras().len() {
            return Err(TagError::FrameCount {
                expected: rig.cameras().len(),
                found: devices.len(),
            });
        }
        let mut cameras = Vec::with_capacity(devices.len());
        for (path, cam) in devices.iter().zip(rig.cameras()) {
            let device = Device::with_path(path).map_err(io(path))?;
            let mut fmt = device.format().map_err(io(path))?;
            fmt.width = cam.model.width();
            fmt.height = cam.model.height();
            fmt.fourcc = FourCC::new(b"GREY");
            let mut got = device.set_format(&fmt).map_err(io(path))?;
            if got.fourcc != FourCC::new(b"GREY") {
                fmt.fourcc = FourCC::new(b"YUYV");
                got = device.set_format(&fmt).map_err(io(path))?;
            }
            let yuyv = got.fourcc == FourCC::new(b"YUYV");
            if (!yuyv && got.fourcc != FourCC::new(b"GREY"))
                || got.width != cam.model.width()
                || got.height != cam.model.height()
            {
                return Err(TagError::FrameSize {
                    camera: cam.name.clone(),
                    width: cam.model.width(),
                    height: cam.model.height(),
                    found_width: got.width,
                    found_height: got.height,
                });
            }
            let stream = Stream::with_buffers(&device, Type::VideoCapture, 4).map_err(io(path))?;
            cameras.push(Camera {
                path: path.clone(),
                stream,
                width: got.width,
                height: got.height,
                stride: got.stride as usize,
                yuyv,
                _device: device,
            });
        }
        Ok(Self {
            cameras,
            start: Instant::now(),
        })
    }
}

impl FrameSource for V4l2Source {
    fn next_frame(&mut self) -> Result<Option<RigFrame>> {
        let mut images = Vec::with_capacity(self.cameras.len());
        let mut timestamp = None;
        for c in &mut self.cameras {
            let (buf, _meta) = c.stream.next().map_err(io(&c.path))?;
            timestamp.get_or_insert_with(|| self.start.elapsed().as_secs_f64());
            let (w, h) = (c.width as usize, c.height as usize);
            let bpp = if c.yuyv { 2 } else { 1 };
            let stride = c.stride.max(w * bpp);
            if buf.len() < stride * (h - 1) + w * bpp {
                return Err(TagError::Image {
                    what: c.path.display().to_string(),
                    reason: format!("a {}-byte buffer for a {w}×{h} frame", buf.len()),
                });
            }
            let mut data = Vec::with_capacity(w * h);
            for y in 0..h {
                let row = &buf[y * stride..y * stride + w * bpp];
                if c.yuyv {
                    data.extend(row.iter().step_by(2));
                } else {
                    data.extend_from_slice(row);
                }
            }
            images.push(GrayImage::new(c.width, c.height, data)?);
        }
        Ok(Some(RigFrame {
            timestamp: timestamp.unwrap_or(0.0),
            images,
        }))
    }
}
