//! The paper's experiments in simulation: Table I (Sec. V-A), the handwriting task (Sec. V-B,
//! Fig. 5), contact changes (Sec. V-C, Fig. 7) and robustness to model error.

use std::sync::Arc;

use grasp_frame::{ContactTriangle, GraspFrame, Twist};
use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use underactuated_energy::{EnergyError, Grasp, GraspSettings, HandModel, ValidityRule};

use crate::controller::{ControlObserver, ControllerParams, PathRecorder, PomController};
use crate::learned::{LearnedMap, LearnedMapError};
use crate::letters::Letter;
use crate::map::TransitionMap;
use crate::sim::{ModelMap, SimError, SimHand, SimSetup, SimTracker};

/// Why an experiment could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// The plant could not hold the object.
    #[error("energy model: {0}")]
    Energy(#[from] EnergyError),
    /// The simulation could not be set up.
    #[error("simulation: {0}")]
    Sim(#[from] SimError),
    /// Bad controller or tracker parameters.
    #[error("control: {0}")]
    Control(#[from] crate::ControlError),
    /// A triangle or transform was invalid.
    #[error("grasp frame: {0}")]
    Grasp(#[from] grasp_frame::GraspError),
    /// A character that is not a capital letter.
    #[error("no letter {0:?}: letters are A–Z")]
    NoLetter(char),
    /// The learned map could not be trained.
    #[error("learned map: {0}")]
    Learned(#[from] LearnedMapError),
}

/// Which map closes the loop.
#[derive(Debug, Clone, Copy)]
pub enum Controller<'a> {
    /// The learned forest map (the paper's).
    Learned(&'a LearnedMap),
    /// The energy model's exact map of the plant (an oracle upper bound).
    Model,
}

/// The map used in a run: learned or exact.
#[derive(Debug)]
enum RunMap<'a> {
    Learned(&'a LearnedMap),
    Model(ModelMap),
}

#[derive(Debug, thiserror::Error)]
enum RunMapError {
    #[error(transparent)]
    Learned(#[from] LearnedMapError),
    #[error(transparent)]
    Model(#[from] SimError),
}

impl TransitionMap for RunMap<'_> {
    type Error = RunMapError;
    fn actuators(&self) -> usize {
        3
    }
    fn actuation(
        &self,
        x: &GraspFrame,
        s: &Twist,
        t: &ContactTriangle,
        out: &mut [f64],
    ) -> Result<(), RunMapError> {
        match self {
            RunMap::Learned(m) => Ok(m.actuation(x, s, t, out)?),
            RunMap::Model(m) => Ok(m.actuation(x, s, t, out)?),
        }
    }
}

/// The plant and tracker a run uses.
#[derive(Debug, Clone)]
pub struct Plant {
    /// The plant's hand model (may differ from the model the map learned).
    pub model: Arc<HandModel>,
    /// Tracker noise, standard deviation per coordinate, m.
    pub noise: f64,
    /// Tracker seed.
    pub seed: u64,
    /// The plant's solver options and validity thresholds (friction coefficient μ among them).
    pub settings: GraspSettings,
}

impl Plant {
    /// The nominal Model O with the energy model's default settings (the `physical` rule), a
    /// perfect tracker.
    #[must_use]
    pub fn nominal() -> Self {
        Self {
            model: Arc::new(HandModel::model_o()),
            noise: 0.0,
            seed: 0,
            settings: GraspSettings::default(),
        }
    }

    /// The nominal Model O under validity rule `rule`, a perfect tracker.
    #[must_use]
    pub fn with_rule(rule: ValidityRule) -> Self {
        Self {
            settings: GraspSettings::with_rule(rule),
            ..Self::nominal()
        }
    }

    /// The plant's validity rule.
    #[must_use]
    pub fn rule(&self) -> ValidityRule {
        self.settings.rule
    }
}

type SimController<'a> = PomController<SimHand, SimTracker, RunMap<'a>>;

fn controller<'a>(
    setup: &SimSetup,
    plant: &Plant,
    map: Controller<'a>,
    params: ControllerParams,
) -> Result<SimController<'a>, ExperimentError> {
    let hand = SimHand::new(setup.sim.clone(), setup.max_step)?;
    let tracker = SimTracker::new(setup.sim.clone(), plant.noise, 0.0, plant.seed)?;
    let map = match map {
        Controller::Learned(m) => RunMap::Learned(m),
        Controller::Model => RunMap::Model(ModelMap::new(setup.sim.clone())),
    };
    Ok(PomController::new(hand, tracker, map, params)?)
}

/// The plant's start grasp of an object with triangle `triangle`: of the grasp near the model's
/// nominal pose ([`Grasp::for_triangle`]) and the valid equilibria at this triangle over a grid of
/// actuations within ±0.3 rad of the nominal pose's (7³ solves, a few milliseconds), the one whose
/// contact forces lie furthest inside their friction cones (the smallest worst cone angle). A grasp
/// at the edge of validity is lost at the first step; the widest margin gives Alg. 1 the most room.
///
/// # Errors
/// [`EnergyError`] from [`Grasp::for_triangle`] when neither it nor any grid point is valid.
pub fn start_grasp(plant: &Plant, triangle: &ContactTriangle) -> Result<Grasp, ExperimentError> {
    let worst_angle = |g: &Grasp| g.validity().cone_angles.iter().copied().fold(0.0, f64::max);
    best_candidate(plant, triangle, worst_angle)
}

/// The plant's grasp of an object with triangle `triangle` that puts a POM `pom_height` above its
/// grasp frame nearest `target` seen from above: of the same candidates as [`start_grasp`], the
/// one whose POM is closest to `target` in the palm's x–y plane. This is how the object settles
/// after it is pushed down in the grasp (Sec. V-C): near where it was, not at an unrelated pose
/// (its height changes with the POM distance).
///
/// # Errors
/// As [`start_grasp`].
pub fn grasp_near(
    plant: &Plant,
    triangle: &ContactTriangle,
    pom_height: f64,
    target: &Point3<f64>,
) -> Result<Grasp, ExperimentError> {
    let distance = |g: &Grasp| match SimSetup::pom_above(g, pom_height) {
        Ok(t) => (t.pom_position(&g.frame()) - target).xy().norm(),
        Err(_) => f64::INFINITY,
    };
    best_candidate(plant, triangle, distance)
}

/// Of the nominal-pose grasp and the valid grid grasps of `triangle`, the one with the least
/// `cost` (the first of equal ones, in a fixed order).
fn best_candidate(
    plant: &Plant,
    triangle: &ContactTriangle,
    cost: impl Fn(&Grasp) -> f64,
) -> Result<Grasp, ExperimentError> {
    let (mut best, first_error) =
        match Grasp::for_triangle(plant.model.clone(), triangle, plant.settings) {
            Ok(g) => (Some((cost(&g), g)), None),
            Err(e) => (None, Some(e)),
        };
    let nominal = plant.model.nominal_pose();
    let mut a0 = plant.model.actuation_for(&nominal);
    // Elastic tendons: the grid is centred on the nominal pose's actuation plus the tendon
    // stretch of the nominal-pose grasp (none for rigid tendons).
    if let Some((_, g)) = &best {
        let taut = plant.model.actuation_for(g.joint_angles());
        for i in 0..3 {
            a0[i] += g.actuation()[i] - taut[i];
        }
    }
    let offsets = [-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3];
    for d0 in offsets {
        for d1 in offsets {
            for d2 in offsets {
                let a = [a0[0] + d0, a0[1] + d1, a0[2] + d2];
                let Ok(g) =
                    Grasp::solve(plant.model.clone(), *triangle, a, &nominal, plant.settings)
                else {
                    continue;
                };
                let c = cost(&g);
                if best.as_ref().is_none_or(|(w, _)| c < *w) {
                    best = Some((c, g));
                }
            }
        }
    }
    // With no valid candidate, report why the nominal-pose grasp failed.
    best.map(|(_, g)| g).ok_or_else(|| {
        ExperimentError::Energy(first_error.unwrap_or(EnergyError::NoGraspFound {
            attempts: 344,
            rejected: underactuated_energy::GraspRejections::default(),
        }))
    })
}

fn sides_m(cm: [f64; 3]) -> Result<ContactTriangle, grasp_frame::GraspError> {
    ContactTriangle::from_sides(cm[0] / 100.0, cm[1] / 100.0, cm[2] / 100.0)
}

/// One of Table I's objects with the paper's figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PaperObject {
    /// Object number (1–5).
    pub object: usize,
    /// T, cm.
    pub sides_cm: [f64; 3],
    /// Waypoints completed in 100 iterations (of 500), and mean distance travelled, cm.
    pub completed_100: usize,
    /// Mean distance travelled per completed waypoint at 100 iterations, cm.
    pub traveled_100_cm: f64,
    /// Waypoints completed in 300 iterations.
    pub completed_300: usize,
    /// Mean distance travelled at 300 iterations, cm.
    pub traveled_300_cm: f64,
}

/// Table I of the paper.
pub const TABLE_ONE: [PaperObject; 5] = [
    PaperObject {
        object: 1,
        sides_cm: [9.1, 6.1, 9.1],
        completed_100: 211,
        traveled_100_cm: 1.7,
        completed_300: 334,
        traveled_300_cm: 2.0,
    },
    PaperObject {
        object: 2,
        sides_cm: [6.7, 4.2, 6.7],
        completed_100: 318,
        traveled_100_cm: 1.8,
        completed_300: 441,
        traveled_300_cm: 2.0,
    },
    PaperObject {
        object: 3,
        sides_cm: [7.4, 4.8, 7.8],
        completed_100: 243,
        traveled_100_cm: 1.8,
        completed_300: 397,
        traveled_300_cm: 2.1,
    },
    PaperObject {
        object: 4,
        sides_cm: [7.3, 5.2, 7.3],
        completed_100: 358,
        traveled_100_cm: 1.9,
        completed_300: 499,
        traveled_300_cm: 2.4,
    },
    PaperObject {
        object: 5,
        sides_cm: [7.7, 4.7, 6.7],
        completed_100: 297,
        traveled_100_cm: 1.9,
        completed_300: 417,
        traveled_300_cm: 2.2,
    },
];

/// The Table I protocol (Sec. V-A).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TableOneParams {
    /// Random waypoints per object (paper: 500).
    pub waypoints: usize,
    /// Radius of the waypoint sphere around the start POM, m (paper: 2.5 cm).
    pub radius: f64,
    /// The threshold d, m (1 mm).
    pub tolerance: f64,
    /// The POM's height above the grasp frame, m (5 cm).
    pub pom_height: f64,
    /// Seed of the waypoints.
    pub seed: u64,
    /// The Cartesian velocity reference (speed, slowing); tolerance and budget are the protocol's.
    pub control: ControllerParams,
    /// The reachable bound's flood fill (its region is the sphere plus 2 mm), or `None` to skip
    /// it (the rows' reachable fields are then `None`).
    #[serde(default = "reachable_default")]
    pub reachable: Option<crate::workspace::WorkspaceParams>,
}

fn reachable_default() -> Option<crate::workspace::WorkspaceParams> {
    Some(crate::workspace::WorkspaceParams::default())
}

/// Table I's Cartesian speed, m of POM motion per iteration: 0.25 mm. The paper does not state
/// one. Its Table I implies it: the sphere's radius (2.5 cm) is 100 such steps, and the completed
/// waypoints' mean travel grows from 1.7–1.9 cm at 100 iterations to 2.0–2.4 cm at 300, so
/// waypoints further than about 2 cm needed more than 100 iterations — at 1 mm per iteration every
/// waypoint of the sphere is within 50 iterations and the two budgets could not differ as they do.
/// `docs/fidelity.md` shows 1 mm beside it.
pub const TABLE_ONE_SPEED: f64 = 0.25e-3;

impl Default for TableOneParams {
    fn default() -> Self {
        Self {
            waypoints: 500,
            radius: 0.025,
            tolerance: 1e-3,
            pom_height: 0.05,
            seed: 1,
            control: ControllerParams::new().speed(TABLE_ONE_SPEED),
            reachable: reachable_default(),
        }
    }
}

/// One object's row of our Table I.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TableOneRow {
    /// Object number (1–5).
    pub object: usize,
    /// T, cm.
    pub sides_cm: [f64; 3],
    /// Virtual radius, cm.
    pub radius_cm: f64,
    /// Waypoints completed with a budget of 100 iterations.
    pub completed_100: usize,
    /// Mean POM path length per completed waypoint, cm.
    pub traveled_100_cm: f64,
    /// Waypoints completed with a budget of 300 iterations.
    pub completed_300: usize,
    /// Mean POM path length per completed waypoint, cm.
    pub traveled_300_cm: f64,
    /// Waypoints run.
    pub waypoints: usize,
    /// Missed waypoints (300 iterations) that ended within 5 mm of their goal (the paper: 73 % of
    /// its misses).
    pub near_misses_300: usize,
    /// The reachable bound: waypoints within d of a POM the plant reaches from its start grasp
    /// by valid steps ([`crate::workspace::reachable_set`]; `None` when not computed).
    pub reachable: Option<usize>,
    /// Reachable waypoints missed at 300 iterations (the controller's misses, not the hand's).
    pub missed_reachable_300: Option<usize>,
    /// The fraction of the waypoint sphere within d of a reachable POM (4,000 seeded samples).
    pub reachable_fraction: Option<f64>,
}

