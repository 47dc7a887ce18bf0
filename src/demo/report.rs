//! `report.md`: every table rendered from [`DemoResults`], the paper's numbers beside ours.

use std::fmt::Write as _;

use pom_control::TARGET_NAMES;
use pom_control::experiments::{CONTACT_CHANGES, LetterResult, TableOneRow};

use super::plots::FIGURES;
use super::results::{DemoResults, Letters, PaperLetter};

/// `x` with `digits` decimals; `-0.00` prints as `0.00` and a non-finite value as `—`.
#[must_use]
pub fn num(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return "—".into();
    }
    let text = format!("{x:.digits$}");
    if text.starts_with('-') && text[1..].chars().all(|c| c == '0' || c == '.') {
        text[1..].to_owned()
    } else {
        text
    }
}

/// A Table I cell: "completed/travelled (cm)", as the paper prints it.
#[must_use]
pub fn table_cell(completed: usize, traveled_cm: f64) -> String {
    format!("{completed}/{}", num(traveled_cm, 1))
}

fn pct(n: usize, of: usize) -> String {
    num(100.0 * n as f64 / of.max(1) as f64, 1)
}

fn figure(out: &mut String, stem: &str) {
    let caption = FIGURES
        .iter()
        .find(|(s, _)| *s == stem)
        .map_or("", |(_, c)| c);
    let _ = writeln!(
        out,
        "\n![{caption}](plots/{stem}.png)\n\n*{caption}* ([SVG](plots/{stem}.svg))\n"
    );
}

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
    data(&mut o, r);
    r2(&mut o, r);
    table_one(&mut o, r);
    random_run(&mut o, r);
    letters(&mut o, r);
    let _ = writeln!(o, "## Files\n");
    let _ = writeln!(
        o,
        "`pairs.bin` (the dataset, checksummed), `pairs.csv` (the same with a header row), \
         `map.bin` (the learned forest), `results.json` (everything above), and under `plots/` \
         each figure as PNG and SVG."
    );
    o
}

fn stages(o: &mut String, r: &DemoResults) {
    let _ = writeln!(o, "## Stage times\n\n| stage | wall time (s) |\n|---|---|");
    for s in &r.stages {
        let _ = writeln!(o, "| {} | {} |", s.stage, num(s.seconds, 2));
    }
    let _ = writeln!(o, "| **total** | **{}** |\n", num(r.total_seconds(), 2));
}

fn data(o: &mut String, r: &DemoResults) {
    let c = &r.collection;
    let _ = writeln!(o, "## Data (Sec. IV-B)\n");
    let _ = writeln!(
        o,
        "| | ours | paper |\n|---|---|---|\n| action–reaction pairs | {} | 29,000 |\n| contact triangles | {} | 500 |\n| rejected initial grasps | {} | — |\n| steps that lost the grasp (not recorded) | {} | — |\n| mean grasp-frame step | {} mm, {}° | — |\n",
        c.pairs,
        c.triangles,
        c.rejected_grasps,
        c.lost_steps,
        num(c.mean_step_translation * 1000.0, 3),
        num(c.mean_step_rotation.to_degrees(), 3)
    );
}

fn r2(o: &mut String, r: &DemoResults) {
    let _ = writeln!(o, "## Learned map: cross-validated R² (Sec. IV-B)\n");
    let Some(cv) = &r.r2 else {
        let _ = writeln!(
            o,
            "Cross-validation was skipped (0 folds). Paper: {}.\n",
            r.paper_r2
        );
        return;
    };
    let k = cv.folds.len();
    let mut head = String::from("| output |");
    let mut rule = String::from("|---|");
    for f in 1..=k {
        let _ = write!(head, " fold {f} |");
        rule.push_str("---|");
    }
    let _ = writeln!(o, "{head} mean | paper |\n{rule}---|---|");
    for (j, name) in TARGET_NAMES.iter().enumerate() {
        let mut row = format!("| {name} |");
        for f in &cv.folds {
            let _ = write!(
                row,
                " {} |",
                num(f.per_output.get(j).copied().unwrap_or(f64::NAN), 4)
            );
        }
        let mean = cv.mean.per_output.get(j).copied().unwrap_or(f64::NAN);
        let _ = writeln!(o, "{row} {} | — |", num(mean, 4));
    }
    let mut row = String::from("| **mean** |");
    for f in &cv.folds {
        let _ = write!(row, " {} |", num(f.mean, 4));
    }
    let _ = writeln!(
        o,
        "{row} **{}** | {} |\n",
        num(cv.mean.mean, 4),
        num(r.paper_r2, 3)
    );
    let verdict = if cv.mean.mean >= r.paper_r2 {
        "at or above"
    } else {
        "below"
    };
    let _ = writeln!(
        o,
        "Our {k}-fold R² is {} ({verdict} the paper's {}). The targets are Δa of the energy \
         model, which is deterministic, so a high R² says the forest interpolates the simulator \
         well; it says nothing about the physical hand the paper's R² was also used for.\n",
        num(cv.mean.mean, 4),
        num(r.paper_r2, 3)
    );
}

