//! The `planner=` of `PomController`, `table_one` and `write_text`: greedy Alg. 1, MPC over the
//! learned map's feasibility model (or, with `map="model"`, the simulation's exact feasibility),
//! or the graph planner over a `Simulation` (the oracle bound).

use std::sync::Arc;

use grasp_frame::{ContactTriangle, GraspFrame};
use nalgebra::Point3;
use pom_control::experiments::PlannerKind;
use pom_control::sim::{ExactFeasibility, SharedSim, SimError};
use pom_control::{
    Feasibility, FeasibilityError, GraphParams, GraphPlanner, Greedy, LearnedMap, Mpc, MpcError,
    MpcParams, Plan, PlanError, PlanInput, Planner, TransitionMap,
};
use pyo3::prelude::*;

use crate::errors::value_error;

/// MPC's keyword arguments (`None`: `pom_control::MpcParams::default()`).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct MpcArgs {
    pub(crate) horizon: Option<usize>,
    pub(crate) min_survival: Option<f64>,
    pub(crate) risk_weight: Option<f64>,
    pub(crate) patience: Option<usize>,
    pub(crate) min_progress: Option<f64>,
    pub(crate) seed: Option<u64>,
}

impl MpcArgs {
    fn given(&self) -> bool {
        self.horizon.is_some()
            || self.min_survival.is_some()
            || self.risk_weight.is_some()
            || self.patience.is_some()
            || self.min_progress.is_some()
            || self.seed.is_some()
    }

    fn params(&self) -> PyResult<MpcParams> {
        let d = MpcParams::default();
        let p = MpcParams {
            horizon: self.horizon.unwrap_or(d.horizon),
            min_survival: self.min_survival.unwrap_or(d.min_survival),
            risk_weight: self.risk_weight.unwrap_or(d.risk_weight),
            patience: self.patience.unwrap_or(d.patience),
            min_progress: self.min_progress.unwrap_or(d.min_progress),
            seed: self.seed.unwrap_or(d.seed),
            ..d
        };
        p.validate().map_err(value_error)?;
        Ok(p)
    }
}

/// `planner=` checked: `"greedy"`, `"mpc"` or `"graph"`, MPC's arguments only with `"mpc"`.
pub(crate) fn kind(name: &str, mpc: &MpcArgs) -> PyResult<PlannerKind> {
    if name != "mpc" && mpc.given() {
        return Err(value_error(format!(
            "horizon, min_survival, risk_weight, patience, min_progress and planner_seed are \
             parameters of planner=\"mpc\", not of planner={name:?}"
        )));
    }
    match name {
        "greedy" => Ok(PlannerKind::Greedy),
        "mpc" => Ok(PlannerKind::Mpc(mpc.params()?)),
        "graph" => Ok(PlannerKind::Graph(GraphParams::new())),
        other => Err(value_error(format!(
            "planner {other:?}: expected \"greedy\", \"mpc\" or \"graph\""
        ))),
    }
}

/// The feasibility model of a controller's MPC.
#[derive(Debug)]
pub(crate) enum AnyFeasibility {
    /// The learned map's (checked present when the planner was built).
    Learned(Arc<LearnedMap>),
    /// The simulation's exact one.
    Exact(Box<ExactFeasibility>),
}

