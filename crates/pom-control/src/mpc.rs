//! [`Mpc`]: a planner that looks H steps ahead over the map and a [`Feasibility`] model, and
//! steps around what greedy Alg. 1 walks into.
//!
//! # What it does each iteration
//!
//! From the POM p (ε from the goal M_g) it considers candidate first moves of the POM: greedy's
//! own (`carVel` towards X_g, the direction v₀ = (M_g − p)/ε) and directions turned away from it by 30°, 60°, 90°, 135° and 180°
//! at eight azimuths (the turn's azimuths rotated by a seeded random angle each iteration), plus
//! `samples` seeded random directions — every move `carVel`'s step length long
//! ([`ControllerParams::car_vel`]). Each candidate is rolled out over the horizon: its first move,
//! then H − 1 greedy moves from the predicted state. A move is the grasp-frame motion Ẋ that puts
//! the POM where it is asked (Alg. 1 line 4 for that point, `GoalMode` included); the map gives its
//! ȧ (line 8) and the feasibility model the probability s that the grasp survives it. The predicted
//! state after a move is the one asked for: the inverse map is the forward model, read backwards.
//!
//! A candidate is **safe** when its first move's s is at least `min_survival`. Of the safe ones it
//! takes the least cost
//!
//! ```text
//! J = |p_H − M_g| + risk_weight · Σₖ −ln max(sₖ, 10⁻⁶)  (+ ∞ once a rollout move's s < min_survival:
//!                                                        the rollout stops there, p_H is where it stopped)
//! ```
//!
//! and executes its first move's ȧ; the greedy candidate wins ties, so where every move is safe
//! (the `paper` rule, mostly) the step is greedy's. When greedy's own rollout is safe with room to
//! spare (every move's s at least half-way from `min_survival` to 1) the other candidates are not
//! weighed at all. The plan is made again every iteration.
//!
//! # When it gives up
//!
//! - no candidate is safe: [`Plan::Unreachable`] with [`MpcGiveUp::NoSafeStep`] (the best s seen);
//! - ε has not come down on its best by `min_progress` of the POM motion asked for since, for
//!   `patience` iterations (a POM sliding along the edge of the reachable set, mostly across the
//!   way to its goal, makes no progress):
//!   [`Plan::Unreachable`] with [`MpcGiveUp::NoProgress`].
//!
//! Both keep the grasp, so a letter goes on to its next waypoint.
//!
//! # Cost
//!
//! H queries of the map and of the feasibility model per iteration where greedy's rollout is sure,
//! (1 + 8·5 + `samples`) · H elsewhere (with the defaults 41 · 4 = 164 of each), and no allocation
//! after the first plan.

use grasp_frame::{ContactTriangle, GraspFrame, PomTransform, Twist};
use nalgebra::{Point3, Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::controller::ControllerParams;
use crate::error::ControlError;
use crate::feasibility::Feasibility;
use crate::hand::ActuatorLimits;
use crate::map::TransitionMap;
use crate::outcome::Failure;
use crate::planner::{Plan, PlanError, PlanInput, Planner};

/// The longest horizon [`MpcParams`] accepts (H steps of about 1 mm: 5 cm ahead).
pub const MAX_HORIZON: usize = 50;
/// The most random candidates [`MpcParams`] accepts.
pub const MAX_SAMPLES: usize = 1024;

/// The turns away from the greedy direction of the structured candidates, degrees.
const TURNS_DEG: [f64; 5] = [30.0, 60.0, 90.0, 135.0, 180.0];
/// The azimuths of each turn.
const AZIMUTHS: usize = 8;

/// The parameters of [`Mpc`], checked by [`MpcParams::validate`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MpcParams {
    /// H, moves per rollout (1 to [`MAX_HORIZON`]; default 4).
    pub horizon: usize,
    /// Seeded random candidate directions beside the structured ones (0 to [`MAX_SAMPLES`];
    /// default 0).
    pub samples: usize,
    /// The least survival probability of a first move that may be executed, in (0, 1)
    /// (default 0.9).
    pub min_survival: f64,
    /// The cost of risk, m per unit of −ln s (≥ 0, finite; default 1 mm).
    pub risk_weight: f64,
    /// Iterations without progress before the goal is given up (≥ 1; default 10).
    pub patience: usize,
    /// What counts as progress: ε coming down on its best by this share of the POM motion asked
    /// for since that best (`carVel`'s step lengths), in [0, 1) (default 0.5). A POM sliding along
    /// the edge of what the hand can reach, mostly across the way to the goal, makes none.
    pub min_progress: f64,
    /// The seed of the random parts (each goal reseeds from it and the goal's count).
    pub seed: u64,
}