fn totals(rows: &[TableOneRow]) -> (usize, usize, usize) {
    rows.iter().fold((0, 0, 0), |(a, b, n), r| {
        (a + r.completed_100, b + r.completed_300, n + r.waypoints)
    })
}

fn table_one(o: &mut String, r: &DemoResults) {
    let t = &r.table_one;
    let _ = writeln!(o, "## Table I: random waypoints (Sec. V-A)\n");
    let _ = writeln!(
        o,
        "Each cell is waypoints completed (of {} per object here, of 500 in the paper) / mean \
         distance travelled per completed waypoint (cm). Waypoints are uniform in a 2.5 cm sphere \
         around the POM 5 cm above the grasp frame, d = 1 mm; a reached waypoint is the next \
         start, a missed one resets the plant. *Learned* is our forest, *model* the energy \
         model's exact map of the same plant (an oracle: it measures the hand model's own \
         workspace).\n",
        r.params.waypoints
    );
    let _ = writeln!(
        o,
        "| object | T (cm) | radius (cm) | 100 iter.: paper | learned | model | 300 iter.: paper | learned | model |\n|---|---|---|---|---|---|---|---|---|"
    );
    for (i, p) in t.paper.iter().enumerate() {
        let (Some(l), Some(m)) = (t.learned.get(i), t.model.get(i)) else {
            continue;
        };
        let _ = writeln!(
            o,
            "| {} | {}, {}, {} | {} | {} | {} | {} | {} | {} | {} |",
            p.object,
            num(p.sides_cm[0], 1),
            num(p.sides_cm[1], 1),
            num(p.sides_cm[2], 1),
            num(l.radius_cm, 2),
            table_cell(p.completed_100, p.traveled_100_cm),
            table_cell(l.completed_100, l.traveled_100_cm),
            table_cell(m.completed_100, m.traveled_100_cm),
            table_cell(p.completed_300, p.traveled_300_cm),
            table_cell(l.completed_300, l.traveled_300_cm),
            table_cell(m.completed_300, m.traveled_300_cm),
        );
    }
    let (l100, l300, ln) = totals(&t.learned);
    let (m100, m300, mn) = totals(&t.model);
    let p100: usize = t.paper.iter().map(|p| p.completed_100).sum();
    let p300: usize = t.paper.iter().map(|p| p.completed_300).sum();
    let pn = 500 * t.paper.len();
    let _ = writeln!(
        o,
        "| **all** | | | {p100}/{pn} ({}%) | {l100}/{ln} ({}%) | {m100}/{mn} ({}%) | {p300}/{pn} ({}%) | {l300}/{ln} ({}%) | {m300}/{mn} ({}%) |\n",
        pct(p100, pn),
        pct(l100, ln),
        pct(m100, mn),
        pct(p300, pn),
        pct(l300, ln),
        pct(m300, mn),
    );
    figure(o, "table_one");
    let _ = writeln!(o, "### Where ours falls short, and why\n");
    let lp = 100.0 * l300 as f64 / ln.max(1) as f64;
    let mp = 100.0 * m300 as f64 / mn.max(1) as f64;
    let pp = 100.0 * p300 as f64 / pn as f64;
    let _ = write!(
        o,
        "Within 300 iterations the learned map completes {}% of the waypoints against the \
         paper's {}%. ",
        num(lp, 1),
        num(pp, 1)
    );
    let close = (lp - mp).abs() <= 0.2 * mp.max(1.0);
    if close {
        let _ = write!(
            o,
            "The exact model map completes {}%, about the same, so the shortfall is not the \
             forest's: it is the hand model's workspace. ",
            num(mp, 1)
        );
    } else {
        let _ = write!(
            o,
            "The exact model map completes {}%: the gap between the two maps is the forest's, \
             the gap between the model map and the paper is the hand model's workspace. ",
            num(mp, 1)
        );
    }
    let same_budget = t.learned.iter().all(|x| x.completed_100 == x.completed_300)
        && t.model.iter().all(|x| x.completed_100 == x.completed_300);
    if same_budget {
        let _ = write!(
            o,
            "The counts at 100 and at 300 iterations are equal, so the extra iterations never \
             help: a waypoint is reached quickly or not at all. "
        );
    }
    let travelled: Vec<f64> = t.learned.iter().map(|x| x.traveled_300_cm).collect();
    let mean_travel = travelled.iter().sum::<f64>() / travelled.len().max(1) as f64;
    let mut lost: Vec<f64> = r
        .random_run
        .runs
        .iter()
        .filter(|w| w.termination.starts_with("grasp lost"))
        .map(|w| path_length(&w.path) * 1000.0)
        .collect();
    lost.sort_by(f64::total_cmp);
    let _ = write!(
        o,
        "Completed waypoints are reached along a mean path of {} cm. ",
        num(mean_travel, 1)
    );
    if let Some(median) = lost.get(lost.len() / 2) {
        let _ = write!(
            o,
            "In the random-waypoint run below, {} of {} waypoints end with the grasp lost, after a \
             median path of {} mm. ",
            lost.len(),
            r.random_run.runs.len(),
            num(*median, 1)
        );
    }
    let _ = writeln!(
        o,
        "The grasp is lost when the energy model's validity check finds a contact force that \
         stops pressing into the object or leaves its friction cone, or a joint at its limit; the \
         run of that waypoint ends there. The paper's physical hand, whose soft fingertips roll \
         and comply, keeps the grasp over most of the 2.5 cm sphere. We do not tune the protocol \
         to hide this: the waypoints, the threshold and the reset rule are the paper's.\n"
    );
}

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

