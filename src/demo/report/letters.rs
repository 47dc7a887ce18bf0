//! The handwriting sections: letters A–E (the table under Fig. 5), "TROS" (Fig. 1), all 26
//! capitals and the letter C while the contacts change (Fig. 7A).

use std::fmt::Write as _;

use pom_control::experiments::{CONTACT_CHANGES, LetterResult, PaperLetter};

use super::cells::{cm, figure, mm, num};
use super::vision::vision_table;
use crate::demo::results::{DemoResults, Letters, RuleRun};

/// The paper's row of letter `l`, if it has one.
pub(super) fn paper_letter(l: char, paper: &[PaperLetter]) -> Option<&PaperLetter> {
    paper.iter().find(|p| p.letter == l)
}

/// A letter table: ours (learned and model map) beside the paper's, then what it shows.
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
        let err = |x: &LetterResult| format!("{} ± {}", mm(x.error_mean), mm(x.error_sd));
        let yes = |b: bool| if b { "yes" } else { "no" }.to_owned();
        let _ = writeln!(
            o,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            l.letter,
            l.waypoints,
            cm(l.ptp),
            pf(|p| num(p.time, 1)),
            num(l.time, 1),
            mf(|m| num(m.time, 1)),
            pf(|p| cm(p.traveled)),
            cm(l.traveled),
            mf(|m| cm(m.traveled)),
            pf(|p| format!("{} ± {}", mm(p.error_mean), mm(p.error_sd))),
            err(l),
            mf(err),
            yes(l.reached),
            mf(|m| if m.reached { "yes" } else { "no" }.to_owned()),
        );
    }
    let written = letters.learned.iter().filter(|l| l.reached).count();
    let written_m = letters.model.iter().filter(|l| l.reached).count();
    let ptp: f64 = 100.0 * letters.learned.iter().map(|l| l.ptp).sum::<f64>();
    let first = |ls: &[LetterResult]| {
        ls.iter()
            .filter(|l| !l.reached && l.traveled.abs() < 1e-11)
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

/// The mean of the letters' mean waypoint errors, m (NaN for none).
pub(super) fn mean_error(ls: &[LetterResult]) -> f64 {
    ls.iter().map(|l| l.error_mean).sum::<f64>() / ls.len() as f64
}

/// The mean of the paper's letters' mean waypoint errors, m (NaN for none).
pub(super) fn paper_mean(ls: &[&PaperLetter]) -> f64 {
    ls.iter().map(|l| l.error_mean).sum::<f64>() / ls.len() as f64
}

/// The length of a letter's POM path in the writing plane, cm, without the jumps of re-grasps.
fn plane_path_cm(l: &LetterResult) -> f64 {
    l.path_xy
        .windows(2)
        .enumerate()
        .filter(|(i, _)| !l.path_breaks.contains(&(i + 1)))
        .map(|(_, w)| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum::<f64>()
        * 100.0
}

/// Every handwriting section of one rule's run, with their figures.
pub(super) fn letters(o: &mut String, run: &RuleRun, r: &DemoResults) {
    let name = run.name();
    let _ = writeln!(o, "## Handwriting: letters A–E (the table under Fig. 5)\n");
    let _ = writeln!(
        o,
        "The tapered object T = {{7.5, 8.0, 7.8}} cm, the POM 7.5 cm above the grasp frame, \
         d = 2 mm, 300 iterations per waypoint, 1 mm per iteration (the paper saw 0.5–1.4 mm \
         steps); time is iterations at 30 Hz. Every letter is 9.3 mm tall; A–E are as wide as \
         their paper lengths need. The paper's figures are the physical hand's.\n"
    );
    letter_table(o, &run.letters, &r.paper_letters);
    let short = |ls: &[LetterResult]| ls.iter().filter(|l| !l.reached).count();
    if short(&run.letters.learned) + short(&run.letters.model) > 0 {
        let why = if run.rule.joint_stops() {
            "the plant's grasp failed this rule's per-step checks (a joint at its stop, or contact \
             forces no longer pressing or inside their friction cones)"
        } else {
            "the constrained equilibrium stopped existing (the fingers could not keep the \
             triangle)"
        };
        let _ = write!(
            o,
            "A letter not written to the end met the limit of Table I: {why}, and the run of the \
             letter ended there. The figures show the intended letters and how far the POM got. "
        );
        let ls = &run.letters.learned;
        if ls.iter().all(|l| l.reachable.is_some()) {
            let inside: usize = ls.iter().filter_map(|l| l.reachable).sum();
            let n: usize = ls.iter().map(|l| l.waypoints).sum();
            let _ = write!(
                o,
                "{inside} of the {n} waypoints lie inside the start grasp's reachable set: a \
                 waypoint the hand reaches along some path of valid steps can still be lost along \
                 the controller's straight one."
            );
        }
        let _ = writeln!(o, "\n");
    }
    figure(o, "letters_abcde", name);
    if let Some(v) = &run.vision {
        vision_table(o, run, v, r);
    }
    let _ = writeln!(o, "## \"TROS\" (Fig. 1)\n");
    letter_table(o, &run.tros, &r.paper_letters);
    figure(o, "letters_tros", name);
    let _ = writeln!(o, "## All 26 capitals\n");
    letter_table(o, &run.alphabet, &r.paper_letters);
    figure(o, "letters_alphabet", name);
    let _ = writeln!(
        o,
        "## The letter C while the contacts change (Sec. V-C, Fig. 7A)\n"
    );
    let parts: Vec<String> = CONTACT_CHANGES
        .iter()
        .map(|c| {
            format!(
                "T = {{{}, {}, {}}} cm with the POM {} cm away",
                num(c.sides[0] * 100.0, 1),
                num(c.sides[1] * 100.0, 1),
                num(c.sides[2] * 100.0, 1),
                num(c.pom_height * 100.0, 1)
            )
        })
        .collect();
    let _ = writeln!(
        o,
        "The top stroke with {}, the long edge with {}, the bottom stroke with {}: at each change \
         the plant re-grasps the object and Alg. 1 sees only the new contacts and POM. The POM's \
         jump at a re-grasp is not counted as path.\n",
        parts[0], parts[1], parts[2]
    );
    letter_table(o, &run.contact_change, &r.paper_letters);
    figure(o, "contact_change_c", name);
}
