//! [`GraphPlanner`]: a path through the reachable set's actuation lattice to the node nearest the
//! goal — the oracle upper bound a planner over a learned map is measured against.
//!
//! At the first [`Planner::plan`] of each goal the planner searches the lattice of
//! [`workspace`](crate::workspace) from the plant's *present* grasp (it holds the simulation, so it
//! knows the plant exactly): best-first towards the goal (weighted A* over the POM's path length),
//! every lattice step checked valid under the plant's rule, a step larger than the servo cap taken
//! as equal sub-steps within it, stopping at the first node within d/2 of the goal or when the
//! region (the span from the present POM to the goal, plus a margin) or the node budget runs out.
//! It then drives the plant along the path to the node nearest the goal, one sub-step per
//! iteration — the very steps the search found valid, so the plant's equilibria are the search's —
//! and from there approaches the goal with Alg. 1's greedy step over the controller's map, each
//! step checked on a copy of the plant before it is sent.
//!
//! A goal whose nearest node is further than d plus the lattice spacing from it ends, once the
//! plant stands on that node, with [`Plan::Unreachable`] and a [`GraphUnreachable`] reason; so
//! does an approach whose next step would lose the grasp or that runs out of iterations.

use std::time::{Duration, Instant};

use grasp_frame::Twist;
use nalgebra::Point3;
use serde::{Deserialize, Serialize};
use underactuated_energy::Solver;

use crate::error::ControlError;
use crate::hand::ActuatorLimits;
use crate::map::TransitionMap;
use crate::outcome::Failure;
use crate::planner::{Plan, PlanError, PlanInput, Planner};
use crate::sim::{SharedSim, Simulation};
use crate::workspace::{Search, WorkspaceError, WorkspaceParams, fill};

/// The parameters of a [`GraphPlanner`]: the lattice's spacing, the margin of its region around
/// the present POM and the goal, and its node budget. Checked by [`GraphParams::validate`] (and
/// by [`GraphPlanner::new`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GraphParams {
    spacing: f64,
    margin: f64,
    max_nodes: usize,
    refinements: usize,
}

impl Default for GraphParams {
    fn default() -> Self {
        Self {
            spacing: 1e-3,
            margin: 5e-3,
            max_nodes: 20_000,
            refinements: 1,
        }
    }
}

impl GraphParams {
    /// The defaults: a 1 mm lattice, a 5 mm margin, 20,000 nodes expanded at most per goal.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets the lattice spacing in POM space at the present grasp, m (0.1–10 mm).
    #[must_use]
    pub fn spacing(mut self, spacing: f64) -> Self {
        self.spacing = spacing;
        self
    }

    /// Sets the margin, m: the search expands nodes within half the present POM's distance to
    /// the goal plus this of their midpoint.
    #[must_use]
    pub fn margin(mut self, margin: f64) -> Self {
        self.margin = margin;
        self
    }

    /// Sets the node budget per goal.
    #[must_use]
    pub fn max_nodes(mut self, n: usize) -> Self {
        self.max_nodes = n;
        self
    }

    /// Sets how many times a search whose nearest node is further than d from the goal is
    /// repeated on a lattice of half the spacing (down to 0.1 mm); the nearest node of all wins.
    #[must_use]
    pub fn refinements(mut self, n: usize) -> Self {
        self.refinements = n;
        self
    }

    /// The refinements of a search that falls short.
    #[must_use]
    pub fn refinement_count(&self) -> usize {
        self.refinements
    }

    /// The lattice spacing, m.
    #[must_use]
    pub fn spacing_m(&self) -> f64 {
        self.spacing
    }

    /// The region's margin, m.
    #[must_use]
    pub fn margin_m(&self) -> f64 {
        self.margin
    }

    /// The node budget per goal.
    #[must_use]
    pub fn node_budget(&self) -> usize {
        self.max_nodes
    }

    /// Checks every parameter.
    ///
    /// # Errors
    /// [`GraphError::Parameter`] naming the first bad one: a spacing outside 0.1–10 mm, a margin
    /// that is not finite and ≥ 0, a node budget of 0.
    pub fn validate(&self) -> Result<(), GraphError> {
        let bad = |name, value, reason| {
            Err(GraphError::Parameter(ControlError::InvalidParameter {
                name,
                value,
                reason,
            }))
        };
        if !(self.spacing >= 1e-4 && self.spacing <= 0.01) {
            return bad("graph.spacing", self.spacing, "must lie in [0.1, 10] mm");
        }
        if !(self.margin.is_finite() && self.margin >= 0.0) {
            return bad("graph.margin", self.margin, "must be finite and ≥ 0");
        }
        if self.max_nodes == 0 {
            return bad("graph.max_nodes", 0.0, "must be at least 1");
        }
        Ok(())
    }
}

