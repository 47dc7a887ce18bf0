//! Peer benchmark: our warm equilibrium solve against scipy's SLSQP on the same 200 problems
//! (125 Model O, 50 three-joint, 25 Model O with slack-able tendons), measured in one run.
//! `cargo bench --bench energy_vs_scipy`.
//!
//! Ours: each problem solved from its start 200 times on this thread, the median per problem;
//! scipy: each solved 3 times in the peer process (`tests/peers/energy_slsqp.py`, mode "bench"),
//! the median per problem, timed around `scipy.optimize.minimize` only. Printed: the median over
//! the problems of each, per kind, and the ratio.

use std::hint::black_box;
use std::time::Instant;

use underactuated_energy::peer::{PeerProblem, peer_problems};
use underactuated_energy::{HandModel, SolveOptions, Solver};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn ours(problems: &[PeerProblem]) -> Vec<f64> {
    let mut solver = Solver::new();
    problems
        .iter()
        .map(|p| {
            let model = HandModel::try_from(p.model.clone()).expect("exported models are valid");
            let options = SolveOptions::new().slack_tendons(p.slack_tendons);
            let [t12, t23, t31] = p.triangle;
            let triangle = grasp_frame::ContactTriangle::from_sides(t12, t23, t31)
                .expect("exported triangles are valid");
            let mut times = Vec::with_capacity(200);
            for _ in 0..200 {
                let start = Instant::now();
                let eq = solver.solve(&model, &triangle, &p.actuation, &p.start, &options);
                times.push(start.elapsed().as_secs_f64());
                black_box(eq.expect("exported problems converge"));
            }
            median(times)
        })
        .collect()
}

fn main() {
    let problems = peer_problems(200, 2024).expect("built-in models give random grasps");
    let our_times = ours(&problems);
    let input = serde_json::json!({ "mode": "bench", "repeats": 3, "problems": problems });
    let answer = match dexmanip::peers::run_json("energy_slsqp.py", &input) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("scipy peer unavailable ({e}); ours only");
            println!("ours: median warm solve {:.2} µs", median(our_times) * 1e6);
            return;
        }
    };
    let scipy_times: Vec<f64> = answer["results"]
        .as_array()
        .expect("results")
        .iter()
        .map(|r| r["seconds"].as_f64().expect("seconds"))
        .collect();
    for kind in ["model_o", "three_joint", "model_o_slack"] {
        let pick = |t: &[f64]| -> Vec<f64> {
            problems
                .iter()
                .zip(t)
                .filter(|(p, _)| p.kind == kind)
                .map(|(_, t)| *t)
                .collect()
        };
        let (o, s) = (median(pick(&our_times)), median(pick(&scipy_times)));
        println!(
            "{kind:13} ours {:8.2} µs   scipy SLSQP {:10.1} µs   ratio {:7.0}×",
            o * 1e6,
            s * 1e6,
            s / o
        );
    }
    let (o, s) = (median(our_times), median(scipy_times));
    println!(
        "all           ours {:8.2} µs   scipy SLSQP {:10.1} µs   ratio {:7.0}×  ({} problems)",
        o * 1e6,
        s * 1e6,
        s / o,
        problems.len()
    );
}
