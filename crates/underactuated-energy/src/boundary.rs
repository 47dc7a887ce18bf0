//! The boundary walks of a collection ([`BoundarySteps`]): after a triangle's pairs are
//! collected, a random walk that **stays** where it was after a lost step (rather than restarting
//! from the triangle's initial grasp, as the pairs' walk does) and keeps its direction for a
//! while, so that it crosses the valid region to its edges — the joint stops and friction cones
//! a planner meets — and then slides along them. Every step it tries is recorded, kept or lost:
//! the survival labels of a feasibility model near the boundary, which the pairs' walk, restarting
//! near the middle of the region after each loss, hardly reaches (28 joint-stop losses of 2,630
//! in the paper's collection under the `physical` rule).
//!
//! A record holds the same columns as a [`crate::RejectedSteps`] record ([`crate::steps::STATE_NAMES`]:
//! X then T, the step ȧ, the triangle) and its outcome: `None` when the grasp survived, else the
//! [`RejectReason`] it was lost for.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{EnergyError, Result};
use crate::grasp::Grasp;
use crate::solver::Solver;
use crate::steps::{ReasonCounts, RejectReason, STATE_COUNT};

/// The seed offset of the boundary walks' random streams (any constant: it keeps them apart from
/// the pairs' walks and the reservoirs of the same seed).
const BOUNDARY_SEED: u64 = 0x0B0D_A2E5_7A1C_0DE5;

/// The chance per kept step that a boundary walk draws a new direction (so a direction lasts 10
/// kept steps on average, 10–30 mm of POM motion: enough to cross the valid region).
const TURN: f64 = 0.1;

/// Lost steps in a row after which a boundary walk goes back to the triangle's initial grasp (a
/// corner it cannot leave with the steps it draws).
const STUCK: usize = 30;

/// The steps of a collection's boundary walks, each with its outcome (module docs).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct BoundarySteps {
    states: Vec<f64>,
    steps: Vec<f64>,
    triangles: Vec<u32>,
    outcomes: Vec<Option<RejectReason>>,
}

impl BoundarySteps {
    /// No records.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends a record: `outcome` `None` for a step that kept the grasp, else why it was lost.
    ///
    /// # Errors
    /// [`EnergyError::NonFinite`] for a NaN or infinite value.
    pub fn push(
        &mut self,
        state: &[f64; STATE_COUNT],
        step: &[f64; 3],
        triangle: u32,
        outcome: Option<RejectReason>,
    ) -> Result<()> {
        if !state.iter().chain(step).all(|v| v.is_finite()) {
            return Err(EnergyError::NonFinite {
                what: "boundary step record",
            });
        }
        self.states.extend_from_slice(state);
        self.steps.extend_from_slice(step);
        self.triangles.push(triangle);
        self.outcomes.push(outcome);
        Ok(())
    }

    /// The number of records.
    #[must_use]
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// True when there is no record.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Record i's state X, T; panics if i ≥ len, like slice indexing.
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

    /// Record i's outcome: `None` when the grasp survived the step, else why it was lost.
    #[must_use]
    pub fn outcome(&self, i: usize) -> Option<RejectReason> {
        self.outcomes[i]
    }

    /// True when record i's step kept the grasp.
    #[must_use]
    pub fn survived(&self, i: usize) -> bool {
        self.outcomes[i].is_none()
    }

    /// The records that kept the grasp.
    #[must_use]
    pub fn survived_count(&self) -> usize {
        self.outcomes.iter().filter(|o| o.is_none()).count()
    }

    /// The lost records by reason.
    #[must_use]
    pub fn lost(&self) -> ReasonCounts {
        let mut c = ReasonCounts::new();
        for r in self.outcomes.iter().flatten() {
            c.add(*r);
        }
        c
    }

    /// Appends `other`'s records.
    pub(crate) fn append(&mut self, other: BoundarySteps) {
        self.states.extend(other.states);
        self.steps.extend(other.steps);
        self.triangles.extend(other.triangles);
        self.outcomes.extend(other.outcomes);
    }