/// Why a [`GraphPlanner`] could not plan (ends the goal with
/// [`Termination::PlannerFailure`](crate::Termination::PlannerFailure)).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GraphError {
    /// A parameter is out of range.
    #[error("graph planner: {0}")]
    Parameter(ControlError),
    /// No lattice could be built from the present grasp (its transition map cannot be
    /// evaluated there).
    #[error("graph planner: no lattice from the present grasp: {0}")]
    Lattice(#[source] WorkspaceError),
}

/// Why a [`GraphPlanner`] found no way on ([`Plan::Unreachable`]'s reason, for
/// [`Failure::downcast_ref`]).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GraphUnreachable {
    /// The lattice node nearest the goal is `distance` from it, further than d plus the
    /// spacing: the goal lies outside the reachable set of the goal's start grasp (as far as the
    /// search's region and budget saw). Said once the plant stands on that node.
    #[error(
        "outside the reachable set: the nearest of {nodes} lattice nodes is {distance} m from the goal"
    )]
    OutsideReachableSet {
        /// The nearest node's distance from the goal, m.
        distance: f64,
        /// The nodes the search kept.
        nodes: usize,
    },
    /// The approach's next greedy step from the nearest node would lose the grasp.
    #[error("the approach from the nearest lattice node is blocked {distance} m from the goal")]
    ApproachBlocked {
        /// ε when it was blocked, m.
        distance: f64,
    },
    /// The approach from the nearest node did not reach the goal in its iterations.
    #[error("the approach did not reach the goal in {iterations} iterations: ε {distance} m")]
    ApproachExhausted {
        /// The approach's iterations.
        iterations: usize,
        /// ε at the end, m.
        distance: f64,
    },
}

/// What one goal's search cost and found ([`GraphPlanner::last_search`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct SearchReport {
    /// Nodes kept.
    pub nodes: usize,
    /// Nodes expanded.
    pub expanded: usize,
    /// Lattice steps found invalid.
    pub invalid_steps: usize,
    /// Whether the node budget ran out.
    pub truncated: bool,
    /// Actuator steps (sub-steps) on the path to the nearest node.
    pub path_steps: usize,
    /// That node's distance from the goal, m.
    pub distance: f64,
    /// The search's wall-clock time.
    pub elapsed: Duration,
}

/// The approach's iterations at most, from the nearest node (a node within d plus the spacing of
/// the goal is a few greedy steps from it).
pub const APPROACH_ITERATIONS: usize = 30;

/// Where the planner is in a goal.
#[derive(Debug, Clone)]
enum Phase {
    /// A new goal: search at the next plan.
    Search,
    /// Driving along the path: `steps[next..]` remain, then the approach (or `Unreachable`).
    Follow {
        steps: Vec<[f64; 3]>,
        next: usize,
        /// The node's distance from the goal, m, and the kept nodes.
        distance: f64,
        nodes: usize,
    },
    /// Greedy steps from the nearest node: those taken so far.
    Approach(usize),
}

/// The graph planner (see the [module docs](self)): the oracle bound over a simulation, for any
/// map `M` (only its approach queries the map). Feature `sim`.
///
/// # Example
///
/// ```
/// use pom_control::graph::{GraphParams, GraphPlanner};
/// use pom_control::sim::{ExactMap, SimHand, SimTracker, Simulation};
/// use pom_control::{ControllerParams, PomController};
/// use grasp_frame::ContactTriangle;
/// use underactuated_energy::{Grasp, GraspSettings, HandModel};
///
/// let triangle = ContactTriangle::from_sides(0.073, 0.052, 0.073)?;
/// let grasp = Grasp::for_triangle(HandModel::model_o(), &triangle, GraspSettings::default())?;
/// let sim = Simulation::new(grasp, 0.05)?;
/// let planner = GraphPlanner::for_simulation(&sim, GraphParams::new())?;
/// let hand = SimHand::new(sim.sim.clone(), sim.max_step)?;
/// let tracker = SimTracker::new(sim.sim.clone(), 0.0, 0.0, 1)?;
/// let map = ExactMap::new(sim.sim.clone());
/// let mut c = PomController::new(hand, tracker, map, ControllerParams::new())?
///     .with_planner(planner);
/// let goal = sim.start + nalgebra::Vector3::new(0.003, 0.0, 0.0);
/// let outcome = c.reach(&goal, &mut ())?;
/// assert!(outcome.reached() || outcome.termination.label() == "unreachable");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct GraphPlanner {
    sim: SharedSim,
    limits: [ActuatorLimits; 3],
    params: GraphParams,
    phase: Phase,
    /// The plant's actuation expected before the next step (a mismatch replans).
    expect: Option<[f64; 3]>,
    last: Option<SearchReport>,
    /// Landing steps tried this goal.
    landings: usize,
    solver: Solver,
}

