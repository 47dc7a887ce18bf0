//! `report.md`: every table rendered from [`DemoResults`], the paper's numbers beside ours.
//!
//! One file per section: `summary` (both rules beside the paper), `learning` (the data and the
//! R²), `table_one`, `random_run`, `letters` (A–E, "TROS", the alphabet, the contact-change C),
//! `planners` (the letters by planner, Fig. 7B–D among them) and `vision` (the letters through the cameras); `cells` formats their numbers and embeds the
//! figures.

mod cells;
mod learning;
mod letters;
mod planners;
mod random_run;
mod summary;
mod table_one;
mod vision;

use std::fmt::Write as _;

pub use cells::{num, table_cell};

use super::results::DemoResults;

/// Renders the report. A pure function of `results`: the same value gives the same text.
#[must_use]
pub fn render(r: &DemoResults) -> String {
    let mut o = String::new();
    let p = &r.params;
    let _ = writeln!(o, "# dexmanip demo report\n");
    let _ = writeln!(
        o,
        "Morgan et al., *A Data-Driven Framework for Learning Dexterous Manipulation of Unknown \
         Objects*, reproduced in simulation on the energy model of the Model O. Every number below \
         is read from `results.json` of the same run; the paper's are from its Table I, its text \
         (R²) and the table under its Fig. 5 (a physical hand).\n"
    );
    let _ = writeln!(
        o,
        "Sizes: {} pairs over {} triangles, {} trees of depth ≤ {}, {} folds, {} Table I waypoints \
         per object, seed {}.\n",
        p.pairs, p.triangles, p.trees, p.depth, p.folds, p.waypoints, p.seed
    );
    stages(&mut o, r);
    summary::summary(&mut o, r);
    for run in &r.runs {
        let _ = writeln!(o, "# Under the {} rule\n", run.name());
        let _ = writeln!(o, "The rule: {}.\n", run.rule);
        learning::data(&mut o, run);
        learning::r2(&mut o, run, r.paper_r2);
        table_one::table_one(&mut o, run, r);
        random_run::random_run(&mut o, run);
        letters::letters(&mut o, run, r);
        planners::planners(&mut o, run);
    }
    let _ = writeln!(o, "# Files\n");
    let _ = writeln!(
        o,
        "Per rule: `pairs-<rule>.bin` (the dataset, checksummed, with its rule and hand), \
         `pairs-<rule>.csv` (the same with a header row), `map-<rule>.bin` (the learned forest \
         with its rule and hand); `results.json` (everything above), and under `plots/` each \
         figure per rule as PNG and SVG."
    );
    o
}

/// The wall time of each stage, and the total.
fn stages(o: &mut String, r: &DemoResults) {
    let _ = writeln!(o, "## Stage times\n\n| stage | wall time (s) |\n|---|---|");
    for s in &r.stages {
        let _ = writeln!(o, "| {} | {} |", s.stage, num(s.seconds, 2));
    }
    let _ = writeln!(o, "| **total** | **{}** |\n", num(r.total_seconds(), 2));
}
