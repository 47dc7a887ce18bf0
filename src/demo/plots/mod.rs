//! The demo's figures, drawn from [`DemoResults`] alone with the shared parts of [`crate::plot`]:
//! the catalogue [`FIGURES`] and [`draw_all`] here, the letters' figure in [`crate::plot`],
//! Table I's in `table_one`, the random-waypoint run's in `random_run`.

mod random_run;
mod table_one;

use std::path::Path;

use super::error::Result;
use super::results::DemoResults;
use crate::plot::{LettersFigure, register_font, render};
use random_run::RandomFigure;
use table_one::TableFigure;

/// The figures of each rule's run: (file stem under `plots/`, caption). Each is drawn once per
/// rule as `<stem>_<rule>.png` and `.svg` (`letters_abcde_paper.png`, …).
pub const FIGURES: [(&str, &str); 6] = [
    (
        "letters_abcde",
        "Letters A–E seen from above (as Fig. 5): waypoints (start ■, connecting ●, finish ★), the intended path, and the POM path with the learned and the model map",
    ),
    (
        "letters_tros",
        "“TROS” seen from above (as Fig. 1), same legend",
    ),
    (
        "letters_alphabet",
        "All 26 capitals at one cap height, seen from above, same legend",
    ),
    (
        "contact_change_c",
        "The letter C while the contacts change (as Fig. 7A): ▲ marks the waypoints at which the object is pushed down and re-grasped with a smaller triangle; the path jumps there (no stroke)",
    ),
    (
        "table_one",
        "Table I: waypoints completed per object within 100 and 300 iterations, % of those run, the paper's beside ours, with the reachable bound",
    ),
    (
        "random_waypoints",
        "Random-waypoint run on object 1 with the learned map (as Fig. 4): the projected straight path (blue) and the POM path (green), seen from above and from the side",
    ),
];

/// The file stem of figure `stem` for the rule named `rule`.
#[must_use]
pub fn figure_stem(stem: &str, rule: &str) -> String {
    format!("{stem}_{rule}")
}

/// Draws every figure of [`FIGURES`] for every rule's run into `dir` as `<stem>_<rule>.svg` and
/// `.png`.
///
/// # Errors
/// [`DemoError::Plot`](super::DemoError::Plot) when drawing or encoding fails,
/// [`DemoError::Io`](super::DemoError::Io) when a write fails.
pub fn draw_all(
    results: &DemoResults,
    dir: &Path,
    tick: &mut dyn FnMut(usize, &str),
) -> Result<()> {
    register_font()?;
    let [abcde, tros, alphabet, c, table, random] = FIGURES.map(|(stem, _)| stem);
    let mut done = 0;
    for run in &results.runs {
        let name = run.name();
        let mut draw =
            |figure: &dyn Fn(&Path, &str) -> crate::plot::Result<()>, stem: &str| -> Result<()> {
                let stem = figure_stem(stem, name);
                figure(dir, &stem)?;
                done += 1;
                tick(done, &stem);
                Ok(())
            };
        draw(
            &|d, st| {
                render(
                    &LettersFigure::new(&run.letters.learned, &run.letters.model, 5),
                    d,
                    st,
                )
            },
            abcde,
        )?;
        draw(
            &|d, st| {
                render(
                    &LettersFigure::new(&run.tros.learned, &run.tros.model, 4),
                    d,
                    st,
                )
            },
            tros,
        )?;
        draw(
            &|d, st| {
                render(
                    &LettersFigure::new(&run.alphabet.learned, &run.alphabet.model, 7),
                    d,
                    st,
                )
            },
            alphabet,
        )?;
        draw(
            &|d, st| {
                render(
                    &LettersFigure::new(&run.contact_change.learned, &run.contact_change.model, 1),
                    d,
                    st,
                )
            },
            c,
        )?;
        draw(
            &|d, st| render(&TableFigure(run, &results.paper_table_one), d, st),
            table,
        )?;
        draw(&|d, st| render(&RandomFigure(run), d, st), random)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::test_letter as letter;

    /// Results with nothing to draw but degenerate paths: no POM path, a single point, a path
    /// standing still, no Table I rows, a waypoint run without a path.
    fn degenerate() -> DemoResults {
        use super::super::params::DemoParams;
        use super::super::results::{Letters, RandomRun, TableOne, WaypointRun};
        let letters = Letters {
            learned: vec![
                letter('A', vec![]),
                letter('B', vec![[0.0, 0.0]]),
                letter('C', vec![[0.0, 0.0], [0.0, 0.0]]),
            ],
            model: vec![letter('A', vec![])],
        };
        let run = super::super::results::RuleRun {
            rule: underactuated_energy::ValidityRule::paper(),
            collection: underactuated_energy::CollectReport::default(),
            r2: None,
            feasibility: None,
            table_one: TableOne {
                learned: vec![],
                model: vec![],
            },
            letters: letters.clone(),
            tros: Letters {
                learned: vec![],
                model: vec![],
            },
            alphabet: Letters {
                learned: vec![],
                model: vec![],
            },
            contact_change: letters,
            random_run: RandomRun {
                object: 1,
                start: [0.0, 0.0, 0.1],
                radius: 0.025,
                runs: vec![WaypointRun {
                    goal: [0.01, 0.0, 0.1],
                    path: vec![],
                    reached: false,
                    iterations: 0,
                    error: -1.0,
                    termination: "tracker failure: no frame".into(),
                }],
                reachable: None,
            },
            vision: None,
            planners: vec![],
        };
        DemoResults {
            params: DemoParams::quick(),
            runs: vec![run],
            paper_r2: 0.965,
            paper_table_one: vec![],
            paper_letters: vec![],
            stages: vec![],
        }
    }

    #[test]
    fn degenerate_results_still_draw_and_render() {
        let dir = tempfile::tempdir().expect("tempdir");
        let r = degenerate();
        let mut ticks = 0;
        draw_all(&r, dir.path(), &mut |_, _| ticks += 1).expect("draws");
        assert_eq!(ticks, FIGURES.len());
        for (stem, _) in FIGURES {
            let png = std::fs::read(
                dir.path()
                    .join(format!("{}.png", figure_stem(stem, "paper"))),
            )
            .expect("png");
            assert_eq!(&png[1..4], b"PNG");
        }
        let report = super::super::report::render(&r);
        assert!(report.contains("Cross-validation was skipped"));
        assert!(report.contains("| 1 | 10.0 | no | 0 | — | 0.0 | tracker failure: no frame |"));
    }
}
