//! `dexmanip eval …`: the paper's experiments in simulation — Table I, robustness, step
//! honouring, sensitivity, the contact-change C and transfer to other hands (`transfer`).

use std::path::{Path, PathBuf};

use forest::ForestParams;
use pom_control::experiments::{self, LetterResult, TableOneParams};
use serde::Serialize;

use super::CliError;
use super::experiment::{MapArgs, check_json, load_map, write_json};
use super::map::{RunInfo, controller, run_info};
use super::tables::{print_letters, print_table_one};
use crate::output::check_outputs;

/// Table I's waypoints.
#[derive(Debug, clap::Args)]
pub struct TableArgs {
    /// Waypoints per object (paper: 500).
    #[arg(long, default_value_t = 500)]
    pub waypoints: usize,
    /// Seed of the waypoints (and of the tracker noise).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Skip the reachable bound (a flood fill of about 2 s per object).
    #[arg(long)]
    pub no_reachable: bool,
}

impl TableArgs {
    /// Table I's parameters: these waypoints with `map`'s options.
    fn params(&self, map: &MapArgs) -> Result<TableOneParams, CliError> {
        super::limits::check_waypoints(self.waypoints)?;
        let d = TableOneParams::default();
        Ok(TableOneParams {
            waypoints: self.waypoints,
            seed: self.seed,
            control: map.control(experiments::TABLE_ONE_SPEED)?,
            planner: map.planner.kind()?,
            reachable: if self.no_reachable { None } else { d.reachable },
            ..d
        })
    }
}

/// `dexmanip eval` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum EvalCommand {
    /// Table I (Sec. V-A): five objects, random waypoints, budgets of 100 and 300 iterations.
    Table1 {
        /// The map and output.
        #[command(flatten)]
        map: MapArgs,
        /// The waypoints.
        #[command(flatten)]
        table: TableArgs,
    },
    /// The map learned on the nominal model on plants with springs ±30 %, links ±3 % and
    /// tracker noise 0.3 mm: Table I completion at 300 iterations.
    Robustness {
        /// The map and output.
        #[command(flatten)]
        map: MapArgs,
        /// The waypoints.
        #[command(flatten)]
        table: TableArgs,
    },
    /// How the achieved POM step follows the requested one (median ratio over Table I's
    /// objects), for requests of 0.1–1.5 mm per iteration.
    Steps {
        /// The map and output.
        #[command(flatten)]
        map: MapArgs,
        /// The requests.
        #[command(flatten)]
        steps: StepArgs,
    },
    /// The sensitivity table of docs/fidelity.md: Table I with the learned map, the oracle and
    /// the reachable bound for each rule and each modelling choice changed alone.
    Sensitivity(SensitivityArgs),
    /// The letter C while the contacts change (Sec. V-C, Fig. 7A), and with the large, medium and
    /// small objects (Fig. 7B–D).
    ContactChange {
        /// The map and output.
        #[command(flatten)]
        map: MapArgs,
    },
    /// A map on hands it was not trained on: for each plant hand (files, mismatched draws or
    /// the single-factor hands) the nominal map, an adapted map and the oracle on the true hand
    /// — Table I at 300 iterations, A–E, the contact-change C (docs/transfer.md).
    Transfer(super::transfer::TransferArgs),
}

/// Arguments of `dexmanip eval steps`.
#[derive(Debug, clap::Args)]
pub struct StepArgs {
    /// Requested POM steps, mm per iteration.
    #[arg(long, value_delimiter = ',', default_values_t = [0.1, 0.25, 0.5, 1.0, 1.5])]
    pub requests_mm: Vec<f64>,
    /// Waypoints per Table I object, each approached from the start grasp.
    #[arg(long, default_value_t = 40)]
    pub waypoints: usize,
    /// Iterations per waypoint.
    #[arg(long, default_value_t = 20)]
    pub iterations: usize,
    /// Ask the forest the raw request instead of normalising it to the training step size
    /// (the map before step honouring, for comparison).
    #[arg(long)]
    pub raw: bool,
}