/// `n` distinct waypoints uniform in the ball of `radius` around `centre`, seeded. Points closer
/// than a millionth of the radius to an earlier one are drawn again. A radius that is not finite
/// and positive, or a centre that is not finite, gives no waypoints (never a loop without end).
#[must_use]
pub fn random_waypoints(
    centre: &Point3<f64>,
    radius: f64,
    n: usize,
    seed: u64,
) -> Vec<Point3<f64>> {
    if !(radius.is_finite() && radius > 0.0 && centre.coords.iter().all(|c| c.is_finite())) {
        return Vec::new();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out: Vec<Point3<f64>> = Vec::with_capacity(n);
    let apart = 1e-6 * radius;
    while out.len() < n {
        let v = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if v.norm_squared() <= 1.0 {
            let p = centre + v * radius;
            if out.iter().all(|q| (q - p).norm() > apart) {
                out.push(p);
            }
        }
    }
    out
}

/// Runs `waypoints` with Table I's rules from `start` (continue after a reached waypoint, reset
/// after a missed one) with `control` (its tolerance and budget as given) and returns each
/// waypoint's outcome: reached, and its final distance to the goal, m.
///
/// # Errors
/// [`ExperimentError`] for bad controller parameters or a non-finite waypoint.
pub fn table_one_outcomes(
    setup: &SimSetup,
    start: &Grasp,
    plant: &Plant,
    map: Controller<'_>,
    waypoints: &[Point3<f64>],
    control: ControllerParams,
) -> Result<Vec<(bool, f64)>, ExperimentError> {
    Ok(run_table_budget(setup, start, plant, map, waypoints, control)?.outcomes)
}

/// One budget's run of a waypoint list: completed, mean path length of the completed (m), and
/// each waypoint's outcome (reached, final distance in m).
struct BudgetRun {
    completed: usize,
    traveled: f64,
    outcomes: Vec<(bool, f64)>,
}

/// Runs a waypoint list with the Table I rules: continue from a reached waypoint, reset the plant
/// to its start grasp after a missed one.
fn run_table_budget(
    setup: &SimSetup,
    start: &Grasp,
    plant: &Plant,
    map: Controller<'_>,
    waypoints: &[Point3<f64>],
    params: ControllerParams,
) -> Result<BudgetRun, ExperimentError> {
    setup.reset(start.clone());
    let mut c = controller(setup, plant, map, params)?;
    let (mut completed, mut traveled) = (0usize, 0.0);
    let mut outcomes = Vec::with_capacity(waypoints.len());
    for w in waypoints {
        let o = c.reach(w, &mut crate::NoObserver)?;
        outcomes.push((o.reached(), o.error));
        if o.reached() {
            completed += 1;
            traveled += o.traveled;
        } else {
            setup.reset(start.clone());
        }
    }
    Ok(BudgetRun {
        completed,
        traveled: if completed > 0 {
            traveled / completed as f64
        } else {
            0.0
        },
        outcomes,
    })
}

/// One object's Table I setup: its start grasp ([`start_grasp`]), the simulation with the POM
/// `params.pom_height` above it, and the object's seeded random waypoints around the start POM
/// (seed `params.seed + object`, object numbered as in Table I).
///
/// # Errors
/// [`ExperimentError`] if the plant cannot grasp the object.
pub fn table_one_setup(
    triangle: &ContactTriangle,
    object: usize,
    plant: &Plant,
    params: &TableOneParams,
) -> Result<(Grasp, SimSetup, Vec<Point3<f64>>), ExperimentError> {
    let start = start_grasp(plant, triangle)?;
    let setup = SimSetup::new(start.clone(), params.pom_height)?;
    let seed = params.seed + object as u64;
    let waypoints = random_waypoints(&setup.start, params.radius, params.waypoints, seed);
    Ok((start, setup, waypoints))
}

fn table_setup(
    object: &PaperObject,
    plant: &Plant,
    params: &TableOneParams,
) -> Result<(Grasp, SimSetup, Vec<Point3<f64>>), ExperimentError> {
    table_one_setup(&sides_m(object.sides_cm)?, object.object, plant, params)
}

/// Table I for one object: both budgets.
///
/// # Errors
/// [`ExperimentError`] if the plant cannot grasp the object.
pub fn table_one_object(
    object: &PaperObject,
    plant: &Plant,
    map: Controller<'_>,
    params: &TableOneParams,
) -> Result<TableOneRow, ExperimentError> {
    let mut rows = object_rows(object, plant, &[map], params)?;
    Ok(rows.remove(0))
}

/// Table I for one object with each of `maps` (one row per map, in order): the start grasp,
/// waypoints and reachable set are computed once.
fn object_rows(
    object: &PaperObject,
    plant: &Plant,
    maps: &[Controller<'_>],
    params: &TableOneParams,
) -> Result<Vec<TableOneRow>, ExperimentError> {
    let triangle = sides_m(object.sides_cm)?;
    let (start, setup, waypoints) = table_setup(object, plant, params)?;
    let reach = match &params.reachable {
        None => None,
        Some(wp) => {
            let pom = setup.sim.borrow().pom;
            let set = crate::workspace::reachable_set(
                &start,
                &pom,
                &setup.start,
                &crate::workspace::WorkspaceParams {
                    region_radius: params.radius + 2e-3,
                    ..*wp
                },
            )?;
            let inside: Vec<bool> = waypoints
                .iter()
                .map(|w| set.contains(w, params.tolerance))
                .collect();
            let fraction = set.fraction_of_ball(
                &setup.start,
                params.radius,
                params.tolerance,
                4000,
                params.seed,
            );
            Some((inside, fraction))
        }
    };
    let base = params.control.tolerance(params.tolerance);
    let mut rows = Vec::with_capacity(maps.len());
    for &map in maps {
        let run = |budget| {
            run_table_budget(
                &setup,
                &start,
                plant,
                map,
                &waypoints,
                base.max_iterations(budget),
            )
        };
        let (r100, r300) = (run(100)?, run(300)?);
        let near_misses_300 = r300
            .outcomes
            .iter()
            .filter(|(reached, e)| !*reached && *e <= 5e-3)
            .count();
        let (reachable, missed_reachable_300, reachable_fraction) = match &reach {
            None => (None, None, None),
            Some((inside, fraction)) => (
                Some(inside.iter().filter(|i| **i).count()),
                Some(
                    inside
                        .iter()
                        .zip(&r300.outcomes)
                        .filter(|(i, (reached, _))| **i && !*reached)
                        .count(),
                ),
                Some(*fraction),
            ),
        };
        rows.push(TableOneRow {
            object: object.object,
            sides_cm: object.sides_cm,
            radius_cm: triangle.virtual_radius() * 100.0,
            completed_100: r100.completed,
            traveled_100_cm: r100.traveled * 100.0,
            completed_300: r300.completed,
            traveled_300_cm: r300.traveled * 100.0,
            waypoints: params.waypoints,
            near_misses_300,
            reachable,
            missed_reachable_300,
            reachable_fraction,
        });
    }
    Ok(rows)
}

/// Table I for all five objects.
///
/// # Errors
/// As [`table_one_object`].
pub fn table_one(
    plant: &Plant,
    map: Controller<'_>,
    params: &TableOneParams,
) -> Result<Vec<TableOneRow>, ExperimentError> {
    let mut per_map = table_one_maps(plant, &[map], params, &|_| {})?;
    Ok(per_map.remove(0))
}

/// Table I for all five objects with each of `maps`: one list of rows per map, in order. Each
/// object's start grasp, waypoints and reachable set are computed once; the objects run in
/// parallel (each seeded by its number, so the rows are the same on any number of threads), and
/// `done(object)` is called as each finishes.
///
/// # Errors
/// As [`table_one_object`].
pub fn table_one_maps(
    plant: &Plant,
    maps: &[Controller<'_>],
    params: &TableOneParams,
    done: &(dyn Fn(usize) + Sync),
) -> Result<Vec<Vec<TableOneRow>>, ExperimentError> {
    use rayon::prelude::*;
    let per_object: Vec<Vec<TableOneRow>> = TABLE_ONE
        .par_iter()
        .map(|o| {
            let rows = object_rows(o, plant, maps, params);
            done(o.object);
            rows
        })
        .collect::<Result<_, _>>()?;
    Ok((0..maps.len())
        .map(|m| per_object.iter().map(|rows| rows[m].clone()).collect())
        .collect())
}

/// The handwriting object (Sec. V-B): T = {7.5, 8.0, 7.8} cm, POM 7.5 cm above the grasp frame.
pub const WRITING_OBJECT_CM: [f64; 3] = [7.5, 8.0, 7.8];
/// POM height for the handwriting task, m.
pub const WRITING_POM_HEIGHT: f64 = 0.075;

/// One written letter, as the table under Fig. 5.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LetterResult {
    /// The letter.
    pub letter: char,
    /// Its waypoints.
    pub waypoints: usize,
    /// Time: iterations at 30 Hz, s.
    pub time_s: f64,
    /// Point-to-point length of the waypoints, cm.
    pub ptp_cm: f64,
    /// Distance the POM travelled from the first waypoint on, cm.
    pub traveled_cm: f64,
    /// Final distance to each waypoint, mean, mm.
    pub error_mm_mean: f64,
    /// Its standard deviation, mm.
    pub error_mm_sd: f64,
    /// Whether every waypoint was reached.
    pub reached: bool,
    /// The waypoints in the writing plane (palm x, y), m.
    pub target_xy: Vec<[f64; 2]>,
    /// The POM path in the writing plane (palm x, y), m.
    pub path_xy: Vec<[f64; 2]>,
    /// Indices into `path_xy` where the path jumps because the object was re-grasped (Fig. 7A):
    /// the path is the pieces between them, and the jump is no stroke.
    #[serde(default)]
    pub path_breaks: Vec<usize>,
    /// Indices into the waypoints at which the contacts changed (the POM had just reached that
    /// waypoint when the object was pushed down).
    #[serde(default)]
    pub changes: Vec<usize>,
    /// The reachable bound: waypoints within d of a POM the start grasp reaches by valid steps
    /// ([`LetterResult::count_reachable`]; `None` when not computed, and for a letter written
    /// across contact changes, whose grasps differ).
    #[serde(default)]
    pub reachable: Option<usize>,
}

impl LetterResult {
    /// Sets [`LetterResult::reachable`] from `set`, the reachable set of the letter's start grasp
    /// (its waypoints lie in the palm-parallel plane through the set's start POM).
    pub fn count_reachable(&mut self, set: &crate::workspace::ReachableSet, tolerance: f64) {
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
    params: &crate::workspace::WorkspaceParams,
) -> Result<crate::workspace::ReachableSet, ExperimentError> {
    let start = start_grasp(plant, &sides_m(WRITING_OBJECT_CM)?)?;
    let setup = SimSetup::new(start.clone(), WRITING_POM_HEIGHT)?;
    let pom = setup.sim.borrow().pom;
    crate::workspace::reachable_set(
        &start,
        &pom,
        &setup.start,
        &crate::workspace::WorkspaceParams {
            region_radius: 0.02,
            ..*params
        },
    )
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
}

impl Default for WritingParams {
    fn default() -> Self {
        Self {
            tolerance: 2e-3,
            max_iterations: 300,
            control: ControllerParams::new(),
        }
    }
}

#[derive(Debug, Default)]
struct LetterWatch {
    path: PathRecorder,
    iterations: usize,
}

impl ControlObserver for LetterWatch {
    fn on_pom(&mut self, i: usize, pom: &Point3<f64>, e: f64) {
        self.path.on_pom(i, pom, e);
    }
    fn on_command(&mut self, _i: usize, _s: &[f64]) {
        self.iterations += 1;
    }
}

/// Writes one letter with an object of triangle `sides_cm` and POM height `pom_height`, starting
/// from a fresh grasp, the letter centred on the start POM in a plane parallel to the palm.
///
/// # Errors
/// [`ExperimentError::NoLetter`] for a character outside A–Z, and setup errors.
pub fn write_letter(
    c: char,
    sides_cm: [f64; 3],
    pom_height: f64,
    plant: &Plant,
    map: Controller<'_>,
    params: &WritingParams,
) -> Result<LetterResult, ExperimentError> {
    let (letter, _setup, waypoints, mut c) =
        prepare_letter(c, sides_cm, pom_height, plant, map, params)?;
    let mut watch = LetterWatch::default();
    let outcomes = c.run_waypoints(&waypoints, &mut watch)?;
    Ok(letter_result(&letter, &waypoints, &outcomes, &watch))
}

/// The letter, the simulation, its waypoints and the controller of one writing run.
type LetterRun<'a> = (Letter, SimSetup, Vec<Point3<f64>>, SimController<'a>);

/// The simulation, waypoints and controller for writing letter `c` with an object of triangle
/// `sides_cm` and POM height `pom_height`, from a fresh start grasp.
fn prepare_letter<'a>(
    c: char,
    sides_cm: [f64; 3],
    pom_height: f64,
    plant: &Plant,
    map: Controller<'a>,
    params: &WritingParams,
) -> Result<LetterRun<'a>, ExperimentError> {
    let letter = Letter::new(c).ok_or(ExperimentError::NoLetter(c))?;
    let start = start_grasp(plant, &sides_m(sides_cm)?)?;
    let setup = SimSetup::new(start, pom_height)?;
    let waypoints = letter.waypoints_at(&setup.start);
    let cp = params
        .control
        .tolerance(params.tolerance)
        .max_iterations(params.max_iterations);
    let controller = controller(&setup, plant, map, cp)?;
    Ok((letter, setup, waypoints, controller))
}

