//! Table I (Sec. V-A): random waypoints within 2.5 cm of each object's start POM, reached with
//! budgets of 100 and 300 iterations; the next waypoint starts where a reached one ended, and the
//! plant is reset to its start grasp after a missed one.

use grasp_frame::ContactTriangle;
use nalgebra::Point3;
use serde::{Deserialize, Serialize};
use underactuated_energy::Grasp;

use super::paper::{PaperObject, TABLE_ONE};
use super::{ExperimentError, MapKind, PlannerKind, Plant, controller, start_grasp};
use crate::controller::ControllerParams;
use crate::observe::ControlObserver;
use crate::outcome::Outcome;
use crate::sim::Simulation;
use crate::waypoints::random_waypoints;
use crate::workspace::{WorkspaceParams, reachable_set};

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
    /// Seed of the waypoints: object k's are seeded `seed + k`.
    pub seed: u64,
    /// The Cartesian velocity reference (speed, slowing); tolerance and budget are the protocol's.
    pub control: ControllerParams,
    /// The reachable bound's flood fill (its region is the sphere plus 2 mm), or `None` to skip
    /// it (the rows' reachable fields are then `None`).
    #[serde(default = "reachable_default")]
    pub reachable: Option<WorkspaceParams>,
    /// The planner that chooses each step (greedy Alg. 1 unless chosen).
    #[serde(default)]
    pub planner: PlannerKind,
}

fn reachable_default() -> Option<WorkspaceParams> {
    Some(WorkspaceParams::default())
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
            planner: PlannerKind::Greedy,
        }
    }
}

/// One object's row of our Table I. Lengths in metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TableOneRow {
    /// Object number (1–5).
    pub object: usize,
    /// T, m.
    pub sides: [f64; 3],
    /// Virtual radius, m.
    pub radius: f64,
    /// Waypoints completed with a budget of 100 iterations.
    pub completed_100: usize,
    /// Mean POM path length per completed waypoint, m.
    pub traveled_100: f64,
    /// Waypoints completed with a budget of 300 iterations.
    pub completed_300: usize,
    /// Mean POM path length per completed waypoint, m.
    pub traveled_300: f64,
    /// Waypoints run.
    pub waypoints: usize,
    /// Missed waypoints (300 iterations) that ended within 5 mm of their goal (the paper: 73 % of
    /// its misses).
    pub near_misses_300: usize,
    /// The reachable bound: waypoints within d of a POM the plant reaches from its start grasp
    /// by valid steps ([`reachable_set`]; `None` when not computed).
    pub reachable: Option<usize>,
    /// Reachable waypoints missed at 300 iterations (the controller's misses, not the hand's).
    pub missed_reachable_300: Option<usize>,
    /// The fraction of the waypoint sphere within d of a reachable POM (4,000 seeded samples).
    pub reachable_fraction: Option<f64>,
}

/// One run of a waypoint list under Table I's rules ([`table_one_run`]).
#[derive(Debug, Clone, PartialEq)]
pub struct TableRun {
    /// Each waypoint's outcome, in order.
    pub outcomes: Vec<Outcome>,
    /// Waypoints reached.
    pub completed: usize,
    /// Mean POM path length per reached waypoint, m (0 when none was).
    pub traveled: f64,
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
) -> Result<(Grasp, Simulation, Vec<Point3<f64>>), ExperimentError> {
    let start = start_grasp(plant, triangle)?;
    let setup = Simulation::new(start.clone(), params.pom_height)?;
    let seed = params.seed + object as u64;
    let waypoints = random_waypoints(&setup.start, params.radius, params.waypoints, seed);
    Ok((start, setup, waypoints))
}

/// Runs `waypoints` with Table I's rules from `start`: continue from a reached waypoint, reset
/// the plant to `start` after a missed one. `control` is used as given (its tolerance and
/// budget too); `observer` sees every iteration and every waypoint's outcome. Greedy Alg. 1
/// chooses the steps ([`table_one_run_with`] for another planner).
///
/// # Errors
/// [`ExperimentError`] for bad controller parameters or a non-finite waypoint.
pub fn table_one_run(
    setup: &Simulation,
    start: &Grasp,
    plant: &Plant,
    map: MapKind<'_>,
    waypoints: &[Point3<f64>],
    control: ControllerParams,
    observer: &mut impl ControlObserver,
) -> Result<TableRun, ExperimentError> {
    table_one_run_with(
        setup,
        start,
        plant,
        map,
        &PlannerKind::Greedy,
        waypoints,
        control,
        observer,
    )
}

