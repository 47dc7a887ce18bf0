//! `dexmanip eval transfer`: a map on hands it was not trained on. For each plant hand (files,
//! seeded mismatched hands or the single-factor hands) the nominal map, the adapted map when
//! given and the oracle on the true hand, side by side; JSON and a Markdown table for
//! `docs/transfer.md`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use pom_control::experiments::transfer::{
    self, MismatchedHand, TransferCase, TransferParams, TransferRow,
};
use pom_control::experiments::{MapKind, Plant};
use pom_control::{LearnedMap, TransitionMap};
use serde::Serialize;
use underactuated_energy::{HandModel, HandSpec, ValidityRule};

use super::CliError;
use super::args::parse_rule;
use super::plant::load_plant_hand;
use crate::output::{check_outputs, write_atomically};

/// Arguments of `dexmanip eval transfer`.
#[derive(Debug, clap::Args)]
#[command(group(
    clap::ArgGroup::new("plants")
        .required(true)
        .args(["hands", "mismatched", "single_factor"])
))]
pub struct TransferArgs {
    /// The nominal map (`dexmanip train`), trained on the built-in Model O.
    pub map: PathBuf,
    /// The plant hands: hand model files (docs/model.md §1).
    #[arg(long, num_args = 1..)]
    pub hands: Vec<PathBuf>,
    /// The plant hands: this many hands drawn around the Model O over issue 25's ranges
    /// (docs/transfer.md), seeded `--seed`.
    #[arg(long)]
    pub mismatched: Option<usize>,
    /// The plant hands: the nominal Model O (the reference), then the single-factor hands, each
    /// build error alone at its range's ends.
    #[arg(long)]
    pub single_factor: bool,
    /// Seed of the mismatched hands.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Adapted maps, one per plant hand in order (`dexmanip train --real`).
    #[arg(long, num_args = 1..)]
    pub adapted: Vec<PathBuf>,
    /// Table I waypoints per object (the first of each object's seeded list).
    #[arg(long, default_value_t = 40)]
    pub waypoints: usize,
    /// Seed of Table I's waypoints (object k's are seeded this plus k, as `eval table1`).
    #[arg(long, default_value_t = 1)]
    pub waypoint_seed: u64,
    /// The plants' validity rule (`paper` or `physical`); a hand file's own `rule` does not
    /// apply.
    #[arg(long, default_value = "paper", value_parser = parse_rule)]
    pub rule: ValidityRule,
    /// Write the results as JSON here.
    #[arg(long)]
    pub out_json: PathBuf,
    /// Write the Markdown table here (for docs/transfer.md).
    #[arg(long)]
    pub out_md: PathBuf,
}

/// The most plant hands of one run (each a few seconds of a release build per map).
const MAX_HANDS: usize = 1000;

#[derive(Debug, Serialize)]
struct TransferJson {
    /// The command line that made the file.
    command: String,
    map_file: String,
    /// The hand the nominal map was trained on (its header; `None`: not recorded).
    map_hand: Option<String>,
    /// The rule its pairs were collected under.
    map_rule: Option<ValidityRule>,
    plant_rule: ValidityRule,
    /// Where the plants came from: `files`, `mismatched` or `single_factor`.
    hands: &'static str,
    /// `--seed` of the mismatched hands (`None` for the other sources).
    hands_seed: Option<u64>,
    /// Mismatched draws refused (invalid or unable to grasp) and drawn again.
    redraws: usize,
    /// Single-factor hands that cannot grasp the paper's objects (not run).
    refused_hands: Vec<String>,
    adapted_files: Vec<String>,
    waypoints_per_object: usize,
    waypoint_seed: u64,
    budget: usize,
    rows: Vec<RowJson>,
    /// The first target (nominal map): plants on which it is met, of all.
    nominal_target_met: usize,
    plants: usize,
}

#[derive(Debug, Serialize)]
struct RowJson {
    /// The file the plant was read from (`--hands`).
    #[serde(skip_serializing_if = "Option::is_none")]
    plant_file: Option<String>,
    /// The hand the map was trained on (as `map_hand`) for comparison.
    map_hand: Option<String>,
    hand_mismatch: bool,
    /// The plant's model, whole (a hand model file's content).
    plant_model: HandSpec,
    /// The adapted map for this plant (`--adapted`).
    #[serde(skip_serializing_if = "Option::is_none")]
    adapted_file: Option<String>,
    #[serde(flatten)]
    row: TransferRow,
    /// The first target's checks for the nominal map.
    nominal_target: transfer::TargetCheck,
    nominal_target_met: bool,
}

/// A plant hand and the file it came from.
struct PlantHand {
    hand: MismatchedHand,
    file: Option<PathBuf>,
}

fn load_map(flag: &str, path: &Path) -> Result<LearnedMap, CliError> {
    LearnedMap::load(path).map_err(|e| {
        CliError::BadInput(format!(
            "{flag} {}: cannot load the map: {e}",
            path.display()
        ))
    })
}

