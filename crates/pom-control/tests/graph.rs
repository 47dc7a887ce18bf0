//! The graph planner, the oracle bound: the lattice graph it searches, the waypoints it reaches
//! that greedy Alg. 1 does not under the `physical` rule, its typed unreachable reasons, its bad
//! input, and the experiments' choice of planner.
#![cfg(feature = "experiments")]

use std::time::Duration;

use nalgebra::Vector3;
use pom_control::experiments::{
    self, ExperimentError, MapKind, PlannerKind, Plant, SimPlannerError, TableOneParams,
    WRITING_OBJECT, WRITING_POM_HEIGHT, WritingParams, start_grasp, triangle,
};
use pom_control::graph::{GraphError, GraphParams, GraphPlanner, GraphUnreachable};
use pom_control::sim::{ExactMap, SimHand, SimTracker, Simulation};
use pom_control::workspace::{WorkspaceParams, reachable_graph, reachable_set};
use pom_control::{ControlError, ControllerParams, PomController, Termination};
use underactuated_energy::{Solver, ValidityRule};

/// The handwriting object's start grasp under `rule` and its simulation.
fn writing_setup(rule: ValidityRule) -> (Plant, Simulation) {
    let plant = Plant::with_rule(rule);
    let start = start_grasp(&plant, &triangle(WRITING_OBJECT).expect("a triangle")).expect("held");
    let sim = Simulation::new(start, WRITING_POM_HEIGHT).expect("sim");
    (plant, sim)
}

type Graphed = PomController<SimHand, SimTracker, ExactMap, GraphPlanner>;

/// The exact map and the graph planner over `sim`, d = 2 mm as the letters.
fn graph_controller(sim: &Simulation, params: GraphParams) -> Graphed {
    let hand = SimHand::new(sim.sim.clone(), sim.max_step).expect("limits");
    let tracker = SimTracker::new(sim.sim.clone(), 0.0, 0.0, 0).expect("tracker");
    let map = ExactMap::new(sim.sim.clone());
    let control = ControllerParams::new().tolerance(2e-3).max_iterations(300);
    PomController::new(hand, tracker, map, control)
        .expect("valid")
        .with_planner(GraphPlanner::for_simulation(sim, params).expect("valid"))
}

#[test]
fn the_graph_keeps_each_nodes_parent_and_its_path_replays_the_fill() {
    let (_, sim) = writing_setup(ValidityRule::physical());
    let start = sim.sim.borrow().grasp.clone();
    let pom = sim.sim.borrow().pom;
    let params = WorkspaceParams {
        region_radius: 0.004,
        ..WorkspaceParams::default()
    };
    let graph = reachable_graph(&start, &pom, &sim.start, &params).expect("a lattice");
    let set = reachable_set(&start, &pom, &sim.start, &params).expect("a lattice");
    // The reachable set is the graph's POMs.
    assert_eq!(set.poms.len(), graph.nodes.len());
    assert!(set.poms.iter().zip(&graph.nodes).all(|(p, n)| *p == n.pom));
    assert_eq!(
        (set.expanded, set.invalid_steps),
        (graph.expanded, graph.invalid_steps)
    );
    assert!(graph.nodes.len() > 20, "{}", graph.nodes.len());
    // Every parent comes first; the furthest node's path, replayed from the start grasp, ends
    // on its actuation and POM.
    for (i, n) in graph.nodes.iter().enumerate().skip(1) {
        assert!(n.parent.is_some_and(|p| p < i) && n.substeps == 1);
    }
    let far = (0..graph.nodes.len())
        .max_by(|a, b| {
            let d = |i: usize| (graph.nodes[i].pom - sim.start).norm();
            d(*a).total_cmp(&d(*b))
        })
        .expect("nodes");
    let path = graph.path_to(far);
    assert_eq!((path[0], *path.last().expect("a path")), (0, far));
    let mut g = start.clone();
    let mut solver = Solver::new();
    for &i in &path[1..] {
        g = g
            .step(&graph.nodes[i].step, &mut solver)
            .expect("a valid step")
            .0;
    }
    assert_eq!(
        g.actuation().map(f64::to_bits),
        graph.nodes[far].actuation.map(f64::to_bits)
    );
    assert!((pom.pom_position(&g.frame()) - graph.nodes[far].pom).norm() < 1e-12);
    assert!(graph.path_to(graph.nodes.len()).is_empty());
    let (nearest, d) = graph.nearest(&graph.nodes[far].pom).expect("finite");
    assert_eq!((nearest, d.to_bits()), (far, 0.0f64.to_bits()));
}

#[test]
fn the_graph_planner_writes_the_c_that_greedy_loses_under_physical() {
    // Measured: greedy loses the grasp on the C's first stroke under `physical` (the straight
    // step meets a joint stop); the graph planner finds valid steps to every waypoint.
    let (plant, _) = writing_setup(ValidityRule::physical());
    let object = triangle(WRITING_OBJECT).expect("a triangle");
    let write = |planner| {
        let params = WritingParams {
            planner,
            ..WritingParams::default()
        };
        experiments::write_letter(
            'C',
            &object,
            WRITING_POM_HEIGHT,
            &plant,
            MapKind::Exact,
            &params,
            &mut (),
        )
        .expect("written")
    };
    let greedy = write(PlannerKind::Greedy);
    let graph = write(PlannerKind::Graph(GraphParams::new()));
    assert_eq!(greedy.waypoints_reached, 0, "{greedy:?}");
    assert_eq!(graph.waypoints_reached, 4);
    assert!(
        graph.reached && graph.error_mean < 2e-3,
        "{}",
        graph.error_mean
    );
    // The default is greedy, bit for bit.
    let default = experiments::write_letter(
        'C',
        &object,
        WRITING_POM_HEIGHT,
        &plant,
        MapKind::Exact,
        &WritingParams::default(),
        &mut (),
    )
    .expect("written");
    assert_eq!(default, greedy);
}

