//! The learned feasibility model with and without the collection's boundary walks
//! (`CollectParams::boundary_per_pair`), under the `physical` rule: the held-back ROC AUC by
//! triangle, and the model's score on the steps of the letters A–E — the steps greedy Alg. 1
//! takes with the exact map, and those of `Mpc` over the plant's exact feasibility (which writes
//! them all), and 12 candidate steps around each, each labelled by the energy model
//! (`Grasp::step` Ok or Err) — with the steps from states where some tried step meets a joint
//! stop scored apart.
//!
//! `cargo run -p pom-control --example feasibility_boundary` (`PAIRS=<n>` pairs, 58 a triangle,
//! default 29,000; `WALKS=<b,…>` the boundary steps per pair to compare, default `0,1,2,4`; one
//! collection with the largest, the others its walks' prefixes, which are the walks a smaller
//! setting takes; `TREES`, `DEPTH`, `LEAF`: the forest; `WRITE=1`: also write A–E with `Mpc` over each model and the exact map)

use std::cell::RefCell;

use grasp_frame::{ContactTriangle, GraspFrame};
use pom_control::experiments::{Plant, WRITING_OBJECT, WRITING_POM_HEIGHT, start_grasp, triangle};
use pom_control::letters::Letter;
use pom_control::sim::{ExactFeasibility, ExactMap, SharedSim, SimHand, SimTracker, Simulation};
use pom_control::{
    Command, ControllerParams, Feasibility, FeasibilityModel, FeasibilityParams, Flow, GreedyOrMpc,
    Mpc, MpcParams, Observe, Parts, PomController, roc_auc,
};
use rand::{Rng, SeedableRng};
use underactuated_energy::{
    BoundarySteps, CollectParams, GraspSettings, RejectReason, Solver, ValidityRule, collect,
};

/// One evaluation step: the state, the step, whether the grasp survived it, why not.
struct Step {
    frame: GraspFrame,
    triangle: ContactTriangle,
    step: [f64; 3],
    lost: Option<RejectReason>,
    /// The index of the state it was tried from.
    state: usize,
}

/// Records, at each command greedy sends, the sent step and `CANDIDATES` steps around it.
struct Recorder {
    sim: SharedSim,
    steps: Vec<Step>,
    states: usize,
    rng: rand_chacha::ChaCha8Rng,
    solver: RefCell<Solver>,
}

const CANDIDATES: usize = 12;

impl Recorder {
    fn label(&self, step: [f64; 3]) -> Option<RejectReason> {
        let sim = self.sim.borrow();
        sim.grasp
            .step(&step, &mut self.solver.borrow_mut())
            .err()
            .map(|e| RejectReason::of(&e))
    }
}

impl<H, T, M> Observe<H, T, M> for Recorder {
    fn command(&mut self, command: &Command<'_>, _parts: Parts<'_, H, T, M>) -> Flow {
        let &[a, b, c] = command.sent else {
            return Flow::Continue;
        };
        let sent = [a, b, c];
        let size = (a * a + b * b + c * c).sqrt().max(0.005);
        let (frame, tri) = {
            let sim = self.sim.borrow();
            (sim.grasp.frame(), sim.grasp.triangle())
        };
        let mut tries = vec![sent];
        for k in 0..CANDIDATES {
            // Half near the sent step (a third of its size off it), half any direction.
            let spread = if k % 2 == 0 { 0.33 } else { 3.0 };
            let v: [f64; 3] =
                std::array::from_fn(|i| sent[i] / size + spread * self.rng.random_range(-1.0..1.0));
            let r = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-9);
            tries.push(v.map(|x| x / r * size));
        }
        for step in tries {
            let lost = self.label(step);
            self.steps.push(Step {
                frame,
                triangle: tri,
                step,
                lost,
                state: self.states,
            });
        }
        self.states += 1;
        Flow::Continue
    }
}

