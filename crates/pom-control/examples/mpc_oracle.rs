//! Greedy Alg. 1 and `Mpc` over an oracle feasibility model, letters A–E under a rule, the exact
//! map: how far a planner that never takes a step the energy model rejects gets (diagnosis).
//!
//! The oracle judges a step from the plant's present state exactly (it steps the plant's grasp
//! in the energy model); a rollout's later moves, from predicted states, it calls safe.
//!
//! `cargo run --release -p pom-control --example mpc_oracle` (`RULE=paper|physical`, default
//! physical; `MAP=<map file>`: the learned map and its feasibility model instead of the exact
//! ones; `H=<horizon>`, `MIN=<min survival>`, `ONLY=<letters>`; `TABLE=<n>`: Table I's
//! protocol on its first n waypoints per object instead of the letters)

use pom_control::experiments::{Plant, WRITING_OBJECT, WRITING_POM_HEIGHT, start_grasp, triangle};
use pom_control::letters::Letter;
use pom_control::sim::{ExactFeasibility, ExactMap, SimHand, SimTracker, Simulation};
use pom_control::{ControllerParams, Mpc, MpcParams, PomController, Termination};
use underactuated_energy::ValidityRule;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    if let Ok(n) = std::env::var("TABLE") {
        return table(n.parse()?);
    }
    let rule = match std::env::var("RULE").as_deref() {
        Ok("paper") => ValidityRule::paper(),
        _ => ValidityRule::physical(),
    };
    let h: usize = std::env::var("H")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(4);
    let min: f64 = std::env::var("MIN")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.5);
    let plant = Plant::with_rule(rule);
    let params = ControllerParams::new().tolerance(2e-3).max_iterations(300);
    for planner in ["greedy", "mpc"] {
        let (mut reached, mut total, mut err) = (0, 0, 0.0);
        for ch in "ABCDE".chars() {
            if std::env::var("ONLY").is_ok_and(|v| !v.contains(ch)) {
                continue;
            }
            let tri = triangle(WRITING_OBJECT)?;
            let setup = Simulation::new(start_grasp(&plant, &tri)?, WRITING_POM_HEIGHT)?;
            let wps = Letter::new(ch).ok_or("letter")?.waypoints_at(&setup.start);
            let hand = SimHand::new(setup.sim.clone(), setup.max_step)?;
            let tracker = SimTracker::new(setup.sim.clone(), 0.0, 0.0, 0)?;
            let learned = std::env::var("MAP")
                .ok()
                .map(pom_control::LearnedMap::load)
                .transpose()?;
            let map = match &learned {
                Some(m) => pom_control::LearnedOrExact::Learned(m),
                None => {
                    pom_control::LearnedOrExact::Exact(Box::new(ExactMap::new(setup.sim.clone())))
                }
            };
            let c = PomController::new(hand, tracker, map, params)?;
            let t0 = std::time::Instant::now();
            let outs = if planner == "greedy" {
                let mut c = c;
                c.run_waypoints(&wps, &mut ())?
            } else {
                let p = mpc_params().horizon(h).min_survival(min);
                match learned.as_ref().and_then(|m| m.feasibility()) {
                    Some(f) => c
                        .with_planner(Mpc::new(f, p)?)
                        .run_waypoints(&wps, &mut ())?,
                    None => {
                        let oracle = ExactFeasibility::new(setup.sim.clone());
                        c.with_planner(Mpc::new(oracle, p)?)
                            .run_waypoints(&wps, &mut ())?
                    }
                }
            };
            let r = outs.iter().filter(|o| o.reached()).count();
            reached += r;
            total += wps.len();
            err += outs
                .iter()
                .filter(|o| o.reached())
                .map(|o| o.error)
                .sum::<f64>();
            let ends: Vec<&str> = outs.iter().map(|o| o.termination.label()).collect();
            let its: usize = outs.iter().map(|o| o.iterations).sum();
            println!(
                "{planner} {ch}: {r}/{} reached, {} run, {its} it, {:.2} s; {:?}",
                wps.len(),
                outs.len(),
                t0.elapsed().as_secs_f64(),
                ends
            );
            for o in &outs {
                if let Termination::GraspLost(f) | Termination::Unreachable { reason: f } =
                    &o.termination
                {
                    println!("   {}: {f}", o.termination.label());
                }
            }
        }
        println!(
            "{planner}: {reached}/{total} reached, mean error {:.2} mm",
            1e3 * err / reached.max(1) as f64
        );
    }
    Ok(())
}

