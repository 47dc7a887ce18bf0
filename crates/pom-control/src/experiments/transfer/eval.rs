//! The transfer runs: on each plant hand, each map (the nominal map, an adapted one) beside the
//! oracle (the exact map of the plant's own model): Table I on a seeded subset of waypoints at
//! 300 iterations, the letters A–E and the contact-change C.

use serde::{Deserialize, Serialize};

use super::super::paper::TABLE_ONE;
use super::super::table_one::{TableOneParams, table_one_run_with, table_one_setup};
use super::super::writing::{WritingParams, contact_change_c, write_text};
use super::super::{ExperimentError, MapKind, Plant};

/// The letters of the transfer runs (Sec. V-B's A–E).
pub const TRANSFER_LETTERS: &str = "ABCDE";

/// The first target of issue 25: the nominal map on a mismatched plant writes A–E with every
/// waypoint reached and a mean waypoint error of at most this, m (the paper's physical hand:
/// 1.16 mm).
pub const TARGET_LETTER_ERROR: f64 = 1.5e-3;
/// … and completes at least this fraction of the oracle's Table I waypoints at 300 iterations.
pub const TARGET_OF_ORACLE: f64 = 0.9;

/// The budget of the transfer's Table I runs, iterations.
pub const TRANSFER_BUDGET: usize = 300;

/// The protocol of [`transfer`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TransferParams {
    /// Table I's protocol: `waypoints` per object (the first `waypoints` of the object's seeded
    /// list, a subset of the full table's), its seed, speed and planner; run at
    /// [`TRANSFER_BUDGET`] iterations only, without the reachable bound.
    pub table: TableOneParams,
    /// The letters' protocol (A–E and the contact-change C).
    pub writing: WritingParams,
}

impl TransferParams {
    /// Table I's defaults with `waypoints` per object seeded `seed`, the letters' defaults.
    #[must_use]
    pub fn new(waypoints: usize, seed: u64) -> Self {
        Self {
            table: TableOneParams {
                waypoints,
                seed,
                reachable: None,
                ..TableOneParams::default()
            },
            writing: WritingParams::default(),
        }
    }
}

/// One plant hand with the maps to run on it (the oracle is added by [`transfer`]).
#[derive(Debug, Clone)]
pub struct TransferCase<'a> {
    /// The plant (its hand, rule and tracker).
    pub plant: Plant,
    /// The maps, each with its label (`nominal`, `adapted`).
    pub maps: Vec<(String, MapKind<'a>)>,
}

/// One letter of a transfer run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LetterSummary {
    /// The letter.
    pub letter: char,
    /// Its waypoints.
    pub waypoints: usize,
    /// Waypoints reached.
    pub waypoints_reached: usize,
    /// Whether every waypoint was reached.
    pub reached: bool,
    /// Mean final distance to each waypoint, m.
    pub error_mean: f64,
}

/// One map on one plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TransferScore {
    /// `nominal`, `adapted` or `oracle`.
    pub map: String,
    /// Table I waypoints reached within [`TRANSFER_BUDGET`] iterations, over the five objects.
    pub table_one_completed: usize,
    /// Table I waypoints run.
    pub table_one_waypoints: usize,
    /// Completion, %.
    pub table_one_percent: f64,
    /// Completed waypoints over the oracle's on the same plant (`None` when the oracle completed
    /// none).
    pub of_oracle: Option<f64>,
    /// The letters A–E.
    pub letters: Vec<LetterSummary>,
    /// Whether every waypoint of every letter was reached.
    pub letters_all_reached: bool,
    /// The mean waypoint error over all the letters' waypoints (each letter's mean weighted by
    /// its waypoints), m.
    pub letters_error_mean: f64,
    /// Whether every waypoint of the contact-change C (Fig. 7A) was reached.
    pub contact_change_reached: bool,
    /// Its mean waypoint error, m.
    pub contact_change_error_mean: f64,
}

