//! The reachable workspace of a grasp: every POM position the plant reaches from its start grasp
//! by valid steps, found by a flood fill through the actuation space.
//!
//! The fill walks a lattice a₀ + i·δ₁ + j·δ₂ + k·δ₃ in the actuation space. Its steps δ are the
//! right singular vectors of the POM's transition map ∂p/∂a at the start grasp, each scaled so that
//! it moves the POM by `spacing` there (at most 0.05 rad): the lattice is about `spacing` apart in
//! POM space in every direction, where a lattice of equal actuator steps would be dense in the
//! directions the hand barely moves the POM and sparse in the others. A node is reached when the
//! step from an already reached neighbour is valid under the plant's
//! [`ValidityRule`](underactuated_energy::ValidityRule) (an equilibrium that exists and passes the
//! rule's per-step checks). The fill expands only nodes whose POM lies within `region_radius` of
//! `region_centre`, so it stays near the waypoints it is asked about, and only the first node
//! whose POM falls in each cube of `spacing / 2` of POM space: nodes that move the POM less than
//! that (the directions in which the actuators mostly change the internal forces) add work but no
//! workspace. That makes the set an estimate from below where a region is reachable only through
//! another configuration with the same POM.
//!
//! The reachable set is the POM positions of the reached nodes and of points along each valid
//! lattice step (interpolated at most `spacing / 2` apart, at most 64 per step: the POM moves
//! continuously along a valid step; a step that jumps to another equilibrium branch is drawn as a
//! straight line it may not have followed). The estimate depends on the spacing: with d = 1 mm it
//! is sound up to a spacing of about 2 mm (on Table I's object 1 under `paper`, 84.6 % of the
//! sphere at 1 mm, 50.7 % at 3 mm, where the gaps between the lattice's lines exceed d). A hand
//! designer can compare two hands by it, and a controller's misses split into those inside it
//! (the controller's fault) and those outside (the hand's).

use std::collections::{HashMap, HashSet, VecDeque};

use grasp_frame::PomTransform;
use nalgebra::Point3;
use serde::{Deserialize, Serialize};
use underactuated_energy::{Grasp, Solver};

use crate::error::ControlError;
use crate::waypoints::random_waypoints;

/// Why a reachable set could not be computed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WorkspaceError {
    /// A parameter of [`WorkspaceParams`] is out of range.
    #[error(transparent)]
    Parameter(#[from] ControlError),
    /// The start grasp's transition map could not be evaluated.
    #[error("energy model: {0}")]
    Energy(#[from] underactuated_energy::EnergyError),
}

/// The parameters of a flood fill, validated by [`reachable_set`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WorkspaceParams {
    /// The lattice spacing in POM space at the start grasp, m (default 1 mm).
    pub spacing: f64,
    /// Nodes expanded at most (default 200,000); a fill that stops there says so.
    pub max_nodes: usize,
    /// Nodes whose POM is further than this from `region_centre` are kept but not expanded, m.
    pub region_radius: f64,
}

impl Default for WorkspaceParams {
    fn default() -> Self {
        Self {
            spacing: 1e-3,
            max_nodes: 200_000,
            region_radius: 0.03,
        }
    }
}

impl WorkspaceParams {
    fn validate(&self) -> Result<(), WorkspaceError> {
        let bad = |name, value: f64, reason| {
            Err(WorkspaceError::Parameter(ControlError::InvalidParameter {
                name,
                value,
                reason,
            }))
        };
        if !(self.spacing >= 1e-4 && self.spacing <= 0.01) {
            return bad("spacing", self.spacing, "must lie in [0.1, 10] mm");
        }
        if self.max_nodes == 0 {
            return bad("max_nodes", 0.0, "must be at least 1");
        }
        if !(self.region_radius > 0.0 && self.region_radius.is_finite()) {
            return bad(
                "region_radius",
                self.region_radius,
                "must be finite and > 0",
            );
        }
        Ok(())
    }
}

