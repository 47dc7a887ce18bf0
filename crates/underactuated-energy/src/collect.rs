//! Data collection (Sec. IV-B): random actuation steps over many random contact triangles,
//! recording (X, Ẋ, T) → ȧ.
//!
//! For each triangle k (its own ChaCha8 stream `k` of the seed, so the result is the same for any
//! number of threads): a random valid grasp ([`Grasp::random`], which defines T), then random
//! steps. Each step Δa has a direction uniform on the unit sphere and a Euclidean size uniform in
//! [`CollectParams::step_size`] (default 0.01–0.03 rad of actuator rotation: for the Model O this
//! moves a POM 5 cm above the grasp frame by about 0.5–1.5 mm, the paper's per-iteration motion).
//! A step that loses the grasp (an invalid equilibrium, a joint or actuator limit, a failed solve)
//! is not recorded and the walk restarts from the triangle's initial grasp; after
//! `max_consecutive_failures` such restarts in a row the triangle is re-drawn.
//!
//! The lost steps are recorded beside the pairs ([`Pairs::rejected_steps`]): the state X, T each
//! was tried from, the step and why it failed ([`RejectReason`]). Their number is bounded: a
//! triangle keeps a uniform sample (reservoir) of at most [`CollectParams::rejected_per_pair`]
//! times its pairs, drawn with a random stream of its own, so the walk and the pairs are the same
//! bytes with or without the records, and every rejection is counted by reason
//! ([`CollectReport::rejected_by_reason`]) whether kept or not.
//!
//! Then, with [`CollectParams::boundary_per_pair`] > 0, each triangle takes a *boundary walk*
//! from its initial grasp ([`crate::boundary`]): a walk of persistent directions that stays put
//! after a lost step, so that it reaches the edges of the valid region (the joint stops among
//! them), every step of which is recorded kept or lost ([`Pairs::boundary_steps`]). It has a
//! random stream of its own and runs after the pairs, so the pairs are the same bytes with or
//! without it.

use std::sync::Arc;

use grasp_frame::features;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::boundary::{self, BoundarySteps};
use crate::dataset::Pairs;
use crate::error::{EnergyError, Result};
use crate::grasp::{Grasp, GraspSettings};
use crate::init::RandomGraspParams;
use crate::model::HandModel;
use crate::solver::Solver;
use crate::steps::{ReasonCounts, RejectReason, RejectedSteps, Reservoir, STATE_COUNT};

/// The most pairs one collection gathers: 10⁷, 345 times the paper's 29 000.
///
/// Why this bound: a pair takes 172 bytes as a dataset (18 features and 3 targets in `f64`, a
/// `u32` triangle index) and about twice that at the peak of a collection (the per-triangle runs
/// and the merged dataset, with each step's grasp-frame origin for the coverage figures) — 10⁷
/// pairs are 1.7 GB of data and about 3.5 GB at the peak, what a workstation can hold beside a
/// copy for its caller (numpy, a file). `10**9` pairs reached 12 GB before this bound and
/// `10**12` aborted the process; both are refused before anything is allocated.
pub const MAX_PAIRS: usize = 10_000_000;

/// The most pairs one triangle's walk gathers: 10⁴ (the paper's collection takes 58).
///
/// Why this bound: the coverage figures compare every visited grasp-frame origin of a triangle
/// with every other (nearest-neighbour distances), n² distances per triangle — 10⁸ at this
/// bound, a fraction of a second; 10⁷ pairs on one triangle would be 10¹⁴, days. Spread many
/// pairs over more triangles instead (which the paper's data does).
pub const MAX_PAIRS_PER_TRIANGLE: usize = 10_000;

/// The most rejected steps a triangle keeps per pair it collects
/// ([`CollectParams::rejected_per_pair`]): 4.
///
/// Why this bound: a kept rejection takes 125 bytes (15 `f64`, a `u32` triangle, a reason), so
/// at [`MAX_PAIRS`] and this bound the records take 5 GB beside the pairs' 1.7 GB; the default, 1,
/// keeps them at 1.25 GB there (3.6 MB for the paper's 29,000 pairs).
pub const MAX_REJECTED_PER_PAIR: usize = 4;

