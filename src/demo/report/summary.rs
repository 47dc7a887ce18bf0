//! The headline section: both rules' figures beside the paper's.

use std::fmt::Write as _;

use pom_control::experiments::{LetterResult, PaperLetter};

use super::cells::{mm, num, pct};
use super::letters::{mean_error, paper_letter, paper_mean};
use super::table_one::totals;
use crate::demo::pipeline::LETTERS;
use crate::demo::results::{DemoResults, Letters, RuleRun};

/// The headline: each rule's figures beside the paper's.
pub(super) fn summary(o: &mut String, r: &DemoResults) {
    let _ = writeln!(o, "## Both rules beside the paper\n");
    let _ = writeln!(
        o,
        "`paper` is Eq. 9 as the paper writes it: force closure checked when a grasp is formed, \
         per step only that the constrained equilibrium exists, no joint stops. `physical` is the \
         Model O as built (the URDF's joint stops, tension, pressing and friction at every step). \
         `docs/fidelity.md` says where the paper says each and gives the evidence for every \
         constant.\n"
    );
    let mut head = String::from("| | paper (physical hand / its simulation) |");
    let mut line = String::from("|---|---|");
    for run in &r.runs {
        let _ = write!(head, " `{}` rule: learned map | model map |", run.name());
        line.push_str("---|---|");
    }
    let _ = writeln!(o, "{head}\n{line}");
    let p100: usize = r.paper_table_one.iter().map(|p| p.completed_100).sum();
    let p300: usize = r.paper_table_one.iter().map(|p| p.completed_300).sum();
    let pn = 500 * r.paper_table_one.len();
    let mut row = |label: &str, paper: String, cell: &dyn Fn(&RuleRun, bool) -> String| {
        let mut line = format!("| {label} | {paper} |");
        for run in &r.runs {
            let _ = write!(line, " {} | {} |", cell(run, true), cell(run, false));
        }
        let _ = writeln!(o, "{line}");
    };
    let rows = |run: &RuleRun, learned: bool| {
        if learned {
            run.table_one.learned.clone()
        } else {
            run.table_one.model.clone()
        }
    };
    row(
        "Table I, 100 iterations",
        format!("{p100}/{pn} ({}%)", pct(p100, pn)),
        &|run, l| {
            let (a, _, n) = totals(&rows(run, l));
            format!("{a}/{n} ({}%)", pct(a, n))
        },
    );
    row(
        "Table I, 300 iterations",
        format!("{p300}/{pn} ({}%)", pct(p300, pn)),
        &|run, l| {
            let (_, b, n) = totals(&rows(run, l));
            format!("{b}/{n} ({}%)", pct(b, n))
        },
    );
    row("misses within 5 mm (300 it.)", "73%".into(), &|run, l| {
        let rs = rows(run, l);
        let near: usize = rs.iter().map(|x| x.near_misses_300).sum();
        let missed: usize = rs.iter().map(|x| x.waypoints - x.completed_300).sum();
        format!("{near}/{missed} ({}%)", pct(near, missed))
    });
    row(
        "reachable bound (waypoints within d of a reachable POM)",
        "—".into(),
        &|run, l| {
            let rs = rows(run, l);
            if rs.iter().any(|x| x.reachable.is_none()) {
                return "—".into();
            }
            let reach: usize = rs.iter().filter_map(|x| x.reachable).sum();
            let n: usize = rs.iter().map(|x| x.waypoints).sum();
            format!("{reach}/{n} ({}%)", pct(reach, n))
        },
    );
    let written = |ls: &Letters, l: bool| {
        let v = if l { &ls.learned } else { &ls.model };
        format!("{} of {}", v.iter().filter(|x| x.reached).count(), v.len())
    };
    let error = |ls: &Letters, l: bool| {
        let v = if l { &ls.learned } else { &ls.model };
        let n = v.len().max(1) as f64;
        format!(
            "{} mm",
            num(1000.0 * v.iter().map(|x| x.error_mean).sum::<f64>() / n, 2)
        )
    };
    row(
        "letters A–E written to the end",
        "5 of 5".into(),
        &|run, l| written(&run.letters, l),
    );
    row(
        "letters A–E, mean waypoint error",
        "1.16 mm".into(),
        &|run, l| error(&run.letters, l),
    );
    if let Some(text) = r.runs.iter().find_map(|run| run.vision.as_ref()).map(|v| {
        v.vision
            .iter()
            .map(|l| l.letter.to_string())
            .collect::<String>()
    }) {
        let paper: Vec<&PaperLetter> = text
            .chars()
            .filter_map(|c| paper_letter(c, &r.paper_letters))
            .collect();
        let all = paper.len() == text.len();
        let text = if text == LETTERS {
            "A–E".to_owned()
        } else {
            text
        };
        let vision = |run: &RuleRun, l: bool, f: &dyn Fn(&[LetterResult]) -> String| match (
            &run.vision,
            l,
        ) {
            (Some(v), true) => f(&v.vision),
            _ => "—".to_owned(),
        };
        row(
            &format!("letters {text} through the four rendered cameras written to the end"),
            if all {
                format!("{} of {} (its cameras)", paper.len(), paper.len())
            } else {
                "—".into()
            },
            &|run, l| {
                vision(run, l, &|v| {
                    format!("{} of {}", v.iter().filter(|x| x.reached).count(), v.len())
                })
            },
        );
        row(
            &format!("letters {text} through the cameras, mean waypoint error"),
            if all {
                format!("{} mm", mm(paper_mean(&paper)))
            } else {
                "—".into()
            },
            &|run, l| vision(run, l, &|v| format!("{} mm", mm(mean_error(v)))),
        );
    }
    row(
        "\"TROS\" written to the end",
        "4 of 4 (Fig. 1)".into(),
        &|run, l| written(&run.tros, l),
    );
    row(
        "all 26 capitals written to the end",
        "—".into(),
        &|run, l| written(&run.alphabet, l),
    );
    row(
        "all 26 capitals, mean waypoint error",
        "—".into(),
        &|run, l| error(&run.alphabet, l),
    );
    let bound = |ls: &Letters, l: bool| {
        let v = if l { &ls.learned } else { &ls.model };
        if v.is_empty() || v.iter().any(|x| x.reachable.is_none()) {
            return "—".to_owned();
        }
        let inside: usize = v.iter().filter_map(|x| x.reachable).sum();
        let n: usize = v.iter().map(|x| x.waypoints).sum();
        format!("{inside} of {n} waypoints")
    };
    row(
        "reachable bound of A–E (waypoints within d of the start grasp's reachable set)",
        "—".into(),
        &|run, l| bound(&run.letters, l),
    );
    row("reachable bound of \"TROS\"", "—".into(), &|run, l| {
        bound(&run.tros, l)
    });
    row(
        "reachable bound of the 26 capitals",
        "—".into(),
        &|run, l| bound(&run.alphabet, l),
    );
    row(
        "the C under contact changes written to the end",
        "yes (Fig. 7A)".into(),
        &|run, l| written(&run.contact_change, l),
    );
    row("random-waypoint run reached", "—".into(), &|run, l| {
        if l {
            let rr = &run.random_run.runs;
            let inside = run
                .random_run
                .reachable
                .map_or_else(String::new, |n| format!(" ({n} inside the reachable set)"));
            format!(
                "{} of {}{inside}",
                rr.iter().filter(|w| w.reached).count(),
                rr.len()
            )
        } else {
            "—".into()
        }
    });
    let _ = writeln!(
        o,
        "\nThe C under contact changes has no single reachable bound: the object is re-grasped \
         twice, and each grasp reaches its own set.\n"
    );
}
