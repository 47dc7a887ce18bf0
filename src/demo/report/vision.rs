//! The section of the letters written through the rendered cameras (vision in the loop).

use std::fmt::Write as _;

use pom_control::experiments::{LetterResult, PaperLetter};

use super::cells::{mm, num};
use super::letters::{mean_error, paper_letter, paper_mean};
use crate::demo::results::{DemoResults, RuleRun, VisionLetters};

/// The letters written through the cameras beside the same letters with the ideal tracker.
pub(super) fn vision_table(o: &mut String, run: &RuleRun, v: &VisionLetters, r: &DemoResults) {
    let text: String = v.vision.iter().map(|l| l.letter).collect();
    let _ = writeln!(o, "### Through the cameras (vision in the loop)\n");
    let _ = writeln!(
        o,
        "The same letters with the learned map, Alg. 1 observing the simulated hand only through \
         the four rendered 1280×720 cameras (AprilTags on the distal links and the object, blur \
         and noise, read back by `tag-tracker`; `docs/tracking.md`), beside the ideal \
         `SimTracker`'s rows of the table above. The cameras' noise has seed {}: `dexmanip write \
         {text} --tracker vision --controller learned --map map-{}.bin --rule {} --seed {}` gives \
         the same rows. The paper's figures are its physical hand's, seen by its cameras.\n",
        v.seed,
        run.name(),
        run.name(),
        v.seed
    );
    let _ = writeln!(
        o,
        "| letter | waypoints | time (s): paper | `SimTracker` | cameras | waypoint error (mm): paper | `SimTracker` | cameras | all reached: `SimTracker` | cameras |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    let err = |x: &LetterResult| format!("{} ± {}", mm(x.error_mean), mm(x.error_sd));
    let yes = |b: bool| if b { "yes" } else { "no" };
    for (i, l) in v.vision.iter().enumerate() {
        let ideal = v.ideal.get(i).filter(|x| x.letter == l.letter);
        let p = paper_letter(l.letter, &r.paper_letters);
        let pf = |f: &dyn Fn(&PaperLetter) -> String| p.map_or_else(|| "—".to_owned(), f);
        let sf = |f: &dyn Fn(&LetterResult) -> String| ideal.map_or_else(|| "—".to_owned(), f);
        let _ = writeln!(
            o,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            l.letter,
            l.waypoints,
            pf(&|p| num(p.time, 1)),
            sf(&|s| num(s.time, 1)),
            num(l.time, 1),
            pf(&|p| format!("{} ± {}", mm(p.error_mean), mm(p.error_sd))),
            sf(&err),
            err(l),
            sf(&|s| yes(s.reached).to_owned()),
            yes(l.reached),
        );
    }
    let paper: Vec<&PaperLetter> = v
        .vision
        .iter()
        .filter_map(|l| paper_letter(l.letter, &r.paper_letters))
        .collect();
    let written = |ls: &[LetterResult]| ls.iter().filter(|l| l.reached).count();
    let n = v.vision.len();
    let _ = writeln!(
        o,
        "| **mean** | | | | | {} | {} | {} | {} of {} | {} of {n} |\n",
        if paper.len() == n {
            mm(paper_mean(&paper))
        } else {
            "—".to_owned()
        },
        mm(mean_error(&v.ideal)),
        mm(mean_error(&v.vision)),
        written(&v.ideal),
        v.ideal.len(),
        written(&v.vision),
    );
    let missed: Vec<String> = v
        .vision
        .iter()
        .filter(|l| !l.reached)
        .map(|l| l.letter.to_string())
        .collect();
    let _ = writeln!(
        o,
        "Through the cameras {} of {n} letters were written to the end ({}), with a mean \
         waypoint error of {} mm against the ideal tracker's {} mm.\n",
        written(&v.vision),
        if missed.is_empty() {
            "all of them".to_owned()
        } else {
            format!("not {}", missed.join(", "))
        },
        mm(mean_error(&v.vision)),
        mm(mean_error(&v.ideal)),
    );
}