/// The most boundary-walk steps a triangle takes per pair it collects
/// ([`CollectParams::boundary_per_pair`]): 8.
///
/// Why this bound: a boundary step takes 126 bytes (15 `f64`, a `u32` triangle, an outcome) and
/// costs a solve like a pair's step, so at [`MAX_PAIRS`] and this bound the records take 10 GB;
/// the default, [`DEFAULT_BOUNDARY_PER_PAIR`], half that (14.6 MB for the paper's 29,000 pairs).
pub const MAX_BOUNDARY_PER_PAIR: usize = 8;

/// The seed offset of the reservoirs' random streams (any constant: it keeps them apart from
/// the walks' streams of the same seed).
const RESERVOIR_SEED: u64 = 0x005E_ED0F_4E7E_C7ED;

/// The parameters of a collection, validated by [`collect`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CollectParams {
    pairs: usize,
    triangles: usize,
    seed: u64,
    step: (f64, f64),
    grasp: RandomGraspParams,
    settings: GraspSettings,
    max_consecutive_failures: usize,
    #[serde(default = "default_rejected_per_pair")]
    rejected_per_pair: usize,
    #[serde(default)]
    boundary_per_pair: usize,
}

fn default_rejected_per_pair() -> usize {
    1
}

/// The default of [`CollectParams::boundary_per_pair`]: 4.
///
/// Measured on the paper's collection under the `physical` rule (29,000 pairs, seed 0; the
/// default `pom_control::FeasibilityParams` forest; `cargo run -p
/// pom-control --example feasibility_boundary`), boundary steps per pair 0 / 1 / 2 / 4 / 8: the
/// feasibility model's held-back ROC AUC by triangle (pairs and lost steps) 0.860 / 0.885 /
/// 0.898 / 0.908 / 0.917, and on the steps from the letters A–E's states where a tried step meets
/// a joint stop (along `Mpc` over the exact feasibility) 0.629 / 0.896 / 0.932 / 0.946 / 0.957;
/// the collection takes 1 + b solves a pair (2.6 s in all at 4, debug), training about 2 s at
/// 0, 5–10 s at 4 and 22 s at 8 (debug, a shared machine), and the forest grows from 25,000
/// leaves to 135,000 at 4 and 219,000 at 8 (its depth bound, and so a query's cost, stays). 4
/// takes most of the gain at half the cost of 8.
pub const DEFAULT_BOUNDARY_PER_PAIR: usize = 4;

impl Default for CollectParams {
    fn default() -> Self {
        Self::new()
    }
}

impl CollectParams {
    /// The paper's collection: 29 000 pairs over 500 triangles, seed 0, steps of 0.01–0.03 rad,
    /// virtual radius 3.5–5.5 cm.
    #[must_use]
    pub fn new() -> Self {
        Self {
            pairs: 29_000,
            triangles: 500,
            seed: 0,
            step: (0.01, 0.03),
            grasp: RandomGraspParams::new(),
            settings: GraspSettings::default(),
            max_consecutive_failures: 50,
            rejected_per_pair: default_rejected_per_pair(),
            boundary_per_pair: DEFAULT_BOUNDARY_PER_PAIR,
        }
    }

    /// The most rejected steps each triangle keeps per pair it collects, 0 to
    /// [`MAX_REJECTED_PER_PAIR`] (default 1; 0 records none, and the pairs carry no rejected
    /// steps). A triangle that loses more keeps a uniform sample of them.
    #[must_use]
    pub fn rejected_per_pair(mut self, n: usize) -> Self {
        self.rejected_per_pair = n;
        self
    }

