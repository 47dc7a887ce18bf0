//! The reachable workspace of a grasp: every POM position the plant reaches from its start grasp
//! by valid steps, found by a flood fill through the actuation space.
//!
//! From the start grasp the fill steps each actuator by ±h (a lattice a₀ + h·(i, j, k) in the
//! actuation space); a lattice node is reached when the step from an already reached neighbour is
//! valid under the plant's [`ValidityRule`](underactuated_energy::ValidityRule) (an equilibrium
//! that exists and passes the rule's per-step checks). The fill expands only nodes whose POM lies
//! within `region_radius` of `region_centre`, so it stays near the waypoints it is asked about.
//! The reachable set is the POM positions of the reached nodes: a hand designer can compare two
//! hands by it, and a controller's misses split into those inside it (the controller's fault) and
//! those outside (the hand's).

use std::collections::{HashMap, VecDeque};

use grasp_frame::PomTransform;
use nalgebra::Point3;
use serde::{Deserialize, Serialize};
use underactuated_energy::Grasp;

use crate::experiments::{ExperimentError, random_waypoints};

/// The parameters of a flood fill, validated by [`reachable_set`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WorkspaceParams {
    /// The lattice step h of each actuator, rad (default 0.015: about 1 mm of POM motion for the
    /// Model O, so the reached POMs are about 1 mm apart).
    pub step: f64,
    /// Nodes expanded at most (default 200,000); a fill that stops there says so.
    pub max_nodes: usize,
    /// Nodes whose POM is further than this from `region_centre` are kept but not expanded, m.
    pub region_radius: f64,
}

impl Default for WorkspaceParams {
    fn default() -> Self {
        Self {
            step: 0.015,
            max_nodes: 200_000,
            region_radius: 0.03,
        }
    }
}

impl WorkspaceParams {
    fn validate(&self) -> Result<(), ExperimentError> {
        let bad = |name, value: f64, reason| {
            Err(ExperimentError::Control(crate::ControlError::InvalidParameter {
                name,
                value,
                reason,
            }))
        };
        if !(self.step > 0.0 && self.step <= 0.2) {
            return bad("step", self.step, "must lie in (0, 0.2] rad");
        }
        if self.max_nodes == 0 {
            return bad("max_nodes", 0.0, "must be at least 1");
        }
        if !(self.region_radius > 0.0 && self.region_radius.is_finite()) {
            return bad("region_radius", self.region_radius, "must be finite and > 0");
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
    /// Nodes expanded.
    pub expanded: usize,
    /// Steps tried that were not valid (each a lost grasp).
    pub invalid_steps: usize,
    /// Whether the fill stopped at `max_nodes` before it ran out of nodes.
    pub truncated: bool,
    /// The lattice step, rad.
    pub step: f64,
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
/// [`ExperimentError::Control`] for bad parameters.
pub fn reachable_set(
    start: &Grasp,
    pom: &PomTransform,
    region_centre: &Point3<f64>,
    params: &WorkspaceParams,
) -> Result<ReachableSet, ExperimentError> {
    params.validate()?;
    let h = params.step;
    let mut seen: HashMap<[i32; 3], ()> = HashMap::new();
    let mut queue: VecDeque<([i32; 3], Grasp)> = VecDeque::new();
    let start_pom = pom.pom_position(&start.frame());
    let mut poms = vec![start_pom];
    seen.insert([0, 0, 0], ());
    queue.push_back(([0, 0, 0], start.clone()));
    let (mut expanded, mut invalid) = (0usize, 0usize);
    let mut truncated = false;
    while let Some((node, grasp)) = queue.pop_front() {
        if expanded >= params.max_nodes {
            truncated = true;
            break;
        }
        expanded += 1;
        for axis in 0..3 {
            for dir in [-1, 1] {
                let mut next = node;
                next[axis] += dir;
                if seen.contains_key(&next) {
                    continue;
                }
                let mut delta = [0.0; 3];
                delta[axis] = f64::from(dir) * h;
                match grasp.step(&delta) {
                    Ok((g, _)) => {
                        seen.insert(next, ());
                        let p = pom.pom_position(&g.frame());
                        poms.push(p);
                        if (p - region_centre).norm() <= params.region_radius {
                            queue.push_back((next, g));
                        }
                    }
                    Err(_) => invalid += 1,
                }
            }
        }
    }
    Ok(ReachableSet::new(start_pom, poms, expanded, invalid, truncated, h))
}

impl ReachableSet {
    fn new(
        start: Point3<f64>,
        poms: Vec<Point3<f64>>,
        expanded: usize,
        invalid_steps: usize,
        truncated: bool,
        step: f64,
    ) -> Self {
        let mut set = Self {
            start,
            poms,
            expanded,
            invalid_steps,
            truncated,
            step,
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
        self.cells.clear();
        for (i, p) in self.poms.iter().enumerate() {
            let k = [p.x, p.y, p.z].map(|c| (c / cell).floor() as i64);
            self.cells.entry(k).or_default().push(i as u32);
        }
    }

    /// The distance from `p` to the nearest reached POM if it is at most `tolerance`, m.
    #[must_use]
    pub fn distance_within(&self, p: &Point3<f64>, tolerance: f64) -> Option<f64> {
        if !(tolerance > 0.0 && tolerance <= self.cell) || !p.coords.iter().all(|c| c.is_finite())
        {
            return self.brute_distance(p).filter(|d| *d <= tolerance);
        }
        let k = self.key(p);
        let mut best = f64::INFINITY;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(ids) = self.cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                        for &i in ids {
                            best = best.min((self.poms[i as usize] - p).norm());
                        }
                    }
                }
            }
        }
        (best <= tolerance).then_some(best)
    }

    fn brute_distance(&self, p: &Point3<f64>) -> Option<f64> {
        self.poms
            .iter()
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
    /// estimated on `samples` seeded uniform points of the ball.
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
        let inside = points.iter().filter(|p| self.contains(p, tolerance)).count();
        inside as f64 / samples as f64
    }
}
