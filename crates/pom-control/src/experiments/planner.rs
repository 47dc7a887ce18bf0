//! Which planner an experiment's controller steps with: [`PlannerKind`], the choice a
//! protocol's parameters carry, and [`SimPlanner`], the planner it builds over the run's
//! simulation.

use grasp_frame::{ContactTriangle, GraspFrame};
use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use super::MapKind;
#[cfg(doc)]
use super::{TableOneParams, WritingParams};
use crate::error::ControlError;
use crate::feasibility::Feasibility;
use crate::feasibility_model::{FeasibilityError, FeasibilityModel};
use crate::graph::{GraphError, GraphParams, GraphPlanner};
use crate::map::TransitionMap;
use crate::mpc::{Mpc, MpcError, MpcParams};
use crate::planner::{Greedy, Plan, PlanError, PlanInput, Planner};
use crate::sim::{ExactFeasibility, SimError, Simulation};

/// Which planner chooses an experiment's steps ([`WritingParams::planner`],
/// [`TableOneParams::planner`]): greedy Alg. 1 (the default, the paper's, bit for bit as before
/// the choice existed), model-predictive control over the map and a feasibility model, or the
/// graph planner over the simulated plant (the oracle bound).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum PlannerKind {
    /// [`Greedy`]: Alg. 1's `carVel` and one map query.
    #[default]
    Greedy,
    /// [`GraphPlanner`] with these parameters.
    Graph(GraphParams),
    /// [`Mpc`] with these parameters, judging its moves by the learned map's feasibility model
    /// (with [`MapKind::Learned`]; a map file without one is refused) or by the plant's exact
    /// feasibility (with [`MapKind::Exact`]: the oracle).
    Mpc(MpcParams),
}

/// The feasibility model of an experiment's [`Mpc`]: the learned map's, or the plant's exact one.
#[derive(Debug)]
pub enum SimFeasibility<'a> {
    /// The learned model stored with the map.
    Learned(&'a FeasibilityModel),
    /// The plant's own answer ([`ExactFeasibility`]).
    Exact(Box<ExactFeasibility>),
}

/// Why a [`SimFeasibility`] could not answer.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimFeasibilityError {
    /// The learned model's error.
    #[error(transparent)]
    Learned(#[from] FeasibilityError),
    /// The exact model's error.
    #[error(transparent)]
    Exact(#[from] SimError),
}

impl Feasibility for SimFeasibility<'_> {
    type Error = SimFeasibilityError;

    fn actuators(&self) -> usize {
        match self {
            Self::Learned(m) => m.actuators(),
            Self::Exact(m) => m.actuators(),
        }
    }

    fn survival(
        &self,
        grasp: &GraspFrame,
        triangle: &ContactTriangle,
        step: &[f64],
    ) -> Result<f64, SimFeasibilityError> {
        Ok(match self {
            Self::Learned(m) => m.survival(grasp, triangle, step)?,
            Self::Exact(m) => m.survival(grasp, triangle, step)?,
        })
    }
}

/// The planner an experiment's controller steps with, as [`PlannerKind`] chose it: each
/// iteration goes to the chosen one.
#[derive(Debug)]
#[non_exhaustive]
pub enum SimPlanner<'a> {
    /// Greedy Alg. 1.
    Greedy(Greedy),
    /// The graph planner over the run's simulation.
    Graph(Box<GraphPlanner>),
    /// Model-predictive control.
    Mpc(Box<Mpc<SimFeasibility<'a>>>),
}

/// Why a [`SimPlanner`] could not plan: the chosen planner's own error.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimPlannerError {
    /// The graph planner's.
    #[error(transparent)]
    Graph(#[from] GraphError),
    /// The MPC planner's.
    #[error(transparent)]
    Mpc(#[from] MpcError),
    /// Bad MPC parameters.
    #[error("mpc: {0}")]
    MpcParameter(#[from] ControlError),
    /// `mpc` with a learned map whose file has no feasibility model.
    #[error(
        "the map has no feasibility model for --planner mpc: collect the pairs again with this \
         version's `dexmanip collect` (it records the steps that lose the grasp), then \
         `dexmanip train`"
    )]
    NoFeasibility,
}

impl<'a> SimPlanner<'a> {
    /// The planner `kind` over the simulation `setup`, closing the loop through `map`.
    ///
    /// # Errors
    /// [`SimPlannerError::Graph`] for bad graph parameters, [`SimPlannerError::MpcParameter`]
    /// for bad MPC parameters, [`SimPlannerError::NoFeasibility`] for `mpc` with a learned map
    /// that has no feasibility model.
    pub fn new(
        kind: &PlannerKind,
        setup: &Simulation,
        map: MapKind<'a>,
    ) -> Result<Self, SimPlannerError> {
        Ok(match kind {
            PlannerKind::Greedy => Self::Greedy(Greedy),
            PlannerKind::Graph(p) => {
                Self::Graph(Box::new(GraphPlanner::for_simulation(setup, *p)?))
            }
            PlannerKind::Mpc(p) => {
                let feasibility = match map {
                    MapKind::Learned(m) => SimFeasibility::Learned(
                        m.feasibility().ok_or(SimPlannerError::NoFeasibility)?,
                    ),
                    MapKind::Exact => {
                        SimFeasibility::Exact(Box::new(ExactFeasibility::new(setup.sim.clone())))
                    }
                };
                Self::Mpc(Box::new(Mpc::new(feasibility, *p)?))
            }
        })
    }
}

impl<M: TransitionMap> Planner<M> for SimPlanner<'_> {
    type Error = SimPlannerError;

    fn begin(&mut self, goal: &Point3<f64>) {
        match self {
            Self::Greedy(g) => Planner::<M>::begin(g, goal),
            Self::Graph(g) => Planner::<M>::begin(g.as_mut(), goal),
            Self::Mpc(p) => Planner::<M>::begin(p.as_mut(), goal),
        }
    }

    fn plan(
        &mut self,
        map: &M,
        input: &PlanInput<'_>,
        step: &mut [f64],
    ) -> Result<Plan, PlanError<M::Error, SimPlannerError>> {
        match self {
            Self::Greedy(g) => g.plan(map, input, step).map_err(|e| match e {
                PlanError::Map(e) => PlanError::Map(e),
                PlanError::Planner(never) => match never {},
            }),
            Self::Graph(g) => g.plan(map, input, step).map_err(|e| match e {
                PlanError::Map(e) => PlanError::Map(e),
                PlanError::Planner(e) => PlanError::Planner(e.into()),
            }),
            Self::Mpc(p) => p.plan(map, input, step).map_err(|e| match e {
                PlanError::Map(e) => PlanError::Map(e),
                PlanError::Planner(e) => PlanError::Planner(e.into()),
            }),
        }
    }
}