    /// The boundary-walk steps each triangle takes per pair it collects, after its pairs, every
    /// one recorded kept or lost ([`Pairs::boundary_steps`]), 0 to [`MAX_BOUNDARY_PER_PAIR`]
    /// (default [`DEFAULT_BOUNDARY_PER_PAIR`]; 0 takes none, and the pairs carry no boundary
    /// steps).
    #[must_use]
    pub fn boundary_per_pair(mut self, n: usize) -> Self {
        self.boundary_per_pair = n;
        self
    }

    /// The number of pairs (split evenly over the triangles, the first ones taking the rest).
    #[must_use]
    pub fn pairs(mut self, n: usize) -> Self {
        self.pairs = n;
        self
    }

    /// The number of contact triangles.
    #[must_use]
    pub fn triangles(mut self, n: usize) -> Self {
        self.triangles = n;
        self
    }

    /// The seed.
    #[must_use]
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// The range of each step's Euclidean size |Δa|, rad.
    #[must_use]
    pub fn step_size(mut self, min: f64, max: f64) -> Self {
        self.step = (min, max);
        self
    }

    /// How initial grasps are drawn (virtual radius range, spread).
    #[must_use]
    pub fn grasp(mut self, grasp: RandomGraspParams) -> Self {
        self.grasp = grasp;
        self
    }

    /// Solver and validity settings.
    #[must_use]
    pub fn settings(mut self, settings: GraspSettings) -> Self {
        self.settings = settings;
        self
    }

    /// Restarts in a row after which a triangle is re-drawn (≥ 1).
    #[must_use]
    pub fn max_consecutive_failures(mut self, n: usize) -> Self {
        self.max_consecutive_failures = n;
        self
    }

    fn validate(&self) -> Result<()> {
        let bad = |name, value: f64, reason| {
            Err(EnergyError::InvalidParameter {
                name,
                value,
                reason,
            })
        };
        if self.triangles == 0 {
            return bad("triangles", 0.0, "must be at least 1");
        }
        if self.pairs < self.triangles {
            return bad(
                "pairs",
                self.pairs as f64,
                "must be at least the number of triangles",
            );
        }
        if u32::try_from(self.triangles).is_err() {
            return bad("triangles", self.triangles as f64, "must fit in u32");
        }
        if self.pairs > MAX_PAIRS {
            return bad(
                "pairs",
                self.pairs as f64,
                "must be at most 10000000 (MAX_PAIRS: 172 bytes a pair, about 3.5 GB at the peak of collecting 10^7)",
            );
        }
        if self.pairs.div_ceil(self.triangles) > MAX_PAIRS_PER_TRIANGLE {
            return bad(
                "pairs",
                self.pairs as f64,
                "must be at most 10000 per triangle (MAX_PAIRS_PER_TRIANGLE: a triangle's coverage check compares every pair of its steps): use more triangles",
            );
        }
        let (lo, hi) = self.step;
        if !(lo > 0.0 && hi >= lo && hi.is_finite()) {
            return bad(
                "step_size",
                if lo > 0.0 { hi } else { lo },
                "need 0 < min ≤ max < ∞",
            );
        }
        if self.max_consecutive_failures == 0 {
            return bad("max_consecutive_failures", 0.0, "must be at least 1");
        }
        if self.rejected_per_pair > MAX_REJECTED_PER_PAIR {
            return bad(
                "rejected_per_pair",
                self.rejected_per_pair as f64,
                "must be at most 4 (MAX_REJECTED_PER_PAIR: 125 bytes a kept rejection)",
            );
        }
        if self.boundary_per_pair > MAX_BOUNDARY_PER_PAIR {
            return bad(
                "boundary_per_pair",
                self.boundary_per_pair as f64,
                "must be at most 8 (MAX_BOUNDARY_PER_PAIR: 126 bytes and a solve a boundary step)",
            );
        }
        self.grasp.validate()
    }
}

/// Progress of a collection, with no-op defaults.
pub trait Observer {
    /// Called once before the work starts.
    fn started(&mut self, triangles: usize, pairs: usize) {
        let _ = (triangles, pairs);
    }
    /// Called as triangles complete (in order, in batches).
    fn progress(&mut self, triangles_done: usize, pairs_done: usize) {
        let _ = (triangles_done, pairs_done);
    }
}