impl GraphPlanner {
    /// A graph planner over the simulated plant `sim` whose servo cap is `max_step` rad per
    /// iteration (the simulated hand's: [`Simulation::max_step`]).
    ///
    /// # Errors
    /// [`GraphError::Parameter`] for bad parameters or a cap that is not finite and > 0.
    pub fn new(sim: SharedSim, max_step: f64, params: GraphParams) -> Result<Self, GraphError> {
        params.validate()?;
        let ranges = sim.borrow().grasp.actuator_limits();
        let mut limits = [ActuatorLimits::new(0.0, 1.0, 1.0).map_err(GraphError::Parameter)?; 3];
        for (l, (min, max)) in limits.iter_mut().zip(ranges) {
            *l = ActuatorLimits::new(min, max, max_step).map_err(GraphError::Parameter)?;
        }
        Ok(Self {
            sim,
            limits,
            params,
            phase: Phase::Search,
            expect: None,
            last: None,
            landings: 0,
            solver: Solver::new(),
        })
    }

    /// A graph planner over `setup`'s plant with its servo cap.
    ///
    /// # Errors
    /// As [`GraphPlanner::new`].
    pub fn for_simulation(setup: &Simulation, params: GraphParams) -> Result<Self, GraphError> {
        Self::new(setup.sim.clone(), setup.max_step, params)
    }

    /// The parameters.
    #[must_use]
    pub fn params(&self) -> &GraphParams {
        &self.params
    }

    /// What the last goal's search cost and found (`None` before the first).
    #[must_use]
    pub fn last_search(&self) -> Option<SearchReport> {
        self.last
    }

    /// Searches the lattice from the plant's present grasp towards `goal`, accepting a node
    /// within `accept` of it, and sets the path to follow.
    fn search(&mut self, goal: &Point3<f64>, tolerance: f64) -> Result<(), GraphError> {
        let t0 = Instant::now();
        let (grasp, pom) = {
            let s = self.sim.borrow();
            (s.grasp.clone(), s.pom)
        };
        let here = pom.pom_position(&grasp.frame());
        let centre = here + (goal - here) / 2.0;
        let search = Search {
            max_step: Some(self.limits[0].max_step()),
            goal: Some((*goal, tolerance / 2.0)),
        };
        let mut spacing = self.params.spacing;
        let mut report = SearchReport {
            nodes: 0,
            expanded: 0,
            invalid_steps: 0,
            truncated: false,
            path_steps: 0,
            distance: f64::INFINITY,
            elapsed: Duration::ZERO,
        };
        let mut best: Option<(f64, Vec<[f64; 3]>)> = None;
        for _ in 0..=self.params.refinements {
            let params = WorkspaceParams {
                spacing,
                max_nodes: self.params.max_nodes,
                region_radius: (goal - here).norm() / 2.0 + self.params.margin.max(spacing),
            };
            let graph =
                fill(&grasp, &pom, &centre, &params, &search).map_err(GraphError::Lattice)?;
            report.nodes += graph.nodes.len();
            report.expanded += graph.expanded;
            report.invalid_steps += graph.invalid_steps;
            report.truncated |= graph.truncated;
            let (target, distance) = graph.nearest(goal).unwrap_or((0, f64::INFINITY));
            if best.as_ref().is_none_or(|(d, _)| distance < *d) {
                let mut steps = Vec::new();
                for i in graph.path_to(target).into_iter().skip(1) {
                    let n = graph.nodes[i];
                    steps.extend(std::iter::repeat_n(n.step, n.substeps));
                }
                best = Some((distance, steps));
            }
            // A node within d will do; otherwise a finer lattice may find a way the coarser
            // one's cells hid.
            if distance < tolerance || spacing / 2.0 < 1e-4 {
                break;
            }
            spacing /= 2.0;
        }
        let (distance, steps) = best.unwrap_or((f64::INFINITY, Vec::new()));
        report.path_steps = steps.len();
        report.distance = distance;
        report.elapsed = t0.elapsed();
        self.last = Some(report);
        self.phase = Phase::Follow {
            steps,
            next: 0,
            distance,
            nodes: report.nodes,
        };
        self.expect = Some(grasp.actuation());
        Ok(())
    }

