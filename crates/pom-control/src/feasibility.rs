//! The `Feasibility` seam: whether the grasp survives an actuator step, as a planner asks it.
//!
//! A greedy step (Alg. 1) cannot tell a step that meets a joint stop, slackens a tendon or leaves
//! a friction cone from one that does not: it looks at the map alone. A planner that looks ahead
//! (`Mpc`) asks a feasibility model too. The learned one is trained from the collection's accepted
//! *and rejected* steps and stored in the map file beside the map.

use grasp_frame::{ContactTriangle, GraspFrame};

/// A model of whether the grasp survives the actuator step ȧ from X with contact triangle T.
pub trait Feasibility {
    /// Why a query failed.
    type Error: std::error::Error + Send + Sync + 'static;

    /// The number of actuators whose steps the model judges.
    fn actuators(&self) -> usize;

    /// The probability in [0, 1] that the grasp survives the step `step` (rad, one per actuator)
    /// from `grasp` with `triangle`: 1 is a step far from every failure, 0 one sure to fail.
    ///
    /// # Errors
    /// The model's error for a query it cannot answer (a step of another length among them).
    fn survival(
        &self,
        grasp: &GraspFrame,
        triangle: &ContactTriangle,
        step: &[f64],
    ) -> Result<f64, Self::Error>;
}

/// A borrowed model is a model.
impl<F: Feasibility + ?Sized> Feasibility for &F {
    type Error = F::Error;
    fn actuators(&self) -> usize {
        (**self).actuators()
    }
    fn survival(
        &self,
        grasp: &GraspFrame,
        triangle: &ContactTriangle,
        step: &[f64],
    ) -> Result<f64, Self::Error> {
        (**self).survival(grasp, triangle, step)
    }
}

/// A boxed model is a model.
impl<F: Feasibility + ?Sized> Feasibility for Box<F> {
    type Error = F::Error;
    fn actuators(&self) -> usize {
        (**self).actuators()
    }
    fn survival(
        &self,
        grasp: &GraspFrame,
        triangle: &ContactTriangle,
        step: &[f64],
    ) -> Result<f64, Self::Error> {
        (**self).survival(grasp, triangle, step)
    }
}
