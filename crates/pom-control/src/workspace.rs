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

use std::collections::{BinaryHeap, HashMap, HashSet, VecDeque};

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
/// region of interest (for Table I, the start POM). [`reachable_graph`] is the same fill with
/// each node's actuation and parent.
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
    let graph = reachable_graph(start, pom, region_centre, params)?;
    let half = params.spacing / 2.0;
    let mut between = Vec::new();
    for node in &graph.nodes {
        if let Some(parent) = node.parent {
            let (here, p) = (graph.nodes[parent].pom, node.pom);
            let pieces = (((p - here).norm() / half).ceil() as usize).min(64);
            for k in 1..pieces {
                between.push(here + (p - here) * (k as f64 / pieces as f64));
            }
        }
    }
    let poms = graph.nodes.iter().map(|n| n.pom).collect();
    Ok(ReachableSet::new(
        graph.start,
        poms,
        between,
        graph.expanded,
        graph.invalid_steps,
        graph.truncated,
        graph.steps,
    ))
}

/// One reached node of a [`ReachableGraph`]: a valid equilibrium of the plant on the lattice.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GraphNode {
    /// The actuator positions, rad.
    pub actuation: [f64; 3],
    /// The POM position, palm frame, m.
    pub pom: Point3<f64>,
    /// The node it was reached from (`None` for the start, node 0).
    pub parent: Option<usize>,
    /// The actuator step from the parent, rad: applied `substeps` times, each valid, it takes
    /// the parent's equilibrium to this one.
    pub step: [f64; 3],
    /// How many times `step` is applied (1 unless the fill was given a largest step).
    pub substeps: usize,
}

/// The actuation lattice a flood fill reached ([`reachable_graph`]): every kept node with its
/// actuation, POM and parent, so that a path from the start to any node is a sequence of steps
/// the fill found valid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReachableGraph {
    /// The POM of the start grasp, palm frame, m.
    pub start: Point3<f64>,
    /// The kept nodes, the start's first, each after its parent.
    pub nodes: Vec<GraphNode>,
    /// Nodes expanded.
    pub expanded: usize,
    /// Steps tried that were not valid (each a lost grasp).
    pub invalid_steps: usize,
    /// Whether the fill stopped at its node budget before it ran out of nodes.
    pub truncated: bool,
    /// The lattice steps δ₁, δ₂, δ₃ in the actuation space, rad.
    pub steps: [[f64; 3]; 3],
}

impl ReachableGraph {
    /// The node whose POM is nearest `p` and its distance, m (`None` for a non-finite `p`).
    #[must_use]
    pub fn nearest(&self, p: &Point3<f64>) -> Option<(usize, f64)> {
        self.nodes
            .iter()
            .enumerate()
            .map(|(i, n)| (i, (n.pom - p).norm()))
            .filter(|(_, d)| d.is_finite())
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// The nodes from the start (node 0) to `node`, in order; empty for an index out of range.
    #[must_use]
    pub fn path_to(&self, node: usize) -> Vec<usize> {
        let mut path = Vec::new();
        let mut at = (node < self.nodes.len()).then_some(node);
        while let Some(i) = at {
            path.push(i);
            at = self.nodes[i].parent;
        }
        path.reverse();
        path
    }
}

/// The flood fill of [`reachable_set`] (see the module docs), keeping the graph: each kept
/// node's actuation, POM and parent.
///
/// # Errors
/// As [`reachable_set`].
pub fn reachable_graph(
    start: &Grasp,
    pom: &PomTransform,
    region_centre: &Point3<f64>,
    params: &WorkspaceParams,
) -> Result<ReachableGraph, WorkspaceError> {
    fill(start, pom, region_centre, params, &Search::default())
}

/// How [`fill`] orders and bounds its fill beyond [`WorkspaceParams`].
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Search {
    /// The largest actuator step, rad: a lattice step with a larger component is taken (and
    /// checked) as that many equal sub-steps. `None`: one step.
    pub(crate) max_step: Option<f64>,
    /// Best-first towards this POM goal, stopping at the first node within the distance, m
    /// (weighted A* over the POM path length); `None`: breadth first over the whole region.
    pub(crate) goal: Option<(Point3<f64>, f64)>,
}

/// A weighted A*'s weight on the distance to go: paths at most this much longer than the
/// shortest on the lattice, found expanding far fewer nodes than a breadth-first fill.
const GOAL_WEIGHT: f64 = 2.0;

/// A frontier entry: its priority, order of insertion, lattice index, grasp, node and POM path
/// length from the start.
struct Open {
    f: f64,
    order: usize,
    lattice: [i32; 3],
    grasp: Grasp,
    node: usize,
    g: f64,
}

impl PartialEq for Open {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == std::cmp::Ordering::Equal
    }
}
impl Eq for Open {}
impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Open {
    /// The least priority first, then the earliest (a max-heap of reversed entries).
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        other
            .f
            .total_cmp(&self.f)
            .then(other.order.cmp(&self.order))
    }
}