/// Why [`AnyFeasibility`] could not answer.
#[derive(Debug, thiserror::Error)]
pub(crate) enum AnyFeasibilityError {
    #[error(transparent)]
    Learned(#[from] FeasibilityError),
    #[error(transparent)]
    Exact(#[from] SimError),
    #[error("the map has no feasibility model")]
    Missing,
}

impl Feasibility for AnyFeasibility {
    type Error = AnyFeasibilityError;

    fn actuators(&self) -> usize {
        3
    }

    fn survival(
        &self,
        grasp: &GraspFrame,
        triangle: &ContactTriangle,
        step: &[f64],
    ) -> Result<f64, AnyFeasibilityError> {
        Ok(match self {
            Self::Learned(m) => m
                .feasibility()
                .ok_or(AnyFeasibilityError::Missing)?
                .survival(grasp, triangle, step)?,
            Self::Exact(f) => f.survival(grasp, triangle, step)?,
        })
    }
}

/// A controller's planner.
#[derive(Debug)]
pub(crate) enum AnyPlanner {
    Greedy,
    Mpc(Box<Mpc<AnyFeasibility>>),
    Graph(Box<GraphPlanner>),
}

/// Why [`AnyPlanner`] could not plan.
#[derive(Debug, thiserror::Error)]
pub(crate) enum AnyPlannerError {
    #[error(transparent)]
    Mpc(#[from] MpcError),
    #[error(transparent)]
    Graph(#[from] pom_control::graph::GraphError),
}

/// The simulation a planner may need: its shared state and servo cap.
pub(crate) type Sim = Option<(SharedSim, f64)>;

impl AnyPlanner {
    /// The planner `kind` for a controller over `learned` (`None`: the exact map) and `sim` (the
    /// `Simulation` given as hand or tracker, if any).
    pub(crate) fn new(
        kind: &PlannerKind,
        learned: Option<&Arc<LearnedMap>>,
        sim: Sim,
    ) -> PyResult<Self> {
        Ok(match kind {
            PlannerKind::Greedy => Self::Greedy,
            PlannerKind::Mpc(p) => {
                let feasibility = match (learned, sim) {
                    (Some(m), _) if m.feasibility().is_some() => {
                        AnyFeasibility::Learned(Arc::clone(m))
                    }
                    (Some(_), _) => {
                        return Err(value_error(
                            "planner=\"mpc\": the map has no feasibility model: collect the pairs \
                             again (dexmanip.energy.collect records the steps that lose the grasp) \
                             and train the map on them",
                        ));
                    }
                    (None, Some((sim, _))) => {
                        AnyFeasibility::Exact(Box::new(ExactFeasibility::new(sim)))
                    }
                    (None, None) => {
                        return Err(value_error(
                            "planner=\"mpc\" with the exact map needs a Simulation as the hand or \
                             the tracker",
                        ));
                    }
                };
                Self::Mpc(Box::new(Mpc::new(feasibility, *p).map_err(value_error)?))
            }
            PlannerKind::Graph(p) => {
                let (sim, max_step) = sim.ok_or_else(|| {
                    value_error(
                        "planner=\"graph\" searches a simulated plant: pass a Simulation as the \
                         hand",
                    )
                })?;
                Self::Graph(Box::new(
                    GraphPlanner::new(sim, max_step, *p).map_err(value_error)?,
                ))
            }
            _ => return Err(value_error("this planner is not available from Python")),
        })
    }
}

impl<M: TransitionMap> Planner<M> for AnyPlanner {
    type Error = AnyPlannerError;

    fn begin(&mut self, goal: &Point3<f64>) {
        match self {
            Self::Greedy => {}
            Self::Mpc(p) => Planner::<M>::begin(p.as_mut(), goal),
            Self::Graph(p) => Planner::<M>::begin(p.as_mut(), goal),
        }
    }

    fn plan(
        &mut self,
        map: &M,
        input: &PlanInput<'_>,
        step: &mut [f64],
    ) -> Result<Plan, PlanError<M::Error, AnyPlannerError>> {
        fn lift<E, P: Into<AnyPlannerError>>(e: PlanError<E, P>) -> PlanError<E, AnyPlannerError> {
            match e {
                PlanError::Map(e) => PlanError::Map(e),
                PlanError::Planner(e) => PlanError::Planner(e.into()),
            }
        }
        match self {
            Self::Greedy => Greedy.plan(map, input, step).map_err(|e| match e {
                PlanError::Map(e) => PlanError::Map(e),
                PlanError::Planner(never) => match never {},
            }),
            Self::Mpc(p) => p.plan(map, input, step).map_err(lift),
            Self::Graph(p) => p.plan(map, input, step).map_err(lift),
        }
    }
}