impl Default for MpcParams {
    fn default() -> Self {
        Self {
            horizon: 4,
            samples: 0,
            min_survival: 0.9,
            risk_weight: 1e-3,
            patience: 10,
            min_progress: 0.5,
            seed: 0,
        }
    }
}

impl MpcParams {
    /// The defaults (see each field).
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets H.
    #[must_use]
    pub fn horizon(mut self, h: usize) -> Self {
        self.horizon = h;
        self
    }

    /// Sets the number of random candidates.
    #[must_use]
    pub fn samples(mut self, n: usize) -> Self {
        self.samples = n;
        self
    }

    /// Sets the least survival probability of an executed move.
    #[must_use]
    pub fn min_survival(mut self, s: f64) -> Self {
        self.min_survival = s;
        self
    }

    /// Sets the cost of risk, m.
    #[must_use]
    pub fn risk_weight(mut self, w: f64) -> Self {
        self.risk_weight = w;
        self
    }

    /// Sets the patience, iterations.
    #[must_use]
    pub fn patience(mut self, n: usize) -> Self {
        self.patience = n;
        self
    }

    /// Sets the share of the motion asked for that must come off ε.
    #[must_use]
    pub fn min_progress(mut self, m: f64) -> Self {
        self.min_progress = m;
        self
    }

    /// Sets the seed.
    #[must_use]
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Checks every parameter.
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`] naming the first bad one.
    pub fn validate(&self) -> Result<(), ControlError> {
        let bad = |name, value: f64, reason| {
            Err(ControlError::InvalidParameter {
                name,
                value,
                reason,
            })
        };
        if !(1..=MAX_HORIZON).contains(&self.horizon) {
            return bad("horizon", self.horizon as f64, "must lie in 1..=50");
        }
        if self.samples > MAX_SAMPLES {
            return bad("samples", self.samples as f64, "must be at most 1024");
        }
        if !(self.min_survival > 0.0 && self.min_survival < 1.0) {
            return bad("min_survival", self.min_survival, "must lie in (0, 1)");
        }
        if !(self.risk_weight >= 0.0 && self.risk_weight.is_finite()) {
            return bad("risk_weight", self.risk_weight, "must be finite and ≥ 0");
        }
        if self.patience == 0 {
            return bad("patience", 0.0, "must be at least 1");
        }
        if !(self.min_progress >= 0.0 && self.min_progress < 1.0) {
            return bad("min_progress", self.min_progress, "must lie in [0, 1)");
        }
        Ok(())
    }
}

/// Why [`Mpc`] gave a goal up ([`Plan::Unreachable`]'s reason).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MpcGiveUp {
    /// Every candidate's first move was predicted to lose the grasp.
    #[error(
        "no safe step: the best first move's survival is {best_survival:.3}, below {min_survival}"
    )]
    NoSafeStep {
        /// The highest survival probability of a first move.
        best_survival: f64,
        /// The threshold.
        min_survival: f64,
    },
    /// ε stopped improving.
    #[error("no progress in {iterations} iterations: best ε {best:.6} m, now {now:.6} m")]
    NoProgress {
        /// The patience spent.
        iterations: usize,
        /// The best ε of the goal, m.
        best: f64,
        /// ε now, m.
        now: f64,
    },
}

/// [`Mpc`]'s own failures.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MpcError {
    /// The feasibility model could not answer (its error kept).
    #[error("feasibility model: {0}")]
    Feasibility(Failure),
    /// The feasibility model judges steps of another number of actuators than the map's.
    #[error("the feasibility model judges {feasibility} actuators, the map commands {map}")]
    Actuators {
        /// The map's actuators.
        map: usize,
        /// The feasibility model's.
        feasibility: usize,
    },
    /// A predicted state could not be turned into a grasp frame (a degenerate rollout).
    #[error("rollout: {0}")]
    Grasp(#[from] grasp_frame::GraspError),
}

/// Model-predictive control over the map and a [`Feasibility`] model (see the module docs).
/// Deterministic: the same seed, goals and observations give the same steps.
#[derive(Debug, Clone)]
pub struct Mpc<F> {
    feasibility: F,
    params: MpcParams,
    rng: ChaCha8Rng,
    goals: u64,
    best: f64,
    since_best: usize,
    asked: f64,
    candidate: Vec<f64>,
    rollout: Vec<f64>,
    chosen: Vec<f64>,
    judged: Vec<f64>,
    at: Vec<f64>,
}

impl<F: Feasibility> Mpc<F> {
    /// A planner judging its moves by `feasibility`.
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`] for bad parameters.
    pub fn new(feasibility: F, params: MpcParams) -> Result<Self, ControlError> {
        params.validate()?;
        let n = feasibility.actuators();
        Ok(Self {
            feasibility,
            params,
            rng: ChaCha8Rng::seed_from_u64(params.seed),
            goals: 0,
            best: f64::INFINITY,
            since_best: 0,
            asked: 0.0,
            candidate: vec![0.0; n],
            rollout: vec![0.0; n],
            chosen: vec![0.0; n],
            judged: vec![0.0; n],
            at: vec![0.0; n],
        })
    }

    /// The parameters.
    #[must_use]
    pub fn params(&self) -> &MpcParams {
        &self.params
    }

    /// The feasibility model.
    #[must_use]
    pub fn feasibility(&self) -> &F {
        &self.feasibility
    }
}