/// The lattice fill behind [`reachable_graph`] and the graph planner's search.
pub(crate) fn fill(
    start: &Grasp,
    pom: &PomTransform,
    region_centre: &Point3<f64>,
    params: &WorkspaceParams,
    search: &Search,
) -> Result<ReachableGraph, WorkspaceError> {
    params.validate()?;
    if let Some(m) = search.max_step {
        if !(m.is_finite() && m > 0.0) {
            return Err(WorkspaceError::Parameter(ControlError::InvalidParameter {
                name: "max_step",
                value: m,
                reason: "must be finite and > 0",
            }));
        }
    }
    let steps = lattice_steps(start, pom, params.spacing)?;
    let mut seen: HashSet<[i32; 3]> = HashSet::new();
    let mut fifo: VecDeque<Open> = VecDeque::new();
    let mut heap: BinaryHeap<Open> = BinaryHeap::new();
    let start_pom = pom.pom_position(&start.frame());
    let mut nodes = vec![GraphNode {
        actuation: start.actuation(),
        pom: start_pom,
        parent: None,
        step: [0.0; 3],
        substeps: 0,
    }];
    let mut solver = Solver::new();
    seen.insert([0, 0, 0]);
    let priority = |g: f64, p: &Point3<f64>| match search.goal {
        Some((goal, _)) => g + GOAL_WEIGHT * (p - goal).norm(),
        None => 0.0,
    };
    let mut order = 0usize;
    let first = Open {
        f: priority(0.0, &start_pom),
        order,
        lattice: [0, 0, 0],
        grasp: start.clone(),
        node: 0,
        g: 0.0,
    };
    let done = |p: &Point3<f64>| {
        search
            .goal
            .is_some_and(|(goal, within)| (p - goal).norm() <= within)
    };
    if done(&start_pom) {
        return Ok(ReachableGraph {
            start: start_pom,
            nodes,
            expanded: 0,
            invalid_steps: 0,
            truncated: false,
            steps,
        });
    }
    if search.goal.is_some() {
        heap.push(first);
    } else {
        fifo.push_back(first);
    }
    let (mut expanded, mut invalid) = (0usize, 0usize);
    let mut truncated = false;
    let half = params.spacing / 2.0;
    let cell_of = |p: &Point3<f64>| [p.x, p.y, p.z].map(|c| (c / half).floor() as i64);
    let mut occupied: HashSet<[i64; 3]> = HashSet::new();
    occupied.insert(cell_of(&start_pom));
    'fill: while let Some(open) = fifo.pop_front().or_else(|| heap.pop()) {
        if expanded >= params.max_nodes {
            truncated = true;
            break;
        }
        expanded += 1;
        let here = nodes[open.node].pom;
        for (axis, step) in steps.iter().enumerate() {
            for dir in [-1, 1] {
                let mut next = open.lattice;
                next[axis] += dir;
                if seen.contains(&next) {
                    continue;
                }
                let delta = step.map(|v| f64::from(dir) * v);
                let Some((g, sub, n)) =
                    take_step(&open.grasp, &delta, search.max_step, &mut solver)
                else {
                    invalid += 1;
                    continue;
                };
                seen.insert(next);
                let p = pom.pom_position(&g.frame());
                if !occupied.insert(cell_of(&p)) {
                    continue;
                }
                nodes.push(GraphNode {
                    actuation: g.actuation(),
                    pom: p,
                    parent: Some(open.node),
                    step: sub,
                    substeps: n,
                });
                if done(&p) {
                    break 'fill;
                }
                if (p - region_centre).norm() <= params.region_radius {
                    order += 1;
                    let g_next = open.g + (p - here).norm();
                    let entry = Open {
                        f: priority(g_next, &p),
                        order,
                        lattice: next,
                        grasp: g,
                        node: nodes.len() - 1,
                        g: g_next,
                    };
                    if search.goal.is_some() {
                        heap.push(entry);
                    } else {
                        fifo.push_back(entry);
                    }
                }
            }
        }
    }
    Ok(ReachableGraph {
        start: start_pom,
        nodes,
        expanded,
        invalid_steps: invalid,
        truncated,
        steps,
    })
}

/// One lattice step from `grasp`, as `n` equal sub-steps no larger than `max_step` (one step
/// without it), each valid: the new grasp, the sub-step and `n`; `None` when one is not valid.
fn take_step(
    grasp: &Grasp,
    delta: &[f64; 3],
    max_step: Option<f64>,
    solver: &mut Solver,
) -> Option<(Grasp, [f64; 3], usize)> {
    let largest = delta.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    // A hair under the cap, so that a sub-step is never clamped by the hand's own arithmetic.
    let n = max_step.map_or(1, |m| {
        ((largest / (m * (1.0 - 1e-9))).ceil() as usize).max(1)
    });
    if n == 1 {
        return grasp.step(delta, solver).ok().map(|(g, _)| (g, *delta, 1));
    }
    let sub = delta.map(|v| v / n as f64);
    let mut g = grasp.step(&sub, solver).ok()?.0;
    for _ in 1..n {
        g = g.step(&sub, solver).ok()?.0;
    }
    Some((g, sub, n))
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
