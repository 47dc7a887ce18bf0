//! `dexmanip train`, `dexmanip eval …` and `dexmanip write`: the learned map and the paper's
//! experiments in simulation.

use std::path::{Path, PathBuf};

use forest::ForestParams;
use pom_control::experiments::{
    self, LetterResult, MapKind, Plant, TABLE_ONE, TableOneParams, WritingParams,
};
use pom_control::{ControllerParams, LearnedMap};
use serde::Serialize;
use underactuated_energy::ValidityRule;

use super::CliError;
use super::progress::TreeBar;
use crate::output::{check_outputs, save_atomically, write_atomically};

/// Arguments of `dexmanip train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// Pairs collected by `dexmanip collect`.
    pub pairs: PathBuf,
    /// Where to write the learned map.
    #[arg(long)]
    pub out: PathBuf,
    /// Trees (paper: 200).
    #[arg(long, default_value_t = 200)]
    pub trees: usize,
    /// Maximum depth (paper: 30; 0: unlimited, as for `forest fit`).
    #[arg(long, default_value_t = 30)]
    pub depth: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Folds of the cross-validation (paper: 5; 0 skips it).
    #[arg(long, default_value_t = 5)]
    pub cv: usize,
    /// The validity rule the pairs must have been collected under (refused otherwise); for a
    /// dataset that does not record one, the rule to record in the map.
    #[arg(long, value_parser = parse_rule)]
    pub rule: Option<ValidityRule>,
    /// Bootstrap draws per tree, scikit-learn's `max_samples`: a count or a fraction of the
    /// pairs in (0, 1] (as `forest fit`); default: as many as pairs.
    #[arg(long, value_parser = super::forest::parse_max_samples)]
    pub max_samples: Option<forest::MaxSamples>,
    /// The most leaves per tree, scikit-learn's `max_leaf_nodes` (as `forest fit`); default:
    /// unlimited.
    #[arg(long)]
    pub max_leaf_nodes: Option<usize>,
    /// No progress bars (drawn on stderr, and only when stderr is a terminal).
    #[arg(long)]
    pub quiet: bool,
    /// Held-back pairs (another `dexmanip collect`, e.g. another seed) to report the forest's
    /// test R² on.
    #[arg(long)]
    pub holdout: Option<PathBuf>,
}

/// Which map closes the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ControllerChoice {
    /// The learned forest (`--map`).
    Learned,
    /// The energy model's exact map (an oracle upper bound).
    Model,
}

/// Options shared by the experiments.
#[derive(Debug, clap::Args)]
pub struct MapArgs {
    /// The learned map (`dexmanip train`); needed with `--controller learned`.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// Which map closes the loop.
    #[arg(long, value_enum, default_value_t = ControllerChoice::Learned)]
    pub controller: ControllerChoice,
    /// Write the results as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Length of the Cartesian velocity reference far from the goal, mm per iteration (default:
    /// the protocol's: 0.25 for Table I and the robustness runs, 1 for the letters).
    #[arg(long)]
    pub speed_mm: Option<f64>,
    /// Friction coefficient μ of the simulated plant's fingertips (default: the energy model's).
    #[arg(long)]
    pub friction: Option<f64>,
    /// Stop just inside the threshold d instead of aiming the last step at the goal itself.
    #[arg(long)]
    pub no_land: bool,
    /// The simulated plant's validity rule: `paper` (Eq. 9 as written: force closure when the
    /// grasp is formed, no joint stops) or `physical` (joint stops, force checks every step).
    #[arg(long, default_value = "paper", value_parser = parse_rule)]
    pub rule: ValidityRule,
}

/// Parses `--rule`.
pub(crate) fn parse_rule(s: &str) -> Result<ValidityRule, String> {
    s.parse()
        .map_err(|e: underactuated_energy::EnergyError| e.to_string())
}

impl MapArgs {
    fn table_params(&self, table: &TableArgs) -> Result<TableOneParams, CliError> {
        super::limits::check_waypoints(table.waypoints)?;
        let d = TableOneParams::default();
        Ok(TableOneParams {
            waypoints: table.waypoints,
            seed: table.seed,
            control: self.control(experiments::TABLE_ONE_SPEED)?,
            reachable: if table.no_reachable {
                None
            } else {
                d.reachable
            },
            ..d
        })
    }

    fn writing_params(&self) -> Result<WritingParams, CliError> {
        let d = WritingParams::default();
        Ok(WritingParams {
            control: self.control(d.control.speed)?,
            ..d
        })
    }