/// The row of the letter table for a run: errors are the final ε at each waypoint; the distance
/// travelled counts from the first waypoint on.
fn letter_result(
    letter: &Letter,
    waypoints: &[Point3<f64>],
    outcomes: &[crate::Outcome],
    watch: &LetterWatch,
) -> LetterResult {
    let errors: Vec<f64> = outcomes.iter().map(|o| o.error * 1000.0).collect();
    let n = errors.len().max(1) as f64;
    let mean = errors.iter().sum::<f64>() / n;
    let sd = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / n).sqrt();
    // `+ 0.0` turns the empty sum's −0.0 into 0.0.
    let traveled = outcomes.iter().skip(1).map(|o| o.traveled).sum::<f64>() + 0.0;
    LetterResult {
        letter: letter.letter,
        waypoints: waypoints.len(),
        time_s: watch.iterations as f64 / 30.0,
        ptp_cm: letter.ptp_length() * 100.0,
        traveled_cm: traveled * 100.0,
        error_mm_mean: mean,
        error_mm_sd: sd,
        reached: outcomes.len() == waypoints.len() && outcomes.iter().all(crate::Outcome::reached),
        target_xy: waypoints.iter().map(|p| [p.x, p.y]).collect(),
        path_xy: watch.path.path.iter().map(|p| [p.x, p.y]).collect(),
        path_breaks: Vec::new(),
        changes: Vec::new(),
        reachable: None,
    }
}