/// The POM positions a grasp reaches by valid steps ([`reachable_set`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReachableSet {
    /// The POM of the start grasp, palm frame, m.
    pub start: Point3<f64>,
    /// The reached POM positions (the start's first), palm frame, m.
    pub poms: Vec<Point3<f64>>,
    /// Points interpolated along the valid lattice steps, palm frame, m.
    pub between: Vec<Point3<f64>>,
    /// Nodes expanded.
    pub expanded: usize,
    /// Steps tried that were not valid (each a lost grasp).
    pub invalid_steps: usize,
    /// Whether the fill stopped at `max_nodes` before it ran out of nodes.
    pub truncated: bool,
    /// The lattice steps δ₁, δ₂, δ₃ in the actuation space, rad.
    pub steps: [[f64; 3]; 3],
    #[serde(skip)]
    cells: HashMap<[i64; 3], Vec<u32>>,
    #[serde(skip)]
    cell: f64,
}

/// Flood-fills the actuation lattice from `start` (see the module docs) and returns the reached
/// POM positions, the POM being `pom` from the grasp frame. `region_centre` is the centre of the
/// region of interest (for Table I, the start POM).
///
/// # Errors
/// [`WorkspaceError::Parameter`] for bad parameters, [`WorkspaceError::Energy`] when the start
/// grasp's transition map cannot be evaluated.
pub fn reachable_set(
    start: &Grasp,
    pom: &PomTransform,
    region_centre: &Point3<f64>,
    params: &WorkspaceParams,
) -> Result<ReachableSet, WorkspaceError> {
    params.validate()?;
    let steps = lattice_steps(start, pom, params.spacing)?;
    let mut seen: HashSet<[i32; 3]> = HashSet::new();
    let mut queue: VecDeque<([i32; 3], Grasp, Point3<f64>)> = VecDeque::new();
    let start_pom = pom.pom_position(&start.frame());
    let mut poms = vec![start_pom];
    let mut between = Vec::new();
    let mut solver = Solver::new();
    seen.insert([0, 0, 0]);
    queue.push_back(([0, 0, 0], start.clone(), start_pom));
    let (mut expanded, mut invalid) = (0usize, 0usize);
    let mut truncated = false;
    let half = params.spacing / 2.0;
    let cell_of = |p: &Point3<f64>| [p.x, p.y, p.z].map(|c| (c / half).floor() as i64);
    let mut occupied: HashSet<[i64; 3]> = HashSet::new();
    occupied.insert(cell_of(&start_pom));
    while let Some((node, grasp, here)) = queue.pop_front() {
        if expanded >= params.max_nodes {
            truncated = true;
            break;
        }
        expanded += 1;
        for (axis, step) in steps.iter().enumerate() {
            for dir in [-1, 1] {
                let mut next = node;
                next[axis] += dir;
                if seen.contains(&next) {
                    continue;
                }
                let delta = step.map(|v| f64::from(dir) * v);
                match grasp.step(&delta, &mut solver) {
                    Ok((g, _)) => {
                        seen.insert(next);
                        let p = pom.pom_position(&g.frame());
                        if !occupied.insert(cell_of(&p)) {
                            continue;
                        }
                        let pieces = (((p - here).norm() / half).ceil() as usize).min(64);
                        for k in 1..pieces {
                            between.push(here + (p - here) * (k as f64 / pieces as f64));
                        }
                        poms.push(p);
                        if (p - region_centre).norm() <= params.region_radius {
                            queue.push_back((next, g, p));
                        }
                    }
                    Err(_) => invalid += 1,
                }
            }
        }
    }
    Ok(ReachableSet::new(
        start_pom, poms, between, expanded, invalid, truncated, steps,
    ))
}

