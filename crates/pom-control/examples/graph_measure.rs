//! The figures of docs/planning.md's graph-planner section: A–E, "TROS" and A–Z with the exact
//! map under both rules, greedy beside the graph planner and the start grasp's reachable set; and
//! Table I under `physical` (20 waypoints per object), greedy beside the graph planner.
//!
//! `cargo run --release -p pom-control --example graph_measure` (`TABLE=1` for Table I only)

use std::time::{Duration, Instant};

use nalgebra::Point3;
use pom_control::experiments::{
    self, MapKind, PlannerKind, Plant, TableOneParams, WRITING_OBJECT, WRITING_POM_HEIGHT,
    WritingParams, start_grasp, triangle,
};
use pom_control::graph::{GraphParams, GraphPlanner};
use pom_control::letters::Letter;
use pom_control::sim::{ExactMap, SimHand, SimTracker, Simulation};
use pom_control::workspace::WorkspaceParams;
use pom_control::{ControllerParams, Outcome, PomController};
use underactuated_energy::ValidityRule;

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

/// One letter with the exact map: each waypoint's outcome and its search's time and size.
fn letter_run(c: char, rule: ValidityRule, graph: bool) -> Vec<(Outcome, Duration, usize)> {
    let (_, sim) = writing_setup(rule);
    let waypoints = Letter::new(c).expect("a letter").waypoints_at(&sim.start);
    let mut out = Vec::new();
    if graph {
        let mut ctl = graph_controller(&sim, GraphParams::new());
        for w in &waypoints {
            let t0 = Instant::now();
            let o = ctl.reach(w, &mut ()).expect("finite");
            let took = t0.elapsed();
            let nodes = ctl.planner_mut().last_search().map_or(0, |r| r.nodes);
            let stop = !o.termination.may_continue();
            out.push((o, took, nodes));
            if stop {
                break;
            }
        }
    } else {
        let hand = SimHand::new(sim.sim.clone(), sim.max_step).expect("limits");
        let tracker = SimTracker::new(sim.sim.clone(), 0.0, 0.0, 0).expect("tracker");
        let control = ControllerParams::new().tolerance(2e-3).max_iterations(300);
        let mut ctl = PomController::new(hand, tracker, ExactMap::new(sim.sim.clone()), control)
            .expect("valid");
        for o in ctl.run_waypoints(&waypoints, &mut ()).expect("finite") {
            out.push((o, Duration::ZERO, 0));
        }
    }
    out
}

/// The figures of `docs/planning.md`: A–E, "TROS" and A–Z with the exact map under both
/// rules, greedy beside the graph planner and the start grasp's reachable set.
fn measure_the_letters() {
    for (name, rule, text) in [
        ("physical", ValidityRule::physical(), "ABCDE"),
        ("paper", ValidityRule::paper(), "ABCDE"),
        ("physical", ValidityRule::physical(), "TROS"),
        (
            "physical",
            ValidityRule::physical(),
            "ABCDEFGHIJKLMNOPQRSTUVWXYZ",
        ),
        ("paper", ValidityRule::paper(), "ABCDEFGHIJKLMNOPQRSTUVWXYZ"),
    ] {
        let plant = Plant::with_rule(rule);
        let set = experiments::writing_reachable_set(&plant, &WorkspaceParams::default())
            .expect("a lattice");
        let mut reachable = 0;
        for c in text.chars() {
            let params = WritingParams::default();
            let mut r = experiments::write_letter(
                c,
                &triangle(WRITING_OBJECT).expect("a triangle"),
                WRITING_POM_HEIGHT,
                &plant,
                MapKind::Exact,
                &params,
                &mut (),
            )
            .expect("written");
            r.count_reachable(&set, params.tolerance);
            reachable += r.reachable.unwrap_or(0);
        }
        for graph in [false, true] {
            let (mut reached, mut letters, mut errors, mut goals) = (0, 0, Vec::new(), 0);
            let (mut times, mut nodes, mut iterations) = (Vec::new(), Vec::new(), 0);
            for c in text.chars() {
                let runs = letter_run(c, rule, graph);
                let n = Letter::new(c)
                    .expect("a letter")
                    .waypoints_at(&Point3::origin())
                    .len();
                let here = runs.iter().filter(|(o, ..)| o.reached()).count();
                reached += here;
                letters += usize::from(here == n);
                goals += n;
                for (o, t, k) in &runs {
                    iterations += o.iterations;
                    if o.reached() {
                        errors.push(o.error);
                    }
                    times.push(*t);
                    nodes.push(*k);
                }
            }
            times.sort();
            nodes.sort_unstable();
            let mean = errors.iter().sum::<f64>() / errors.len().max(1) as f64;
            println!(
                "{text} {name:8} {:6} waypoints {reached}/{goals} (reachable set {reachable}), letters {letters}/{}, \
                 mean error {:.2} mm, iterations {iterations}, per goal: time median {:?} max {:?}, nodes median {} max {}",
                if graph { "graph" } else { "greedy" },
                text.len(),
                mean * 1e3,
                times[times.len() / 2],
                times.last().copied().unwrap_or_default(),
                nodes[nodes.len() / 2],
                nodes.last().copied().unwrap_or_default(),
            );
        }
    }
}

/// Table I under `physical` with the exact map, 20 waypoints per object: greedy beside the
/// graph planner and the reachable bound.
fn measure_table_one_under_physical() {
    let plant = Plant::with_rule(ValidityRule::physical());
    for planner in [
        PlannerKind::Greedy,
        PlannerKind::Graph(GraphParams::new()),
        PlannerKind::Graph(GraphParams::new().refinements(0)),
    ] {
        let params = TableOneParams {
            waypoints: 20,
            planner,
            ..TableOneParams::default()
        };
        let t0 = Instant::now();
        let rows = experiments::table_one(&plant, MapKind::Exact, &params).expect("runs");
        let sum =
            |f: &dyn Fn(&experiments::TableOneRow) -> usize| rows.iter().map(f).sum::<usize>();
        println!(
            "{planner:?}: completed 100 {} 300 {} of {}, reachable {}, reachable missed at 300 {}, in {:?}",
            sum(&|r| r.completed_100),
            sum(&|r| r.completed_300),
            sum(&|r| r.waypoints),
            sum(&|r| r.reachable.unwrap_or(0)),
            sum(&|r| r.missed_reachable_300.unwrap_or(0)),
            t0.elapsed()
        );
    }
}

fn main() {
    if std::env::var("TABLE").is_err() {
        measure_the_letters();
    }
    measure_table_one_under_physical();
}
