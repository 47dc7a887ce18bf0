//! `dexmanip train`: the learned map h: (X, Ẋ, T) → ȧ fitted on collected pairs, with its k-fold
//! and held-back R².

use std::path::PathBuf;

use forest::ForestParams;
use pom_control::LearnedMap;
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