    /// Whether the plant stands where the path left it.
    fn on_path(&self) -> bool {
        let a = self.sim.borrow().grasp.actuation();
        self.expect
            .is_some_and(|e| e.iter().zip(&a).all(|(e, a)| (e - a).abs() <= 1e-9))
    }
}

impl<M: TransitionMap> Planner<M> for GraphPlanner {
    type Error = GraphError;

    fn begin(&mut self, _goal: &Point3<f64>) {
        self.phase = Phase::Search;
        self.expect = None;
        self.landings = 0;
    }

    fn plan(
        &mut self,
        map: &M,
        input: &PlanInput<'_>,
        step: &mut [f64],
    ) -> Result<Plan, PlanError<M::Error, GraphError>> {
        if step.len() != 3 {
            return Err(PlanError::Planner(GraphError::Parameter(
                ControlError::ActuatorCount {
                    expected: 3,
                    found: step.len(),
                },
            )));
        }
        let d = input.params.tolerance;
        let follow = matches!(self.phase, Phase::Follow { .. });
        if matches!(self.phase, Phase::Search) || (follow && !self.on_path()) {
            self.search(input.goal, d).map_err(PlanError::Planner)?;
        }
        // Near the goal, Alg. 1's landing step (`carVel` aims at the goal itself within d plus one
        // step) when, tried on a copy of the plant, it is valid and ends within d: the POM ends
        // near the goal rather than where the path first crosses d. (A landing that falls short
        // can leave the plant where the goal is out of reach: the path goes on instead.)
        if matches!(self.phase, Phase::Follow { .. })
            && self.landings < APPROACH_ITERATIONS
            && input.distance <= d + input.params.speed
        {
            self.landings += 1;
            let landing = self.greedy(map, input, step).map_err(PlanError::Map)?;
            if let Some((reference, after)) = landing {
                if (after - input.goal).norm() < d {
                    self.expect = None;
                    return Ok(Plan::Step { reference });
                }
            }
        }
        let taken = match &mut self.phase {
            Phase::Follow {
                steps,
                next,
                distance,
                nodes,
            } => {
                if let Some(s) = steps.get(*next) {
                    *next += 1;
                    step.copy_from_slice(s);
                    let here = self.sim.borrow().grasp.actuation();
                    self.expect = Some([here[0] + s[0], here[1] + s[1], here[2] + s[2]]);
                    // A step of the path is an actuator step, chosen for no Cartesian reference.
                    return Ok(Plan::Step {
                        reference: Twist::zero(),
                    });
                }
                if *distance > d + self.params.spacing {
                    return Ok(Plan::Unreachable {
                        reason: Failure::new(GraphUnreachable::OutsideReachableSet {
                            distance: *distance,
                            nodes: *nodes,
                        }),
                    });
                }
                self.phase = Phase::Approach(0);
                0
            }
            Phase::Approach(taken) => *taken,
            Phase::Search => 0,
        };
        if taken >= APPROACH_ITERATIONS {
            return Ok(Plan::Unreachable {
                reason: Failure::new(GraphUnreachable::ApproachExhausted {
                    iterations: taken,
                    distance: input.distance,
                }),
            });
        }
        self.phase = Phase::Approach(taken + 1);
        match self.greedy(map, input, step).map_err(PlanError::Map)? {
            Some((reference, _)) => Ok(Plan::Step { reference }),
            None => Ok(Plan::Unreachable {
                reason: Failure::new(GraphUnreachable::ApproachBlocked {
                    distance: input.distance,
                }),
            }),
        }
    }
}

impl GraphPlanner {
    /// Alg. 1 lines 7–8 into `step`, then the step as the hand will clamp it tried on a copy of
    /// the plant: its reference and the POM it leads to when it is valid, `None` when it would
    /// lose the grasp.
    fn greedy<M: TransitionMap>(
        &mut self,
        map: &M,
        input: &PlanInput<'_>,
        step: &mut [f64],
    ) -> Result<Option<(Twist, Point3<f64>)>, M::Error> {
        let reference = input
            .params
            .car_vel(input.grasp, input.goal_frame, input.distance);
        map.actuation(input.grasp, &reference, input.triangle, step)?;
        let (grasp, pom) = {
            let s = self.sim.borrow();
            (s.grasp.clone(), s.pom)
        };
        let a = grasp.actuation();
        let mut sent = [0.0; 3];
        for (i, l) in self.limits.iter().enumerate() {
            sent[i] = l.clamp_step(a[i], step[i]);
        }
        Ok(grasp
            .step(&sent, &mut self.solver)
            .ok()
            .map(|(g, _)| (reference, pom.pom_position(&g.frame()))))
    }
}
