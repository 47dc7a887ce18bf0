//! The paper's collection protocol on a hand ([`Task::Explore`](crate::Task::Explore)): small
//! seeded random actuation steps around the grasp, within the limits, re-centring towards the
//! start actuation before a limit — what `underactuated_energy::collect` does on the energy model,
//! done on the hand the map will run on, so that its log gives observed pairs (`log::pairs`).
//!
//! [`Explore`] is a [`Planner`]: the runner runs an explore task as any other, through Alg. 1's
//! executor (which clamps each step to the limits again, logs each iteration and stops safely
//! when the grasp is lost), with the explorer choosing the steps instead of the map.
//!
//! Each step has a direction uniform on the unit sphere and a Euclidean size uniform in
//! [½, 3⁄2] × `step_rad` (the collection's default 0.01–0.03 rad is `step_rad` = 0.02). A
//! component that would carry its actuator more than [`EXCURSION`] from the start actuation, or
//! closer than two step sizes to a limit, is turned towards the start actuation instead; each
//! component is at most the limit's `max_step`. An actuator found at or past a limit (which the
//! explorer never steps to: the hand is not following its commands, or the grasp formed there)
//! or with no room for the step on either side ends the run: [`ExploreError::AtLimit`], a
//! planner failure, whose safe stop is the runner's.

use grasp_frame::Twist;
use pom_control::{Plan, PlanError, PlanInput, Planner, TransitionMap};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// How far an actuator may wander from the start actuation, rad: the spread of the collection's
/// walks (a walk of the paper's 58 pairs a triangle at 0.02 rad a step spreads over about
/// 0.02·√58 ≈ 0.15 rad before the collection starts a new one).
pub const EXCURSION: f64 = 0.15;

/// The largest `step_rad` an explore task takes, rad (the collection's largest default step is
/// 0.03 rad; ten times the default keeps a typo in degrees out).
pub const MAX_STEP_RAD: f64 = 0.2;

/// Why an explore step could not be chosen.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ExploreError {
    /// An actuator has no room for a step within its limits.
    #[error(
        "actuator {actuator} at {position} rad has no room for a {step} rad step inside its \
         limits ({min}, {max}) rad: the explore run stops here"
    )]
    AtLimit {
        /// The actuator, from 0.
        actuator: usize,
        /// Its position, rad.
        position: f64,
        /// The step size, rad.
        step: f64,
        /// Its lower limit, rad.
        min: f64,
        /// Its upper limit, rad.
        max: f64,
    },
}

/// Seeded random actuation steps around the start actuation (see the module docs).
#[derive(Debug, Clone)]
pub struct Explore {
    rng: ChaCha8Rng,
    step_rad: f64,
    start: Option<Vec<f64>>,
    direction: Vec<f64>,
}

impl Explore {
    /// An explorer with steps of about `step_rad` rad, seeded (`step_rad` is checked by
    /// [`Task::validate`](crate::Task::validate)).
    #[must_use]
    pub fn new(step_rad: f64, seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            step_rad,
            start: None,
            direction: Vec::new(),
        }
    }

    /// The start actuation, once the first step was planned.
    #[must_use]
    pub fn start(&self) -> Option<&[f64]> {
        self.start.as_deref()
    }

    /// A standard normal draw (Box–Muller: the crate has `rand` without `rand_distr`).
    fn normal(&mut self) -> f64 {
        let u: f64 = 1.0 - self.rng.random::<f64>(); // (0, 1]
        let v: f64 = self.rng.random();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

impl<M: TransitionMap> Planner<M> for Explore {
    type Error = ExploreError;

    fn plan(
        &mut self,
        _map: &M,
        input: &PlanInput<'_>,
        step: &mut [f64],
    ) -> Result<Plan, PlanError<M::Error, Self::Error>> {
        let a = input.positions;
        let n = a.len().min(step.len()).min(input.limits.len());
        let start = self.start.get_or_insert_with(|| a.to_vec()).clone();
        self.direction.resize(n, 0.0);
        let mut norm = 0.0;
        for k in 0..n {
            let g = self.normal();
            self.direction[k] = g;
            norm += g * g;
        }
        let norm = norm.sqrt().max(f64::MIN_POSITIVE);
        let size = self.step_rad * self.rng.random_range(0.5..=1.5);
        let margin = 2.0 * self.step_rad;
        for k in 0..n {
            let l = &input.limits[k];
            if !(a[k] > l.min() && a[k] < l.max()) {
                return Err(PlanError::Planner(ExploreError::AtLimit {
                    actuator: k,
                    position: a[k],
                    step: 0.0,
                    min: l.min(),
                    max: l.max(),
                }));
            }
            let mut d = (self.direction[k] / norm * size).clamp(-l.max_step(), l.max_step());
            let next = a[k] + d;
            let home = start.get(k).copied().unwrap_or(a[k]);
            if (next - home).abs() > EXCURSION || next < l.min() + margin || next > l.max() - margin
            {
                // Towards the start actuation; from the start itself, away from the nearer
                // limit.
                let towards = if (a[k] - home).abs() > 1e-12 {
                    (home - a[k]).signum()
                } else if a[k] - l.min() < l.max() - a[k] {
                    1.0
                } else {
                    -1.0
                };
                d = towards * d.abs();
            }
            let next = a[k] + d;
            if !(next >= l.min() && next <= l.max()) {
                return Err(PlanError::Planner(ExploreError::AtLimit {
                    actuator: k,
                    position: a[k],
                    step: d.abs(),
                    min: l.min(),
                    max: l.max(),
                }));
            }
            step[k] = d;
        }
        for s in step.iter_mut().skip(n) {
            *s = 0.0;
        }
        Ok(Plan::Step {
            reference: Twist::zero(),
        })
    }
}
