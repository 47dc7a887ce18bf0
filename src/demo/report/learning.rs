//! The data and the learned map's sections: the collection (Sec. IV-B) and the cross-validated
//! R².

use std::fmt::Write as _;

use underactuated_energy::TARGET_NAMES;

use super::cells::num;
use crate::demo::results::RuleRun;

/// The collection beside the paper's 29,000 pairs over 500 triangles.
pub(super) fn data(o: &mut String, r: &RuleRun) {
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

/// The R² per fold and output beside the paper's, and what it says.
pub(super) fn r2(o: &mut String, r: &RuleRun, paper_r2: f64) {
    let _ = writeln!(o, "## Learned map: cross-validated R² (Sec. IV-B)\n");
    let Some(cv) = &r.r2 else {
        let _ = writeln!(
            o,
            "Cross-validation was skipped (0 folds). Paper: {paper_r2}.\n"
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
        num(paper_r2, 3)
    );
    let verdict = if cv.mean.mean >= paper_r2 {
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
        num(paper_r2, 3)
    );
}
