//! The handwriting task (Sec. V-B, Fig. 5): letters written by the POM in a plane parallel to the
//! palm, and the letter C while the object is pushed down in the grasp (Sec. V-C, Fig. 7).

use grasp_frame::ContactTriangle;
use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use super::paper::{CONTACT_CHANGES, WRITING_OBJECT, WRITING_POM_HEIGHT, triangle};
use super::{
    ExperimentError, MapKind, PlannerKind, Plant, SimController, controller, controller_with,
    grasp_near, start_grasp,
};
use crate::controller::ControllerParams;
use crate::letters::Letter;
use crate::observe::ControlObserver;
use crate::outcome::Outcome;
pub use crate::score::LetterResult;
use crate::score::{WaypointRecorder, iterations_time, score_letter};
use crate::sim::SharedSim;
use crate::sim::Simulation;
use crate::tracker::Tracker;
use crate::workspace::{ReachableSet, WorkspaceParams, reachable_set};

impl LetterResult {
    /// Sets [`LetterResult::reachable`] from `set`, the reachable set of the letter's start grasp
    /// (its waypoints lie in the palm-parallel plane through the set's start POM).
    pub fn count_reachable(&mut self, set: &ReachableSet, tolerance: f64) {
        let z = set.start.z;
        self.reachable = Some(
            self.target_xy
                .iter()
                .filter(|p| set.contains(&Point3::new(p[0], p[1], z), tolerance))
                .count(),
        );
    }
}

/// The reachable set of the handwriting object's start grasp (the grasp every letter of
/// [`write_letter`] starts from), the POM 7.5 cm above the grasp frame, over the 2 cm around the
/// start POM that the letters use.
///
/// # Errors
/// [`ExperimentError`] if the plant cannot grasp the object.
pub fn writing_reachable_set(
    plant: &Plant,
    params: &WorkspaceParams,
) -> Result<ReachableSet, ExperimentError> {
    let start = start_grasp(plant, &triangle(WRITING_OBJECT)?)?;
    let setup = Simulation::new(start.clone(), WRITING_POM_HEIGHT)?;
    let pom = setup.sim.borrow().pom;
    reachable_set(
        &start,
        &pom,
        &setup.start,
        &WorkspaceParams {
            region_radius: 0.02,
            ..*params
        },
    )
    .map_err(ExperimentError::from)
}

/// Parameters of the writing runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WritingParams {
    /// The threshold d, m (2 mm).
    pub tolerance: f64,
    /// Iterations allowed per waypoint (300).
    pub max_iterations: usize,
    /// The Cartesian velocity reference (speed, slowing); tolerance and budget are the above.
    pub control: ControllerParams,
    /// The planner that chooses each step (greedy Alg. 1 unless chosen).
    #[serde(default)]
    pub planner: PlannerKind,
}

impl Default for WritingParams {
    fn default() -> Self {
        Self {
            tolerance: 2e-3,
            max_iterations: 300,
            control: ControllerParams::new(),
            planner: PlannerKind::Greedy,
        }
    }
}

/// The letter's own record and the caller's observer, both told everything.
struct Tee<'a, O>(&'a mut WaypointRecorder, &'a mut O);

impl<O: ControlObserver> ControlObserver for Tee<'_, O> {
    fn on_pom(&mut self, i: usize, pom: &Point3<f64>, e: f64) {
        self.0.on_pom(i, pom, e);
        self.1.on_pom(i, pom, e);
    }
    fn on_command(&mut self, i: usize, s: &[f64]) {
        self.0.on_command(i, s);
        self.1.on_command(i, s);
    }
    fn on_outcome(&mut self, goal: &Point3<f64>, o: &Outcome) {
        self.0.on_outcome(goal, o);
        self.1.on_outcome(goal, o);
    }
}