/// The steps of A–E along greedy's paths (`oracle` false) or those of `Mpc` over the plant's
/// exact feasibility (which writes every letter under `physical`).
fn letter_steps(plant: &Plant, oracle: bool) -> Result<Vec<Step>, Box<dyn std::error::Error>> {
    let params = ControllerParams::new().tolerance(2e-3).max_iterations(300);
    let mut all = Vec::new();
    let mut states = 0;
    for (n, ch) in "ABCDE".chars().enumerate() {
        let tri = triangle(WRITING_OBJECT)?;
        let setup = Simulation::new(start_grasp(plant, &tri)?, WRITING_POM_HEIGHT)?;
        let wps = Letter::new(ch).ok_or("letter")?.waypoints_at(&setup.start);
        let hand = SimHand::new(setup.sim.clone(), setup.max_step)?;
        let tracker = SimTracker::new(setup.sim.clone(), 0.0, 0.0, 0)?;
        let map = ExactMap::new(setup.sim.clone());
        let c = PomController::new(hand, tracker, map, params)?;
        let planner = if oracle {
            let exact = ExactFeasibility::new(setup.sim.clone());
            GreedyOrMpc::Mpc(Box::new(Mpc::new(exact, MpcParams::new())?))
        } else {
            GreedyOrMpc::Greedy
        };
        let mut c = c.with_planner(planner);
        let mut rec = Recorder {
            sim: setup.sim.clone(),
            steps: Vec::new(),
            states,
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(n as u64),
            solver: RefCell::new(Solver::new()),
        };
        let outs = c.run_waypoints(&wps, &mut rec)?;
        let lost = rec.steps.iter().filter(|s| s.lost.is_some()).count();
        println!(
            "{} letter {ch}: {} waypoints run, {} states, {} steps, {lost} lost (joint stop {})",
            if oracle { "mpc (exact)" } else { "greedy" },
            outs.len(),
            rec.states - states,
            rec.steps.len(),
            rec.steps
                .iter()
                .filter(|s| s.lost == Some(RejectReason::JointStop))
                .count()
        );
        states = rec.states;
        all.extend(rec.steps);
    }
    Ok(all)
}

/// Scores `model` on `steps`: AUC, accuracy at 0.5, recall of lost steps, false alarms on kept.
fn score(model: &FeasibilityModel, steps: &[&Step]) -> Result<String, Box<dyn std::error::Error>> {
    let mut scores = Vec::new();
    let mut labels = Vec::new();
    for s in steps {
        scores.push(model.survival(&s.frame, &s.triangle, &s.step)?);
        labels.push(s.lost.is_none());
    }
    let auc = roc_auc(&scores, &labels)?;
    let n = steps.len();
    let correct = scores
        .iter()
        .zip(&labels)
        .filter(|(p, l)| (**p >= 0.5) == **l)
        .count();
    let lost = labels.iter().filter(|l| !**l).count();
    let caught = scores
        .iter()
        .zip(&labels)
        .filter(|(p, l)| !**l && **p < 0.5)
        .count();
    let alarms = scores
        .iter()
        .zip(&labels)
        .filter(|(p, l)| **l && **p < 0.5)
        .count();
    Ok(format!(
        "{n} steps ({lost} lost): AUC {}, accuracy {:.3}, lost caught {caught}/{lost}, kept called lost {alarms}/{}",
        auc.map_or("-".into(), |a| format!("{a:.3}")),
        correct as f64 / n.max(1) as f64,
        n - lost
    ))
}

/// `Mpc` over `model` (and the exact map) writing A–E under the plant's rule: waypoints
/// reached of those run, and the letters' ends.
fn write_with(
    plant: &Plant,
    model: &FeasibilityModel,
) -> Result<String, Box<dyn std::error::Error>> {
    let params = ControllerParams::new().tolerance(2e-3).max_iterations(300);
    let (mut reached, mut total) = (0, 0);
    let mut ends = Vec::new();
    for ch in "ABCDE".chars() {
        let tri = triangle(WRITING_OBJECT)?;
        let setup = Simulation::new(start_grasp(plant, &tri)?, WRITING_POM_HEIGHT)?;
        let wps = Letter::new(ch).ok_or("letter")?.waypoints_at(&setup.start);
        let hand = SimHand::new(setup.sim.clone(), setup.max_step)?;
        let tracker = SimTracker::new(setup.sim.clone(), 0.0, 0.0, 0)?;
        let map = ExactMap::new(setup.sim.clone());
        let mut c = PomController::new(hand, tracker, map, params)?
            .with_planner(Mpc::new(model.clone(), MpcParams::new())?);
        let outs = c.run_waypoints(&wps, &mut ())?;
        reached += outs.iter().filter(|o| o.reached()).count();
        total += wps.len();
        ends.push(format!(
            "{ch} {}",
            outs.last().map_or("-", |o| o.termination.label())
        ));
    }
    Ok(format!(
        "{reached}/{total} waypoints reached; ends: {}",
        ends.join(", ")
    ))
}

/// Every step; the steps the planner took (the first of each state's); the steps from states
/// where some tried step met a joint stop.
fn subsets(eval: &[Step]) -> (Vec<&Step>, Vec<&Step>, Vec<&Step>) {
    let near: std::collections::BTreeSet<usize> = eval
        .iter()
        .filter(|s| s.lost == Some(RejectReason::JointStop))
        .map(|s| s.state)
        .collect();
    let all: Vec<&Step> = eval.iter().collect();
    let at_stops: Vec<&Step> = eval.iter().filter(|s| near.contains(&s.state)).collect();
    let taken: Vec<&Step> = eval.iter().step_by(CANDIDATES + 1).collect();
    (all, taken, at_stops)
}

