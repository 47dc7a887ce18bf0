//! The tables the command line prints: Table I beside the paper's and the letter table (`eval`,
//! `write` and `report`).

use pom_control::experiments::{self, LetterResult, TABLE_ONE};

/// Prints our Table I beside the paper's, with the near misses and the reachable bound.
pub(crate) fn print_table_one(rows: &[experiments::TableOneRow]) {
    println!(
        "| object | T (cm) | radius (cm) | completed/traveled (cm), 100 iter. | paper | 300 iter. | paper | misses within 5 mm | reachable bound | reachable missed |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let (mut c100, mut c300, mut p100, mut p300, mut reach, mut near, mut missed) =
        (0, 0, 0, 0, 0, 0, 0);
    for (r, p) in rows.iter().zip(&TABLE_ONE) {
        let misses = r.waypoints - r.completed_300;
        println!(
            "| {} | {:.1}, {:.1}, {:.1} | {:.2} | {}/{:.1} | {}/{:.1} | {}/{:.1} | {}/{:.1} | {} of {} | {} | {} |",
            r.object,
            r.sides[0] * 100.0,
            r.sides[1] * 100.0,
            r.sides[2] * 100.0,
            r.radius * 100.0,
            r.completed_100,
            r.traveled_100 * 100.0,
            p.completed_100,
            p.traveled_100 * 100.0,
            r.completed_300,
            r.traveled_300 * 100.0,
            p.completed_300,
            p.traveled_300 * 100.0,
            r.near_misses_300,
            misses,
            match (r.reachable, r.reachable_fraction) {
                (Some(n), Some(f)) => format!("{n} ({:.0} % of the sphere)", f * 100.0),
                _ => "—".into(),
            },
            r.missed_reachable_300
                .map_or_else(|| "—".to_owned(), |m| m.to_string())
        );
        c100 += r.completed_100;
        c300 += r.completed_300;
        p100 += p.completed_100;
        p300 += p.completed_300;
        reach += r.reachable.unwrap_or(0);
        near += r.near_misses_300;
        missed += r.waypoints - r.completed_300;
    }
    let share = |a: usize, b: usize| {
        if b == 0 {
            0.0
        } else {
            100.0 * a as f64 / b as f64
        }
    };
    println!(
        "| all | | | {c100} ({:.1} % of the paper's) | {p100} | {c300} ({:.1} % of the paper's) | {p300} | {near} of {missed} ({:.0} %; paper 73 %) | {reach} | |",
        share(c100, p100),
        share(c300, p300),
        share(near, missed)
    );
}

/// Prints the letter table: ours beside the paper's time, travelled distance and error.
pub(crate) fn print_letters(letters: &[LetterResult]) {
    println!(
        "| letter | waypoints | time (s) | PTP (cm) | traveled (cm) | waypoint error (mm) | reached | paper: time / traveled / error |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for l in letters {
        let paper = experiments::PAPER_LETTERS
            .iter()
            .find(|p| p.letter == l.letter)
            .map_or_else(
                || "—".to_owned(),
                |p| {
                    format!(
                        "{:.1} s / {:.2} cm / {:.2} ± {:.2} mm",
                        p.time,
                        p.traveled * 100.0,
                        p.error_mean * 1000.0,
                        p.error_sd * 1000.0
                    )
                },
            );
        println!(
            "| {} | {} | {:.1} | {:.2} | {:.2} | {:.2} ± {:.2} | {} | {} |",
            l.letter,
            l.waypoints,
            l.time,
            l.ptp * 100.0,
            l.traveled * 100.0,
            l.error_mean * 1000.0,
            l.error_sd * 1000.0,
            l.reached,
            paper
        );
    }
}
