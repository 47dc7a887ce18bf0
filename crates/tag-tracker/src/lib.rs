#![doc = include_str!("../README.md")]

mod calibrate;
mod camera;
mod detect;
mod doc;
mod error;
mod family;
mod fuse;
#[cfg(feature = "tracker")]
mod hand;
mod image;
mod intrinsics;
mod pose;
mod render;
mod rig;
mod search;
mod source;
#[cfg(feature = "tracker")]
pub mod synthetic;
mod tag36h11;
#[cfg(feature = "tracker")]
mod tracker;
#[cfg(feature = "v4l2")]
mod v4l2;

pub use calibrate::{Board, BoardTag, CameraCalibration, calibrate_rig};
pub use camera::CameraModel;
pub use detect::{Detection, Detector, DetectorConfig, MIN_SEARCH_SIDE, Roi, border_score};
pub use error::{Result, TagError};
pub use family::TagFamily;
pub use fuse::{
    FrameReport, RigFrame, RigTracker, SearchStats, TagEstimate, TagRejection, TrackConfig,
    corner_sigma_px,
};
#[cfg(feature = "tracker")]
pub use hand::{
    FingerMarker, HandMarkers, HandState, ObjectMarker, TrackFailure, check_jump, hand_state,
    tag_pose_for_contact,
};
pub use image::{GrayImage, MAX_DIMENSION};
pub use intrinsics::{parse_intrinsics, read_intrinsics, to_ros_yaml};
pub use pose::{
    View, ippe_square, refine, refine_camera, refine_weighted, reprojection_rms,
    single_camera_pose, tag_corners, view_angle,
};
pub use render::{PlacedTag, RenderSettings, TagTruth, render, truth};
pub use rig::{Rig, RigCamera, TagSizes};
pub use source::{
    FrameSource, ImageDirSource, SyntheticSource, frame_seed, overhead_rig, render_rig,
};
#[cfg(feature = "tracker")]
pub use tracker::VisionTracker;
#[cfg(feature = "v4l2")]
pub use v4l2::V4l2Source;
