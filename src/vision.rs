//! Vision in the loop (simulation): the handwriting task with the four-camera AprilTag rig of
//! `tag-tracker` as Alg. 1's tracker instead of the ideal `SimTracker`.
//!
//! Each observation renders the simulated Model O's state into the rig's four cameras — a 15 mm tag
//! on each distal link (placed from the energy model's contact and contact normal: on a mount on
//! the back of the link tilted 50° up, with the Model O's default marker → contact offset), a
//! 30 mm tag on the object whose centre is the POM — and `tag-tracker` reads the contacts and
//! the POM back from the pixels. Alg. 1 then sees only what the cameras see, with their noise and their
//! failures.

use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use pom_control::LearnedMap;
use pom_control::experiments::{
    self, ExperimentError, LetterResult, MapKind, Plant, WRITING_OBJECT, WRITING_POM_HEIGHT,
    WritingParams,
};
use pom_control::sim::SharedSim;
use tag_tracker::render::{PlacedTag, RenderSettings};
use tag_tracker::synthetic::{hand_tags, model_o_rig};
use tag_tracker::{HandMarkers, RigTracker, SyntheticSource, TrackConfig, VisionTracker};

/// Why a vision-in-the-loop run could not be set up.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum VisionError {
    /// A letter outside A–Z.
    #[error("no letter {0:?}")]
    NoLetter(char),
    /// The simulation could not start.
    #[error("simulation: {0}")]
    Sim(String),
    /// The rig could not be built.
    #[error("rig: {0}")]
    Rig(#[from] tag_tracker::TagError),
}

/// The tags that show the simulation's present state: finger tags on the distal links, the
/// object's tag at the POM.
#[must_use]
pub fn scene(sim: &SharedSim, markers: &HandMarkers) -> Vec<PlacedTag> {
    let s = sim.borrow();
    let contacts = s.grasp.contacts();
    let normals = s.grasp.contact_normals();
    let rotations = std::array::from_fn(|i| {
        // The back of the link faces away from the object (against the inward contact normal);
        // the tag sits on a mount that tilts it 50° up from there, so that the overhead cameras
        // see it face-on enough (the bare back of the link faces them at ~80°, past the grazing
        // limit). y runs up the mount, towards the tip.
        let back = (-normals[i]).normalize();
        let up = Vector3::z() - back * back.dot(&Vector3::z());
        let up = up
            .try_normalize(1e-6)
            .unwrap_or_else(|| back.cross(&Vector3::x()).normalize());
        let tilt = 50f64.to_radians();
        let z = (back * tilt.cos() + up * tilt.sin()).normalize();
        let y = (Vector3::z() - z * z.dot(&Vector3::z()))
            .try_normalize(1e-6)
            .unwrap_or(up);
        let x = y.cross(&z);
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_basis_unchecked(&[x, y, z]))
    });
    hand_tags(markers, &contacts, &rotations, &s.pom_pose())
}

/// Writes each letter of `text` with the rig's cameras as the tracker: the protocol, the
/// waypoints and the rows are `pom_control::experiments::write_letter`'s
/// ([`experiments::write_letter_tracked`]); only the tracker differs (the POM path is the one the
/// cameras saw).
///
/// # Errors
/// [`VisionError`] when a letter, the start grasp or the rig cannot be set up; a run that ends
/// because the cameras lost the tags is a row with `reached = false`.
pub fn write_text_vision(
    text: &str,
    plant: &Plant,
    learned: Option<&LearnedMap>,
    params: &WritingParams,
    seed: u64,
) -> Result<Vec<LetterResult>, VisionError> {
    write_text_vision_observed(text, plant, learned, params, seed, &mut |_, _| {})
}

/// [`write_text_vision`], calling `on_letter(k, row)` when the `k`-th letter (from 0) is written:
/// the same rows for the same seed, with progress (the demo's stage bar).
///
/// # Errors
/// As [`write_text_vision`].
pub fn write_text_vision_observed(
    text: &str,
    plant: &Plant,
    learned: Option<&LearnedMap>,
    params: &WritingParams,
    seed: u64,
    on_letter: &mut dyn FnMut(usize, &LetterResult),
) -> Result<Vec<LetterResult>, VisionError> {
    let markers = HandMarkers::model_o();
    let rig = model_o_rig()?;
    let object =
        experiments::triangle(WRITING_OBJECT).map_err(|e| VisionError::Sim(e.to_string()))?;
    let map = learned.map_or(MapKind::Exact, MapKind::Learned);
    let mut out = Vec::new();
    for (k, c) in text.chars().filter(|c| !c.is_whitespace()).enumerate() {
        let tracker = |sim: &SharedSim| -> Result<_, tag_tracker::TagError> {
            let sim = sim.clone();
            let source = SyntheticSource::new(
                rig.clone(),
                RenderSettings::realistic(),
                seed ^ (k as u64) << 32,
                30.0,
                move |_| Some(scene(&sim, &markers)),
            );
            Ok(VisionTracker::new(
                source,
                RigTracker::new(rig.clone(), TrackConfig::default())?,
                markers,
                0.01,
            ))
        };
        let row = experiments::write_letter_tracked(
            c,
            &object,
            WRITING_POM_HEIGHT,
            plant,
            map,
            params,
            tracker,
            &mut (),
        )
        .map_err(|e| match e {
            ExperimentError::NoLetter(c) => VisionError::NoLetter(c),
            other => VisionError::Sim(other.to_string()),
        })?;
        on_letter(k, &row);
        out.push(row);
    }
    Ok(out)
}
