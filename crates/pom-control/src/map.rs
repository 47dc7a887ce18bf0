//! The `TransitionMap` seam: Alg. 1's h(X, Ẋ, T) → ȧ.

use grasp_frame::{ContactTriangle, GraspFrame, Twist};

/// The inverse object transition map h: (X, Ẋ, T) → ȧ — the actuator motion expected to move the
/// grasp frame by Ẋ from X for contact triangle T. The learned map (a random forest) and the
/// energy model's exact map both implement it.
pub trait TransitionMap {
    /// Why a query failed.
    type Error: std::error::Error + Send + Sync + 'static;

    /// The number of actuators the map commands.
    fn actuators(&self) -> usize;

    /// Writes ȧ (rad per step, one per actuator) for the requested grasp-frame step into `out`.
    ///
    /// # Errors
    /// The map's error for a query it cannot answer.
    fn actuation(
        &self,
        grasp: &GraspFrame,
        step: &Twist,
        triangle: &ContactTriangle,
        out: &mut [f64],
    ) -> Result<(), Self::Error>;
}

/// A borrowed map is a map: several controllers can share one.
impl<M: TransitionMap + ?Sized> TransitionMap for &M {
    type Error = M::Error;
    fn actuators(&self) -> usize {
        (**self).actuators()
    }
    fn actuation(
        &self,
        grasp: &GraspFrame,
        step: &Twist,
        triangle: &ContactTriangle,
        out: &mut [f64],
    ) -> Result<(), Self::Error> {
        (**self).actuation(grasp, step, triangle, out)
    }
}

/// A boxed map is a map.
impl<M: TransitionMap + ?Sized> TransitionMap for Box<M> {
    type Error = M::Error;
    fn actuators(&self) -> usize {
        (**self).actuators()
    }
    fn actuation(
        &self,
        grasp: &GraspFrame,
        step: &Twist,
        triangle: &ContactTriangle,
        out: &mut [f64],
    ) -> Result<(), Self::Error> {
        (**self).actuation(grasp, step, triangle, out)
    }
}