/// One candidate's rollout.
struct Rollout {
    first_survival: f64,
    /// The least survival of the rollout's moves (the one it stopped at included).
    least_survival: f64,
    cost: f64,
    reference: Twist,
}

impl<F: Feasibility> Mpc<F> {
    fn survival(
        &self,
        grasp: &GraspFrame,
        triangle: &ContactTriangle,
        step: &[f64],
    ) -> Result<f64, MpcError> {
        let s = self
            .feasibility
            .survival(grasp, triangle, step)
            .map_err(|e| MpcError::Feasibility(Failure::new(e)))?;
        // A NaN from a model is no survival.
        Ok(if s.is_nan() { 0.0 } else { s.clamp(0.0, 1.0) })
    }

    /// The survival of `step` (in `self.judged` on return: clamped as the executor will clamp
    /// it, from the predicted positions `self.at`), and the positions after it.
    fn judge(
        &mut self,
        grasp: &GraspFrame,
        triangle: &ContactTriangle,
        limits: &[ActuatorLimits],
        step: &[f64],
    ) -> Result<f64, MpcError> {
        for (((j, &r), p), l) in self.judged.iter_mut().zip(step).zip(&self.at).zip(limits) {
            *j = l.clamp_step(*p, r);
        }
        let judged = std::mem::take(&mut self.judged);
        let s = self.survival(grasp, triangle, &judged);
        for (p, j) in self.at.iter_mut().zip(&judged) {
            *p += j;
        }
        self.judged = judged;
        s
    }

