//! The steps a collection tried and lost ([`RejectedSteps`]), with why each failed
//! ([`RejectReason`]): the negative examples of a feasibility model, beside the accepted steps
//! that are the pairs themselves.
//!
//! An accepted step's state and step are already in its pair: the features hold X (columns 0–8:
//! g_o, g_x, g_y) and T (columns 15–17), the targets ȧ. So a collection records only the rejected
//! steps, in the same columns: [`RejectedSteps::state`] is X then T (12 values, the pairs'
//! columns 0–8 and 15–17), [`RejectedSteps::step`] the ȧ tried (3 values, rad).

use serde::{Deserialize, Serialize};

use crate::error::{EnergyError, Result};
use crate::validity::Invalidity;

/// The number of state values of a step record: X (g_o, g_x, g_y: 9) then T (3).
pub const STATE_COUNT: usize = 12;

/// The names of the state values, in order (the pairs' feature names of X and T).
pub const STATE_NAMES: [&str; STATE_COUNT] = [
    "x_ox", "x_oy", "x_oz", "x_gx_x", "x_gx_y", "x_gx_z", "x_gy_x", "x_gy_y", "x_gy_z", "t_12",
    "t_23", "t_31",
];

/// Why a step lost the grasp: the class of the [`EnergyError`] that [`crate::Grasp::step`]
/// returned ([`RejectReason::of`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[non_exhaustive]
pub enum RejectReason {
    /// A joint would pass its stop ([`EnergyError::JointLimit`]).
    JointStop,
    /// An actuator would leave its range ([`EnergyError::ActuationOutOfRange`]).
    ActuatorRange,
    /// A taut tendon would have to push ([`Invalidity::NegativeTension`]).
    TendonSlack,
    /// A contact force would leave its friction cone ([`Invalidity::OutsideFrictionCone`]).
    FrictionCone,
    /// The constraint Jacobian would be near-singular ([`Invalidity::IllConditioned`]).
    IllConditioned,
    /// A contact would come too close to the palm ([`Invalidity::BelowPalm`]).
    BelowPalm,
    /// A fingertip would pull instead of press, or the equilibrium would not be a minimum
    /// ([`Invalidity::NotPressing`], [`Invalidity::NotStable`]).
    NotPressingOrStable,
    /// The equilibrium solve failed ([`EnergyError::NotConverged`], [`EnergyError::Singular`]).
    SolveFailure,
    /// Any other error (kinematics, a degenerate frame).
    Other,
}

/// The number of reason classes.
pub const REASON_COUNT: usize = 9;

impl RejectReason {
    /// Every class, in order (the order of [`ReasonCounts`]).
    pub const ALL: [RejectReason; REASON_COUNT] = [
        Self::JointStop,
        Self::ActuatorRange,
        Self::TendonSlack,
        Self::FrictionCone,
        Self::IllConditioned,
        Self::BelowPalm,
        Self::NotPressingOrStable,
        Self::SolveFailure,
        Self::Other,
    ];

    /// The class of a step's error.
    ///
    /// # Example
    /// ```
    /// use underactuated_energy::{EnergyError, RejectReason};
    /// let e = EnergyError::Singular { iteration: 3 };
    /// assert_eq!(RejectReason::of(&e), RejectReason::SolveFailure);
    /// ```
    #[must_use]
    pub fn of(error: &EnergyError) -> Self {
        match error {
            EnergyError::JointLimit { .. } => Self::JointStop,
            EnergyError::ActuationOutOfRange { .. } => Self::ActuatorRange,
            EnergyError::NotConverged { .. } | EnergyError::Singular { .. } => Self::SolveFailure,
            EnergyError::InvalidGrasp { reason } => match reason {
                Invalidity::NegativeTension { .. } => Self::TendonSlack,
                Invalidity::OutsideFrictionCone { .. } => Self::FrictionCone,
                Invalidity::IllConditioned { .. } => Self::IllConditioned,
                Invalidity::BelowPalm { .. } => Self::BelowPalm,
                Invalidity::NotPressing { .. } | Invalidity::NotStable { .. } => {
                    Self::NotPressingOrStable
                }
            },
            _ => Self::Other,
        }
    }

    /// A short snake-case name (`joint_stop`, `actuator_range`, …) for reports and JSON.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::JointStop => "joint_stop",
            Self::ActuatorRange => "actuator_range",
            Self::TendonSlack => "tendon_slack",
            Self::FrictionCone => "friction_cone",
            Self::IllConditioned => "ill_conditioned",
            Self::BelowPalm => "below_palm",
            Self::NotPressingOrStable => "not_pressing_or_stable",
            Self::SolveFailure => "solve_failure",
            Self::Other => "other",
        }
    }

    fn index(self) -> usize {
        Self::ALL
            .iter()
            .position(|r| *r == self)
            .expect("ALL lists every class")
    }
}

