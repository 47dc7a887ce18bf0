//! The paper's experiments in simulation, one module per protocol: Table I (Sec. V-A,
//! [`table_one`](mod@table_one)), the handwriting task and the contact changes (Sec. V-B and V-C,
//! [`writing`]), robustness to model error ([`robustness`](mod@robustness)), how a map honours the requested
//! step ([`steps`]), the model-sensitivity study ([`sensitivity`]) and transfer to hands built
//! otherwise than the map's model ([`transfer`](mod@transfer)). The paper's own figures are in
//! [`paper`].
//!
//! Each protocol is one public function that the demo, the command line and a user call alike;
//! the ones that drive Alg. 1 take a [`ControlObserver`](crate::ControlObserver) (`&mut ()` for
//! none). Every length is in metres.

use grasp_frame::ContactTriangle;
use nalgebra::Point3;
use underactuated_energy::{EnergyError, Grasp};

use crate::controller::{ControllerParams, PomController};
use crate::learned::{LearnedMap, LearnedMapError};
use crate::learned_or_exact::LearnedOrExact;
use crate::sim::{ExactMap, SimError, SimHand, SimTracker, Simulation};
use crate::tracker::Tracker;
use crate::workspace::WorkspaceError;

pub mod paper;
pub mod planner;
pub mod robustness;
pub mod sensitivity;
pub mod steps;
pub mod table_one;
pub mod transfer;
pub mod writing;

/// [`Plant`] lives with the simulation; it is re-exported here, where it was.
pub use crate::sim::Plant;
pub use paper::{
    CONTACT_CHANGES, ContactChange, PAPER_LETTERS, PaperLetter, PaperObject, TABLE_ONE,
    WRITING_OBJECT, WRITING_POM_HEIGHT, triangle,
};
pub use planner::{PlannerKind, SimFeasibility, SimFeasibilityError, SimPlanner, SimPlannerError};
pub use robustness::{RobustnessRow, robustness, robustness_plants};
pub use sensitivity::{SensitivityCase, SensitivityRow, sensitivity_cases, sensitivity_row};
pub use steps::{StepHonouring, step_honouring};
pub use table_one::{
    TABLE_ONE_SPEED, TableOneParams, TableOneRow, TableRun, table_one, table_one_maps,
    table_one_object, table_one_reachable, table_one_run, table_one_run_with, table_one_setup,
};
pub use writing::{
    FIGURE_SEVEN_OBJECTS, LetterResult, WritingParams, contact_change_c, letter_c_on_each_object,
    write_letter, write_letter_tracked, write_text, writing_reachable_set,
};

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
    /// The chosen planner could not be set up ([`PlannerKind`]).
    #[error("planner: {0}")]
    Planner(#[from] SimPlannerError),
    /// The caller's tracker could not be set up ([`writing::write_letter_tracked`]).
    #[error("tracker: {0}")]
    Tracker(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// No draw of a mismatched hand was a valid hand able to grasp the paper's objects
    /// ([`transfer::mismatched_hands`]).
    #[error(
        "mismatched hand #{hand}: none of {draws} draws was a valid hand able to grasp the \
         paper's objects"
    )]
    NoValidHand {
        /// The hand's index in the list.
        hand: usize,
        /// The draws tried.
        draws: usize,
    },
}

impl From<WorkspaceError> for ExperimentError {
    fn from(e: WorkspaceError) -> Self {
        match e {
            WorkspaceError::Parameter(e) => Self::Control(e),
            WorkspaceError::Energy(e) => Self::Energy(e),
        }
    }
}

/// Which map closes the loop — a choice of map, made before the simulation it may need exists
/// (the exact map is the simulated plant's, built for each run as a [`LearnedOrExact::Exact`]).
/// The command line's `--controller learned|model` chooses it.
#[derive(Debug, Clone, Copy)]
pub enum MapKind<'a> {
    /// The learned forest map (the paper's).
    Learned(&'a LearnedMap),
    /// The energy model's exact map of the plant (an oracle upper bound).
    Exact,
}

/// The old name of [`MapKind`] (its variant `Model` is now [`MapKind::Exact`]).
#[deprecated(note = "renamed `MapKind`: it is a choice of map, not a controller")]
pub type Controller<'a> = MapKind<'a>;

pub(crate) type SimController<'a, T = SimTracker> =
    PomController<SimHand, T, LearnedOrExact<&'a LearnedMap>, SimPlanner<'a>>;

/// The plant's simulated hand, `map`, the plant's ideal tracker (its noise and seed) and
/// `planner`.
pub(crate) fn controller<'a>(
    setup: &Simulation,
    plant: &Plant,
    map: MapKind<'a>,
    params: ControllerParams,
    planner: &PlannerKind,
) -> Result<SimController<'a>, ExperimentError> {
    let tracker = SimTracker::new(setup.sim.clone(), plant.noise, 0.0, plant.seed)?;
    controller_with(setup, map, params, tracker, planner)
}

/// The plant's simulated hand, `map` and `planner` with the caller's `tracker`.
pub(crate) fn controller_with<'a, T: Tracker>(
    setup: &Simulation,
    map: MapKind<'a>,
    params: ControllerParams,
    tracker: T,
    planner: &PlannerKind,
) -> Result<SimController<'a, T>, ExperimentError> {
    let hand = SimHand::new(setup.sim.clone(), setup.max_step)?;
    let planner = SimPlanner::new(planner, setup, map)?;
    let map = match map {
        MapKind::Learned(m) => LearnedOrExact::Learned(m),
        MapKind::Exact => LearnedOrExact::Exact(Box::new(ExactMap::new(setup.sim.clone()))),
    };
    Ok(PomController::new(hand, tracker, map, params)?.with_planner(planner))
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
    let distance = |g: &Grasp| match Simulation::pom_above(g, pom_height) {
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
    let mut a0 = plant.model.actuation_for(&nominal)?;
    // Elastic tendons: the grid is centred on the nominal pose's actuation plus the tendon
    // stretch of the nominal-pose grasp (none for rigid tendons).
    if let Some((_, g)) = &best {
        let taut = plant.model.actuation_for(g.joint_angles())?;
        for i in 0..3 {
            a0[i] += g.actuation()[i] - taut[i];
        }
    }
    let offsets = [-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3];
    let mut solver = underactuated_energy::Solver::new();
    for d0 in offsets {
        for d1 in offsets {
            for d2 in offsets {
                let a = [a0[0] + d0, a0[1] + d1, a0[2] + d2];
                let Ok(g) = Grasp::form(
                    plant.model.clone(),
                    *triangle,
                    a,
                    &nominal,
                    plant.settings,
                    &mut solver,
                ) else {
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