/// Runs `dexmanip eval transfer`.
///
/// # Errors
/// [`CliError::BadInput`] (exit 2, nothing written) for an unreadable map, a hand file that is
/// not a valid hand, has another number of actuators than the map or cannot grasp the paper's
/// objects, or an `--adapted` count other than the hands'; [`CliError::Failed`] if a run fails.
pub fn run(args: &TransferArgs) -> Result<(), CliError> {
    let mut inputs: Vec<(&str, &Path)> = vec![("MAP", args.map.as_path())];
    inputs.extend(args.hands.iter().map(|p| ("--hands", p.as_path())));
    inputs.extend(args.adapted.iter().map(|p| ("--adapted", p.as_path())));
    check_outputs(
        &inputs,
        &[
            ("--out-json", args.out_json.as_path()),
            ("--out-md", args.out_md.as_path()),
        ],
    )?;
    super::limits::check_waypoints(args.waypoints)?;
    if args.mismatched.is_some_and(|n| n == 0 || n > MAX_HANDS) {
        return Err(CliError::BadInput(format!(
            "--mismatched must lie in 1..={MAX_HANDS}"
        )));
    }
    let nominal = load_map("MAP", &args.map)?;
    let actuators = nominal.actuators();
    let settings = Plant::with_rule(args.rule).settings;
    let base = HandModel::model_o();
    let (mut redraws, mut refused) = (0, Vec::new());
    let (source, hands): (&'static str, Vec<PlantHand>) = if !args.hands.is_empty() {
        let mut hands = Vec::new();
        for path in &args.hands {
            let model = Arc::new(load_plant_hand("--hands", path, actuators)?);
            let plant = Plant {
                model: Arc::clone(&model),
                settings,
                ..Plant::nominal()
            };
            transfer::check_grasps_paper_objects(&plant).map_err(|e| {
                CliError::BadInput(format!(
                    "--hands {}: the hand cannot grasp the paper's objects under the {} rule: {e}",
                    path.display(),
                    args.rule.name()
                ))
            })?;
            hands.push(PlantHand {
                hand: MismatchedHand {
                    name: model.spec().name.clone(),
                    model,
                },
                file: Some(path.clone()),
            });
        }
        ("files", hands)
    } else if let Some(n) = args.mismatched {
        let drawn = transfer::mismatched_hands(&base, settings, n, args.seed)
            .map_err(|e| CliError::Failed(e.to_string()))?;
        redraws = drawn.redraws;
        let hands = drawn
            .hands
            .into_iter()
            .map(|hand| PlantHand { hand, file: None });
        ("mismatched", hands.collect())
    } else {
        let (hands, out) = transfer::single_factor_hands(&base, settings)
            .map_err(|e| CliError::Failed(e.to_string()))?;
        refused = out;
        for name in &refused {
            eprintln!("note: {name} cannot grasp the paper's objects: not run");
        }
        // The nominal hand first: the reference each factor's row is read against.
        let reference = MismatchedHand {
            name: base.spec().name.clone(),
            model: Arc::new(base.clone()),
        };
        let hands = std::iter::once(reference)
            .chain(hands)
            .map(|hand| PlantHand { hand, file: None });
        ("single_factor", hands.collect())
    };
    if !args.adapted.is_empty() && args.adapted.len() != hands.len() {
        return Err(CliError::BadInput(format!(
            "--adapted: {} maps for {} plant hands: give one adapted map per hand, in order",
            args.adapted.len(),
            hands.len()
        )));
    }
    let adapted = args
        .adapted
        .iter()
        .map(|p| {
            let m = load_map("--adapted", p)?;
            if m.actuators() != actuators {
                return Err(CliError::BadInput(format!(
                    "--adapted {}: the map commands {} actuators, the nominal map {actuators}",
                    p.display(),
                    m.actuators()
                )));
            }
            Ok(m)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let map_info = nominal.info().clone();
    if map_info.rule.is_some_and(|r| r != args.rule) {
        eprintln!(
            "warning: the map was trained under the {} rule, the plants run under the {} rule",
            map_info.rule.map_or("unknown", |r| r.name()),
            args.rule.name()
        );
    }

    let cases: Vec<TransferCase<'_>> = hands
        .iter()
        .enumerate()
        .map(|(i, h)| {
            let mut maps = vec![("nominal".to_owned(), MapKind::Learned(&nominal))];
            if let Some(m) = adapted.get(i) {
                maps.push(("adapted".to_owned(), MapKind::Learned(m)));
            }
            TransferCase {
                plant: Plant {
                    model: Arc::clone(&h.hand.model),
                    settings,
                    ..Plant::nominal()
                },
                maps,
            }
        })
        .collect();
    let params = TransferParams::new(args.waypoints, args.waypoint_seed);
    let total = cases.len();
    let rows = transfer::transfer(&cases, &params, &|i| {
        eprintln!("transfer: plant {} of {total} done", i + 1);
    })
    .map_err(|e| CliError::Failed(e.to_string()))?;

    let command = std::iter::once("dexmanip".to_owned())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ");
    let rows: Vec<RowJson> = rows
        .into_iter()
        .zip(&hands)
        .enumerate()
        .map(|(i, (row, h))| {
            let target = row.scores[0].target();
            RowJson {
                plant_file: h.file.as_ref().map(|p| p.display().to_string()),
                map_hand: map_info.hand.clone(),
                hand_mismatch: map_info.hand.as_ref() != Some(&row.plant_hand),
                plant_model: h.hand.model.spec().clone(),
                adapted_file: args.adapted.get(i).map(|p| p.display().to_string()),
                row,
                nominal_target: target,
                nominal_target_met: target.met(),
            }
        })
        .collect();
    let json = TransferJson {
        command,
        map_file: args.map.display().to_string(),
        map_hand: map_info.hand.clone(),
        map_rule: map_info.rule,
        plant_rule: args.rule,
        hands: source,
        hands_seed: (source == "mismatched").then_some(args.seed),
        redraws,
        refused_hands: refused,
        adapted_files: args
            .adapted
            .iter()
            .map(|p| p.display().to_string())
            .collect(),
        waypoints_per_object: args.waypoints,
        waypoint_seed: args.waypoint_seed,
        budget: transfer::TRANSFER_BUDGET,
        nominal_target_met: rows.iter().filter(|r| r.nominal_target_met).count(),
        plants: rows.len(),
        rows,
    };
    let md = markdown(&json);
    println!("{md}");
    let text = serde_json::to_string_pretty(&json).map_err(|e| CliError::Failed(e.to_string()))?;
    write_atomically(&args.out_json, text.as_bytes())?;
    write_atomically(&args.out_md, md.as_bytes())?;
    Ok(())
}

/// The table of `docs/transfer.md`: one line per plant and map, and the target's tally.
fn markdown(j: &TransferJson) -> String {
    let mut s = String::new();
    let yes = |b: bool| if b { "yes" } else { "**no**" };
    let _ = writeln!(
        s,
        "Made by `{}` (map trained on {} under the {} rule; plants under the {} rule; Table I: \
         {} waypoints per object, {} iterations).\n",
        j.command,
        j.map_hand.as_deref().unwrap_or("an unrecorded hand"),
        j.map_rule.map_or("unrecorded", |r| r.name()),
        j.plant_rule.name(),
        j.waypoints_per_object,
        j.budget
    );
    let _ = writeln!(
        s,
        "| plant hand | map | Table I completed | of oracle | A–E all reached | A–E error (mm) | C reached | first target |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for r in &j.rows {
        for (k, sc) in r.row.scores.iter().enumerate() {
            let hand = if k == 0 {
                r.row.plant_hand.as_str()
            } else {
                ""
            };
            let of = sc
                .of_oracle
                .map_or("—".to_owned(), |x| format!("{:.0} %", 100.0 * x));
            let reached: usize = sc.letters.iter().map(|l| l.waypoints_reached).sum();
            let n: usize = sc.letters.iter().map(|l| l.waypoints).sum();
            let target = if sc.map == "oracle" {
                String::new()
            } else {
                let t = sc.target();
                if t.met() {
                    "met".to_owned()
                } else {
                    let mut why = Vec::new();
                    if !t.letters_reached {
                        why.push("A–E missed");
                    }
                    if !t.letter_error {
                        why.push("error");
                    }
                    if !t.of_oracle {
                        why.push("Table I");
                    }
                    format!("**not met** ({})", why.join(", "))
                }
            };
            let _ = writeln!(
                s,
                "| {hand} | {} | {}/{} ({:.1} %) | {of} | {} ({reached}/{n}) | {:.2} | {} | {target} |",
                sc.map,
                sc.table_one_completed,
                sc.table_one_waypoints,
                sc.table_one_percent,
                yes(sc.letters_all_reached),
                sc.letters_error_mean * 1e3,
                yes(sc.contact_change_reached),
            );
        }
    }
    let _ = writeln!(
        s,
        "\nFirst target (nominal map: A–E all reached, mean error ≤ {} mm, Table I ≥ {:.0} % of \
         the oracle's): met on {} of {} plants.",
        transfer::TARGET_LETTER_ERROR * 1e3,
        transfer::TARGET_OF_ORACLE * 100.0,
        j.nominal_target_met,
        j.plants
    );
    if j.redraws > 0 {
        let _ = writeln!(
            s,
            "\n{} draws were refused (not a hand able to grasp the paper's objects) and drawn again.",
            j.redraws
        );
    }
    if !j.refused_hands.is_empty() {
        let _ = writeln!(
            s,
            "\nNot run (cannot grasp the paper's objects): {}.",
            j.refused_hands.join("; ")
        );
    }
    s
}
