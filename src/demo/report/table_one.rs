//! Table I's section (Sec. V-A): per object the paper's, the learned and the model map's
//! completions with the reachable bound, and a paragraph on the differences.

use std::fmt::Write as _;

use pom_control::experiments::TableOneRow;

use super::cells::{figure, num, opt, pct, table_cell};
use crate::demo::results::{DemoResults, RuleRun};

/// Completed within 100 and 300 iterations, and waypoints run, over `rows`.
pub(super) fn totals(rows: &[TableOneRow]) -> (usize, usize, usize) {
    rows.iter().fold((0, 0, 0), |(a, b, n), r| {
        (a + r.completed_100, b + r.completed_300, n + r.waypoints)
    })
}

/// Table I for one rule's run, with its figure.
pub(super) fn table_one(o: &mut String, run: &RuleRun, r: &DemoResults) {
    let t = &run.table_one;
    let paper = &r.paper_table_one;
    let _ = writeln!(o, "## Table I: random waypoints (Sec. V-A)\n");
    let _ = writeln!(
        o,
        "Each cell is waypoints completed (of {} per object here, of 500 in the paper) / mean \
         distance travelled per completed waypoint (cm). Waypoints are uniform in a 2.5 cm sphere \
         around the POM 5 cm above the grasp frame, d = 1 mm, at {} mm per iteration (the paper \
         states no speed; `docs/fidelity.md` says why this one); a reached waypoint is the next \
         start, a missed one resets the plant. *Learned* is our forest, *model* the energy \
         model's exact map of the same plant (an oracle). *Reachable* is the bound: the \
         waypoints within d of a POM the plant reaches from its start grasp by valid steps \
         (`dexmanip workspace`), with the share of the sphere so covered.\n",
        r.params.waypoints,
        num(pom_control::experiments::TABLE_ONE_SPEED * 1000.0, 2)
    );
    let _ = writeln!(
        o,
        "| object | T (cm) | radius (cm) | 100 iter.: paper | learned | model | 300 iter.: paper | learned | model | reachable | missed inside the reachable set (learned / model) |\n|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for (i, p) in paper.iter().enumerate() {
        let (Some(l), Some(m)) = (t.learned.get(i), t.model.get(i)) else {
            continue;
        };
        let _ = writeln!(
            o,
            "| {} | {}, {}, {} | {} | {} | {} | {} | {} | {} | {} | {} | {} / {} |",
            p.object,
            num(p.sides[0] * 100.0, 1),
            num(p.sides[1] * 100.0, 1),
            num(p.sides[2] * 100.0, 1),
            num(l.radius * 100.0, 2),
            table_cell(p.completed_100, p.traveled_100),
            table_cell(l.completed_100, l.traveled_100),
            table_cell(m.completed_100, m.traveled_100),
            table_cell(p.completed_300, p.traveled_300),
            table_cell(l.completed_300, l.traveled_300),
            table_cell(m.completed_300, m.traveled_300),
            match (l.reachable, l.reachable_fraction) {
                (Some(n), Some(f)) => format!("{n} ({}% of the sphere)", num(f * 100.0, 0)),
                _ => "—".into(),
            },
            opt(l.missed_reachable_300),
            opt(m.missed_reachable_300),
        );
    }
    let (l100, l300, ln) = totals(&t.learned);
    let (m100, m300, mn) = totals(&t.model);
    let p100: usize = paper.iter().map(|p| p.completed_100).sum();
    let p300: usize = paper.iter().map(|p| p.completed_300).sum();
    let pn = 500 * paper.len();
    let reach: usize = t.learned.iter().filter_map(|x| x.reachable).sum();
    let _ = writeln!(
        o,
        "| **all** | | | {p100}/{pn} ({}%) | {l100}/{ln} ({}%) | {m100}/{mn} ({}%) | {p300}/{pn} ({}%) | {l300}/{ln} ({}%) | {m300}/{mn} ({}%) | {reach}/{ln} ({}%) | |\n",
        pct(p100, pn),
        pct(l100, ln),
        pct(m100, mn),
        pct(p300, pn),
        pct(l300, ln),
        pct(m300, mn),
        pct(reach, ln),
    );
    figure(o, "table_one", run.name());
    let _ = writeln!(o, "### Against the paper, and why\n");
    let lp = 100.0 * l300 as f64 / ln.max(1) as f64;
    let mp = 100.0 * m300 as f64 / mn.max(1) as f64;
    let pp = 100.0 * p300 as f64 / pn as f64;
    let rp = 100.0 * reach as f64 / ln.max(1) as f64;
    let _ = write!(
        o,
        "Within 300 iterations the learned map completes {}% of the waypoints against the \
         paper's {}%, and the exact model map {}%",
        num(lp, 1),
        num(pp, 1),
        num(mp, 1),
    );
    if t.learned.iter().all(|x| x.reachable.is_some()) {
        let _ = write!(
            o,
            "; {}% of the waypoints lie inside the plant's reachable set. ",
            num(rp, 1)
        );
    } else {
        let _ = write!(o, " (the reachable bound was not computed in this run). ");
    }
    if (lp - mp).abs() <= 0.05 * mp.max(1.0) {
        let _ = write!(
            o,
            "The two maps are within 5% of each other, so what the learned map misses is not \
             the forest's: the hand model's workspace decides. "
        );
    } else {
        let _ = write!(
            o,
            "The gap between the two maps is the forest's; the gap between the model map and \
             the reachable bound is the greedy controller's. "
        );
    }
    let near: usize = t.learned.iter().map(|x| x.near_misses_300).sum();
    let near_m: usize = t.model.iter().map(|x| x.near_misses_300).sum();
    let (missed, missed_m) = (ln - l300, mn - m300);
    let _ = write!(
        o,
        "Of the learned map's {missed} misses, {near} ({}%) ended within 5 mm of the goal, of the \
         model map's {missed_m}, {near_m} ({}%); the paper: 73%. ",
        pct(near, missed),
        pct(near_m, missed_m)
    );
    if run.rule.joint_stops() {
        let _ = writeln!(
            o,
            "Under this rule a step ends the grasp when a joint reaches its stop or a contact \
             force leaves its friction cone or stops pressing, which on this hand model happens \
             within a few millimetres of the start for most directions.\n"
        );
    } else {
        let _ = writeln!(
            o,
            "Under this rule the grasp is lost only where the constrained equilibrium stops \
             existing, so a miss is mostly a goal outside the reachable set run out of \
             iterations: the exact map stops at the set's edge, near the goal; the learned map, \
             asked for motion the hand cannot make there, drifts (the random-waypoint run below \
             shows such a path). The protocols are the paper's, not tuned to hide this.\n"
        );
    }
}
