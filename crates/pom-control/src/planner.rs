//! The `Planner` seam: what chooses the next actuator step from the observation and the goal
//! (Alg. 1 lines 7–8), and [`Greedy`], Alg. 1's own choice.

use std::convert::Infallible;

use grasp_frame::{ContactTriangle, GraspFrame, PomTransform, Twist};
use nalgebra::Point3;

use crate::controller::ControllerParams;
use crate::hand::ActuatorLimits;
use crate::map::TransitionMap;
use crate::outcome::Failure;
use crate::tracker::Observation;

/// What a [`Planner`] is told each iteration: the state Alg. 1 has computed from the last
/// observation (lines 1–3 or 10–12, 6 and 4), palm frame, m.
///
/// The executor builds it; the fields are a view of its state (nothing is copied or allocated).
#[derive(Debug, Clone, Copy)]
#[non_exhaustive]
pub struct PlanInput<'a> {
    /// The iteration being planned, 1 to `max_iterations`.
    pub iteration: usize,
    /// The observation the state comes from.
    pub observation: &'a Observation,
    /// T, the contact triangle (line 10, `calcT`).
    pub triangle: &'a ContactTriangle,
    /// t, the POM as a rigid transform from the grasp frame (line 12, `calcTrans`).
    pub transform: &'a PomTransform,
    /// X ← invTrans(M, t) (line 6).
    pub grasp: &'a GraspFrame,
    /// M_g, the POM goal position.
    pub goal: &'a Point3<f64>,
    /// X_g ← invTrans(M_g, t) (line 4, by [`ControllerParams::goal`]).
    pub goal_frame: &'a GraspFrame,
    /// ε, the POM's distance from M_g, m (line 13 of the last iteration).
    pub distance: f64,
    /// The controller's parameters (`carVel`'s speed and slowing, the threshold d).
    pub params: &'a ControllerParams,
    /// The hand's actuator positions, rad, read this iteration before planning.
    pub positions: &'a [f64],
    /// The hand's limits: the executor clamps the planned step to them
    /// ([`ActuatorLimits::clamp_step`] from `positions`) before sending it.
    pub limits: &'a [ActuatorLimits],
}

/// What a [`Planner`] decided.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Plan {
    /// ȧ is written into the step buffer; `reference` is the grasp-frame motion Ẋ it was chosen
    /// for (the observer sees both).
    Step {
        /// Ẋ, the Cartesian velocity reference behind the step.
        reference: Twist,
    },
    /// There is no way on from here to the goal: the run ends with
    /// [`Termination::Unreachable`](crate::Termination::Unreachable) and nothing is sent.
    Unreachable {
        /// Why (the planner's own type, kept whole).
        reason: Failure,
    },
}

/// Why a [`Planner`] could not plan: its map's error or its own, each kept as raised (the
/// executor ends the run with [`Termination::MapFailure`](crate::Termination::MapFailure) or
/// [`Termination::PlannerFailure`](crate::Termination::PlannerFailure)).
#[derive(Debug, thiserror::Error)]
pub enum PlanError<M, P> {
    /// The transition map's error.
    #[error(transparent)]
    Map(M),
    /// The planner's own error.
    #[error(transparent)]
    Planner(P),
}

/// What chooses the next actuator step ȧ from the observed state and the goal: Alg. 1's greedy
/// `carVel` and one map query ([`Greedy`], the default), or a planner that looks further ahead
/// over the map `M`.
///
/// The executor ([`PomController::reach`](crate::PomController::reach)) calls
/// [`Planner::begin`] once per goal and [`Planner::plan`] once per iteration, then clamps the step
/// to the hand's limits and sends it. A planner never talks to the hand or the tracker.
pub trait Planner<M: TransitionMap> {
    /// The planner's own failures (use [`Infallible`] when it has none).
    type Error: std::error::Error + Send + Sync + 'static;

    /// A new goal `goal` (palm frame) begins: forget plans made for the last one. Default: nothing.
    fn begin(&mut self, _goal: &Point3<f64>) {}

    /// Writes the next step ȧ (rad, one per actuator, before clamping) into `step` and says what
    /// it was chosen for, or that there is no way on.
    ///
    /// # Errors
    /// [`PlanError::Map`] with the map's error, [`PlanError::Planner`] with the planner's.
    fn plan(
        &mut self,
        map: &M,
        input: &PlanInput<'_>,
        step: &mut [f64],
    ) -> Result<Plan, PlanError<M::Error, Self::Error>>;
}

/// A planner borrowed mutably is a planner.
impl<M: TransitionMap, P: Planner<M> + ?Sized> Planner<M> for &mut P {
    type Error = P::Error;
    fn begin(&mut self, goal: &Point3<f64>) {
        (**self).begin(goal);
    }
    fn plan(
        &mut self,
        map: &M,
        input: &PlanInput<'_>,
        step: &mut [f64],
    ) -> Result<Plan, PlanError<M::Error, Self::Error>> {
        (**self).plan(map, input, step)
    }
}

/// A boxed planner is a planner.
impl<M: TransitionMap, P: Planner<M> + ?Sized> Planner<M> for Box<P> {
    type Error = P::Error;
    fn begin(&mut self, goal: &Point3<f64>) {
        (**self).begin(goal);
    }
    fn plan(
        &mut self,
        map: &M,
        input: &PlanInput<'_>,
        step: &mut [f64],
    ) -> Result<Plan, PlanError<M::Error, Self::Error>> {
        (**self).plan(map, input, step)
    }
}

/// Alg. 1's own step: the Cartesian velocity reference straight towards the goal frame
/// ([`ControllerParams::car_vel`]) and one query of the inverse map. Stateless; it never says
/// [`Plan::Unreachable`] (it cannot tell: it looks one step ahead).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Greedy;

impl<M: TransitionMap> Planner<M> for Greedy {
    type Error = Infallible;

    fn plan(
        &mut self,
        map: &M,
        input: &PlanInput<'_>,
        step: &mut [f64],
    ) -> Result<Plan, PlanError<M::Error, Infallible>> {
        // 7: Ẋ ← carVel(X, X_g)
        let reference = input
            .params
            .car_vel(input.grasp, input.goal_frame, input.distance);
        // 8: ȧ ← h(X, Ẋ, T)
        map.actuation(input.grasp, &reference, input.triangle, step)
            .map_err(PlanError::Map)?;
        Ok(Plan::Step { reference })
    }
}