#[test]
fn a_goal_outside_the_reachable_set_ends_unreachable_early_and_the_next_is_run() {
    let (_, sim) = writing_setup(ValidityRule::physical());
    let mut c = graph_controller(&sim, GraphParams::new().margin(2e-3));
    // 4 cm above the start POM: no valid steps lead there.
    let far = sim.start + Vector3::new(0.0, 0.0, 0.04);
    let near = sim.start + Vector3::new(0.003, 0.0, 0.0);
    let out = c.run_waypoints(&[far, near], &mut ()).expect("finite");
    assert_eq!(out.len(), 2, "{out:?}");
    let Termination::Unreachable { reason } = &out[0].termination else {
        panic!("{:?}", out[0])
    };
    let Some(GraphUnreachable::OutsideReachableSet { distance, nodes }) = reason.downcast_ref()
    else {
        panic!("{reason}")
    };
    assert!(*distance > 2e-3 && *nodes > 1, "{distance} {nodes}");
    assert!(out[0].iterations < 60, "{:?}", out[0]);
    assert!(out[1].reached(), "{:?}", out[1]);
    let report = c.planner_mut().last_search().expect("searched");
    assert!(report.nodes >= 1 && report.elapsed > Duration::ZERO);
}

#[test]
fn bad_graph_input_is_a_typed_error() {
    let (plant, sim) = writing_setup(ValidityRule::paper());
    let name = |e: GraphError| match e {
        GraphError::Parameter(ControlError::InvalidParameter { name, .. }) => name,
        e => panic!("{e}"),
    };
    let p = GraphParams::new();
    for (bad, expected) in [
        (p.spacing(0.0), "graph.spacing"),
        (p.spacing(f64::NAN), "graph.spacing"),
        (p.spacing(0.05), "graph.spacing"),
        (p.margin(f64::NAN), "graph.margin"),
        (p.margin(-1e-3), "graph.margin"),
        (p.max_nodes(0), "graph.max_nodes"),
    ] {
        assert_eq!(name(bad.validate().expect_err("bad")), expected);
        assert_eq!(
            name(GraphPlanner::for_simulation(&sim, bad).expect_err("bad")),
            expected
        );
    }
    assert!(p.validate().is_ok() && p.refinements(0).validate().is_ok());
    for cap in [0.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            GraphPlanner::new(sim.sim.clone(), cap, p),
            Err(GraphError::Parameter(ControlError::InvalidLimits { .. }))
        ));
    }
    // Through an experiment: nothing runs, the planner's error says why.
    let params = WritingParams {
        planner: PlannerKind::Graph(p.max_nodes(0)),
        ..WritingParams::default()
    };
    let e = experiments::write_letter(
        'C',
        &triangle(WRITING_OBJECT).expect("a triangle"),
        WRITING_POM_HEIGHT,
        &plant,
        MapKind::Exact,
        &params,
        &mut (),
    )
    .expect_err("bad planner parameters");
    assert!(
        matches!(
            e,
            ExperimentError::Planner(SimPlannerError::Graph(GraphError::Parameter(_)))
        ),
        "{e}"
    );
    // The choice travels with the parameters; older JSON without it reads as greedy.
    let json = serde_json::to_value(params).expect("serialises");
    let mut old = json.clone();
    old.as_object_mut().expect("an object").remove("planner");
    let read: WritingParams = serde_json::from_value(old).expect("older JSON reads");
    assert_eq!(read.planner, PlannerKind::Greedy);
    let back: WritingParams = serde_json::from_value(json).expect("reads");
    assert_eq!(back, params);
}

#[test]
fn table_one_runs_with_the_graph_planner() {
    // Three waypoints of object 4 under `physical`, 100 iterations: the planner's choice reaches
    // Table I's protocol (greedy's numbers are `tests/sim.rs`'s).
    let plant = Plant::with_rule(ValidityRule::physical());
    let params = TableOneParams {
        waypoints: 3,
        reachable: None,
        planner: PlannerKind::Graph(GraphParams::new()),
        ..TableOneParams::default()
    };
    let object = experiments::TABLE_ONE[3];
    let (start, setup, waypoints) =
        experiments::table_one_setup(&object.triangle().expect("a triangle"), 4, &plant, &params)
            .expect("held");
    let control = params
        .control
        .tolerance(params.tolerance)
        .max_iterations(100);
    let greedy = experiments::table_one_run(
        &setup,
        &start,
        &plant,
        MapKind::Exact,
        &waypoints,
        control,
        &mut (),
    )
    .expect("runs");
    let graph = experiments::table_one_run_with(
        &setup,
        &start,
        &plant,
        MapKind::Exact,
        &params.planner,
        &waypoints,
        control,
        &mut (),
    )
    .expect("runs");
    assert_eq!(graph.outcomes.len(), 3);
    assert!(graph.completed >= greedy.completed, "{graph:?} {greedy:?}");
    for o in &graph.outcomes {
        assert!(o.termination.may_continue(), "{o:?}");
    }
}