/// Writes each letter of `text` with the handwriting object (Sec. V-B).
///
/// # Errors
/// As [`write_letter`].
pub fn write_text(
    text: &str,
    plant: &Plant,
    map: Controller<'_>,
    params: &WritingParams,
) -> Result<Vec<LetterResult>, ExperimentError> {
    text.chars()
        .filter(|c| !c.is_whitespace())
        .map(|c| write_letter(c, WRITING_OBJECT_CM, WRITING_POM_HEIGHT, plant, map, params))
        .collect()
}

/// The contact changes of Sec. V-C: (T in cm, POM distance in m) for each part of the letter C.
pub const CONTACT_CHANGES: [([f64; 3], f64); 3] = [
    ([7.5, 8.0, 7.8], 0.075),
    ([6.9, 6.7, 7.4], 0.063),
    ([5.9, 5.9, 6.3], 0.052),
];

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
    map: Controller<'_>,
    params: &WritingParams,
) -> Result<LetterResult, ExperimentError> {
    let (sides0, h0) = CONTACT_CHANGES[0];
    let (letter, setup, waypoints, mut c) = prepare_letter('C', sides0, h0, plant, map, params)?;
    let mut watch = LetterWatch::default();
    let mut outcomes = Vec::new();
    let mut waypoints = waypoints;
    let (mut breaks, mut changes) = (Vec::new(), Vec::new());
    for i in 0..waypoints.len() {
        // Waypoints 1–2 are the top stroke, 2–3 the long edge, 3–4 the bottom stroke.
        if i >= 2 {
            breaks.push(watch.path.path.len());
            changes.push(i - 1);
            let (sides, h) = CONTACT_CHANGES[(i - 1).min(2)];
            let here = Point3::from(setup.sim.borrow().pom_pose().translation.vector);
            let grasp = grasp_near(plant, &sides_m(sides)?, h, &here)?;
            let pom = SimSetup::pom_above(&grasp, h)?;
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
        outcomes.push(c.reach(&waypoints[i], &mut watch)?);
    }
    let mut result = letter_result(&letter, &waypoints, &outcomes, &watch);
    result.path_breaks = breaks;
    result.changes = changes;
    Ok(result)
}

/// One plant of the robustness experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobustnessRow {
    /// What differs from the nominal model.
    pub plant: String,
    /// Waypoints completed within 300 iterations, over the five Table I objects.
    pub completed_300: usize,
    /// Waypoints run.
    pub waypoints: usize,
    /// Completion, %.
    pub percent: f64,
    /// Drop from the nominal plant, percentage points (positive = worse).
    pub drop_pp: f64,
}

