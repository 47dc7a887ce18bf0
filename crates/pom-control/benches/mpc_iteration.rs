//! The planner's time per control iteration, greedy Alg. 1 beside `Mpc`, on the simulated Model O
//! with the learned map and the learned feasibility model (the paper's collection under
//! `physical`, 200 trees of depth 30 for the map, the default 40 × 20 for the feasibility model):
//! every iteration of the letters A–E and of Table I (200 waypoints per object, 300 iterations,
//! the plant reset after a miss) under the `physical` rule, timed by the executor
//! (`Timings::plan`). Prints the median, p99 and
//! worst of each, and MPC's median over greedy's in the same run.
//!
//! `cargo bench -p pom-control --bench mpc_iteration` (the budget: MPC ≤ 5 ms median,
//! ≤ 15 ms p99 on a 2-core machine)

use std::time::Duration;

use forest::ForestParams;
use pom_control::experiments::{
    Plant, TABLE_ONE, TableOneParams, WRITING_OBJECT, WRITING_POM_HEIGHT, start_grasp, triangle,
};
use pom_control::letters::Letter;
use pom_control::sim::{SimHand, SimTracker, Simulation};
use pom_control::{
    ControllerParams, FeasibilityModel, FeasibilityParams, Flow, GreedyOrMpc, Iteration,
    LearnedMap, Mpc, MpcParams, Observe, Parts, PomController, random_waypoints,
};
use underactuated_energy::{CollectParams, GraspSettings, HandModel, ValidityRule, collect};

/// Every iteration's planning time.
#[derive(Default)]
struct Plans(Vec<Duration>);

impl<H, T, M> Observe<H, T, M> for Plans {
    fn iteration(&mut self, it: &Iteration<'_>, _parts: Parts<'_, H, T, M>) -> Flow {
        if it.index > 0 {
            self.0.push(it.timings.plan);
        }
        Flow::Continue
    }
}

fn quantile(sorted: &[Duration], q: f64) -> Duration {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (pairs, _) = collect(
        &HandModel::model_o(),
        &CollectParams::new()
            .pairs(29_000)
            .triangles(500)
            .settings(GraspSettings::with_rule(ValidityRule::physical())),
        &mut (),
    )?;
    let feasibility = FeasibilityModel::train(&pairs, &FeasibilityParams::new())?;
    let map = LearnedMap::train_on_pairs(&pairs, &ForestParams::paper())?;
    let plant = Plant::with_rule(ValidityRule::physical());
    let mut medians = Vec::new();
    for name in ["greedy", "mpc"] {
        let planner = || -> Result<GreedyOrMpc<&FeasibilityModel>, pom_control::ControlError> {
            Ok(if name == "greedy" {
                GreedyOrMpc::Greedy
            } else {
                GreedyOrMpc::Mpc(Box::new(Mpc::new(&feasibility, MpcParams::new())?))
            })
        };
        let mut plans = Plans::default();
        for ch in "ABCDE".chars() {
            let setup = Simulation::new(
                start_grasp(&plant, &triangle(WRITING_OBJECT)?)?,
                WRITING_POM_HEIGHT,
            )?;
            let wps = Letter::new(ch)
                .ok_or("a letter")?
                .waypoints_at(&setup.start);
            let params = ControllerParams::new().tolerance(2e-3).max_iterations(300);
            let mut c = PomController::new(
                SimHand::new(setup.sim.clone(), setup.max_step)?,
                SimTracker::new(setup.sim.clone(), 0.0, 0.0, 0)?,
                &map,
                params,
            )?
            .with_planner(planner()?);
            c.run_waypoints(&wps, &mut plans)?;
        }
        let tp = TableOneParams::default();
        for object in &TABLE_ONE {
            let start = start_grasp(&plant, &object.triangle()?)?;
            let setup = Simulation::new(start.clone(), tp.pom_height)?;
            let mut c = PomController::new(
                SimHand::new(setup.sim.clone(), setup.max_step)?,
                SimTracker::new(setup.sim.clone(), 0.0, 0.0, 0)?,
                &map,
                tp.control.tolerance(tp.tolerance).max_iterations(300),
            )?
            .with_planner(planner()?);
            let seed = tp.seed + object.object as u64;
            for w in random_waypoints(&setup.start, tp.radius, 200, seed) {
                if !c.reach(&w, &mut plans)?.reached() {
                    setup.reset(start.clone());
                }
            }
        }
        let mut t = plans.0;
        t.sort();
        let (median, p99, worst) = (quantile(&t, 0.5), quantile(&t, 0.99), t[t.len() - 1]);
        println!(
            "{name:6} plan per iteration over {} iterations: median {:.3} ms, p99 {:.3} ms, worst {:.3} ms",
            t.len(),
            median.as_secs_f64() * 1e3,
            p99.as_secs_f64() * 1e3,
            worst.as_secs_f64() * 1e3
        );
        medians.push(median.as_secs_f64());
    }
    println!("mpc / greedy median: {:.0}×", medians[1] / medians[0]);
    Ok(())
}