    /// Checks a decoded value's lengths and values (a file's payload).
    pub(crate) fn check(&self) -> std::result::Result<(), String> {
        let n = self.len();
        if self.states.len() != n * STATE_COUNT
            || self.steps.len() != n * 3
            || self.outcomes.len() != n
        {
            return Err(format!("boundary-step columns do not match their {n} rows"));
        }
        if !self.states.iter().chain(&self.steps).all(|v| v.is_finite()) {
            return Err("non-finite value in the boundary steps".into());
        }
        Ok(())
    }
}

/// The state columns of a record: X (g_o, g_x, g_y) then T.
pub(crate) fn state_of(g: &Grasp) -> [f64; STATE_COUNT] {
    let f = g.frame();
    let (o, gx, gy) = (f.origin(), f.x_axis(), f.y_axis());
    let t = g.triangle().sides();
    [
        o.x, o.y, o.z, gx.x, gx.y, gx.z, gy.x, gy.y, gy.z, t[0], t[1], t[2],
    ]
}

/// A unit direction uniform on the sphere.
fn direction(rng: &mut ChaCha8Rng) -> [f64; 3] {
    loop {
        let v: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let r = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if r > 0.05 && r <= 1.0 {
            return v.map(|c| c / r);
        }
    }
}

/// Triangle `k`'s boundary walk of `count` steps from `init` (its own random stream of `seed`):
/// each step keeps the walk's direction, perturbed by a fifth of a random one, with a size uniform
/// in `(lo, hi)`; a kept step moves the walk on and turns it with chance [`TURN`], a lost one
/// leaves it where it was and turns it, and [`STUCK`] losses in a row take it back to `init`.
pub(crate) fn walk(
    init: &Grasp,
    seed: u64,
    k: usize,
    count: usize,
    (lo, hi): (f64, f64),
) -> Result<BoundarySteps> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ BOUNDARY_SEED);
    rng.set_stream(k as u64);
    let mut out = BoundarySteps::new();
    let mut solver = Solver::new();
    let mut cur = init.clone();
    let mut dir = direction(&mut rng);
    let mut lost_in_a_row = 0;
    let tri = k as u32;
    while out.len() < count {
        let wobble = direction(&mut rng);
        let v: [f64; 3] = std::array::from_fn(|i| dir[i] + 0.2 * wobble[i]);
        let r = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-9);
        let size = if hi > lo {
            rng.random_range(lo..hi)
        } else {
            lo
        };
        let da = v.map(|c| c / r * size);
        let state = state_of(&cur);
        match cur.step(&da, &mut solver) {
            Ok((next, _)) => {
                out.push(&state, &da, tri, None)?;
                cur = next;
                lost_in_a_row = 0;
                if rng.random_bool(TURN) {
                    dir = direction(&mut rng);
                }
            }
            Err(e) => {
                out.push(&state, &da, tri, Some(RejectReason::of(&e)))?;
                dir = direction(&mut rng);
                lost_in_a_row += 1;
                if lost_in_a_row >= STUCK {
                    cur = init.clone();
                    lost_in_a_row = 0;
                }
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_round_trip_their_columns_and_refuse_non_finite_values() {
        let mut b = BoundarySteps::new();
        b.push(&[1.0; 12], &[0.01, 0.0, 0.0], 3, None)
            .expect("finite");
        b.push(
            &[2.0; 12],
            &[0.0, 0.02, 0.0],
            4,
            Some(RejectReason::JointStop),
        )
        .expect("finite");
        assert_eq!(b.len(), 2);
        assert!(b.survived(0) && !b.survived(1));
        assert_eq!(b.survived_count(), 1);
        assert_eq!(b.lost().get(RejectReason::JointStop), 1);
        assert_eq!(b.state(1)[0].to_bits(), 2.0f64.to_bits());
        assert_eq!(b.step(1)[1].to_bits(), 0.02f64.to_bits());
        assert_eq!(b.triangle(1), 4);
        assert!(b.check().is_ok());
        assert!(matches!(
            b.push(&[f64::NAN; 12], &[0.0; 3], 0, None),
            Err(EnergyError::NonFinite { .. })
        ));
        assert_eq!(b.len(), 2);
        let mut c = b.clone();
        c.outcomes.pop();
        assert!(c.check().is_err());
    }
}
