//! Which planner an experiment's controller steps with: [`PlannerKind`], the choice a
//! protocol's parameters carry, and [`SimPlanner`], the planner it builds over the run's
//! simulation.

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

#[cfg(doc)]
use super::{TableOneParams, WritingParams};
use crate::graph::{GraphError, GraphParams, GraphPlanner};
use crate::map::TransitionMap;
use crate::planner::{Greedy, Plan, PlanError, PlanInput, Planner};
use crate::sim::Simulation;

/// Which planner chooses an experiment's steps ([`WritingParams::planner`],
/// [`TableOneParams::planner`]): greedy Alg. 1 (the default, the paper's, bit for bit as before
/// the choice existed) or the graph planner over the simulated plant (the oracle bound).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum PlannerKind {
    /// [`Greedy`]: Alg. 1's `carVel` and one map query.
    #[default]
    Greedy,
    /// [`GraphPlanner`] with these parameters.
    Graph(GraphParams),
}

/// The planner an experiment's controller steps with, as [`PlannerKind`] chose it: each
/// iteration goes to the chosen one.
#[derive(Debug)]
#[non_exhaustive]
pub enum SimPlanner {
    /// Greedy Alg. 1.
    Greedy(Greedy),
    /// The graph planner over the run's simulation.
    Graph(Box<GraphPlanner>),
}

/// Why a [`SimPlanner`] could not plan: the chosen planner's own error.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimPlannerError {
    /// The graph planner's.
    #[error(transparent)]
    Graph(#[from] GraphError),
}

impl SimPlanner {
    /// The planner `kind` over the simulation `setup`.
    ///
    /// # Errors
    /// [`SimPlannerError::Graph`] for bad graph parameters.
    pub fn new(kind: &PlannerKind, setup: &Simulation) -> Result<Self, SimPlannerError> {
        Ok(match kind {
            PlannerKind::Greedy => Self::Greedy(Greedy),
            PlannerKind::Graph(p) => {
                Self::Graph(Box::new(GraphPlanner::for_simulation(setup, *p)?))
            }
        })
    }
}

impl<M: TransitionMap> Planner<M> for SimPlanner {
    type Error = SimPlannerError;

    fn begin(&mut self, goal: &Point3<f64>) {
        match self {
            Self::Greedy(g) => Planner::<M>::begin(g, goal),
            Self::Graph(g) => Planner::<M>::begin(g.as_mut(), goal),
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
        }
    }
}
