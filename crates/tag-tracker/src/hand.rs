//! The paper's state detection (Fig. 3, 6): contacts from finger markers, T and X through
//! `grasp-frame`, the POM from the object's tag.

use std::path::Path;

use grasp_frame::{ContactTriangle, GraspFrame};
use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::doc;
use crate::error::{Result, TagError, io_err};
use crate::fuse::{FrameReport, TagRejection};
use crate::rig::{parse_pose, pose_value};

/// A finger's marker: its tag and where the fingertip contact is in the tag's frame (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FingerMarker {
    /// The tag on the back of the distal link.
    pub tag: u32,
    /// The contact point in the tag frame, m (the tag frame: origin at the tag's centre, x right
    /// and y up on the upright tag, z out of its face).
    pub contact_in_tag: Point3<f64>,
}

/// The object's marker: its tag and the POM's pose in the tag's frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObjectMarker {
    /// The tag on the object.
    pub tag: u32,
    /// POM frame → tag frame (identity: the tag's centre is the POM, as in the handwriting task).
    pub pom_in_tag: Isometry3<f64>,
}

/// Where the markers are: three finger markers (p1 thumb, p2 the +x finger, p3 the −x finger,
/// the order `grasp-frame` expects) and the object's marker. The four tags are distinct.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HandMarkers {
    fingers: [FingerMarker; 3],
    object: ObjectMarker,
}

impl HandMarkers {
    /// Markers of three fingers and the object.
    ///
    /// # Errors
    /// [`TagError::DuplicateTag`] when two markers share a tag; [`TagError::UnknownTag`] outside
    /// tag36h11; [`TagError::Field`] for a non-finite offset.
    pub fn new(fingers: [FingerMarker; 3], object: ObjectMarker) -> Result<Self> {
        let ids = [fingers[0].tag, fingers[1].tag, fingers[2].tag, object.tag];
        for (i, id) in ids.iter().enumerate() {
            crate::TagFamily::Tag36h11.check(*id)?;
            if ids[..i].contains(id) {
                return Err(TagError::DuplicateTag {
                    id: *id,
                    context: "the hand markers".into(),
                });
            }
        }
        let finite = fingers
            .iter()
            .all(|f| f.contact_in_tag.iter().all(|x| x.is_finite()))
            && object
                .pom_in_tag
                .translation
                .vector
                .iter()
                .all(|x| x.is_finite());
        if !finite {
            return Err(TagError::Field {
                file: "hand markers".into(),
                field: "contact_in_tag".into(),
                reason: "not finite".into(),
            });
        }
        Ok(Self { fingers, object })
    }

    /// The defaults for the Yale OpenHand Model O (docs/tracking.md): tags 1, 2, 3 (15 mm) on
    /// the backs of the distal links of the thumb, the +x and the −x finger, each 25 mm from its
    /// distal pivot, y along the link towards the tip, z out of the back; the contact 12.5 mm
    /// further along the link and 12 mm through it (the pad's centre, 37.5 mm from the pivot);
    /// tag 0 (30 mm) on the object, its centre the POM.
    #[must_use]
    pub fn model_o() -> Self {
        let f = |tag| FingerMarker {
            tag,
            contact_in_tag: Point3::new(0.0, 0.0125, -0.012),
        };
        Self {
            fingers: [f(1), f(2), f(3)],
            object: ObjectMarker {
                tag: 0,
                pom_in_tag: Isometry3::identity(),
            },
        }
    }

    /// The finger markers, p1..p3.
    #[must_use]
    pub fn fingers(&self) -> &[FingerMarker; 3] {
        &self.fingers
    }

    /// The object marker.
    #[must_use]
    pub fn object(&self) -> &ObjectMarker {
        &self.object
    }

    /// Reads a hand-markers file (YAML or JSON):
    ///
    /// ```yaml
    /// fingers:                       # p1 (thumb), p2 (+x finger), p3 (−x finger)
    ///   - {tag: 1, contact_in_tag: [0.0, 0.0125, -0.012]}
    ///   - {tag: 2, contact_in_tag: [0.0, 0.0125, -0.012]}
    ///   - {tag: 3, contact_in_tag: [0.0, 0.0125, -0.012]}
    /// object:
    ///   tag: 0
    ///   pom_in_tag: {translation: [0, 0, 0], quaternion_wxyz: [1, 0, 0, 0]}   # optional
    /// ```
    ///
    /// # Errors
    /// [`TagError::Io`], [`TagError::Parse`], [`TagError::Field`] naming the field,
    /// [`TagError::DuplicateTag`].
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(io_err(path))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// As [`HandMarkers::load`] from text.
    ///
    /// # Errors
    /// As [`HandMarkers::load`].
    pub fn parse(text: &str, file: &str) -> Result<Self> {
        let v = doc::parse(text, file)?;
        let root = doc::root(file, &v);
        let list = root.key("fingers")?;
        let items = list.array()?;
        if items.len() != 3 {
            return Err(list.err(format!("expected 3 fingers, found {}", items.len())));
        }
        let mut fingers = [FingerMarker {
            tag: 0,
            contact_in_tag: Point3::origin(),
        }; 3];
        for (f, n) in fingers.iter_mut().zip(&items) {
            let c = n.key("contact_in_tag")?.f64s(Some(3))?;
            *f = FingerMarker {
                tag: n.key("tag")?.u32()?,
                contact_in_tag: Point3::new(c[0], c[1], c[2]),
            };
        }
        let o = root.key("object")?;
        let pom_in_tag = match o.opt("pom_in_tag") {
            Some(p) => parse_pose(&p)?,
            None => Isometry3::identity(),
        };
        Self::new(
            fingers,
            ObjectMarker {
                tag: o.key("tag")?.u32()?,
                pom_in_tag,
            },
        )
    }