    /// Rolls one candidate first move out over the horizon: towards `first` (palm frame), or
    /// greedy's own `carVel` for `None`. Its ȧ (before clamping) is left in `self.candidate`.
    fn roll<M: TransitionMap>(
        &mut self,
        map: &M,
        input: &PlanInput<'_>,
        t: &PomTransform,
        first: Option<&Point3<f64>>,
    ) -> Result<Rollout, PlanError<M::Error, MpcError>> {
        let params = input.params;
        let mut grasp = *input.grasp;
        let reference = match first {
            None => params.car_vel(input.grasp, input.goal_frame, input.distance),
            Some(first) => {
                let goal_x = params
                    .goal_frame(t, first, &grasp)
                    .map_err(|e| PlanError::Planner(e.into()))?;
                Twist::between(grasp.pose(), goal_x.pose())
            }
        };
        map.actuation(&grasp, &reference, input.triangle, &mut self.candidate)
            .map_err(PlanError::Map)?;
        self.at.copy_from_slice(input.positions);
        let candidate = std::mem::take(&mut self.candidate);
        let s0 = self.judge(&grasp, input.triangle, input.limits, &candidate);
        self.candidate = candidate;
        let s0 = s0.map_err(PlanError::Planner)?;
        let mut risk = -s0.max(1e-6).ln();
        let mut least = s0;
        let mut twist = reference;
        let mut pom = t.pom_position(&grasp);
        if s0 >= self.params.min_survival {
            for k in 0..self.params.horizon {
                if k > 0 {
                    let epsilon = (input.goal - pom).norm();
                    let goal = params
                        .goal_frame(t, input.goal, &grasp)
                        .map_err(|e| PlanError::Planner(e.into()))?;
                    twist = params.car_vel(&grasp, &goal, epsilon);
                    map.actuation(&grasp, &twist, input.triangle, &mut self.rollout)
                        .map_err(PlanError::Map)?;
                    let step = std::mem::take(&mut self.rollout);
                    let s = self.judge(&grasp, input.triangle, input.limits, &step);
                    self.rollout = step;
                    let s = s.map_err(PlanError::Planner)?;
                    least = least.min(s);
                    if s < self.params.min_survival {
                        break;
                    }
                    risk -= s.max(1e-6).ln();
                }
                grasp = GraspFrame::from_pose(twist.apply(grasp.pose()))
                    .map_err(|e| PlanError::Planner(e.into()))?;
                pom = t.pom_position(&grasp);
            }
        }
        Ok(Rollout {
            first_survival: s0,
            least_survival: least,
            cost: (input.goal - pom).norm() + self.params.risk_weight * risk,
            reference,
        })
    }
}

/// A unit vector orthogonal to `v`.
fn orthogonal(v: &Vector3<f64>) -> Vector3<f64> {
    let a = if v.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    v.cross(&a).normalize()
}

impl<M: TransitionMap, F: Feasibility> Planner<M> for Mpc<F> {
    type Error = MpcError;

    fn begin(&mut self, _goal: &Point3<f64>) {
        self.goals += 1;
        let mut rng = ChaCha8Rng::seed_from_u64(self.params.seed);
        rng.set_stream(self.goals);
        self.rng = rng;
        self.best = f64::INFINITY;
        self.since_best = 0;
        self.asked = 0.0;
    }