/// The variants of the robustness experiment (the paper's sim-to-real claim): the nominal plant,
/// spring constants ±30 %, link lengths ±3 % and tracker noise of 0.3 mm.
///
/// # Errors
/// The energy model's errors for an invalid scaling.
pub fn robustness_plants(base: &Plant, seed: u64) -> Result<Vec<(String, Plant)>, ExperimentError> {
    use underactuated_energy::Scale;
    let nominal = base.model.as_ref();
    let scaled = |name: &str, scale: Scale| -> Result<(String, Plant), ExperimentError> {
        let model = Arc::new(nominal.scaled(scale)?);
        Ok((
            name.to_owned(),
            Plant {
                model,
                ..Plant::nominal()
            },
        ))
    };
    let one = Scale::default();
    Ok(vec![
        ("nominal".to_owned(), base.clone()),
        scaled(
            "springs +30%",
            Scale {
                stiffness: 1.3,
                ..one
            },
        )?,
        scaled(
            "springs −30%",
            Scale {
                stiffness: 0.7,
                ..one
            },
        )?,
        scaled(
            "links +3%",
            Scale {
                length: 1.03,
                ..one
            },
        )?,
        scaled(
            "links −3%",
            Scale {
                length: 0.97,
                ..one
            },
        )?,
        (
            "tracker noise 0.3 mm".to_owned(),
            Plant {
                noise: 3e-4,
                seed,
                ..Plant::nominal()
            },
        ),
    ])
}