/// `()` ignores everything: `collect(&model, &params, &mut ())`.
impl Observer for () {}

/// How well the steps spread over each triangle's workspace (in the spirit of the paper's
/// nearest-neighbour check).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Coverage {
    /// Mean over triangles of the RMS distance of the visited grasp-frame origins from their
    /// mean, m.
    pub mean_spread: f64,
    /// The least such spread, m.
    pub min_spread: f64,
    /// Mean over triangles of the mean nearest-neighbour distance between visited origins, m.
    pub mean_neighbour_distance: f64,
    /// Mean over triangles of the distance in T-space (max-norm of the sides) to the nearest
    /// other triangle, m: how densely the collection samples object geometries.
    pub mean_triangle_neighbour: f64,
    /// Mean ratio of each triangle's spread to its T-space nearest neighbour's (1 = similar
    /// triangles are explored alike).
    pub mean_neighbour_spread_ratio: f64,
}

/// What a collection did.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct CollectReport {
    /// Pairs recorded.
    pub pairs: usize,
    /// Triangles used (including re-drawn ones).
    pub triangles: usize,
    /// Random initial grasps rejected (radius out of range or invalid).
    pub rejected_grasps: usize,
    /// Steps that lost the grasp (not pairs; a bounded sample of them is kept as rejected
    /// steps).
    pub lost_steps: usize,
    /// Every lost step by why it was lost.
    #[serde(default)]
    pub rejected_by_reason: ReasonCounts,
    /// Lost steps kept as rejected-step records (at most
    /// [`CollectParams::rejected_per_pair`] per pair).
    #[serde(default)]
    pub rejected_kept: usize,
    /// Boundary-walk steps recorded ([`CollectParams::boundary_per_pair`] per pair).
    #[serde(default)]
    pub boundary_steps: usize,
    /// Of them, the lost ones by reason.
    #[serde(default)]
    pub boundary_lost: ReasonCounts,
    /// Triangles re-drawn after too many failures in a row.
    pub redrawn_triangles: usize,
    /// Mean |Δp| of the recorded steps, m.
    pub mean_step_translation: f64,
    /// Mean |Δφ| of the recorded steps, rad.
    pub mean_step_rotation: f64,
    /// The coverage report.
    pub coverage: Coverage,
}

struct TriangleRun {
    data: Pairs,
    reasons: ReasonCounts,
    sides: [f64; 3],
    rejected: usize,
    lost: usize,
    redrawn: usize,
    spread: f64,
    neighbour: f64,
    translation_sum: f64,
    rotation_sum: f64,
}