/// The first `per_pair` × (its pairs) boundary steps of each triangle.
fn prefix(b: &BoundarySteps, pairs_of: &[usize], per_pair: usize) -> BoundarySteps {
    let mut out = BoundarySteps::new();
    let mut seen = vec![0usize; pairs_of.len()];
    for i in 0..b.len() {
        let t = b.triangle(i) as usize;
        if seen[t] < per_pair * pairs_of[t] {
            seen[t] += 1;
            let s: [f64; 12] = std::array::from_fn(|j| b.state(i)[j]);
            let d: [f64; 3] = std::array::from_fn(|j| b.step(i)[j]);
            out.push(&s, &d, b.triangle(i), b.outcome(i))
                .expect("finite: they were");
        }
    }
    out
}

/// The default forest, or `TREES=<n> DEPTH=<d> LEAF=<rows>` from the environment.
fn forest_params() -> FeasibilityParams {
    let var = |name| {
        std::env::var(name)
            .ok()
            .and_then(|v| v.parse::<usize>().ok())
    };
    let mut p = FeasibilityParams::new();
    if let Some(n) = var("TREES") {
        p = p.trees(n);
    }
    if let Some(n) = var("DEPTH") {
        p = p.max_depth(n);
    }
    if let Some(n) = var("LEAF") {
        p = p.min_samples_leaf(n);
    }
    p
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let pairs: usize = std::env::var("PAIRS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(29_000);
    let walks: Vec<usize> = std::env::var("WALKS")
        .unwrap_or_else(|_| "0,1,2,4".into())
        .split(',')
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    let most = walks.iter().copied().max().unwrap_or(0);
    let rule = ValidityRule::physical();
    let plant = Plant::with_rule(rule);
    let t0 = std::time::Instant::now();
    let greedy = letter_steps(&plant, false)?;
    let exact = letter_steps(&plant, true)?;
    println!(
        "letters' steps labelled in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    let sets = [("greedy", &greedy), ("mpc (exact)", &exact)];
    let params = CollectParams::new()
        .pairs(pairs)
        .triangles((pairs / 58).max(2))
        .settings(GraspSettings::with_rule(rule))
        .boundary_per_pair(most);
    let t0 = std::time::Instant::now();
    let (data, report) = collect(&plant.model, &params, &mut ())?;
    println!(
        "collected {} pairs, {} lost steps ({}), {} boundary steps (lost: {}) in {:.1} s",
        report.pairs,
        report.lost_steps,
        report.rejected_by_reason,
        report.boundary_steps,
        report.boundary_lost,
        t0.elapsed().as_secs_f64()
    );
    let mut pairs_of = vec![0usize; report.triangles];
    for &t in data.triangle_indices() {
        pairs_of[t as usize] += 1;
    }
    let full = data.boundary_steps().cloned();
    for b in walks {
        let d = data.clone().with_boundary_steps(
            full.as_ref()
                .filter(|_| b > 0)
                .map(|f| prefix(f, &pairs_of, b)),
        );
        let t0 = std::time::Instant::now();
        let model = FeasibilityModel::train(&d, &forest_params())?;
        let r = model.report();
        println!(
            "boundary_per_pair {b}: {} boundary records ({} lost: {}); trained in {:.1} s, {} leaves, {} bytes",
            r.boundary_survived + r.boundary_lost,
            r.boundary_lost,
            r.boundary_lost_by_reason,
            t0.elapsed().as_secs_f64(),
            model.forest().n_leaves(),
            model.to_bytes()?.len()
        );
        println!(
            "  held back (by triangle), pairs + lost steps: AUC {:?}, accuracy {:?}; boundary steps: AUC {:?}, accuracy {:?} ({} rows)",
            r.roc_auc,
            r.accuracy,
            r.boundary_roc_auc,
            r.boundary_accuracy,
            r.held_back_boundary_rows
        );
        for (name, eval) in sets {
            let (all, taken, at_stops) = subsets(eval);
            println!("  {name} A–E, every step:     {}", score(&model, &all)?);
            println!("  {name} A–E, steps taken:    {}", score(&model, &taken)?);
            println!(
                "  {name} A–E, at joint stops: {}",
                score(&model, &at_stops)?
            );
        }
        if std::env::var("WRITE").is_ok() {
            println!(
                "  mpc over the model, exact map: {}",
                write_with(&plant, &model)?
            );
        }
    }
    Ok(())
}