/// Table I's protocol (300 iterations, the plant reset after a miss) on `n` waypoints per object.
fn table(n: usize) -> Result<(), Box<dyn std::error::Error>> {
    use pom_control::experiments::{TABLE_ONE, TableOneParams};
    let rule = match std::env::var("RULE").as_deref() {
        Ok("paper") => ValidityRule::paper(),
        _ => ValidityRule::physical(),
    };
    let plant = Plant::with_rule(rule);
    let tp = TableOneParams::default();
    let params = tp.control.tolerance(tp.tolerance).max_iterations(300);
    for planner in ["greedy", "mpc"] {
        let (mut reached, mut missed, mut miss_its) = (0, 0, 0);
        let mut kinds = std::collections::BTreeMap::<&str, (usize, usize)>::new();
        let t0 = std::time::Instant::now();
        for object in &TABLE_ONE {
            let start = start_grasp(&plant, &object.triangle()?)?;
            let setup = Simulation::new(start.clone(), tp.pom_height)?;
            let wps = pom_control::random_waypoints(
                &setup.start,
                tp.radius,
                n,
                tp.seed + object.object as u64,
            );
            let hand = SimHand::new(setup.sim.clone(), setup.max_step)?;
            let tracker = SimTracker::new(setup.sim.clone(), 0.0, 0.0, 0)?;
            let map = ExactMap::new(setup.sim.clone());
            let c = PomController::new(hand, tracker, map, params)?;
            let oracle = ExactFeasibility::new(setup.sim.clone());
            let mpc = pom_control::GreedyOrMpc::Mpc(Box::new(Mpc::new(oracle, mpc_params())?));
            let mut c = c.with_planner(if planner == "greedy" {
                pom_control::GreedyOrMpc::Greedy
            } else {
                mpc
            });
            for w in &wps {
                let o = c.reach(w, &mut ())?;
                if o.reached() {
                    reached += 1;
                } else {
                    missed += 1;
                    miss_its += o.iterations;
                    let why = match &o.termination {
                        pom_control::Termination::Unreachable { reason } => reason
                            .downcast_ref::<pom_control::MpcGiveUp>()
                            .map_or("unreachable", |g| match g {
                                pom_control::MpcGiveUp::NoSafeStep { .. } => "no safe step",
                                _ => "no progress",
                            }),
                        t => t.label(),
                    };
                    let e = kinds.entry(why).or_insert((0, 0));
                    e.0 += 1;
                    e.1 += o.iterations;
                    setup.reset(start.clone());
                }
            }
        }
        println!(
            "{planner}: {reached} reached of {}, misses end after {:.1} iterations on average, {:.1} s",
            reached + missed,
            miss_its as f64 / missed.max(1) as f64,
            t0.elapsed().as_secs_f64()
        );
        for (k, (n, its)) in &kinds {
            println!(
                "  {k}: {n}, {:.1} iterations on average",
                *its as f64 / *n as f64
            );
        }
    }
    Ok(())
}

/// `MpcParams` with `PAT=<patience>` and `PROG=<min progress>` from the environment.
fn mpc_params() -> MpcParams {
    let mut p = MpcParams::new();
    if let Some(v) = std::env::var("PAT").ok().and_then(|v| v.parse().ok()) {
        p = p.patience(v);
    }
    if let Some(v) = std::env::var("PROG").ok().and_then(|v| v.parse().ok()) {
        p = p.min_progress(v);
    }
    p
}
