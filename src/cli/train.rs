//! `dexmanip train`: the learned map h: (X, Ẋ, T) → ȧ fitted on collected pairs, with its k-fold
//! and held-back R², and beside it the feasibility model (whether a step keeps the grasp) when
//! the pairs carry their rejected steps, with its held-back accuracy and ROC AUC.

use std::path::PathBuf;

use forest::ForestParams;
use pom_control::{FeasibilityModel, FeasibilityParams, LearnedMap};
use underactuated_energy::ValidityRule;

use super::CliError;
use super::args::parse_rule;
use super::progress::TreeBar;
use crate::output::{check_outputs, save_atomically};

/// Arguments of `dexmanip train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// Pairs collected by `dexmanip collect` (or `--pairs`).
    #[arg(required_unless_present = "pairs_flag", conflicts_with = "pairs_flag")]
    pub pairs: Option<PathBuf>,
    /// The same as the positional PAIRS.
    #[arg(long = "pairs", value_name = "SIM")]
    pub pairs_flag: Option<PathBuf>,
    /// Pairs observed on a hand (`dexmanip pairs`) to train on beside the simulated ones: the
    /// map adapted to that hand (docs/transfer.md).
    #[arg(long)]
    pub real: Option<PathBuf>,
    /// How many times each observed pair counts beside a simulated one (its row is copied;
    /// docs/transfer.md).
    #[arg(long, requires = "real", default_value_t = pom_control::DEFAULT_REAL_WEIGHT)]
    pub real_weight: usize,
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
    /// Do not train the feasibility model (trained by default when the pairs carry the steps
    /// their collection lost, as `dexmanip collect` writes them).
    #[arg(long)]
    pub no_feasibility: bool,
    /// Trees of the feasibility model (small: a planner asks it hundreds of times per
    /// iteration).
    #[arg(long, default_value_t = 40)]
    pub feasibility_trees: usize,
    /// Maximum depth of the feasibility model's trees.
    #[arg(long, default_value_t = 20)]
    pub feasibility_depth: usize,
}