/// The first target's three checks for one map on one plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct TargetCheck {
    /// A–E: every waypoint reached.
    pub letters_reached: bool,
    /// A–E: mean waypoint error ≤ [`TARGET_LETTER_ERROR`].
    pub letter_error: bool,
    /// Table I ≥ [`TARGET_OF_ORACLE`] of the oracle's completion.
    pub of_oracle: bool,
}

impl TargetCheck {
    /// All three checks pass.
    #[must_use]
    pub fn met(&self) -> bool {
        self.letters_reached && self.letter_error && self.of_oracle
    }
}

impl TransferScore {
    /// The first target's checks for this score.
    #[must_use]
    pub fn target(&self) -> TargetCheck {
        TargetCheck {
            letters_reached: self.letters_all_reached,
            letter_error: self.letters_error_mean <= TARGET_LETTER_ERROR,
            // No oracle waypoint completed: nothing to fall short of.
            of_oracle: self.of_oracle.is_none_or(|r| r >= TARGET_OF_ORACLE),
        }
    }
}

/// One plant's row: each map's score, the oracle's last.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TransferRow {
    /// The plant hand's name.
    pub plant_hand: String,
    /// The scores, in the case's map order, then the oracle.
    pub scores: Vec<TransferScore>,
}

/// Runs every case ([`transfer_row`]); the cases run in parallel, each deterministic on its
/// own (the ideal tracker, seeded waypoints), so the rows are the same on any number of threads.
///
/// # Errors
/// The first case's [`ExperimentError`], in case order.
pub fn transfer(
    cases: &[TransferCase<'_>],
    params: &TransferParams,
    done: &(dyn Fn(usize) + Sync),
) -> Result<Vec<TransferRow>, ExperimentError> {
    use rayon::prelude::*;
    cases
        .par_iter()
        .enumerate()
        .map(|(i, c)| {
            let row = transfer_row(c, params);
            done(i);
            row
        })
        .collect()
}

/// One plant: each of the case's maps and the oracle (the exact map of the plant's own model),
/// on Table I's seeded waypoints at [`TRANSFER_BUDGET`] iterations, the letters A–E and the
/// contact-change C.
///
/// # Errors
/// [`ExperimentError`] if the plant cannot grasp an object, or for bad parameters.
pub fn transfer_row(
    case: &TransferCase<'_>,
    params: &TransferParams,
) -> Result<TransferRow, ExperimentError> {
    let plant = &case.plant;
    let mut maps = case.maps.clone();
    maps.push(("oracle".to_owned(), MapKind::Exact));
    let mut completed = vec![0usize; maps.len()];
    let tp = &params.table;
    let control = tp
        .control
        .tolerance(tp.tolerance)
        .max_iterations(TRANSFER_BUDGET);
    for object in &TABLE_ONE {
        let (start, setup, waypoints) =
            table_one_setup(&object.triangle()?, object.object, plant, tp)?;
        for (n, (_, map)) in completed.iter_mut().zip(&maps) {
            *n += table_one_run_with(
                &setup,
                &start,
                plant,
                *map,
                &tp.planner,
                &waypoints,
                control,
                &mut (),
            )?
            .completed;
        }
    }
    let total = tp.waypoints * TABLE_ONE.len();
    let oracle = *completed.last().unwrap_or(&0);
    let mut scores = Vec::with_capacity(maps.len());
    for ((label, map), done) in maps.iter().zip(completed) {
        let letters = write_text(TRANSFER_LETTERS, plant, *map, &params.writing, &mut ())?;
        let c = contact_change_c(plant, *map, &params.writing, &mut ())?;
        let n: usize = letters.iter().map(|l| l.waypoints).sum();
        let weighted: f64 = letters
            .iter()
            .map(|l| l.error_mean * l.waypoints as f64)
            .sum();
        scores.push(TransferScore {
            map: label.clone(),
            table_one_completed: done,
            table_one_waypoints: total,
            table_one_percent: 100.0 * done as f64 / total.max(1) as f64,
            of_oracle: (oracle > 0).then(|| done as f64 / oracle as f64),
            letters_all_reached: letters.iter().all(|l| l.reached),
            letters_error_mean: if n > 0 { weighted / n as f64 } else { 0.0 },
            letters: letters
                .iter()
                .map(|l| LetterSummary {
                    letter: l.letter,
                    waypoints: l.waypoints,
                    waypoints_reached: l.waypoints_reached,
                    reached: l.reached,
                    error_mean: l.error_mean,
                })
                .collect(),
            contact_change_reached: c.reached,
            contact_change_error_mean: c.error_mean,
        });
    }
    Ok(TransferRow {
        plant_hand: plant.model.spec().name.clone(),
        scores,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use underactuated_energy::ValidityRule;

    #[test]
    fn the_oracle_on_the_nominal_hand_is_its_own_reference_and_the_fields_agree() {
        let case = TransferCase {
            plant: Plant::with_rule(ValidityRule::paper()),
            maps: Vec::new(),
        };
        let params = TransferParams::new(2, 1);
        let row = transfer_row(&case, &params).unwrap();
        assert_eq!(row.plant_hand, "Yale OpenHand Model O");
        assert_eq!(row.scores.len(), 1);
        let s = &row.scores[0];
        assert_eq!(s.map, "oracle");
        assert_eq!(s.table_one_waypoints, 10);
        assert!(s.table_one_completed <= 10);
        assert!((s.table_one_percent - 10.0 * s.table_one_completed as f64).abs() < 1e-9);
        match s.of_oracle {
            Some(r) => assert!((r - 1.0).abs() < 1e-12),
            None => assert_eq!(s.table_one_completed, 0),
        }
        let letters: String = s.letters.iter().map(|l| l.letter).collect();
        assert_eq!(letters, TRANSFER_LETTERS);
        assert_eq!(
            s.letters_all_reached,
            s.letters.iter().all(|l| l.waypoints_reached == l.waypoints)
        );
        // The oracle on its own model writes the letters (docs/planning.md's figures).
        assert!(s.letters_all_reached && s.letters_error_mean < TARGET_LETTER_ERROR);
        assert!(s.target().met());
    }

    #[test]
    fn the_rows_are_the_same_on_one_thread_and_on_two() {
        let plant = Plant::with_rule(ValidityRule::paper());
        let mut spec = plant.model.spec().clone();
        for f in &mut spec.fingers {
            f.tendon_stiffness = Some(20e3);
        }
        let soft = Plant {
            model: std::sync::Arc::new(spec.build().unwrap()),
            ..plant.clone()
        };
        let cases: Vec<TransferCase<'_>> = [plant, soft]
            .into_iter()
            .map(|plant| TransferCase {
                plant,
                maps: Vec::new(),
            })
            .collect();
        let params = TransferParams::new(1, 3);
        let on = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| transfer(&cases, &params, &|_| {}).unwrap())
        };
        let one = on(1);
        assert_eq!(one.len(), 2);
        assert_ne!(one[0], one[1], "another hand, other figures");
        assert_eq!(one, on(2));
    }

    #[test]
    fn a_target_check_fails_on_each_of_its_counts() {
        let s = TransferScore {
            map: "nominal".into(),
            table_one_completed: 8,
            table_one_waypoints: 10,
            table_one_percent: 80.0,
            of_oracle: Some(0.8),
            letters: Vec::new(),
            letters_all_reached: true,
            letters_error_mean: 1.0e-3,
            contact_change_reached: true,
            contact_change_error_mean: 0.0,
        };
        let t = s.target();
        assert!(t.letters_reached && t.letter_error && !t.of_oracle && !t.met());
        let s = TransferScore {
            of_oracle: Some(0.95),
            letters_error_mean: 1.6e-3,
            ..s
        };
        assert!(!s.target().letter_error && s.target().of_oracle);
    }
}