    fn plant(&self) -> Result<Plant, CliError> {
        let mut plant = Plant::with_rule(self.rule);
        if let Some(mu) = self.friction {
            if !(mu.is_finite() && mu > 0.0) {
                return Err(CliError::BadInput(format!(
                    "--friction {mu}: μ must be finite and > 0"
                )));
            }
            plant.settings.validity = plant.settings.validity.friction(mu);
        }
        Ok(plant)
    }

    fn control(&self, default_speed: f64) -> Result<ControllerParams, CliError> {
        let speed = self.speed_mm.map_or(default_speed, |mm| mm / 1000.0);
        let p = ControllerParams::new().speed(speed).land(!self.no_land);
        p.validate()
            .map_err(|e| CliError::BadInput(format!("--speed-mm: {e}")))?;
        Ok(p)
    }
}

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

/// Arguments of `dexmanip write`.
#[derive(Debug, clap::Args)]
pub struct WriteArgs {
    /// The capital letters to write (A–Z).
    pub text: String,
    /// The map and output.
    #[command(flatten)]
    pub map: MapArgs,
    /// What Alg. 1 observes: `ideal` (the simulation's state) or `vision` (four rendered cameras
    /// read back by tag-tracker; see docs/tracking.md).
    #[arg(long, value_enum, default_value_t = TrackerChoice::Ideal)]
    pub tracker: TrackerChoice,
    /// Seed of the rendered cameras' noise (`--tracker vision`).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// The tracker of `dexmanip write`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TrackerChoice {
    /// The simulation's own state (`SimTracker`).
    Ideal,
    /// The four-camera AprilTag rig, rendered and read back (`tag_tracker::VisionTracker`).
    Vision,
}

fn load_map(args: &MapArgs) -> Result<Option<LearnedMap>, CliError> {
    load_learned(args.controller, &args.map)
}

/// The learned map of `--map` for `--controller learned` (`None` for the model map).
pub(crate) fn load_learned(
    controller: ControllerChoice,
    map: &Option<PathBuf>,
) -> Result<Option<LearnedMap>, CliError> {
    match (controller, map) {
        (ControllerChoice::Model, _) => Ok(None),
        (ControllerChoice::Learned, Some(path)) => LearnedMap::load(path).map(Some).map_err(|e| {
            CliError::BadInput(format!("cannot load the map {}: {e}", path.display()))
        }),
        (ControllerChoice::Learned, None) => Err(CliError::BadInput(
            "--controller learned needs --map map.bin (from `dexmanip train`)".into(),
        )),
    }
}

fn controller(map: &Option<LearnedMap>) -> MapKind<'_> {
    map.as_ref().map_or(MapKind::Exact, MapKind::Learned)
}

fn write_json(path: &Option<PathBuf>, value: &impl Serialize) -> Result<(), CliError> {
    let Some(path) = path else { return Ok(()) };
    let text = serde_json::to_string_pretty(value).map_err(|e| CliError::Failed(e.to_string()))?;
    Ok(write_atomically(path, text.as_bytes())?)
}

/// Checks `--json` against `--map` and its directory, before any work.
fn check_json(args: &MapArgs) -> Result<(), CliError> {
    let inputs: Vec<(&str, &Path)> = args.map.iter().map(|m| ("--map", m.as_path())).collect();
    let outputs: Vec<(&str, &Path)> = args.json.iter().map(|j| ("--json", j.as_path())).collect();
    Ok(check_outputs(&inputs, &outputs)?)
}

