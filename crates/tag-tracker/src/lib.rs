// The README is the crate's documentation and its example a doctest; the example renders its
// frames and writes them as PNG, so it needs the default features. Other feature sets get the
// short overview below.
#![cfg_attr(
    all(feature = "tracker", feature = "render", feature = "png"),
    doc = include_str!("../README.md")
)]
#![cfg_attr(
    not(all(feature = "tracker", feature = "render", feature = "png")),
    doc = "Multi-camera AprilTag tracking: calibrated cameras and rigs, detection, tag poses \
           fused over cameras, frame sources and the hand state as a `pom_control::Tracker`. \
           The README with its example is this page when the default features are on."
)]

mod calibrate;
mod camera;
pub mod detect;
mod doc;
mod error;
mod family;
mod fuse;
#[cfg(feature = "tracker")]
mod hand;
mod image;
mod intrinsics;
pub mod pose;
#[cfg(feature = "render")]
pub mod render;
mod rig;
mod search;
mod source;
#[cfg(all(feature = "render", feature = "tracker"))]
pub mod synthetic;
mod tag36h11;
#[cfg(feature = "tracker")]
mod tracker;
#[cfg(feature = "v4l2")]
mod v4l2;

// The tracker and what it reports.
pub use fuse::{
    FrameReport, RigFrame, RigTracker, SearchStats, TagEstimate, TagRejection, TrackConfig,
};
#[cfg(feature = "tracker")]
pub use hand::{FingerMarker, HandMarkers, HandState, ObjectMarker, TrackFailure, hand_state};
#[cfg(feature = "tracker")]
pub use tracker::VisionTracker;

// Cameras, rigs and their calibration.
pub use calibrate::{Board, BoardTag, CameraCalibration, calibrate_rig};
pub use camera::CameraModel;
pub use rig::{Rig, RigCamera, TagSizes};

// Detection.
pub use detect::{Detection, Detector, DetectorConfig};
pub use family::TagFamily;
pub use image::GrayImage;

// Frame sources.
#[cfg(feature = "render")]
pub use render::SyntheticSource;
pub use source::{FrameSource, ImageDirSource};
#[cfg(feature = "v4l2")]
pub use v4l2::V4l2Source;

pub use error::{Result, TagError};