/// Table I's completion at 300 iterations for each plant of [`robustness_plants`], with the map
/// learned on the nominal model. A plant that cannot grasp an object counts that object's
/// waypoints as missed.
///
/// # Errors
/// As [`robustness_plants`].
pub fn robustness(
    base: &Plant,
    map: Controller<'_>,
    params: &TableOneParams,
) -> Result<Vec<RobustnessRow>, ExperimentError> {
    let mut rows = Vec::new();
    let mut nominal_percent = None;
    for (name, plant) in robustness_plants(base, params.seed)? {
        let mut completed = 0;
        for object in &TABLE_ONE {
            let Ok((start, setup, waypoints)) = table_setup(object, &plant, params) else {
                continue;
            };
            let cp = params
                .control
                .tolerance(params.tolerance)
                .max_iterations(300);
            completed += run_table_budget(&setup, &start, &plant, map, &waypoints, cp)?.completed;
        }
        let total = params.waypoints * TABLE_ONE.len();
        let percent = 100.0 * completed as f64 / total as f64;
        let base = *nominal_percent.get_or_insert(percent);
        rows.push(RobustnessRow {
            plant: name,
            completed_300: completed,
            waypoints: total,
            percent,
            drop_pp: base - percent,
        });
    }
    Ok(rows)
}

