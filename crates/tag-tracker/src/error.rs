//! The crate's one error type.

use std::path::PathBuf;

/// Why a tag-tracker call failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TagError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Image bytes that do not decode (garbage, truncated, unsupported).
    #[error("image {what}: {reason}")]
    Image {
        /// The file name or "bytes".
        what: String,
        /// What is wrong.
        reason: String,
    },
    /// An image of zero size, or whose pixel buffer does not match its size.
    #[error("image of {width}×{height} pixels with {len} bytes: {reason}")]
    ImageSize {
        /// Width, px.
        width: u32,
        /// Height, px.
        height: u32,
        /// Length of the pixel buffer.
        len: usize,
        /// What is wrong.
        reason: &'static str,
    },
    /// A frame whose size is not its camera's.
    #[error(
        "camera {camera}: frame of {found_width}×{found_height} px, the camera's intrinsics are for {width}×{height}"
    )]
    FrameSize {
        /// The camera's name.
        camera: String,
        /// The camera's width, px.
        width: u32,
        /// The camera's height, px.
        height: u32,
        /// The frame's width, px.
        found_width: u32,
        /// The frame's height, px.
        found_height: u32,
    },
    /// A rig frame with the wrong number of images.
    #[error("a rig frame of {found} images for a rig of {expected} cameras")]
    FrameCount {
        /// The rig's cameras.
        expected: usize,
        /// The images given.
        found: usize,
    },
    /// Camera directories of a recording with different numbers of frames.
    #[error(
        "camera {camera} has {frames} frame(s) in {dir}, camera {first_camera} has {first_frames}: every camera needs one image per rig frame"
    )]
    CameraFrames {
        /// The camera whose count differs from the first camera's.
        camera: String,
        /// Its frames.
        frames: usize,
        /// Its directory.
        dir: PathBuf,
        /// The rig's first camera.
        first_camera: String,
        /// Its frames.
        first_frames: usize,
    },
    /// A file that is not valid YAML or JSON.
    #[error("{file}: not valid {format}: {reason}")]
    Parse {
        /// The file.
        file: String,
        /// "YAML" or "JSON".
        format: &'static str,
        /// The parser's message.
        reason: String,
    },
    /// A missing or wrong-typed field of a rig, intrinsics, markers or scene file.
    #[error("{file}: field `{field}`: {reason}")]
    Field {
        /// The file.
        file: String,
        /// The field's path (`cameras[1].camera_to_palm.translation`).
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A camera parameter out of its range (a non-positive focal length, a NaN).
    #[error("camera parameter {parameter} = {value}: {reason}")]
    Intrinsics {
        /// The parameter.
        parameter: &'static str,
        /// Its value.
        value: f64,
        /// The rule it breaks.
        reason: &'static str,
    },
    /// A tag ID listed twice where IDs must be unique.
    #[error("tag {id} listed twice in {context}")]
    DuplicateTag {
        /// The tag ID.
        id: u32,
        /// Where.
        context: String,
    },
    /// A tag size that is not a positive finite length.
    #[error("tag {id}: size {size} m is not a positive finite length")]
    TagSize {
        /// The tag ID.
        id: u32,
        /// The size, m.
        size: f64,
    },
    /// A tag ID outside the family.
    #[error("tag {id} is not in {family} (IDs 0..{count})")]
    UnknownTag {
        /// The tag ID.
        id: u32,
        /// The family's name.
        family: &'static str,
        /// The family's size.
        count: usize,
    },
    /// The AprilTag library could not be set up or run.
    #[error("AprilTag detector: {reason}")]
    Detector {
        /// What failed.
        reason: String,
    },
    /// Four corners from which no pose follows (collinear, behind the camera, non-finite).
    #[error("no pose from these corners: {reason}")]
    Degenerate {
        /// Why.
        reason: &'static str,
    },
    /// A detector or tracker parameter out of range.
    #[error("parameter {name} = {value}: {reason}")]
    Parameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The rule it breaks.
        reason: &'static str,
    },
    /// Rig calibration could not find a camera's extrinsics.
    #[error("calibrating camera {camera}: {reason}")]
    Calibration {
        /// The camera.
        camera: String,
        /// Why.
        reason: String,
    },
    /// The contacts give no grasp frame.
    #[error("grasp frame: {0}")]
    Grasp(#[from] grasp_frame::GraspError),
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, TagError>;

pub(crate) fn io_err(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> TagError {
    let path = path.into();
    move |source| TagError::Io { path, source }
}

#[cfg(test)]
mod tests {
    use std::error::Error as _;

    use super::*;

    #[test]
    fn a_missing_file_is_an_io_error_naming_the_path_with_the_io_error_as_source() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("none.png");
        let err = crate::GrayImage::open(&path).expect_err("there is no file");
        assert!(matches!(&err, TagError::Io { path: p, .. } if *p == path));
        assert!(
            err.to_string()
                .starts_with(&format!("{}: ", path.display())),
            "{err}"
        );
        let io = err
            .source()
            .and_then(|s| s.downcast_ref::<std::io::Error>())
            .expect("the source is the std::io::Error");
        assert_eq!(io.kind(), std::io::ErrorKind::NotFound);
    }
}