/// Writes one letter with an object of triangle `object` and the POM `pom_height` above its
/// grasp frame, starting from a fresh grasp, the letter centred on the start POM in a plane
/// parallel to the palm. `observer` sees every iteration.
///
/// # Errors
/// [`ExperimentError::NoLetter`] for a character outside A–Z, and setup errors.
pub fn write_letter(
    c: char,
    object: &ContactTriangle,
    pom_height: f64,
    plant: &Plant,
    map: MapKind<'_>,
    params: &WritingParams,
    observer: &mut impl ControlObserver,
) -> Result<LetterResult, ExperimentError> {
    let (letter, _setup, waypoints, mut c) =
        prepare_letter(c, object, pom_height, plant, map, params)?;
    let mut watch = WaypointRecorder::default();
    c.run_waypoints(&waypoints, &mut Tee(&mut watch, observer))?;
    letter_result(&letter, &waypoints, &watch)
}

/// [`write_letter`] with a tracker of the caller's over the simulation: `tracker` is given the
/// fresh simulation (its shared state, to render or read) and returns the tracker Alg. 1 observes
/// through — cameras reading tags drawn from it, say (`dexmanip write --tracker vision`). The run,
/// its waypoints and its row are [`write_letter`]'s.
///
/// # Errors
/// As [`write_letter`], and [`ExperimentError::Tracker`] when `tracker` fails.
#[allow(clippy::too_many_arguments)]
pub fn write_letter_tracked<T, E>(
    c: char,
    object: &ContactTriangle,
    pom_height: f64,
    plant: &Plant,
    map: MapKind<'_>,
    params: &WritingParams,
    tracker: impl FnOnce(&SharedSim) -> Result<T, E>,
    observer: &mut impl ControlObserver,
) -> Result<LetterResult, ExperimentError>
where
    T: Tracker,
    E: std::error::Error + Send + Sync + 'static,
{
    let (letter, setup, waypoints) = prepare_setup(c, object, pom_height, plant)?;
    let tracker = tracker(&setup.sim).map_err(|e| ExperimentError::Tracker(Box::new(e)))?;
    let mut c = controller_with(&setup, map, letter_params(params), tracker, &params.planner)?;
    let mut watch = WaypointRecorder::default();
    c.run_waypoints(&waypoints, &mut Tee(&mut watch, observer))?;
    letter_result(&letter, &waypoints, &watch)
}

/// The letter, its fresh simulation and its waypoints.
fn prepare_setup(
    c: char,
    object: &ContactTriangle,
    pom_height: f64,
    plant: &Plant,
) -> Result<(Letter, Simulation, Vec<Point3<f64>>), ExperimentError> {
    let letter = Letter::new(c).ok_or(ExperimentError::NoLetter(c))?;
    let start = start_grasp(plant, object)?;
    let setup = Simulation::new(start, pom_height)?;
    let waypoints = letter.waypoints_at(&setup.start);
    Ok((letter, setup, waypoints))
}

/// The controller parameters of a writing run.
fn letter_params(params: &WritingParams) -> ControllerParams {
    params
        .control
        .tolerance(params.tolerance)
        .max_iterations(params.max_iterations)
}

/// The letter, the simulation, its waypoints and the controller of one writing run.
type LetterRun<'a> = (Letter, Simulation, Vec<Point3<f64>>, SimController<'a>);

/// The simulation, waypoints and controller for writing letter `c` with an object of triangle
/// `object` and POM height `pom_height`, from a fresh start grasp.
fn prepare_letter<'a>(
    c: char,
    object: &ContactTriangle,
    pom_height: f64,
    plant: &Plant,
    map: MapKind<'a>,
    params: &WritingParams,
) -> Result<LetterRun<'a>, ExperimentError> {
    let (letter, setup, waypoints) = prepare_setup(c, object, pom_height, plant)?;
    let controller = controller(&setup, plant, map, letter_params(params), &params.planner)?;
    Ok((letter, setup, waypoints, controller))
}

/// The row of the letter table for a run ([`score_letter`]), timed by its commands at 30 Hz.
fn letter_result(
    letter: &Letter,
    waypoints: &[Point3<f64>],
    watch: &WaypointRecorder,
) -> Result<LetterResult, ExperimentError> {
    let time = iterations_time(watch.commands());
    let score = score_letter(waypoints, &watch.runs(), time)?;
    Ok(LetterResult::from_score(
        letter.letter,
        &score,
        waypoints,
        watch.path(),
    ))
}