/// [`table_one_run`] with the steps chosen by `planner`.
///
/// # Errors
/// As [`table_one_run`], and [`ExperimentError::Planner`] for bad planner parameters.
#[allow(clippy::too_many_arguments)]
pub fn table_one_run_with(
    setup: &Simulation,
    start: &Grasp,
    plant: &Plant,
    map: MapKind<'_>,
    planner: &PlannerKind,
    waypoints: &[Point3<f64>],
    control: ControllerParams,
    observer: &mut impl ControlObserver,
) -> Result<TableRun, ExperimentError> {
    setup.reset(start.clone());
    let mut c = controller(setup, plant, map, control, planner)?;
    let (mut completed, mut traveled) = (0usize, 0.0);
    let mut outcomes = Vec::with_capacity(waypoints.len());
    for w in waypoints {
        let o = c.reach(w, observer)?;
        if o.reached() {
            completed += 1;
            traveled += o.traveled;
        } else {
            setup.reset(start.clone());
        }
        outcomes.push(o);
    }
    Ok(TableRun {
        outcomes,
        completed,
        traveled: if completed > 0 {
            traveled / completed as f64
        } else {
            0.0
        },
    })
}

/// The reachable bound of a Table I setup: for each waypoint, whether it lies within
/// `params.tolerance` of a POM the plant reaches from `start` by valid steps (the flood fill
/// over the sphere plus 2 mm), and the fraction of the whole sphere that does (4,000 samples
/// seeded `params.seed`).
///
/// # Errors
/// [`ExperimentError`] for bad workspace parameters.
pub fn table_one_reachable(
    setup: &Simulation,
    start: &Grasp,
    waypoints: &[Point3<f64>],
    params: &TableOneParams,
    workspace: &WorkspaceParams,
) -> Result<(Vec<bool>, f64), ExperimentError> {
    let pom = setup.sim.borrow().pom;
    let set = reachable_set(
        start,
        &pom,
        &setup.start,
        &WorkspaceParams {
            region_radius: params.radius + 2e-3,
            ..*workspace
        },
    )?;
    let inside = waypoints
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
    Ok((inside, fraction))
}

/// Table I for one object: both budgets.
///
/// # Errors
/// [`ExperimentError`] if the plant cannot grasp the object.
pub fn table_one_object(
    object: &PaperObject,
    plant: &Plant,
    map: MapKind<'_>,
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
    maps: &[MapKind<'_>],
    params: &TableOneParams,
) -> Result<Vec<TableOneRow>, ExperimentError> {
    let triangle = object.triangle()?;
    let (start, setup, waypoints) = table_one_setup(&triangle, object.object, plant, params)?;
    let reach = match &params.reachable {
        None => None,
        Some(wp) => Some(table_one_reachable(&setup, &start, &waypoints, params, wp)?),
    };
    let base = params.control.tolerance(params.tolerance);
    let mut rows = Vec::with_capacity(maps.len());
    for &map in maps {
        let run = |budget| {
            table_one_run_with(
                &setup,
                &start,
                plant,
                map,
                &params.planner,
                &waypoints,
                base.max_iterations(budget),
                &mut (),
            )
        };
        let (r100, r300) = (run(100)?, run(300)?);
        let near_misses_300 = r300
            .outcomes
            .iter()
            .filter(|o| !o.reached() && o.error <= 5e-3)
            .count();
        let (reachable, missed_reachable_300, reachable_fraction) = match &reach {
            None => (None, None, None),
            Some((inside, fraction)) => (
                Some(inside.iter().filter(|i| **i).count()),
                Some(
                    inside
                        .iter()
                        .zip(&r300.outcomes)
                        .filter(|(i, o)| **i && !o.reached())
                        .count(),
                ),
                Some(*fraction),
            ),
        };
        rows.push(TableOneRow {
            object: object.object,
            sides: object.sides,
            radius: triangle.virtual_radius(),
            completed_100: r100.completed,
            traveled_100: r100.traveled,
            completed_300: r300.completed,
            traveled_300: r300.traveled,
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
    map: MapKind<'_>,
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
    maps: &[MapKind<'_>],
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