/// Arguments of `dexmanip eval sensitivity`.
#[derive(Debug, clap::Args)]
pub struct SensitivityArgs {
    /// Table I waypoints per object.
    #[arg(long, default_value_t = 500)]
    pub waypoints: usize,
    /// Pairs collected per configuration (58 per triangle, as the paper's 29,000 over 500).
    #[arg(long, default_value_t = 29_000)]
    pub pairs: usize,
    /// Trees of each configuration's forest (depth 30).
    #[arg(long, default_value_t = 200)]
    pub trees: usize,
    /// Seed of the collections, the forests and (plus one) the waypoints.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write the table as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// Runs `dexmanip eval …`.
///
/// # Errors
/// [`CliError::BadInput`] for a missing map, [`CliError::Failed`] if the simulation cannot start.
pub fn eval(cmd: &EvalCommand) -> Result<(), CliError> {
    let failed = |e: experiments::ExperimentError| CliError::Failed(e.to_string());
    match cmd {
        EvalCommand::Table1 { map, .. }
        | EvalCommand::Robustness { map, .. }
        | EvalCommand::Steps { map, .. }
        | EvalCommand::ContactChange { map, .. } => check_json(map)?,
        // Checks its own inputs and outputs.
        EvalCommand::Transfer(_) => {}
        EvalCommand::Sensitivity(args) => {
            let json: Vec<(&str, &Path)> =
                args.json.iter().map(|j| ("--json", j.as_path())).collect();
            check_outputs(&[], &json)?;
        }
    }
    match cmd {
        EvalCommand::Table1 { map, table } => {
            let learned = load_map(map)?;
            let plant = map.plant(&learned)?;
            let info =
                run_info(&learned, &plant, map.plant.as_deref()).planned(map.planner.planner);
            let params = table.params(map)?;
            let rows =
                experiments::table_one(&plant, controller(&learned), &params).map_err(failed)?;
            print_table_one(&rows);
            write_json(
                &map.json,
                &TableJson {
                    run: info,
                    objects: rows,
                },
            )
        }
        EvalCommand::Robustness { map, table } => {
            let learned = load_map(map)?;
            let plant = map.plant(&learned)?;
            let info =
                run_info(&learned, &plant, map.plant.as_deref()).planned(map.planner.planner);
            let params = table.params(map)?;
            let rows =
                experiments::robustness(&plant, controller(&learned), &params).map_err(failed)?;
            println!("| plant | completed in 300 iter. | % | drop (pp) |");
            println!("|---|---|---|---|");
            for r in &rows {
                println!(
                    "| {} | {}/{} | {:.1} | {:+.1} |",
                    r.plant, r.completed_300, r.waypoints, r.percent, r.drop_pp
                );
            }
            write_json(
                &map.json,
                &RobustnessJson {
                    run: info,
                    plants: rows,
                },
            )
        }
        EvalCommand::Sensitivity(args) => sensitivity(args),
        EvalCommand::Transfer(args) => super::transfer::run(args),
        EvalCommand::Steps { map, steps } => {
            // Step honouring measures the map's own step, greedy's by definition.
            if map.planner.planner != super::planner::PlannerName::Greedy {
                return Err(CliError::BadInput(
                    "eval steps measures how the map honours greedy's step: --planner does not \
                     apply"
                        .into(),
                ));
            }
            let learned = load_map(map)?.map(|m| m.normalise_steps(!steps.raw));
            let plant = map.plant(&learned)?;
            let info =
                run_info(&learned, &plant, map.plant.as_deref()).planned(map.planner.planner);
            if steps.waypoints == 0 || steps.iterations == 0 || steps.requests_mm.is_empty() {
                return Err(CliError::BadInput(
                    "--waypoints, --iterations and --requests-mm need at least one each".into(),
                ));
            }
            println!(
                "| requested (mm) | median achieved / requested | 10th–90th percentile | iterations | without the servo cap: median | 10th–90th |"
            );
            println!("|---|---|---|---|---|---|");
            let mut rows = Vec::new();
            for &mm in &steps.requests_mm {
                if !(mm.is_finite() && mm > 0.0 && mm <= 10.0) {
                    return Err(CliError::BadInput(format!(
                        "--requests-mm {mm}: each request must lie in (0, 10] mm"
                    )));
                }
                let run = |cap| {
                    experiments::step_honouring(
                        &plant,
                        controller(&learned),
                        mm / 1000.0,
                        steps.waypoints,
                        steps.iterations,
                        cap,
                    )
                    .map_err(failed)
                };
                let (r, free) = (run(true)?, run(false)?);
                println!(
                    "| {mm} | {:.3} | {:.3}–{:.3} | {} | {:.3} | {:.3}–{:.3} |",
                    r.median_ratio, r.p10, r.p90, r.samples, free.median_ratio, free.p10, free.p90
                );
                rows.push(StepsRow {
                    servo_cap: r,
                    map_alone: free,
                });
            }
            write_json(
                &map.json,
                &StepsJson {
                    run: info,
                    raw: steps.raw,
                    steps: rows,
                },
            )
        }
        EvalCommand::ContactChange { map } => {
            let learned = load_map(map)?;
            let plant = map.plant(&learned)?;
            let info =
                run_info(&learned, &plant, map.plant.as_deref()).planned(map.planner.planner);
            let params = map.writing_params()?;
            // Fig. 7A: the contacts change while the letter is written; Fig. 7B–D: the large,
            // medium and small objects, each with the POM 7.5 cm above the grasp frame.
            let mut cases = vec![ContactCase {
                case: "A: contacts change on one object".into(),
                result: experiments::contact_change_c(
                    &plant,
                    controller(&learned),
                    &params,
                    &mut (),
                )
                .map_err(failed)?,
            }];
            let rows = experiments::letter_c_on_each_object(&plant, controller(&learned), &params)
                .map_err(failed)?;
            for ((change, name), result) in experiments::CONTACT_CHANGES
                .iter()
                .zip(["B: large", "C: medium", "D: small"])
                .zip(rows)
            {
                let [a, b, c] = change.sides.map(|s| s * 100.0);
                cases.push(ContactCase {
                    case: format!("{name} object [{a:.1}, {b:.1}, {c:.1}] cm"),
                    result,
                });
            }
            for c in &cases {
                println!("Fig. 7{}", c.case);
                print_letters(std::slice::from_ref(&c.result));
            }
            write_json(&map.json, &ContactJson { run: info, cases })
        }
    }
}

#[derive(Debug, Serialize)]
struct TableJson {
    run: RunInfo,
    objects: Vec<experiments::TableOneRow>,
}

#[derive(Debug, Serialize)]
struct SensitivityJson {
    waypoints_per_object: usize,
    pairs: usize,
    trees: usize,
    seed: u64,
    rows: Vec<experiments::SensitivityRow>,
}

fn sensitivity(args: &SensitivityArgs) -> Result<(), CliError> {
    if args.waypoints == 0 || args.trees == 0 || args.pairs < 58 {
        return Err(CliError::BadInput(
            "--waypoints and --trees must be at least 1, --pairs at least 58 (one triangle)".into(),
        ));
    }
    super::limits::check_memory(
        "--pairs",
        args.pairs,
        super::limits::BYTES_PER_PAIR,
        "a pair",
    )?;
    super::limits::check_memory(
        "--waypoints",
        args.waypoints,
        super::limits::BYTES_PER_WAYPOINT,
        "a waypoint",
    )?;
    let cases = experiments::sensitivity_cases().map_err(|e| CliError::Failed(e.to_string()))?;
    let forest = ForestParams::paper().n_trees(args.trees).seed(args.seed);
    let pct = |n: usize, of: usize| 100.0 * n as f64 / of.max(1) as f64;
    println!(
        "| configuration | speed (mm/it.) | learned 100 / 300 it. | oracle 100 / 300 it. | reachable bound |"
    );
    println!("|---|---|---|---|---|");
    println!("| the paper (Table I) | — | 1427 / 2088 of 2500 (57.1 / 83.5 %) | — | — |");
    let mut rows = Vec::new();
    for case in &cases {
        let r = experiments::sensitivity_row(case, args.pairs, &forest, args.waypoints, args.seed)
            .map_err(|e| CliError::Failed(format!("{}: {e}", case.label)))?;
        println!(
            "| {} | {} | {} / {} of {} ({:.1} / {:.1} %) | {} / {} ({:.1} / {:.1} %) | {} ({:.1} %) |",
            r.label,
            r.speed * 1000.0,
            r.learned[0],
            r.learned[1],
            r.waypoints,
            pct(r.learned[0], r.waypoints),
            pct(r.learned[1], r.waypoints),
            r.model[0],
            r.model[1],
            pct(r.model[0], r.waypoints),
            pct(r.model[1], r.waypoints),
            r.reachable,
            pct(r.reachable, r.waypoints),
        );
        rows.push(r);
    }
    write_json(
        &args.json,
        &SensitivityJson {
            waypoints_per_object: args.waypoints,
            pairs: args.pairs,
            trees: args.trees,
            seed: args.seed,
            rows,
        },
    )
}

#[derive(Debug, Serialize)]
struct StepsRow {
    servo_cap: experiments::StepHonouring,
    map_alone: experiments::StepHonouring,
}

#[derive(Debug, Serialize)]
struct StepsJson {
    run: RunInfo,
    raw: bool,
    steps: Vec<StepsRow>,
}

#[derive(Debug, Serialize)]
struct ContactCase {
    case: String,
    result: LetterResult,
}

#[derive(Debug, Serialize)]
struct ContactJson {
    run: RunInfo,
    cases: Vec<ContactCase>,
}

#[derive(Debug, Serialize)]
struct RobustnessJson {
    run: RunInfo,
    plants: Vec<experiments::RobustnessRow>,
}