/// The paper's letter table under Fig. 5: (letter, waypoints, time s, PTP cm, travelled cm, waypoint
/// error mean mm, sd mm), physical hand.
pub const PAPER_LETTER_TABLE: [(char, usize, f64, f64, f64, f64, f64); 5] = [
    ('A', 7, 24.2, 3.92, 4.60, 1.01, 0.33),
    ('B', 7, 21.5, 4.42, 5.31, 0.85, 0.24),
    ('C', 4, 9.3, 1.91, 2.13, 0.85, 0.32),
    ('D', 5, 28.9, 3.68, 4.72, 1.6, 0.38),
    ('E', 7, 20.6, 2.85, 3.10, 1.5, 0.2),
];

/// How well a map honours the requested step size: the achieved POM step over the requested one,
/// per iteration of Alg. 1, over Table I's objects ([`step_honouring`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepHonouring {
    /// The requested POM step, m per iteration.
    pub request: f64,
    /// The median ratio achieved / requested.
    pub median_ratio: f64,
    /// The 10th percentile of the ratio.
    pub p10: f64,
    /// The 90th percentile of the ratio.
    pub p90: f64,
    /// Iterations measured (the ratios are 0 when none was).
    pub samples: usize,
}

#[derive(Debug, Default)]
struct StepWatch {
    request: f64,
    last: Option<(Point3<f64>, f64)>,
    ratios: Vec<f64>,
}

impl ControlObserver for StepWatch {
    fn on_pom(&mut self, _i: usize, pom: &Point3<f64>, e: f64) {
        if let Some((prev, prev_e)) = self.last {
            // Only iterations whose reference was the full request (far from the goal).
            if prev_e > 2.0 * self.request {
                self.ratios.push((pom - prev).norm() / self.request);
            }
        }
        self.last = Some((*pom, e));
    }
    fn on_outcome(&mut self, _goal: &Point3<f64>, _o: &crate::Outcome) {
        self.last = None;
    }
}

/// Measures how the achieved POM step follows the requested one: for each of Table I's objects,
/// `waypoints` of its seeded waypoints are each approached for up to `iterations` iterations from
/// the start grasp, with a reference of exactly `request` metres per iteration (no slowing, no
/// landing), and every iteration whose reference was the full request gives achieved / requested.
///
/// `servo_cap`: whether the simulated servos limit each actuator's step as in every other run
/// ([`crate::sim::servo_step_cap`], 1.5 mm of POM motion for the strongest actuator alone), or
/// execute what the map asks (the map's own step, up to the actuator ranges).
///
/// # Errors
/// [`ExperimentError`] for a bad request or a plant that cannot grasp an object.
pub fn step_honouring(
    plant: &Plant,
    map: Controller<'_>,
    request: f64,
    waypoints: usize,
    iterations: usize,
    servo_cap: bool,
) -> Result<StepHonouring, ExperimentError> {
    let params = TableOneParams {
        waypoints: waypoints.max(1),
        ..TableOneParams::default()
    };
    let control = ControllerParams::new()
        .speed(request)
        .slow_radius(1e-9)
        .min_fraction(1.0)
        .land(false)
        .tolerance(params.tolerance)
        .max_iterations(iterations.max(1));
    control.validate()?;
    let mut ratios = Vec::new();
    for object in &TABLE_ONE {
        let (start, mut setup, goals) = table_setup(object, plant, &params)?;
        if !servo_cap {
            setup.max_step = 1.0;
        }
        let mut c = controller(&setup, plant, map, control)?;
        for w in &goals {
            setup.reset(start.clone());
            let mut watch = StepWatch {
                request,
                ..StepWatch::default()
            };
            c.reach(w, &mut watch)?;
            ratios.extend(watch.ratios);
        }
    }
    ratios.sort_by(f64::total_cmp);
    let at = |q: f64| {
        if ratios.is_empty() {
            0.0
        } else {
            ratios[((ratios.len() - 1) as f64 * q).round() as usize]
        }
    };
    Ok(StepHonouring {
        request,
        median_ratio: at(0.5),
        p10: at(0.1),
        p90: at(0.9),
        samples: ratios.len(),
    })
}

/// One configuration of the sensitivity study (`docs/fidelity.md`): a hand model, a validity
/// rule and a Table I speed.
#[derive(Debug, Clone)]
pub struct SensitivityCase {
    /// What differs from the baseline, for the table.
    pub label: String,
    /// The plant (and the hand the learned map's pairs are collected on).
    pub model: HandModel,
    /// The rule of the collection and the plant.
    pub rule: ValidityRule,
    /// Table I's speed, m per iteration.
    pub speed: f64,
}

/// The Model O preset with `edit` applied to its spec.
fn model_o_with(
    edit: impl Fn(&mut underactuated_energy::HandSpec),
) -> Result<HandModel, ExperimentError> {
    let mut spec = HandModel::model_o().spec().clone();
    edit(&mut spec);
    Ok(spec.build()?)
}