/// Collects `params.pairs` action–reaction pairs over `params.triangles` random triangles on
/// `model`, in parallel over triangles, reporting progress to `observer`.
///
/// # Errors
/// [`EnergyError::InvalidParameter`] for bad parameters (a step longer than the actuators' range
/// among them), [`EnergyError::NoGraspFound`] when a triangle's initial grasp cannot be drawn,
/// [`EnergyError::NoValidStep`] when no step can be taken from a triangle's grasps.
pub fn collect(
    model: &HandModel,
    params: &CollectParams,
    observer: &mut impl Observer,
) -> Result<(Pairs, CollectReport)> {
    params.validate()?;
    params.settings.validity.validate()?;
    // A step longer than the diagonal of the actuators' ranges leaves them from any start.
    let reach = model
        .actuator_limits()
        .iter()
        .map(|(lo, hi)| (hi - lo).powi(2))
        .sum::<f64>()
        .sqrt();
    if params.step.0 > reach {
        return Err(EnergyError::InvalidParameter {
            name: "step_size",
            value: params.step.0,
            reason: "exceeds the actuators' whole range (the diagonal of their limits): no step of this size can be valid",
        });
    }
    let model = Arc::new(model.clone());
    let n = params.triangles;
    let keep = params.rejected_per_pair > 0;
    observer.started(n, params.pairs);
    let base = params.pairs / n;
    let extra = params.pairs % n;
    const BATCH: usize = 32;
    let mut runs: Vec<TriangleRun> = Vec::with_capacity(n);
    let mut pairs_done = 0;
    for start in (0..n).step_by(BATCH) {
        let end = (start + BATCH).min(n);
        let batch: Vec<Result<TriangleRun>> = (start..end)
            .into_par_iter()
            .map(|k| run_triangle(&model, params, k, base + usize::from(k < extra)))
            .collect();
        for r in batch {
            let r = r?;
            pairs_done += r.data.len();
            runs.push(r);
        }
        observer.progress(end, pairs_done);
    }
    let mut data = Pairs::new()
        .with_rejected_steps(keep.then(RejectedSteps::new))
        .with_boundary_steps((params.boundary_per_pair > 0).then(BoundarySteps::new));
    let mut report = CollectReport {
        triangles: n,
        ..CollectReport::default()
    };
    let (mut tsum, mut rsum) = (0.0, 0.0);
    for r in &runs {
        report.rejected_grasps += r.rejected;
        report.lost_steps += r.lost;
        report.redrawn_triangles += r.redrawn;
        report.rejected_by_reason.merge(&r.reasons);
        report.rejected_kept += r.data.rejected_steps().map_or(0, RejectedSteps::len);
        if let Some(b) = r.data.boundary_steps() {
            report.boundary_steps += b.len();
            report.boundary_lost.merge(&b.lost());
        }
        tsum += r.translation_sum;
        rsum += r.rotation_sum;
    }
    report.triangles += report.redrawn_triangles;
    report.coverage = coverage(&runs);
    for r in runs {
        data.append(r.data);
    }
    report.pairs = data.len();
    let data = data.with_provenance(Some(crate::dataset::Provenance {
        hand: model.spec().name.clone(),
        rule: params.settings.rule,
    }));
    report.mean_step_translation = tsum / data.len() as f64;
    report.mean_step_rotation = rsum / data.len() as f64;
    Ok((data, report))
}

/// Grasps of one triangle tried in a row without a single valid step before collection gives
/// up with [`EnergyError::NoValidStep`] (the default settings need a handful at most).
const MAX_REDRAWS: usize = 100;