    fn plan(
        &mut self,
        map: &M,
        input: &PlanInput<'_>,
        step: &mut [f64],
    ) -> Result<Plan, PlanError<M::Error, MpcError>> {
        let n = map.actuators();
        if self.feasibility.actuators() != n
            || input.positions.len() != n
            || input.limits.len() != n
        {
            return Err(PlanError::Planner(MpcError::Actuators {
                map: n,
                feasibility: self.feasibility.actuators(),
            }));
        }
        let epsilon = input.distance;
        let greedy = params_step(input.params, epsilon);
        // Progress: ε must come down on its best by `min_progress` of the POM motion asked for
        // since that best, within `patience` iterations.
        if !self.best.is_finite() || epsilon < self.best - self.params.min_progress * self.asked {
            self.best = epsilon.min(self.best);
            self.since_best = 0;
            self.asked = 0.0;
        } else if self.since_best + 1 >= self.params.patience {
            return Ok(Plan::Unreachable {
                reason: Failure::new(MpcGiveUp::NoProgress {
                    iterations: self.since_best + 1,
                    best: self.best,
                    now: epsilon,
                }),
            });
        } else {
            self.since_best += 1;
        }
        self.asked += greedy;
        let t = *input.transform;
        let pom = t.pom_position(input.grasp);
        let toward = input.goal - pom;
        let v0 = if toward.norm() > 1e-12 {
            toward / toward.norm()
        } else {
            Vector3::z()
        };
        let e1 = orthogonal(&v0);
        let e2 = v0.cross(&e1);
        let spin: f64 = self.rng.random_range(0.0..std::f64::consts::TAU);
        let structured = 1 + TURNS_DEG.len() * AZIMUTHS;
        let mut best: Option<Rollout> = None;
        let mut best_survival = 0.0_f64;
        // Survival with room to spare: half-way from the threshold to 1.
        let sure = 1.0 - (1.0 - self.params.min_survival) / 2.0;
        for c in 0..structured + self.params.samples {
            let v = if c == 0 {
                Vector3::zeros()
            } else if c < structured {
                let turn = TURNS_DEG[(c - 1) / AZIMUTHS].to_radians();
                let az =
                    spin + std::f64::consts::TAU * ((c - 1) % AZIMUTHS) as f64 / AZIMUTHS as f64;
                v0 * turn.cos() + (e1 * az.cos() + e2 * az.sin()) * turn.sin()
            } else {
                random_unit(&mut self.rng)
            };
            let first = pom + v * greedy;
            let r = self.roll(map, input, &t, (c > 0).then_some(&first))?;
            best_survival = best_survival.max(r.first_survival);
            if r.first_survival < self.params.min_survival {
                continue;
            }
            // Another candidate must beat the incumbent by more than rounding (1 nm): where all
            // are equally good, greedy's step, the first, is kept.
            let sure = c == 0 && r.least_survival >= sure;
            if best.as_ref().is_none_or(|b| r.cost < b.cost - 1e-9) {
                self.chosen.copy_from_slice(&self.candidate);
                best = Some(r);
            }
            // Greedy's whole rollout is safe with room to spare: no other move can do much
            // better, and the others are not weighed (most iterations, and all of the `paper`
            // rule's, cost H queries instead of (1 + 40 + samples) · H).
            if sure {
                break;
            }
        }
        match best {
            Some(r) => {
                step.copy_from_slice(&self.chosen);
                Ok(Plan::Step {
                    reference: r.reference,
                })
            }
            None => Ok(Plan::Unreachable {
                reason: Failure::new(MpcGiveUp::NoSafeStep {
                    best_survival,
                    min_survival: self.params.min_survival,
                }),
            }),
        }
    }
}

/// `carVel`'s step length for a POM ε from its goal, m (as [`ControllerParams::car_vel`]).
fn params_step(params: &ControllerParams, epsilon: f64) -> f64 {
    if epsilon.is_nan() || epsilon <= f64::EPSILON {
        return 0.0;
    }
    if params.land && epsilon <= params.tolerance + params.speed {
        epsilon
    } else {
        let fraction = (epsilon / params.slow_radius).clamp(params.min_fraction, 1.0);
        (params.speed * fraction).min(epsilon)
    }
}

/// A uniform random unit vector.
fn random_unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
        let r = v.norm();
        if r > 0.05 && r <= 1.0 {
            return Unit::new_normalize(v).into_inner();
        }
    }
}

/// Greedy Alg. 1 or [`Mpc`], chosen at run time (the command line's and Python's `planner`).
#[derive(Debug, Clone)]
pub enum GreedyOrMpc<F> {
    /// Alg. 1's own step ([`Greedy`](crate::Greedy)).
    Greedy,
    /// [`Mpc`] over the feasibility model `F`.
    Mpc(Box<Mpc<F>>),
}

impl<M: TransitionMap, F: Feasibility> Planner<M> for GreedyOrMpc<F> {
    type Error = MpcError;

    fn begin(&mut self, goal: &Point3<f64>) {
        if let Self::Mpc(p) = self {
            <Mpc<F> as Planner<M>>::begin(p.as_mut(), goal);
        }
    }

    fn plan(
        &mut self,
        map: &M,
        input: &PlanInput<'_>,
        step: &mut [f64],
    ) -> Result<Plan, PlanError<M::Error, MpcError>> {
        match self {
            Self::Greedy => crate::Greedy.plan(map, input, step).map_err(|e| match e {
                PlanError::Map(e) => PlanError::Map(e),
                PlanError::Planner(never) => match never {},
            }),
            Self::Mpc(p) => p.as_mut().plan(map, input, step),
        }
    }
}