/// Runs `dexmanip train`.
///
/// # Errors
/// [`CliError::BadInput`] for an unreadable pairs file or bad parameters.
pub fn train(args: &TrainArgs) -> Result<(), CliError> {
    let Some(sim_path) = args.pairs.as_ref().or(args.pairs_flag.as_ref()) else {
        return Err(CliError::BadInput(
            "the simulated pairs are needed: PAIRS or --pairs".into(),
        ));
    };
    let mut inputs = vec![("PAIRS", sim_path.as_path())];
    inputs.extend(args.holdout.iter().map(|h| ("--holdout", h.as_path())));
    inputs.extend(args.real.iter().map(|h| ("--real", h.as_path())));
    check_outputs(&inputs, &[("--out", &args.out)])?;
    let real = match &args.real {
        Some(path) => Some(load_real(path)?),
        None => None,
    };
    let holdout = match &args.holdout {
        Some(path) => Some(underactuated_energy::Pairs::load(path).map_err(|e| {
            CliError::BadInput(format!("cannot read --holdout {}: {e}", path.display()))
        })?),
        None => None,
    };
    let pairs = underactuated_energy::Pairs::load(sim_path).map_err(|e| {
        CliError::BadInput(format!("cannot read pairs {}: {e}", sim_path.display()))
    })?;
    if pairs.observed().is_some() {
        return Err(CliError::BadInput(format!(
            "{} holds pairs observed on a hand (`dexmanip pairs`): give them as --real beside \
             the simulated pairs",
            sim_path.display()
        )));
    }
    let recorded = pairs.provenance().map(|p| p.rule);
    match (recorded, args.rule) {
        (Some(have), Some(want)) if have != want => {
            return Err(CliError::BadInput(format!(
                "{} was collected under the {} rule, not the {} rule asked for by --rule",
                sim_path.display(),
                have,
                want
            )));
        }
        (None, None) => eprintln!(
            "warning: {} does not record its validity rule (a dataset from before rules were \
             recorded); the map will not record one either (name it with --rule)",
            sim_path.display()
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
    feasibility_params(args)
        .check()
        .map_err(|e| CliError::BadInput(format!("feasibility model: {e}")))?;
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
    let map = match &real {
        Some(real) => {
            LearnedMap::train_adapted_observed(&pairs, real, args.real_weight, &params, &watch)
                .map_err(adapt_error)
        }
        None => LearnedMap::train_on_pairs_observed(&pairs, &params, &watch)
            .map_err(super::forest::learned_error),
    };
    bar.finish();
    let mut map = map?;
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
    if let Some(model) = feasibility(args, sim_path, &pairs)? {
        map = map.with_feasibility(model);
    }
    if recorded.is_none() {
        map = map.with_rule(args.rule);
    }
    if let Some(rule) = map.info().rule {
        println!("rule: {rule}");
    }
    print_adapted(&map);
    save_atomically(&args.out, |p| map.save(p))?;
    println!(
        "trained on {} pairs in {:.2} s, written to {}",
        map.info().pairs,
        start.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(())
}

/// Reads observed pairs (`--real`), repeating the warning they record.
pub(crate) fn load_real(path: &std::path::Path) -> Result<underactuated_energy::Pairs, CliError> {
    let real = underactuated_energy::Pairs::load(path)
        .map_err(|e| CliError::BadInput(format!("cannot read --real {}: {e}", path.display())))?;
    if let Some(w) = real.observed().and_then(|o| o.warning.as_ref()) {
        eprintln!("WARNING: {}: {w}", path.display());
    }
    Ok(real)
}

/// An adaptation's error for the command line: an interrupted fit exits 130, the rest is bad
/// input (exit 2).
pub(crate) fn adapt_error(e: pom_control::AdaptError) -> CliError {
    match e {
        pom_control::AdaptError::Learned(e) => super::forest::learned_error(e),
        e => CliError::BadInput(format!("--real: {e}")),
    }
}

/// Prints what an adapted map was trained on.
pub(crate) fn print_adapted(map: &LearnedMap) {
    if let Some(a) = &map.info().adapted {
        println!(
            "adapted: {} simulated pairs and {} observed pairs (each counted {} times) from {} \
             log(s) of {}",
            a.sim_pairs,
            a.real_pairs,
            a.real_weight,
            a.logs.len(),
            a.hands.join(", ")
        );
        if let Some(w) = &a.warning {
            eprintln!("WARNING: the observed pairs say: {w}");
        }
    }
}

fn feasibility_params(args: &TrainArgs) -> FeasibilityParams {
    FeasibilityParams::new()
        .trees(args.feasibility_trees)
        .max_depth(args.feasibility_depth)
        .seed(args.seed)
}

/// Trains the feasibility model when the pairs carry rejected steps and it is not skipped,
/// printing its held-back scores.
fn feasibility(
    args: &TrainArgs,
    path: &std::path::Path,
    pairs: &underactuated_energy::Pairs,
) -> Result<Option<FeasibilityModel>, CliError> {
    if args.no_feasibility {
        return Ok(None);
    }
    if pairs.rejected_steps().is_none() {
        println!(
            "feasibility model: none ({} carries no rejected steps: collect the pairs again with \
             this version of `dexmanip collect` to get one)",
            path.display()
        );
        return Ok(None);
    }
    let params = feasibility_params(args);
    let start = std::time::Instant::now();
    let bar = TreeBar::new(args.quiet, args.feasibility_trees, "feasibility");
    let watch = super::forest::Stoppable::new(&bar)?;
    let model = FeasibilityModel::train_observed(pairs, &params, &watch);
    bar.finish();
    let model = model.map_err(|e| match e {
        pom_control::FeasibilityError::Forest(e) => super::forest::bad(e),
        e => CliError::BadInput(format!("feasibility model: {e}")),
    })?;
    watch.check()?;
    print_feasibility(model.report(), start.elapsed().as_secs_f64());
    Ok(Some(model))
}

fn print_feasibility(r: &pom_control::FeasibilityReport, seconds: f64) {
    println!(
        "feasibility model: {} trees of depth ≤ {} on {} steps ({} kept, {} lost: {}), fitted in {:.2} s",
        r.trees,
        r.max_depth,
        r.survived + r.rejected,
        r.survived,
        r.rejected,
        r.kept_by_reason,
        seconds
    );
    let auc = r
        .roc_auc
        .map_or_else(|| "undefined (one class)".to_owned(), |a| format!("{a:.4}"));
    let accuracy = r.accuracy.map_or_else(
        || "undefined (nothing held back)".to_owned(),
        |a| format!("{a:.4}"),
    );
    println!(
        "feasibility held back ({} steps of {} triangles, {} lost): accuracy {accuracy}, ROC AUC {auc}",
        r.held_back_rows, r.held_back_triangles, r.held_back_rejected
    );
    if r.boundary_survived + r.boundary_lost > 0 {
        let fmt = |v: Option<f64>| v.map_or_else(|| "undefined".to_owned(), |a| format!("{a:.4}"));
        println!(
            "feasibility boundary walks: trained on {} steps ({} lost: {}); held back {}: accuracy {}, ROC AUC {}",
            r.boundary_survived + r.boundary_lost,
            r.boundary_lost,
            r.boundary_lost_by_reason,
            r.held_back_boundary_rows,
            fmt(r.boundary_accuracy),
            fmt(r.boundary_roc_auc)
        );
    }
}

/// Arguments of `dexmanip refit`.
#[derive(Debug, clap::Args)]
pub struct RefitArgs {
    /// The map to adapt (`dexmanip train`).
    pub map: PathBuf,
    /// Pairs observed on the hand (`dexmanip pairs`).
    pub real: PathBuf,
    /// The simulated pairs the map was trained on (a map file holds no training rows; their
    /// count, hand and rule are checked against the map's header).
    #[arg(long = "pairs", value_name = "SIM")]
    pub pairs: PathBuf,
    /// Where to write the adapted map.
    #[arg(long)]
    pub out: PathBuf,
    /// How many times each observed pair counts beside a simulated one (docs/transfer.md).
    #[arg(long, default_value_t = pom_control::DEFAULT_REAL_WEIGHT)]
    pub real_weight: usize,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs `dexmanip refit`: the map retrained with its own forest parameters on its simulated
/// pairs and the observed ones, keeping its feasibility model.
///
/// # Errors
/// [`CliError::BadInput`] for unreadable files, simulated pairs that are not the map's, observed
/// pairs that are not observed or of another rule, a bad weight.
pub fn refit(args: &RefitArgs) -> Result<(), CliError> {
    check_outputs(
        &[
            ("MAP", args.map.as_path()),
            ("REAL", args.real.as_path()),
            ("--pairs", args.pairs.as_path()),
        ],
        &[("--out", &args.out)],
    )?;
    let map = LearnedMap::load(&args.map).map_err(|e| {
        CliError::BadInput(format!("cannot load the map {}: {e}", args.map.display()))
    })?;
    let sim = underactuated_energy::Pairs::load(&args.pairs).map_err(|e| {
        CliError::BadInput(format!("cannot read --pairs {}: {e}", args.pairs.display()))
    })?;
    let real = load_real(&args.real)?;
    let start = std::time::Instant::now();
    let trees = map.forest().n_trees();
    let bar = TreeBar::new(args.quiet, trees, "refit");
    let watch = super::forest::Stoppable::new(&bar)?;
    let adapted = map.refit(&sim, &real, args.real_weight, &watch);
    bar.finish();
    let adapted = adapted.map_err(adapt_error)?;
    watch.check()?;
    print_adapted(&adapted);
    save_atomically(&args.out, |p| adapted.save(p))?;
    println!(
        "refitted {} in {:.2} s ({} trees), written to {}",
        args.map.display(),
        start.elapsed().as_secs_f64(),
        trees,
        args.out.display()
    );
    Ok(())
}