impl std::fmt::Display for RejectReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A count per [`RejectReason`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ReasonCounts([u64; REASON_COUNT]);

impl ReasonCounts {
    /// No counts.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Counts one more of `reason`.
    pub fn add(&mut self, reason: RejectReason) {
        self.0[reason.index()] += 1;
    }

    /// The count of `reason`.
    #[must_use]
    pub fn get(&self, reason: RejectReason) -> u64 {
        self.0[reason.index()]
    }

    /// The sum of all counts.
    #[must_use]
    pub fn total(&self) -> u64 {
        self.0.iter().sum()
    }

    /// Each class with its count, in [`RejectReason::ALL`] order.
    pub fn iter(&self) -> impl Iterator<Item = (RejectReason, u64)> + '_ {
        RejectReason::ALL.into_iter().zip(self.0)
    }

    /// Adds every count of `other`.
    pub fn merge(&mut self, other: &ReasonCounts) {
        for (a, b) in self.0.iter_mut().zip(other.0) {
            *a += b;
        }
    }
}

impl std::fmt::Display for ReasonCounts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut first = true;
        for (r, n) in self.iter().filter(|(_, n)| *n > 0) {
            if !first {
                f.write_str(", ")?;
            }
            write!(f, "{r} {n}")?;
            first = false;
        }
        if first {
            f.write_str("none")?;
        }
        Ok(())
    }
}

/// The steps a collection tried that lost the grasp: for each, the state it was tried from
/// (X and T, [`STATE_NAMES`]), the step ȧ, the triangle and the [`RejectReason`].
///
/// A collection keeps at most a bounded number of them per triangle (a uniform sample of its
/// rejections, [`crate::CollectParams::rejected_per_pair`]); [`RejectedSteps::seen`] counts every
/// rejection by reason, kept or not.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RejectedSteps {
    states: Vec<f64>,
    steps: Vec<f64>,
    triangles: Vec<u32>,
    reasons: Vec<RejectReason>,
    seen: ReasonCounts,
}

impl RejectedSteps {
    /// No records.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends a record (and counts it as seen).
    ///
    /// # Errors
    /// [`EnergyError::NonFinite`] for a NaN or infinite value.
    pub fn push(
        &mut self,
        state: &[f64; STATE_COUNT],
        step: &[f64; 3],
        triangle: u32,
        reason: RejectReason,
    ) -> Result<()> {
        self.push_unseen(state, step, triangle, reason)?;
        self.seen.add(reason);
        Ok(())
    }

    fn push_unseen(
        &mut self,
        state: &[f64; STATE_COUNT],
        step: &[f64; 3],
        triangle: u32,
        reason: RejectReason,
    ) -> Result<()> {
        if !state.iter().chain(step).all(|v| v.is_finite()) {
            return Err(EnergyError::NonFinite {
                what: "rejected step record",
            });
        }
        self.states.extend_from_slice(state);
        self.steps.extend_from_slice(step);
        self.triangles.push(triangle);
        self.reasons.push(reason);
        Ok(())
    }

    /// Overwrites record `i` (the reservoir sample of a collection).
    fn replace(
        &mut self,
        i: usize,
        state: &[f64; STATE_COUNT],
        step: &[f64; 3],
        triangle: u32,
        reason: RejectReason,
    ) {
        self.states[i * STATE_COUNT..(i + 1) * STATE_COUNT].copy_from_slice(state);
        self.steps[i * 3..(i + 1) * 3].copy_from_slice(step);
        self.triangles[i] = triangle;
        self.reasons[i] = reason;
    }

    /// The number of records kept.
    #[must_use]
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// True when no record is kept.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Record i's state X, T ([`STATE_NAMES`]); panics if i ≥ len, like slice indexing.
    #[must_use]
    pub fn state(&self, i: usize) -> &[f64] {
        &self.states[i * STATE_COUNT..(i + 1) * STATE_COUNT]
    }

    /// Record i's step ȧ, rad.
    #[must_use]
    pub fn step(&self, i: usize) -> &[f64] {
        &self.steps[i * 3..(i + 1) * 3]
    }

    /// Record i's triangle index.
    #[must_use]
    pub fn triangle(&self, i: usize) -> u32 {
        self.triangles[i]
    }

    /// Record i's reason.
    #[must_use]
    pub fn reason(&self, i: usize) -> RejectReason {
        self.reasons[i]
    }

    /// All reasons, in record order.
    #[must_use]
    pub fn reasons(&self) -> &[RejectReason] {
        &self.reasons
    }

    /// The kept records by reason.
    #[must_use]
    pub fn kept(&self) -> ReasonCounts {
        let mut c = ReasonCounts::new();
        for r in &self.reasons {
            c.add(*r);
        }
        c
    }

    /// Every rejection the collection saw, by reason, kept or not.
    #[must_use]
    pub fn seen(&self) -> &ReasonCounts {
        &self.seen
    }

    /// Appends `other`'s records and counts.
    pub(crate) fn append(&mut self, other: RejectedSteps) {
        self.states.extend(other.states);
        self.steps.extend(other.steps);
        self.triangles.extend(other.triangles);
        self.reasons.extend(other.reasons);
        self.seen.merge(&other.seen);
    }