/// The lattice steps: ∂p/∂a's right singular vectors at the start grasp, each scaled to move the
/// POM by `spacing` (at most 0.05 rad).
fn lattice_steps(
    start: &Grasp,
    pom: &PomTransform,
    spacing: f64,
) -> Result<[[f64; 3]; 3], WorkspaceError> {
    let j = start.pom_transition_map(pom, &mut Solver::new())?;
    let svd = j.svd(false, true);
    let v_t = svd
        .v_t
        .expect("the SVD was asked for its right singular vectors");
    let mut out = [[0.0; 3]; 3];
    for (k, step) in out.iter_mut().enumerate() {
        let sigma = svd.singular_values[k];
        let len = if sigma > 0.0 && sigma.is_finite() {
            (spacing / sigma).min(0.05)
        } else {
            0.05
        };
        for (i, v) in step.iter_mut().enumerate() {
            *v = v_t[(k, i)] * len;
        }
    }
    Ok(out)
}

impl ReachableSet {
    fn new(
        start: Point3<f64>,
        poms: Vec<Point3<f64>>,
        between: Vec<Point3<f64>>,
        expanded: usize,
        invalid_steps: usize,
        truncated: bool,
        steps: [[f64; 3]; 3],
    ) -> Self {
        let mut set = Self {
            start,
            poms,
            between,
            expanded,
            invalid_steps,
            truncated,
            steps,
            cells: HashMap::new(),
            cell: 1e-3,
        };
        set.index(1e-3);
        set
    }

    fn key(&self, p: &Point3<f64>) -> [i64; 3] {
        [p.x, p.y, p.z].map(|c| (c / self.cell).floor() as i64)
    }

    fn index(&mut self, cell: f64) {
        self.cell = cell;
        let mut cells: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
        for (i, p) in self.points().enumerate() {
            let k = [p.x, p.y, p.z].map(|c| (c / cell).floor() as i64);
            cells.entry(k).or_default().push(i as u32);
        }
        self.cells = cells;
    }

    /// The distance from `p` to the nearest reached or interpolated POM if it is at most
    /// `tolerance`, m.
    #[must_use]
    pub fn distance_within(&self, p: &Point3<f64>, tolerance: f64) -> Option<f64> {
        if !(tolerance > 0.0 && tolerance <= self.cell && p.coords.iter().all(|c| c.is_finite())) {
            return self.brute_distance(p).filter(|d| *d <= tolerance);
        }
        let k = self.key(p);
        let mut best = f64::INFINITY;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(ids) = self.cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                        for &i in ids {
                            best = best.min((self.point(i as usize) - p).norm());
                        }
                    }
                }
            }
        }
        (best <= tolerance).then_some(best)
    }

    fn points(&self) -> impl Iterator<Item = &Point3<f64>> {
        self.poms.iter().chain(&self.between)
    }

    fn point(&self, i: usize) -> Point3<f64> {
        if i < self.poms.len() {
            self.poms[i]
        } else {
            self.between[i - self.poms.len()]
        }
    }

    fn brute_distance(&self, p: &Point3<f64>) -> Option<f64> {
        self.points()
            .map(|q| (q - p).norm())
            .filter(|d| d.is_finite())
            .min_by(f64::total_cmp)
    }

    /// Whether `p` is within `tolerance` of a reached POM.
    #[must_use]
    pub fn contains(&self, p: &Point3<f64>, tolerance: f64) -> bool {
        self.distance_within(p, tolerance).is_some()
    }

    /// The fraction of the ball of `radius` around `centre` within `tolerance` of a reached POM,
    /// estimated on `samples` seeded uniform points of the ball (0 for a radius that is not
    /// finite and positive).
    #[must_use]
    pub fn fraction_of_ball(
        &self,
        centre: &Point3<f64>,
        radius: f64,
        tolerance: f64,
        samples: usize,
        seed: u64,
    ) -> f64 {
        if samples == 0 {
            return 0.0;
        }
        let points = random_waypoints(centre, radius, samples, seed);
        let inside = points
            .iter()
            .filter(|p| self.contains(p, tolerance))
            .count();
        inside as f64 / samples as f64
    }
}
