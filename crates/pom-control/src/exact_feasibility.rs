//! [`ExactFeasibility`]: the energy model's own answer to "does the grasp survive this step", an
//! oracle for [`Mpc`](crate::Mpc) in simulation.

use std::cell::RefCell;

use grasp_frame::{ContactTriangle, GraspFrame};
use underactuated_energy::Solver;

use crate::feasibility::Feasibility;
use crate::sim::{SharedSim, SimError};

/// How far a queried grasp frame's origin may lie from the plant's for the query to be about the
/// plant's present state, m.
const PRESENT: f64 = 1e-6;

/// The plant's exact feasibility: a step from the plant's **present** state (the queried grasp
/// frame within 1 µm of the plant's) survives exactly when the energy model's step from its
/// equilibrium is valid under the plant's rule (1 or 0). A query from any other state — a rollout's
/// predicted one — is answered 1: the oracle knows the plant, not where a prediction would leave
/// it. It bounds what a learned feasibility model can give a one-step-ahead planner.
#[derive(Debug)]
pub struct ExactFeasibility {
    sim: SharedSim,
    solver: RefCell<Solver>,
}

impl ExactFeasibility {
    /// The exact feasibility of the plant in `sim`.
    #[must_use]
    pub fn new(sim: SharedSim) -> Self {
        Self {
            sim,
            solver: RefCell::new(Solver::new()),
        }
    }
}

impl Feasibility for ExactFeasibility {
    type Error = SimError;

    fn actuators(&self) -> usize {
        3
    }

    fn survival(
        &self,
        grasp: &GraspFrame,
        _triangle: &ContactTriangle,
        step: &[f64],
    ) -> Result<f64, SimError> {
        let &[a, b, c] = step else {
            return Err(SimError::Length(step.len()));
        };
        let sim = self.sim.borrow();
        if (sim.grasp.frame().origin() - grasp.origin()).norm() > PRESENT {
            return Ok(1.0);
        }
        let valid = sim
            .grasp
            .step(&[a, b, c], &mut self.solver.borrow_mut())
            .is_ok();
        Ok(if valid { 1.0 } else { 0.0 })
    }
}