    /// Checks a decoded value's lengths and values (a file's payload).
    pub(crate) fn check(&self) -> std::result::Result<(), String> {
        let n = self.len();
        if self.states.len() != n * STATE_COUNT
            || self.steps.len() != n * 3
            || self.reasons.len() != n
        {
            return Err(format!("rejected-step columns do not match their {n} rows"));
        }
        if !self.states.iter().chain(&self.steps).all(|v| v.is_finite()) {
            return Err("non-finite value in the rejected steps".into());
        }
        if self.seen.total() < n as u64 {
            return Err(format!(
                "{} rejections seen but {n} kept",
                self.seen.total()
            ));
        }
        Ok(())
    }
}

/// A uniform sample of at most `capacity` of a triangle's rejections (Algorithm R), drawn with
/// its own random stream so that the collection's walk is the same with or without it.
pub(crate) struct Reservoir {
    capacity: usize,
    offered: u64,
    pub(crate) records: RejectedSteps,
}

impl Reservoir {
    pub(crate) fn new(capacity: usize) -> Self {
        Self {
            capacity,
            offered: 0,
            records: RejectedSteps::new(),
        }
    }

    /// Offers one rejection: counted always, kept with probability capacity / offered.
    pub(crate) fn offer(
        &mut self,
        rng: &mut impl rand::Rng,
        state: &[f64; STATE_COUNT],
        step: &[f64; 3],
        triangle: u32,
        reason: RejectReason,
    ) -> Result<()> {
        self.offered += 1;
        if self.capacity == 0 {
            self.records.seen.add(reason);
            return Ok(());
        }
        if self.records.len() < self.capacity {
            self.records.push(state, step, triangle, reason)?;
        } else {
            self.records.seen.add(reason);
            let j = rng.random_range(0..self.offered);
            if (j as usize) < self.capacity {
                if !state.iter().chain(step).all(|v| v.is_finite()) {
                    return Err(EnergyError::NonFinite {
                        what: "rejected step record",
                    });
                }
                self.records
                    .replace(j as usize, state, step, triangle, reason);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;

    #[test]
    fn errors_map_to_their_classes() {
        let cases = [
            (
                EnergyError::JointLimit {
                    finger: 0,
                    joint: 1,
                    angle: 1.3,
                    lower: 0.0,
                    upper: 1.24,
                },
                RejectReason::JointStop,
            ),
            (
                EnergyError::ActuationOutOfRange {
                    actuator: 2,
                    value: 9.0,
                    min: 0.0,
                    max: 3.0,
                },
                RejectReason::ActuatorRange,
            ),
            (
                EnergyError::InvalidGrasp {
                    reason: Invalidity::NegativeTension {
                        finger: 1,
                        tension: -0.1,
                        min: 0.0,
                    },
                },
                RejectReason::TendonSlack,
            ),
            (
                EnergyError::NotConverged {
                    iterations: 50,
                    residual: 1.0,
                },
                RejectReason::SolveFailure,
            ),
            (EnergyError::NonFinite { what: "x" }, RejectReason::Other),
        ];
        for (e, r) in cases {
            assert_eq!(RejectReason::of(&e), r, "{e}");
        }
        let names: std::collections::BTreeSet<_> =
            RejectReason::ALL.iter().map(|r| r.name()).collect();
        assert_eq!(names.len(), REASON_COUNT);
    }

    #[test]
    fn the_reservoir_keeps_a_bounded_uniform_sample_and_counts_everything() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut res = Reservoir::new(100);
        for i in 0..1000 {
            let reason = if i % 4 == 0 {
                RejectReason::JointStop
            } else {
                RejectReason::FrictionCone
            };
            res.offer(&mut rng, &[i as f64; 12], &[0.01; 3], 0, reason)
                .expect("finite");
        }
        let r = res.records;
        assert_eq!(r.len(), 100);
        assert_eq!(r.seen().total(), 1000);
        assert_eq!(r.seen().get(RejectReason::JointStop), 250);
        // Uniform: the kept records' mean index is near the middle (499.5; the standard error of
        // 100 draws is about 29).
        let mean = (0..r.len()).map(|i| r.state(i)[0]).sum::<f64>() / 100.0;
        assert!((mean - 499.5).abs() < 120.0, "{mean}");
        assert!(r.check().is_ok());
        let mut none = Reservoir::new(0);
        none.offer(&mut rng, &[0.0; 12], &[0.0; 3], 0, RejectReason::Other)
            .expect("counted");
        assert_eq!((none.records.len(), none.records.seen().total()), (0, 1));
    }

    #[test]
    fn non_finite_records_are_refused() {
        let mut r = RejectedSteps::new();
        assert_eq!(
            r.push(&[f64::NAN; 12], &[0.0; 3], 0, RejectReason::Other),
            Err(EnergyError::NonFinite {
                what: "rejected step record"
            })
        );
        assert!(r.is_empty());
    }
}
