//! The random-waypoint run's section (Fig. 4): per waypoint whether and how it was reached.

use std::fmt::Write as _;

use super::cells::{figure, num};
use crate::demo::results::RuleRun;

/// The length of a path of palm-frame points, m.
fn path_length(path: &[[f64; 3]]) -> f64 {
    path.windows(2)
        .map(|p| {
            ((p[1][0] - p[0][0]).powi(2)
                + (p[1][1] - p[0][1]).powi(2)
                + (p[1][2] - p[0][2]).powi(2))
            .sqrt()
        })
        .sum()
}

/// The random-waypoint run's table, with its figure.
pub(super) fn random_run(o: &mut String, rr: &RuleRun) {
    let run = &rr.random_run;
    let _ = writeln!(o, "## A random-waypoint run (Fig. 4)\n");
    let _ = writeln!(
        o,
        "The first {} Table I waypoints of object {} with the learned map, budget 300 \
         iterations, under the Table I rules.\n",
        run.runs.len(),
        run.object
    );
    let _ = writeln!(
        o,
        "| # | goal from start POM (mm) | reached | iterations | final error (mm) | path (mm) | why it stopped |\n|---|---|---|---|---|---|---|"
    );
    for (i, w) in run.runs.iter().enumerate() {
        let d = ((w.goal[0] - run.start[0]).powi(2)
            + (w.goal[1] - run.start[1]).powi(2)
            + (w.goal[2] - run.start[2]).powi(2))
        .sqrt();
        let len = path_length(&w.path);
        let why = w.termination.replace('|', "/");
        let _ = writeln!(
            o,
            "| {} | {} | {} | {} | {} | {} | {} |",
            i + 1,
            num(d * 1000.0, 1),
            if w.reached { "yes" } else { "no" },
            w.iterations,
            if w.error < 0.0 {
                "—".to_owned()
            } else {
                num(w.error * 1000.0, 2)
            },
            num(len * 1000.0, 1),
            why
        );
    }
    let missed = run.runs.iter().filter(|w| !w.reached).count();
    let lost = run
        .runs
        .iter()
        .filter(|w| w.termination.starts_with("grasp lost"))
        .count();
    let _ = writeln!(
        o,
        "\n{missed} of {} waypoints were missed; {lost} of the misses ended with the grasp lost.\n",
        run.runs.len()
    );
    figure(o, "random_waypoints", rr.name());
}