fn random_run(o: &mut String, r: &DemoResults) {
    let run = &r.random_run;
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
            if w.error_mm < 0.0 {
                "—".to_owned()
            } else {
                num(w.error_mm, 2)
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
    figure(o, "random_waypoints");
}

fn paper_letter(l: char, paper: &[PaperLetter]) -> Option<&PaperLetter> {
    paper.iter().find(|p| p.letter == l)
}

fn letter_table(o: &mut String, letters: &Letters, paper: &[PaperLetter]) {
    let _ = writeln!(
        o,
        "| letter | waypoints | PTP (cm) | time (s): paper | learned | model | travelled (cm): paper | learned | model | waypoint error (mm): paper | learned | model | all reached: learned | model |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for (i, l) in letters.learned.iter().enumerate() {
        let m = letters.model.get(i);
        let p = paper_letter(l.letter, paper);
        let pf = |f: fn(&PaperLetter) -> String| p.map_or_else(|| "—".to_owned(), f);
        let mf = |f: fn(&LetterResult) -> String| m.map_or_else(|| "—".to_owned(), f);
        let err =
            |x: &LetterResult| format!("{} ± {}", num(x.error_mm_mean, 2), num(x.error_mm_sd, 2));
        let yes = |b: bool| if b { "yes" } else { "no" }.to_owned();
        let _ = writeln!(
            o,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            l.letter,
            l.waypoints,
            num(l.ptp_cm, 2),
            pf(|p| num(p.time_s, 1)),
            num(l.time_s, 1),
            mf(|m| num(m.time_s, 1)),
            pf(|p| num(p.traveled_cm, 2)),
            num(l.traveled_cm, 2),
            mf(|m| num(m.traveled_cm, 2)),
            pf(|p| format!("{} ± {}", num(p.error_mm_mean, 2), num(p.error_mm_sd, 2))),
            err(l),
            mf(|m| format!("{} ± {}", num(m.error_mm_mean, 2), num(m.error_mm_sd, 2))),
            yes(l.reached),
            mf(|m| if m.reached { "yes" } else { "no" }.to_owned()),
        );
    }
    let written = letters.learned.iter().filter(|l| l.reached).count();
    let written_m = letters.model.iter().filter(|l| l.reached).count();
    let ptp: f64 = letters.learned.iter().map(|l| l.ptp_cm).sum();
    let first = |ls: &[LetterResult]| {
        ls.iter()
            .filter(|l| !l.reached && l.traveled_cm.abs() < 1e-9)
            .count()
    };
    let plane = |ls: &[LetterResult]| ls.iter().map(plane_path_cm).sum::<f64>();
    let (fl, fm) = (first(&letters.learned), first(&letters.model));
    let n = letters.learned.len();
    let _ = write!(
        o,
        "\nWritten to the end: {written} of {n} with the learned map, {written_m} of {n} with the \
         model map. *Travelled* counts from the first waypoint on, as the paper's. "
    );
    if fl + fm > 0 {
        let _ = write!(
            o,
            "{fl} of {n} letters (learned) and {fm} of {n} (model) lost the grasp on the way to \
             their first waypoint, so their travelled distance is 0 and their waypoint error is \
             that one waypoint's. "
        );
    }
    let _ = writeln!(
        o,
        "The POM's whole path in the writing plane was {} cm (learned) and {} cm (model), \
         against {} cm of strokes.\n",
        num(plane(&letters.learned), 2),
        num(plane(&letters.model), 2),
        num(ptp, 2),
    );
}

/// The length of a letter's POM path in the writing plane, cm.
fn plane_path_cm(l: &LetterResult) -> f64 {
    l.path_xy
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum::<f64>()
        * 100.0
}

fn letters(o: &mut String, r: &DemoResults) {
    let _ = writeln!(o, "## Handwriting: letters A–E (the table under Fig. 5)\n");
    let _ = writeln!(
        o,
        "The tapered object T = {{7.5, 8.0, 7.8}} cm, the POM 7.5 cm above the grasp frame, \
         d = 2 mm, 300 iterations per waypoint; time is iterations at 30 Hz. The paper's figures \
         are the physical hand's.\n"
    );
    letter_table(o, &r.letters, &r.paper_letters);
    let short = |ls: &[LetterResult]| ls.iter().filter(|l| !l.reached).count();
    if short(&r.letters.learned) + short(&r.letters.model) > 0 {
        let _ = writeln!(
            o,
            "A letter not written to the end met the limit of Table I: the plant's grasp failed \
             the energy model's validity check (a joint at its stop, or contact forces no longer \
             pressing or inside their friction cones) and the run of the letter ended there. The \
             figures show the intended letters and how far the POM got.\n"
        );
    }
    figure(o, "letters_abcde");
    let _ = writeln!(o, "## \"TROS\" (Fig. 1)\n");
    letter_table(o, &r.tros, &r.paper_letters);
    figure(o, "letters_tros");
    let _ = writeln!(
        o,
        "## The letter C while the contacts change (Sec. V-C, Fig. 7A)\n"
    );
    let parts: Vec<String> = CONTACT_CHANGES
        .iter()
        .map(|(t, h)| {
            format!(
                "T = {{{}, {}, {}}} cm with the POM {} cm away",
                num(t[0], 1),
                num(t[1], 1),
                num(t[2], 1),
                num(h * 100.0, 1)
            )
        })
        .collect();
    let _ = writeln!(
        o,
        "The top stroke with {}, the long edge with {}, the bottom stroke with {}: at each change \
         the plant re-grasps the object and Alg. 1 sees only the new contacts and POM.\n",
        parts[0], parts[1], parts[2]
    );
    letter_table(o, &r.contact_change, &r.paper_letters);
    figure(o, "contact_change_c");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_print_without_negative_zero_or_nan() {
        assert_eq!(num(-0.0, 2), "0.00");
        assert_eq!(num(-0.0001, 2), "0.00");
        assert_eq!(num(-0.5, 1), "-0.5");
        assert_eq!(num(f64::NAN, 2), "—");
        assert_eq!(num(f64::INFINITY, 2), "—");
        assert_eq!(table_cell(44, 1.6449), "44/1.6");
    }
}