/// Runs `dexmanip train`.
///
/// # Errors
/// [`CliError::BadInput`] for an unreadable pairs file or bad parameters.
pub fn train(args: &TrainArgs) -> Result<(), CliError> {
    let mut inputs = vec![("PAIRS", args.pairs.as_path())];
    inputs.extend(args.holdout.iter().map(|h| ("--holdout", h.as_path())));
    check_outputs(&inputs, &[("--out", &args.out)])?;
    let holdout = match &args.holdout {
        Some(path) => Some(underactuated_energy::Pairs::load(path).map_err(|e| {
            CliError::BadInput(format!("cannot read --holdout {}: {e}", path.display()))
        })?),
        None => None,
    };
    let pairs = underactuated_energy::Pairs::load(&args.pairs).map_err(|e| {
        CliError::BadInput(format!("cannot read pairs {}: {e}", args.pairs.display()))
    })?;
    let recorded = pairs.provenance().map(|p| p.rule);
    match (recorded, args.rule) {
        (Some(have), Some(want)) if have != want => {
            return Err(CliError::BadInput(format!(
                "{} was collected under the {} rule, not the {} rule asked for by --rule",
                args.pairs.display(),
                have,
                want
            )));
        }
        (None, None) => eprintln!(
            "warning: {} does not record its validity rule (a dataset from before rules were \
             recorded); the map will not record one either (name it with --rule)",
            args.pairs.display()
        ),
        _ => {}
    }
    let params = ForestParams::new()
        .n_trees(args.trees)
        .max_depth((args.depth > 0).then_some(args.depth))
        .seed(args.seed)
        .max_samples(args.max_samples)
        .max_leaf_nodes(args.max_leaf_nodes);
    if let Err(e) = params.check_ref() {
        return Err(CliError::BadInput(e.to_string()));
    }
    if args.cv > 0 {
        let features = pairs.feature_matrix().to_vec();
        let targets = pairs.target_matrix().to_vec();
        let bar = TreeBar::new(
            args.quiet,
            args.cv * args.trees,
            &format!("{}-fold CV", args.cv),
        );
        let watch = super::forest::Stoppable::new(&bar)?;
        let cv = LearnedMap::cross_validate_observed(
            features, targets, &params, args.cv, args.seed, &watch,
        );
        bar.finish();
        let cv = cv.map_err(super::forest::learned_error)?;
        println!(
            "{}-fold cross-validated R²: {:.4} (paper: 0.965)",
            args.cv, cv.mean.mean
        );
    }
    let start = std::time::Instant::now();
    let bar = TreeBar::new(args.quiet, args.trees, "fit");
    let watch = super::forest::Stoppable::new(&bar)?;
    let map = LearnedMap::train_on_pairs_observed(&pairs, &params, &watch);
    bar.finish();
    let mut map = map.map_err(super::forest::learned_error)?;
    watch.check()?;
    let forest = map.forest();
    println!(
        "forest: {} trees, {} leaves, {:.1} MiB in memory, fitted in {:.2} s",
        forest.n_trees(),
        forest.n_leaves(),
        forest.memory_bytes() as f64 / 1_048_576.0,
        start.elapsed().as_secs_f64()
    );
    if let Some(test) = &holdout {
        let r2 = forest::Matrix::new(
            test.len(),
            grasp_frame::FEATURE_COUNT,
            test.feature_matrix().to_vec(),
        )
        .and_then(|x| forest.predict_par(&x))
        .and_then(|p| {
            forest::Matrix::new(test.len(), 3, test.target_matrix().to_vec())
                .and_then(|y| forest::r2_score(&y, &p))
        })
        .map_err(|e| CliError::BadInput(format!("--holdout: {e}")))?;
        println!(
            "held-back R² on {} pairs: {:.4} (per actuator {:.4} {:.4} {:.4})",
            test.len(),
            r2.mean,
            r2.per_output[0],
            r2.per_output[1],
            r2.per_output[2]
        );
    }
    if recorded.is_none() {
        map = map.with_rule(args.rule);
    }
    if let Some(rule) = map.info().rule {
        println!("rule: {rule}");
    }
    save_atomically(&args.out, |p| map.save(p))?;
    println!(
        "trained on {} pairs in {:.2} s, written to {}",
        pairs.len(),
        start.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(())
}

#[derive(Debug, Serialize)]
struct TableJson {
    run: RunInfo,
    objects: Vec<experiments::TableOneRow>,
}

/// What every experiment's JSON says of its run: the plant's rule and the map's.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct RunInfo {
    /// The simulated plant's validity rule.
    pub(crate) plant_rule: ValidityRule,
    /// `learned` or `model`.
    pub(crate) controller: &'static str,
    /// The rule the learned map's pairs were collected under (`None`: the model map, or a map
    /// file that does not record it).
    pub(crate) map_rule: Option<ValidityRule>,
    /// The hand the learned map was trained on, when recorded.
    pub(crate) map_hand: Option<String>,
    /// True when the map was trained under another rule than the plant's.
    pub(crate) rule_mismatch: bool,
    /// The simulated plant's hand.
    pub(crate) plant_hand: String,
    /// True when the map was trained on another hand than the plant's.
    pub(crate) hand_mismatch: bool,
}