/// The sensitivity study's configurations: each rule on the URDF's Model O at Table I's speed,
/// then one choice changed at a time — the speed (1 mm), the distal travel (2.0 rad), the
/// per-step checks (force closure at formation with joint stops, with and without the tension
/// check), the proximal springs' rest (upright, π/2), and the bases and proximal link of the
/// preset before the URDF (thumb (0, 40) mm, fingers (±26, −30.4) mm, 62.5 mm, distal travel
/// π/2, proximal π).
///
/// # Errors
/// [`ExperimentError::Energy`] if a variant is not a valid model (it always is).
pub fn sensitivity_cases() -> Result<Vec<SensitivityCase>, ExperimentError> {
    use underactuated_energy::ForceChecks;
    let urdf = HandModel::model_o();
    let (paper, physical) = (ValidityRule::paper(), ValidityRule::physical());
    let distal_2 = model_o_with(|s| {
        for f in &mut s.fingers {
            f.joints[1].upper = 2.0;
        }
    })?;
    let upright = model_o_with(|s| {
        for f in &mut s.fingers {
            f.joints[0].rest_angle = std::f64::consts::FRAC_PI_2;
        }
    })?;
    let before = model_o_with(|s| {
        let bases = [[0.0, 0.040], [0.026, -0.0304], [-0.026, -0.0304]];
        for (f, b) in s.fingers.iter_mut().zip(bases) {
            f.base[0] = b[0];
            f.base[1] = b[1];
            f.closing_azimuth = (-b[1]).atan2(-b[0]);
            f.joints[0].link_length = 0.0625;
            f.joints[0].upper = std::f64::consts::PI;
            f.joints[1].upper = std::f64::consts::FRAC_PI_2;
        }
    })?;
    let formation_stops = ValidityRule::custom(ForceChecks::AtFormation, true, true)?;
    let formation_stops_no_tension = ValidityRule::custom(ForceChecks::AtFormation, true, false)?;
    let case = |label: &str, model: &HandModel, rule, speed| SensitivityCase {
        label: label.to_owned(),
        model: model.clone(),
        rule,
        speed,
    };
    let v = TABLE_ONE_SPEED;
    Ok(vec![
        case("paper rule, URDF Model O", &urdf, paper, v),
        case("physical rule, URDF Model O", &urdf, physical, v),
        case("paper rule, 1 mm per iteration", &urdf, paper, 1e-3),
        case("physical rule, 1 mm per iteration", &urdf, physical, 1e-3),
        case(
            "physical rule, distal travel 2.0 rad",
            &distal_2,
            physical,
            v,
        ),
        case(
            "force closure at formation, joint stops, tension every step",
            &urdf,
            formation_stops,
            v,
        ),
        case(
            "force closure at formation, joint stops, no tension check",
            &urdf,
            formation_stops_no_tension,
            v,
        ),
        case(
            "force closure at formation, joint stops, no tension check, distal 2.0 rad",
            &distal_2,
            formation_stops_no_tension,
            v,
        ),
        case(
            "paper rule, proximal rest upright (π/2)",
            &upright,
            paper,
            v,
        ),
        case(
            "physical rule, proximal rest upright (π/2)",
            &upright,
            physical,
            v,
        ),
        case(
            "paper rule, bases and ranges before the URDF",
            &before,
            paper,
            v,
        ),
        case(
            "physical rule, bases and ranges before the URDF (the landed tree's Model O)",
            &before,
            physical,
            v,
        ),
    ])
}

/// One row of the sensitivity table: Table I totals (of 5 × `waypoints`) at 100 and 300
/// iterations with the learned map and the oracle, and the reachable bound.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensitivityRow {
    /// The configuration.
    pub label: String,
    /// Its rule.
    pub rule: ValidityRule,
    /// Table I's speed, m per iteration.
    pub speed: f64,
    /// Waypoints run (all objects).
    pub waypoints: usize,
    /// Learned map: completed at 100 and 300 iterations.
    pub learned: [usize; 2],
    /// Exact model map: completed at 100 and 300 iterations.
    pub model: [usize; 2],
    /// Waypoints inside the reachable set.
    pub reachable: usize,
}

/// Runs one sensitivity case: collects `pairs` pairs on the case's hand under its rule, trains
/// the forest with `forest`, and runs Table I (`waypoints` per object, seeded) with the learned
/// and the exact map, with the reachable bound.
///
/// # Errors
/// The collection's, the forest's and the experiments' errors.
pub fn sensitivity_row(
    case: &SensitivityCase,
    pairs: usize,
    forest: &forest::ForestParams,
    waypoints: usize,
    seed: u64,
) -> Result<SensitivityRow, ExperimentError> {
    let collect = underactuated_energy::CollectParams::new()
        .pairs(pairs)
        .triangles((pairs / 58).max(1))
        .seed(seed)
        .settings(GraspSettings::with_rule(case.rule));
    let (data, _) = underactuated_energy::collect(
        &case.model,
        &collect,
        &mut underactuated_energy::NoObserver,
    )?;
    let map = LearnedMap::train_on_pairs(&data, forest)?;
    let plant = Plant {
        model: Arc::new(case.model.clone()),
        settings: GraspSettings::with_rule(case.rule),
        ..Plant::nominal()
    };
    let params = TableOneParams {
        waypoints,
        seed: seed + 1,
        control: ControllerParams::new().speed(case.speed),
        ..TableOneParams::default()
    };
    let rows = table_one_maps(
        &plant,
        &[Controller::Learned(&map), Controller::Model],
        &params,
        &|_| {},
    )?;
    let sum = |rows: &[TableOneRow], budget: usize| -> usize {
        rows.iter()
            .map(|r| {
                if budget == 100 {
                    r.completed_100
                } else {
                    r.completed_300
                }
            })
            .sum()
    };
    Ok(SensitivityRow {
        label: case.label.clone(),
        rule: case.rule,
        speed: case.speed,
        waypoints: waypoints * TABLE_ONE.len(),
        learned: [sum(&rows[0], 100), sum(&rows[0], 300)],
        model: [sum(&rows[1], 100), sum(&rows[1], 300)],
        reachable: rows[0].iter().filter_map(|r| r.reachable).sum(),
    })
}
