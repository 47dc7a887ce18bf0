//! Vision in the loop (simulation): the handwriting task with the four-camera AprilTag rig of
//! `tag-tracker` as Alg. 1's tracker instead of the ideal `SimTracker`.
//!
//! Each observation renders the simulated Model O's state into the rig's four cameras — a 15 mm tag
//! on each distal link (placed from the energy model's contact and contact normal: on a mount on
//! the back of the link tilted 50° up, with the Model O's default marker → contact offset), a
//! 30 mm tag on the object whose centre is the POM — and `tag-tracker` reads the contacts and
//! the POM back from the pixels. Alg. 1 then sees only what the cameras see, with their noise and their
//! failures.

use std::collections::BTreeMap;

use grasp_frame::{ContactTriangle, GraspFrame, Twist};
use nalgebra::{Point3, Rotation3, UnitQuaternion, Vector3};
use pom_control::experiments::{
    LetterResult, Plant, WRITING_OBJECT_CM, WRITING_POM_HEIGHT, WritingParams, start_grasp,
};
use pom_control::letters::Letter;
use pom_control::sim::{ModelMap, SharedSim, SimError, SimHand, SimSetup};
use pom_control::{ControlObserver, LearnedMap, LearnedMapError, PomController, TransitionMap};
use tag_tracker::synthetic::{FINGER_TAG_SIZE, OBJECT_TAG_SIZE};
use tag_tracker::{
    HandMarkers, PlacedTag, RenderSettings, RigTracker, SyntheticSource, TagSizes, TrackConfig,
    VisionTracker, overhead_rig, tag_pose_for_contact,
};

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

enum Map<'a> {
    Learned(&'a LearnedMap),
    Model(ModelMap),
}

#[derive(Debug, thiserror::Error)]
enum MapError {
    #[error(transparent)]
    Learned(#[from] LearnedMapError),
    #[error(transparent)]
    Model(#[from] SimError),
}

impl TransitionMap for Map<'_> {
    type Error = MapError;
    fn actuators(&self) -> usize {
        3
    }
    fn actuation(
        &self,
        x: &GraspFrame,
        s: &Twist,
        t: &ContactTriangle,
        out: &mut [f64],
    ) -> Result<(), MapError> {
        match self {
            Map::Learned(m) => Ok(m.actuation(x, s, t, out)?),
            Map::Model(m) => Ok(m.actuation(x, s, t, out)?),
        }
    }
}

#[derive(Default)]
struct Watch {
    path: Vec<[f64; 2]>,
    iterations: usize,
}

impl ControlObserver for Watch {
    fn on_pom(&mut self, _i: usize, m: &Point3<f64>, _e: f64) {
        self.path.push([m.x, m.y]);
    }
    fn on_command(&mut self, _i: usize, _step: &[f64]) {
        self.iterations += 1;
    }
}

/// The tags that show the simulation's present state: finger tags on the distal links, the
/// object's tag at the POM.
#[must_use]
pub fn scene(sim: &SharedSim, markers: &HandMarkers) -> Vec<PlacedTag> {
    let s = sim.borrow();
    let contacts = s.grasp.contacts();
    let normals = s.grasp.contact_normals();
    let mut tags = Vec::with_capacity(4);
    for ((m, c), n) in markers.fingers().iter().zip(&contacts).zip(&normals) {
        // The back of the link faces away from the object (against the inward contact normal);
        // the tag sits on a mount that tilts it 50° up from there, so that the overhead cameras
        // see it face-on enough (the bare back of the link faces them at ~80°, past the grazing
        // limit). y runs up the mount, towards the tip.
        let back = (-n).normalize();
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
        let r = UnitQuaternion::from_rotation_matrix(&Rotation3::from_basis_unchecked(&[x, y, z]));
        tags.push(PlacedTag {
            id: m.tag,
            size: FINGER_TAG_SIZE,
            pose: tag_pose_for_contact(m, c, r),
        });
    }
    let obj = markers.object();
    tags.push(PlacedTag {
        id: obj.tag,
        size: OBJECT_TAG_SIZE,
        pose: s.pom_pose() * obj.pom_in_tag.inverse(),
    });
    tags
}

/// Writes each letter of `text` with the rig's cameras as the tracker; the rows are those of
/// `pom_control::experiments::write_text` (final ε per waypoint, the POM path seen by the cameras).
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
    let markers = HandMarkers::model_o();
    let mut sizes = BTreeMap::from([(markers.object().tag, OBJECT_TAG_SIZE)]);
    for f in markers.fingers() {
        sizes.insert(f.tag, FINGER_TAG_SIZE);
    }
    let rig = overhead_rig(
        1280,
        720,
        900.0,
        0.40,
        0.15,
        0.10,
        TagSizes::new(None, sizes)?,
    )?;
    let sim_err = |e: &dyn std::fmt::Display| VisionError::Sim(e.to_string());
    let mut out = Vec::new();
    for (k, c) in text.chars().filter(|c| !c.is_whitespace()).enumerate() {
        let letter = Letter::new(c).ok_or(VisionError::NoLetter(c))?;
        let sides = WRITING_OBJECT_CM.map(|x| x / 100.0);
        let triangle =
            ContactTriangle::from_sides(sides[0], sides[1], sides[2]).map_err(|e| sim_err(&e))?;
        let start = start_grasp(plant, &triangle).map_err(|e| sim_err(&e))?;
        let setup = SimSetup::new(start, WRITING_POM_HEIGHT).map_err(|e| sim_err(&e))?;
        let waypoints = letter.waypoints_at(&setup.start);
        let hand = SimHand::new(setup.sim.clone(), setup.max_step).map_err(|e| sim_err(&e))?;
        let sim = setup.sim.clone();
        let m2 = markers;
        let source = SyntheticSource::new(
            rig.clone(),
            RenderSettings::realistic(),
            seed ^ (k as u64) << 32,
            30.0,
            move |_| Some(scene(&sim, &m2)),
        );
        let tracker = VisionTracker::new(
            source,
            RigTracker::new(rig.clone(), TrackConfig::default())?,
            markers,
            0.01,
        );
        let map = match learned {
            Some(m) => Map::Learned(m),
            None => Map::Model(ModelMap::new(setup.sim.clone())),
        };
        let cp = params
            .control
            .tolerance(params.tolerance)
            .max_iterations(params.max_iterations);
        let mut controller = PomController::new(hand, tracker, map, cp).map_err(|e| sim_err(&e))?;
        let mut watch = Watch::default();
        let outcomes = controller
            .run_waypoints(&waypoints, &mut watch)
            .map_err(|e| sim_err(&e))?;
        let errors: Vec<f64> = outcomes.iter().map(|o| o.error * 1000.0).collect();
        let n = errors.len().max(1) as f64;
        let mean = errors.iter().sum::<f64>() / n;
        let sd = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / n).sqrt();
        out.push(LetterResult {
            letter: c,
            waypoints: waypoints.len(),
            time_s: watch.iterations as f64 / 30.0,
            ptp_cm: letter.ptp_length() * 100.0,
            traveled_cm: outcomes.iter().skip(1).map(|o| o.traveled).sum::<f64>() * 100.0 + 0.0,
            error_mm_mean: mean,
            error_mm_sd: sd,
            reached: outcomes.len() == waypoints.len()
                && outcomes.iter().all(pom_control::Outcome::reached),
            target_xy: waypoints.iter().map(|w| [w.x, w.y]).collect(),
            path_xy: watch.path,
            path_breaks: Vec::new(),
            changes: Vec::new(),
            reachable: None,
        });
    }
    Ok(out)
}