/// The run's [`RunInfo`]; warns loudly on stderr when the map's rule is not the plant's.
pub(crate) fn run_info(map: &Option<LearnedMap>, plant_rule: ValidityRule) -> RunInfo {
    let info = map.as_ref().map(|m| m.info().clone()).unwrap_or_default();
    let rule_mismatch = info.rule.is_some_and(|r| r != plant_rule);
    // `eval` and `write` simulate the built-in Model O.
    let plant_hand = Plant::nominal().model.spec().name.clone();
    let hand_mismatch = info.hand.as_ref().is_some_and(|h| *h != plant_hand);
    if hand_mismatch {
        eprintln!(
            "warning: the map was trained on pairs of the hand {:?}, but the plant is the \
             built-in {plant_hand}: its figures say nothing of either hand",
            info.hand.as_deref().unwrap_or_default()
        );
    }
    if rule_mismatch {
        eprintln!(
            "warning: the map was trained on pairs collected under the {} rule, but the plant \
             runs under the {} rule: its figures are not those of either rule",
            info.rule.map_or("unknown", |r| r.name()),
            plant_rule.name()
        );
    } else if map.is_some() && info.rule.is_none() {
        eprintln!(
            "warning: the map file does not record the rule its pairs were collected under \
             (a map from before rules were recorded); the plant runs under the {} rule",
            plant_rule.name()
        );
    }
    RunInfo {
        plant_rule,
        controller: if map.is_some() { "learned" } else { "model" },
        map_rule: info.rule,
        map_hand: info.hand,
        rule_mismatch,
        plant_hand,
        hand_mismatch,
    }
}

/// Prints our Table I beside the paper's, with the near misses and the reachable bound.
fn print_table_one(rows: &[experiments::TableOneRow]) {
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
        EvalCommand::Sensitivity(args) => {
            let json: Vec<(&str, &Path)> =
                args.json.iter().map(|j| ("--json", j.as_path())).collect();
            check_outputs(&[], &json)?;
        }
    }
    match cmd {
        EvalCommand::Table1 { map, table } => {
            let learned = load_map(map)?;
            let info = run_info(&learned, map.rule);
            let params = map.table_params(table)?;
            let rows = experiments::table_one(&map.plant()?, controller(&learned), &params)
                .map_err(failed)?;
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
            let info = run_info(&learned, map.rule);
            let params = map.table_params(table)?;
            let rows = experiments::robustness(&map.plant()?, controller(&learned), &params)
                .map_err(failed)?;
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
        EvalCommand::Steps { map, steps } => {
            let learned = load_map(map)?.map(|m| m.normalise_steps(!steps.raw));
            let info = run_info(&learned, map.rule);
            if steps.waypoints == 0 || steps.iterations == 0 || steps.requests_mm.is_empty() {
                return Err(CliError::BadInput(
                    "--waypoints, --iterations and --requests-mm need at least one each".into(),
                ));
            }
            let plant = map.plant()?;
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
            let info = run_info(&learned, map.rule);
            let params = map.writing_params()?;
            let plant = map.plant()?;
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
            for (change, name) in
                experiments::CONTACT_CHANGES
                    .iter()
                    .zip(["B: large", "C: medium", "D: small"])
            {
                let object = experiments::triangle(change.sides)
                    .map_err(|e| failed(experiments::ExperimentError::from(e)))?;
                let result = experiments::write_letter(
                    'C',
                    &object,
                    experiments::WRITING_POM_HEIGHT,
                    &plant,
                    controller(&learned),
                    &params,
                    &mut (),
                )
                .map_err(failed)?;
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

#[derive(Debug, Serialize)]
struct LettersJson {
    run: RunInfo,
    letters: Vec<LetterResult>,
}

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

/// Runs `dexmanip write`.
///
/// # Errors
/// [`CliError::BadInput`] for a character outside A–Z or a missing map.
pub fn write(args: &WriteArgs) -> Result<(), CliError> {
    if args.text.trim().is_empty() {
        return Err(CliError::BadInput(
            "nothing to write: give at least one letter A–Z".into(),
        ));
    }
    if let Some(c) = args
        .text
        .chars()
        .find(|c| !c.is_ascii_alphabetic() && !c.is_whitespace())
    {
        return Err(CliError::BadInput(format!(
            "cannot write {c:?}: letters are A–Z"
        )));
    }
    check_json(&args.map)?;
    let learned = load_map(&args.map)?;
    let info = run_info(&learned, args.map.rule);
    let params = args.map.writing_params()?;
    let letters = match args.tracker {
        TrackerChoice::Ideal => experiments::write_text(
            &args.text,
            &args.map.plant()?,
            controller(&learned),
            &params,
            &mut (),
        )
        .map_err(|e| CliError::Failed(e.to_string()))?,
        TrackerChoice::Vision => crate::vision::write_text_vision(
            &args.text,
            &args.map.plant()?,
            learned.as_ref(),
            &params,
            args.seed,
        )
        .map_err(|e| CliError::Failed(e.to_string()))?,
    };
    print_letters(&letters);
    write_json(&args.map.json, &LettersJson { run: info, letters })
}