    /// The markers as the file format of [`HandMarkers::load`] (YAML).
    #[must_use]
    pub fn to_yaml(&self) -> String {
        let fingers: Vec<_> = self
            .fingers
            .iter()
            .map(|f| json!({"tag": f.tag, "contact_in_tag": [f.contact_in_tag.x, f.contact_in_tag.y, f.contact_in_tag.z]}))
            .collect();
        doc::to_yaml(&json!({"fingers": fingers,
            "object": {"tag": self.object.tag, "pom_in_tag": pose_value(&self.object.pom_in_tag)}}))
    }
}

/// The hand-object state of one rig frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HandState {
    /// The frame's timestamp, s.
    pub timestamp: f64,
    /// The contacts p1, p2, p3, palm frame, m.
    pub contacts: [Point3<f64>; 3],
    /// The contact triangle T.
    pub triangle: ContactTriangle,
    /// The grasp frame X (Eq. 7).
    pub grasp: GraspFrame,
    /// The POM's pose, palm frame.
    pub pom: Isometry3<f64>,
    /// The reprojection RMS of the four tags (fingers p1..p3, then the object), px.
    pub rms_px: [f64; 4],
}

/// Why the hand state could not be observed: a tracker failure, never a wrong state.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrackFailure {
    /// A marker's tag was not detected in any camera.
    #[error("tag {tag} not seen")]
    NotSeen {
        /// The tag.
        tag: u32,
    },
    /// A marker's tag was seen by too few cameras.
    #[error("tag {tag} seen by {seen} camera(s), {required} required")]
    TooFewCameras {
        /// The tag.
        tag: u32,
        /// Cameras that saw it.
        seen: usize,
        /// Cameras required.
        required: usize,
    },
    /// A marker's pose fits its corners badly.
    #[error("tag {tag}: reprojection RMS {rms_px:.3} px over {limit_px:.3} px")]
    Rms {
        /// The tag.
        tag: u32,
        /// The RMS, px.
        rms_px: f64,
        /// The limit, px.
        limit_px: f64,
    },
    /// A marker seen only at grazing angles.
    #[error("tag {tag} seen only at grazing angles ({angle_deg:.1}° > {limit_deg:.1}°)")]
    Grazing {
        /// The tag.
        tag: u32,
        /// The smallest angle, degrees.
        angle_deg: f64,
        /// The limit, degrees.
        limit_deg: f64,
    },
    /// A point moved further since the last accepted state than the hand can move it (an
    /// outlier).
    #[error("{what} jumped {distance_m:.4} m since the last frame (limit {limit_m:.4} m)")]
    Jump {
        /// "p1", "p2", "p3" or "POM".
        what: &'static str,
        /// The distance, m.
        distance_m: f64,
        /// The limit, m.
        limit_m: f64,
    },
    /// Every view of a marker's tag had part of its border covered.
    #[error("tag {tag} partly covered in every view ({cameras} camera(s))")]
    Occluded {
        /// The tag.
        tag: u32,
        /// Cameras whose view was partly covered.
        cameras: usize,
    },
    /// Two poses of a marker's tag fit its corners nearly equally well, and no recent pose picks
    /// one (one camera, steep view): reported rather than guessed.
    #[error(
        "tag {tag}: ambiguous pose (RMS {rms_px:.3} vs {alternative_rms_px:.3} px, {apart_deg:.0}° apart)"
    )]
    Ambiguous {
        /// The tag.
        tag: u32,
        /// The better pose's RMS, px.
        rms_px: f64,
        /// The other pose's RMS, px.
        alternative_rms_px: f64,
        /// The rotation between them, degrees.
        apart_deg: f64,
    },
    /// No pose followed from a marker's corners.
    #[error("tag {tag}: {reason}")]
    Degenerate {
        /// The tag.
        tag: u32,
        /// Why.
        reason: String,
    },
    /// The contacts give no grasp frame (collinear, coincident).
    #[error("no grasp frame from the contacts: {0}")]
    Grasp(#[from] grasp_frame::GraspError),
    /// The frame source failed (a file, a camera, a frame of the wrong size).
    #[error("frame source: {0}")]
    Source(#[from] TagError),
    /// The frame source has no more frames.
    #[error("the frame source has no more frames")]
    EndOfFrames,
}

impl TrackFailure {
    fn from_rejection(r: &TagRejection) -> Self {
        match r {
            TagRejection::TooFewCameras { id, seen, required } => Self::TooFewCameras {
                tag: *id,
                seen: *seen,
                required: *required,
            },
            TagRejection::Grazing {
                id,
                angle_deg,
                limit_deg,
            } => Self::Grazing {
                tag: *id,
                angle_deg: *angle_deg,
                limit_deg: *limit_deg,
            },
            TagRejection::Rms {
                id,
                rms_px,
                limit_px,
            } => Self::Rms {
                tag: *id,
                rms_px: *rms_px,
                limit_px: *limit_px,
            },
            TagRejection::Degenerate { id, reason } => Self::Degenerate {
                tag: *id,
                reason: reason.clone(),
            },
            TagRejection::NoSize { id } => Self::Degenerate {
                tag: *id,
                reason: "no size in the rig".into(),
            },
            TagRejection::Occluded { id, cameras, .. } => Self::Occluded {
                tag: *id,
                cameras: *cameras,
            },
            TagRejection::Ambiguous {
                id,
                rms_px,
                alternative_rms_px,
                apart_deg,
            } => Self::Ambiguous {
                tag: *id,
                rms_px: *rms_px,
                alternative_rms_px: *alternative_rms_px,
                apart_deg: *apart_deg,
            },
        }
    }
}

/// The hand state in a frame's report.
///
/// # Errors
/// The [`TrackFailure`] of the first marker without a pose, or [`TrackFailure::Grasp`].
pub fn hand_state(
    markers: &HandMarkers,
    report: &FrameReport,
) -> std::result::Result<HandState, TrackFailure> {
    let pose_of = |tag: u32| match report.tags.get(&tag) {
        Some(t) => Ok((t.tag_to_palm, t.rms_px)),
        None => Err(match report.rejected.get(&tag) {
            Some(r) => TrackFailure::from_rejection(r),
            None => TrackFailure::NotSeen { tag },
        }),
    };
    let mut contacts = [Point3::origin(); 3];
    let mut rms = [0.0; 4];
    for (i, f) in markers.fingers.iter().enumerate() {
        let (pose, r) = pose_of(f.tag)?;
        contacts[i] = pose * f.contact_in_tag;
        rms[i] = r;
    }
    let (obj, r) = pose_of(markers.object.tag)?;
    rms[3] = r;
    let pom = obj * markers.object.pom_in_tag;
    let [p1, p2, p3] = contacts;
    let grasp = GraspFrame::from_contacts(p1, p2, p3)?;
    let triangle = ContactTriangle::from_contacts(p1, p2, p3)?;
    Ok(HandState {
        timestamp: report.timestamp,
        contacts,
        triangle,
        grasp,
        pom,
        rms_px: rms,
    })
}

/// Checks a new state against the last accepted one: no contact or POM may have moved more than
/// `limit_m`.
///
/// # Errors
/// [`TrackFailure::Jump`] naming the first point that moved too far.
pub(crate) fn check_jump(
    last: &HandState,
    new: &HandState,
    limit_m: f64,
) -> std::result::Result<(), TrackFailure> {
    let names = ["p1", "p2", "p3"];
    for (i, name) in names.iter().enumerate() {
        let d = (new.contacts[i] - last.contacts[i]).norm();
        if d.is_nan() || d > limit_m {
            return Err(TrackFailure::Jump {
                what: name,
                distance_m: d,
                limit_m,
            });
        }
    }
    let d = (new.pom.translation.vector - last.pom.translation.vector).norm();
    if d.is_nan() || d > limit_m {
        return Err(TrackFailure::Jump {
            what: "POM",
            distance_m: d,
            limit_m,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markers_file_round_trips_and_rejects_duplicates() {
        let m = HandMarkers::model_o();
        assert_eq!(HandMarkers::parse(&m.to_yaml(), "m.yaml").unwrap(), m);
        let dup = m.to_yaml().replacen("tag: 2", "tag: 1", 1);
        assert!(matches!(
            HandMarkers::parse(&dup, "m.yaml"),
            Err(TagError::DuplicateTag { id: 1, .. })
        ));
        let e = HandMarkers::parse("fingers: []\nobject: {tag: 0}\n", "m.yaml").unwrap_err();
        assert!(
            matches!(&e, TagError::Field { field, .. } if field == "fingers"),
            "{e}"
        );
    }
}