/// Writes each letter of `text` (whitespace skipped) with the handwriting object (Sec. V-B).
///
/// # Errors
/// As [`write_letter`].
pub fn write_text(
    text: &str,
    plant: &Plant,
    map: MapKind<'_>,
    params: &WritingParams,
    observer: &mut impl ControlObserver,
) -> Result<Vec<LetterResult>, ExperimentError> {
    let object = triangle(WRITING_OBJECT)?;
    text.chars()
        .filter(|c| !c.is_whitespace())
        .map(|c| write_letter(c, &object, WRITING_POM_HEIGHT, plant, map, params, observer))
        .collect()
}

/// The letter C while the object slides down in the grasp (Fig. 7A): the first stroke with the
/// large triangle, the long edge with the medium one, the last stroke with the small one; at each
/// change the plant re-grasps the object with the new triangle ([`grasp_near`]: the candidate
/// grasp whose POM is nearest, seen from above, the POM before the change, as an object pushed
/// down in the grasp settles near where it was) and the POM's distance changes; the rest of the
/// letter is written in the plane parallel to the palm through the POM's new height (the paper
/// judges Fig. 7A "in a top-down view"). Alg. 1 sees only the new contacts and POM.
///
/// # Errors
/// Setup errors.
pub fn contact_change_c(
    plant: &Plant,
    map: MapKind<'_>,
    params: &WritingParams,
    observer: &mut impl ControlObserver,
) -> Result<LetterResult, ExperimentError> {
    let first = CONTACT_CHANGES[0];
    let (letter, setup, waypoints, mut c) = prepare_letter(
        'C',
        &triangle(first.sides)?,
        first.pom_height,
        plant,
        map,
        params,
    )?;
    let mut watch = WaypointRecorder::default();
    let mut waypoints = waypoints;
    let (mut breaks, mut changes) = (Vec::new(), Vec::new());
    for i in 0..waypoints.len() {
        // Waypoints 1–2 are the top stroke, 2–3 the long edge, 3–4 the bottom stroke.
        if i >= 2 {
            breaks.push(watch.path().len());
            changes.push(i - 1);
            let change = CONTACT_CHANGES[(i - 1).min(2)];
            let here = Point3::from(setup.sim.borrow().pom_pose().translation.vector);
            let h = change.pom_height;
            let grasp = grasp_near(plant, &triangle(change.sides)?, h, &here)?;
            let pom = Simulation::pom_above(&grasp, h)?;
            let mut s = setup.sim.borrow_mut();
            s.grasp = grasp;
            s.pom = pom;
            // The letter goes on in the plane parallel to the palm through the POM's new height
            // (the paper's "top-down view").
            let z = s.pom_pose().translation.vector.z;
            for w in &mut waypoints[i..] {
                w.z = z;
            }
        }
        // Every waypoint is run whatever the last one's end (unlike `run_waypoints`, which stops
        // after a lost grasp): stopping here would change greedy's figures under `physical`.
        c.reach(&waypoints[i], &mut Tee(&mut watch, observer))?;
    }
    let mut result = letter_result(&letter, &waypoints, &watch)?;
    result.path_breaks = breaks;
    result.changes = changes;
    Ok(result)
}

/// The objects of Fig. 7B–D, the letter C written on each from a fresh grasp: the large,
/// medium and small triangles of the contact changes ([`CONTACT_CHANGES`]: the virtual radii seen
/// before and after each change), each with the POM [`WRITING_POM_HEIGHT`] (7.5 cm) above its
/// grasp frame.
pub const FIGURE_SEVEN_OBJECTS: [&str; 3] = ["large", "medium", "small"];

/// Fig. 7B–D: the letter C on the large, medium and small objects ([`FIGURE_SEVEN_OBJECTS`]),
/// one row each, in that order.
///
/// # Errors
/// As [`write_letter`].
pub fn letter_c_on_each_object(
    plant: &Plant,
    map: MapKind<'_>,
    params: &WritingParams,
) -> Result<Vec<LetterResult>, ExperimentError> {
    CONTACT_CHANGES
        .iter()
        .map(|change| {
            let object = triangle(change.sides)?;
            write_letter(
                'C',
                &object,
                WRITING_POM_HEIGHT,
                plant,
                map,
                params,
                &mut (),
            )
        })
        .collect()
}
