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
    if let Some(model) = feasibility(args, &pairs)? {
        map = map.with_feasibility(model);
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
    pairs: &underactuated_energy::Pairs,
) -> Result<Option<FeasibilityModel>, CliError> {
    if args.no_feasibility {
        return Ok(None);
    }
    if pairs.rejected_steps().is_none() {
        println!(
            "feasibility model: none ({} carries no rejected steps: collect the pairs again with \
             this version of `dexmanip collect` to get one)",
            args.pairs.display()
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
