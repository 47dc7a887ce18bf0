//! The letters by planner: greedy Alg. 1 with each map, MPC over the learned map and its
//! feasibility model, and the graph planner's oracle bound (docs/planning.md).

use std::fmt::Write as _;

use pom_control::experiments::LetterResult;

use super::cells::mm;
use crate::demo::results::RuleRun;

/// "w of n letters, r of m waypoints (b reachable), e mm".
fn cell(letters: &[LetterResult]) -> String {
    let written = letters.iter().filter(|l| l.reached).count();
    let reached: usize = letters.iter().map(|l| l.waypoints_reached).sum();
    let n: usize = letters.iter().map(|l| l.waypoints).sum();
    let bound = if letters.iter().all(|l| l.reachable.is_some()) {
        let inside: usize = letters.iter().filter_map(|l| l.reachable).sum();
        format!(" ({inside} reachable)")
    } else {
        String::new()
    };
    let seen: Vec<&LetterResult> = letters.iter().filter(|l| l.waypoints_reached > 0).collect();
    let error = if seen.is_empty() {
        "—".to_owned()
    } else {
        format!(
            "{} mm",
            mm(seen.iter().map(|l| l.error_mean).sum::<f64>() / seen.len() as f64)
        )
    };
    format!(
        "{written} of {} written; {reached} of {n} waypoints{bound}; {error}",
        letters.len()
    )
}

/// One C: its waypoints reached of its waypoints.
fn c(l: &LetterResult) -> String {
    format!("{} of {}", l.waypoints_reached, l.waypoints)
}

/// The planners' table of one rule.
pub(super) fn planners(o: &mut String, run: &RuleRun) {
    if run.planners.is_empty() {
        return;
    }
    let _ = writeln!(
        o,
        "## Planners\n\nGreedy Alg. 1 (the paper's), MPC over the learned map and its feasibility \
         model, and the graph planner's path through the plant's reachable set (an oracle: it \
         searches the energy model). Each cell: letters written to the end; waypoints reached \
         (the start grasp's reachable bound); the mean waypoint error of the letters that \
         reached any. A planner that gives a waypoint up goes on to the next.\n"
    );
    let _ = writeln!(
        o,
        "| planner | map | A–E | \"TROS\" | A–Z | C, contacts changing (7A) | C, large (7B) | C, \
         medium (7C) | C, small (7D) |\n|---|---|---|---|---|---|---|---|---|"
    );
    for p in &run.planners {
        let seven: Vec<String> = p.figure_seven.iter().map(c).collect();
        let _ = writeln!(
            o,
            "| {} | {} | {} | {} | {} | {} | {} |",
            p.planner,
            p.map,
            cell(&p.letters),
            cell(&p.tros),
            cell(&p.alphabet),
            c(&p.contact_change),
            seven.join(" | ")
        );
    }
    let _ = writeln!(o);
}