fn run_triangle(
    model: &Arc<HandModel>,
    params: &CollectParams,
    k: usize,
    pairs: usize,
) -> Result<TriangleRun> {
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    rng.set_stream(k as u64);
    let mut reservoir_rng = ChaCha8Rng::seed_from_u64(params.seed ^ RESERVOIR_SEED);
    reservoir_rng.set_stream(k as u64);
    let mut reservoir = Reservoir::new(params.rejected_per_pair * pairs);
    let (mut init, mut rejected) =
        Grasp::random(Arc::clone(model), &mut rng, &params.grasp, params.settings)?;
    let mut data = Pairs::new();
    let mut solver = Solver::new();
    let mut cur = init.clone();
    let (mut lost, mut redrawn, mut fails) = (0, 0, 0);
    let mut attempts_since_valid = 0usize;
    let (mut tsum, mut rsum) = (0.0, 0.0);
    let mut origins: Vec<nalgebra::Point3<f64>> = Vec::with_capacity(pairs + 1);
    origins.push(init.frame().origin());
    let tri = k as u32;
    while data.len() < pairs {
        let da = sample_step(&mut rng, params.step);
        match cur.step(&da, &mut solver) {
            Ok((next, twist)) => {
                let f = features::encode(&cur.frame(), &twist, &cur.triangle());
                data.push(&f, &da, tri)?;
                tsum += twist.translation.norm();
                rsum += twist.rotation.norm();
                origins.push(next.frame().origin());
                cur = next;
                fails = 0;
                attempts_since_valid = 0;
            }
            Err(e) => {
                let f = cur.frame();
                let (o, gx, gy) = (f.origin(), f.x_axis(), f.y_axis());
                let t = cur.triangle().sides();
                let state: [f64; STATE_COUNT] = [
                    o.x, o.y, o.z, gx.x, gx.y, gx.z, gy.x, gy.y, gy.z, t[0], t[1], t[2],
                ];
                reservoir.offer(&mut reservoir_rng, &state, &da, tri, RejectReason::of(&e))?;
                lost += 1;
                fails += 1;
                attempts_since_valid += 1;
                let grasps = attempts_since_valid / params.max_consecutive_failures;
                if grasps >= MAX_REDRAWS {
                    return Err(EnergyError::NoValidStep {
                        triangle: k,
                        min: params.step.0,
                        max: params.step.1,
                        attempts: attempts_since_valid,
                        grasps,
                        last: Box::new(e),
                    });
                }
                if fails >= params.max_consecutive_failures {
                    let (g, r) =
                        Grasp::random(Arc::clone(model), &mut rng, &params.grasp, params.settings)?;
                    rejected += r;
                    redrawn += 1;
                    init = g;
                    fails = 0;
                }
                cur = init.clone();
            }
        }
    }
    let (spread, neighbour) = spread(&origins);
    let reasons = *reservoir.records.seen();
    let kept = (params.rejected_per_pair > 0).then_some(reservoir.records);
    let walked = if params.boundary_per_pair > 0 {
        Some(boundary::walk(
            &init,
            params.seed,
            k,
            params.boundary_per_pair * pairs,
            params.step,
        )?)
    } else {
        None
    };
    Ok(TriangleRun {
        data: data.with_rejected_steps(kept).with_boundary_steps(walked),
        reasons,
        sides: init.triangle().sides(),
        rejected,
        lost,
        redrawn,
        spread,
        neighbour,
        translation_sum: tsum,
        rotation_sum: rsum,
    })
}

fn sample_step(rng: &mut ChaCha8Rng, (lo, hi): (f64, f64)) -> [f64; 3] {
    loop {
        let v: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let r = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if r > 0.05 && r <= 1.0 {
            let size = if hi > lo {
                rng.random_range(lo..hi)
            } else {
                lo
            };
            return v.map(|c| c / r * size);
        }
    }
}

fn spread(points: &[nalgebra::Point3<f64>]) -> (f64, f64) {
    let n = points.len() as f64;
    let mean = points
        .iter()
        .fold(nalgebra::Vector3::zeros(), |s, p| s + p.coords)
        / n;
    let rms = (points
        .iter()
        .map(|p| (p.coords - mean).norm_squared())
        .sum::<f64>()
        / n)
        .sqrt();
    if points.len() < 2 {
        return (rms, 0.0);
    }
    let mut nn = 0.0;
    for (i, p) in points.iter().enumerate() {
        let d = points
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, q)| (p - q).norm())
            .fold(f64::INFINITY, f64::min);
        nn += d;
    }
    (rms, nn / n)
}

fn coverage(runs: &[TriangleRun]) -> Coverage {
    let n = runs.len() as f64;
    let mut c = Coverage {
        min_spread: f64::INFINITY,
        ..Coverage::default()
    };
    for (i, r) in runs.iter().enumerate() {
        c.mean_spread += r.spread / n;
        c.min_spread = c.min_spread.min(r.spread);
        c.mean_neighbour_distance += r.neighbour / n;
        let mut best = (f64::INFINITY, i);
        for (j, s) in runs.iter().enumerate() {
            if j != i {
                let d = (0..3)
                    .map(|k| (r.sides[k] - s.sides[k]).abs())
                    .fold(0.0, f64::max);
                if d < best.0 {
                    best = (d, j);
                }
            }
        }
        if best.0.is_finite() {
            c.mean_triangle_neighbour += best.0 / n;
            let other = runs[best.1].spread;
            if other > 0.0 {
                c.mean_neighbour_spread_ratio += r.spread / other / n;
            }
        }
    }
    if !c.min_spread.is_finite() {
        c.min_spread = 0.0;
    }
    c
}
