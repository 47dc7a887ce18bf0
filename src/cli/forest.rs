//! `dexmanip forest`: fit, query and describe random-forest models on any numeric CSV file with a
//! header row.
//!
//! - `dexmanip forest fit --csv train.csv --targets y0,y1,y2 [--features a,b] [--trees N]
//!   [--depth D] [--seed S] [--threads T] [--cv K] --out model.bin` fits the paper's forest
//!   (200 trees, depth 30 unless told otherwise) on the named targets and every other column (or
//!   `--features`), printing the seeded K-fold R² first with `--cv`.
//! - `dexmanip forest predict model.bin --csv rows.csv --out pred.csv` matches the model's
//!   features by name (other columns are ignored) and writes one row of predictions per input row
//!   under a header of the target names.
//! - `dexmanip forest info model.bin` prints the model's shape, parameters and importances.
//!
//! A missing column, a non-numeric or non-finite cell or a ragged row is bad input (exit code 2)
//! with a message naming the file, the row (1-based, and its line) and the column; so is a count
//! past the forest's bounds (`--trees` above `forest::MAX_TREES`). SIGINT or SIGTERM during a
//! fit or its cross-validation stops it within milliseconds (the fit polls the flag at every
//! tree node): exit code 130, and no model file is written.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use forest::{Dataset, Forest, ForestParams, Matrix, MaxSamples, cross_validate_observed};

use super::CliError;
use super::progress::TreeBar;
use crate::output::{check_outputs, save_atomically, write_atomically};

/// Arguments of `dexmanip forest`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// What to do.
    #[command(subcommand)]
    pub command: ForestCommand,
}

/// The `forest` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum ForestCommand {
    /// Fit a forest to a CSV file and write the model.
    Fit(FitArgs),
    /// Predict the rows of a CSV file with a model.
    Predict(PredictArgs),
    /// Describe a model file.
    Info(InfoArgs),
}

/// Arguments of `dexmanip forest fit`.
#[derive(Debug, clap::Args)]
pub struct FitArgs {
    /// The training CSV (header row, numeric cells).
    #[arg(long)]
    pub csv: PathBuf,
    /// The target columns, comma-separated.
    #[arg(long)]
    pub targets: String,
    /// The feature columns, comma-separated (default: every column that is not a target nor an
    /// index: `triangle`, `index`, `id`, `idx`, `row`).
    #[arg(long)]
    pub features: Option<String>,
    /// The number of trees.
    #[arg(long, default_value_t = 200)]
    pub trees: usize,
    /// The maximum tree depth (0: unlimited).
    #[arg(long, default_value_t = 30)]
    pub depth: usize,
    /// The master seed (of the trees and of the folds).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Training threads, at least 1 (default: all cores).
    #[arg(long, value_parser = parse_threads)]
    pub threads: Option<usize>,
    /// Print the K-fold cross-validated R² before fitting on all rows.
    #[arg(long)]
    pub cv: Option<usize>,
    /// Adjacent feature values closer than this are not split between (scikit-learn: 1e-7).
    #[arg(long, default_value_t = 1e-7)]
    pub min_split_gap: f64,
    /// Bootstrap draws per tree, scikit-learn's `max_samples`: a count (`5000`) or a fraction
    /// of the rows in (0, 1] (`0.25`); default: as many as rows.
    #[arg(long, value_parser = parse_max_samples)]
    pub max_samples: Option<MaxSamples>,
    /// The most leaves per tree, scikit-learn's `max_leaf_nodes` (at least 2; trees then grow
    /// best-first); default: unlimited.
    #[arg(long)]
    pub max_leaf_nodes: Option<usize>,
    /// No progress bar (it is drawn on stderr, and only when stderr is a terminal).
    #[arg(long)]
    pub quiet: bool,
    /// Where to write the model.
    #[arg(long)]
    pub out: PathBuf,
}

/// Parses `--max-samples`: an integer is a count, a number with a point or exponent a fraction.
///
/// # Errors
/// A message for text that is neither.
pub fn parse_max_samples(s: &str) -> Result<MaxSamples, String> {
    if let Ok(n) = s.parse::<usize>() {
        return Ok(MaxSamples::Count(n));
    }
    match s.parse::<f64>() {
        Ok(f) => Ok(MaxSamples::Fraction(f)),
        Err(_) => Err(format!(
            "{s:?} is neither a count (5000) nor a fraction of the rows (0.25)"
        )),
    }
}

/// Arguments of `dexmanip forest predict`.
#[derive(Debug, clap::Args)]
pub struct PredictArgs {
    /// The model file.
    pub model: PathBuf,
    /// The rows to predict (header row; the model's features are matched by name).
    #[arg(long)]
    pub csv: PathBuf,
    /// Where to write the predictions (CSV with a header of target names).
    #[arg(long)]
    pub out: PathBuf,
}

/// Arguments of `dexmanip forest info`.
#[derive(Debug, clap::Args)]
pub struct InfoArgs {
    /// The model file.
    pub model: PathBuf,
}

/// Runs `dexmanip forest`.
///
/// # Errors
/// [`CliError::BadInput`] for bad CSV, columns, parameters or model files;
/// [`CliError::Failed`] when writing fails.
pub fn run(args: &Args) -> Result<(), CliError> {
    match &args.command {
        ForestCommand::Fit(a) => fit(a),
        ForestCommand::Predict(a) => predict(a),
        ForestCommand::Info(a) => info(a),
    }
}

/// A CSV file's header and its cells, still as text.
#[derive(Debug)]
pub struct Table {
    path: String,
    header: Vec<String>,
    rows: Vec<(u64, Vec<String>)>,
}

impl Table {
    /// Reads a CSV file with a header row; every row must have as many cells as the header.
    ///
    /// # Errors
    /// [`CliError::BadInput`] for an unreadable file, an empty header, duplicate column names, a
    /// ragged row or no data rows.
    pub fn read(path: &Path) -> Result<Self, CliError> {
        let name = path.display().to_string();
        let bad = |m: String| CliError::BadInput(format!("{name}: {m}"));
        let text = read_text(path).map_err(bad)?;
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let header: Vec<String> = reader
            .headers()
            .map_err(|e| bad(e.to_string()))?
            .iter()
            .map(str::to_owned)
            .collect();
        if header.is_empty() || header.iter().all(String::is_empty) {
            return Err(bad("no header row".into()));
        }
        for (i, h) in header.iter().enumerate() {
            if header[..i].contains(h) {
                return Err(bad(format!("column {h:?} appears twice in the header")));
            }
        }
        let mut rows = Vec::new();
        for (i, rec) in reader.records().enumerate() {
            let rec = rec.map_err(|e| bad(format!("row {}: {e}", i + 1)))?;
            let line = rec.position().map_or(0, csv::Position::line);
            if rec.len() != header.len() {
                return Err(bad(format!(
                    "row {} (line {line}) has {} cells, the header has {}",
                    i + 1,
                    rec.len(),
                    header.len()
                )));
            }
            rows.push((line, rec.iter().map(str::to_owned).collect()));
        }
        if rows.is_empty() {
            return Err(bad("no data rows".into()));
        }
        Ok(Self {
            path: name,
            header,
            rows,
        })
    }

    /// The column index of each name.
    ///
    /// # Errors
    /// [`CliError::BadInput`] naming the first missing column.
    pub fn columns(&self, names: &[String], role: &str) -> Result<Vec<usize>, CliError> {
        names
            .iter()
            .map(|n| {
                self.header.iter().position(|h| h == n).ok_or_else(|| {
                    CliError::BadInput(format!(
                        "{}: {role} column {n:?} is not in the header ({})",
                        self.path,
                        self.header.join(",")
                    ))
                })
            })
            .collect()
    }

    /// The numeric matrix of the given columns, in that order.
    ///
    /// # Errors
    /// [`CliError::BadInput`] naming the row, line and column of a cell that is not a finite
    /// number.
    pub fn matrix(&self, cols: &[usize]) -> Result<Matrix, CliError> {
        let mut data = Vec::with_capacity(self.rows.len() * cols.len());
        for (r, (line, cells)) in self.rows.iter().enumerate() {
            for &c in cols {
                let cell = &cells[c];
                match cell.parse::<f64>() {
                    Ok(v) if v.is_finite() && (v as f32).is_finite() => data.push(v),
                    _ => {
                        return Err(CliError::BadInput(format!(
                            "{}: row {} (line {line}), column {:?}: {cell:?} is not a finite number",
                            self.path,
                            r + 1,
                            self.header[c]
                        )));
                    }
                }
            }
        }
        Matrix::new(self.rows.len(), cols.len(), data)
            .map_err(|e| CliError::BadInput(format!("{}: {e}", self.path)))
    }
}

/// Reads a CSV file as text, in chunks, refusing binary data (a NUL byte, invalid UTF-8) at
/// once and anything larger than a quarter of the memory available — so `/dev/zero` or random
/// bytes are named for what they are instead of growing without bound or parsing as no rows.
fn read_text(path: &Path) -> Result<String, String> {
    use std::io::Read;
    let limit = super::limits::read_limit();
    let mut file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut bytes = Vec::new();
    let mut chunk = vec![0u8; 1 << 16];
    loop {
        let n = file.read(&mut chunk).map_err(|e| e.to_string())?;
        if n == 0 {
            break;
        }
        if let Some(i) = chunk[..n].iter().position(|&b| b == 0) {
            return Err(format!(
                "not a CSV text file: binary data (a NUL byte at offset {})",
                bytes.len() + i
            ));
        }
        bytes.extend_from_slice(&chunk[..n]);
        if bytes.len() as u64 > limit {
            return Err(format!(
                "larger than {limit} bytes, a quarter of the memory available: refusing to read it whole"
            ));
        }
    }
    String::from_utf8(bytes).map_err(|e| {
        format!(
            "not a CSV text file: invalid UTF-8 at offset {}",
            e.utf8_error().valid_up_to()
        )
    })
}

/// Column names taken for row or group indices, left out of the default features: `triangle`
/// numbers the pairs of one contact triangle in `dexmanip collect --csv`; the others are the
/// usual names of an exported row index.
const INDEX_COLUMNS: [&str; 6] = ["triangle", "index", "id", "idx", "row", "unnamed: 0"];

/// `--threads`: a count of at least 1.
fn parse_threads(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(0) => Err(
            "0 threads cannot train: give at least 1 (or leave --threads out for all cores)".into(),
        ),
        Ok(n) => Ok(n),
        Err(e) => Err(e.to_string()),
    }
}

/// Refuses a column named twice in `--targets` or `--features`.
fn no_duplicates(names: &[String], flag: &str) -> Result<(), CliError> {
    for (i, n) in names.iter().enumerate() {
        if names[..i].contains(n) {
            return Err(CliError::BadInput(format!(
                "{flag} names column {n:?} twice"
            )));
        }
    }
    Ok(())
}

fn split_names(list: &str) -> Vec<String> {
    list.split(',')
        .map(|s| s.trim().to_owned())
        .filter(|s| !s.is_empty())
        .collect()
}

/// A forest error for the command line: a fit stopped by a signal is an interruption (exit code
/// 130), anything else bad input.
pub(crate) fn bad(e: forest::ForestError) -> CliError {
    match e {
        forest::ForestError::Interrupted { .. } => {
            CliError::Interrupted(format!("{e}: stopped by a signal, no model written"))
        }
        e => CliError::BadInput(e.to_string()),
    }
}

/// A learned map's error for the command line: a fit stopped by a signal is an interruption
/// (exit code 130), anything else bad input.
pub(crate) fn learned_error(e: pom_control::LearnedMapError) -> CliError {
    match e {
        pom_control::LearnedMapError::Forest(e) => bad(e),
        e => CliError::BadInput(e.to_string()),
    }
}

/// A fit's observer on the command line: the progress bar, and SIGINT or SIGTERM to stop (the
/// handlers are installed when it is made, so a signal before the fit starts stops it too).
pub(crate) struct Stoppable<'a> {
    bar: &'a TreeBar,
    stop: crate::run::StopFlag,
}

impl<'a> Stoppable<'a> {
    /// Watches a fit with `bar`, stopping it on SIGINT or SIGTERM from now on.
    ///
    /// # Errors
    /// [`CliError::Failed`] when the signal handlers cannot be installed.
    pub(crate) fn new(bar: &'a TreeBar) -> Result<Self, CliError> {
        let stop = crate::run::StopFlag::on_signals()
            .map_err(|e| CliError::Failed(format!("cannot install the SIGINT handler: {e}")))?;
        Ok(Self { bar, stop })
    }

    /// [`CliError::Interrupted`] if a signal came (after the fit, before its model is written).
    pub(crate) fn check(&self) -> Result<(), CliError> {
        if self.stop.requested() {
            return Err(CliError::Interrupted(
                "stopped by a signal, no model written".into(),
            ));
        }
        Ok(())
    }
}

impl forest::Observe for Stoppable<'_> {
    fn fit_started(&self, n_trees: usize) {
        self.bar.fit_started(n_trees);
    }
    fn tree_finished(&self, done: usize, n_trees: usize) {
        self.bar.tree_finished(done, n_trees);
    }
    fn fold_started(&self, fold: usize, k: usize) {
        self.bar.fold_started(fold, k);
    }
    fn fold_finished(&self, fold: usize, k: usize, r2: &forest::R2) {
        self.bar.fold_finished(fold, k, r2);
    }
    fn interrupted(&self) -> bool {
        self.stop.requested()
    }
}

fn fit(a: &FitArgs) -> Result<(), CliError> {
    check_outputs(&[("--csv", &a.csv)], &[("--out", &a.out)])?;
    let table = Table::read(&a.csv)?;
    let targets = split_names(&a.targets);
    if targets.is_empty() {
        return Err(CliError::BadInput("--targets names no column".into()));
    }
    no_duplicates(&targets, "--targets")?;
    let target_cols = table.columns(&targets, "target")?;
    let features: Vec<String> = match &a.features {
        Some(list) => split_names(list),
        None => {
            let (index, features): (Vec<String>, Vec<String>) = table
                .header
                .iter()
                .filter(|h| !targets.contains(h))
                .cloned()
                .partition(|h| INDEX_COLUMNS.contains(&h.to_ascii_lowercase().as_str()));
            for i in &index {
                eprintln!(
                    "note: column {i:?} numbers rows (an index, such as the triangle of a `dexmanip collect --csv` pair), not a feature: left out; pass --features to choose the columns"
                );
            }
            features
        }
    };
    if features.is_empty() {
        return Err(CliError::BadInput(format!(
            "{}: no feature columns besides the targets",
            table.path
        )));
    }
    no_duplicates(&features, "--features")?;
    if let Some(t) = features.iter().find(|f| targets.contains(f)) {
        return Err(CliError::BadInput(format!(
            "column {t:?} is both a feature and a target"
        )));
    }
    let feature_cols = table.columns(&features, "feature")?;
    let x = table.matrix(&feature_cols)?;
    let y = table.matrix(&target_cols)?;
    let data = Dataset::new(x, y)
        .and_then(|d| d.with_feature_names(features.iter().cloned()))
        .and_then(|d| d.with_target_names(targets.iter().cloned()))
        .map_err(bad)?;
    let params = ForestParams::paper()
        .n_trees(a.trees)
        .max_depth((a.depth > 0).then_some(a.depth))
        .seed(a.seed)
        .n_threads(a.threads)
        .min_split_gap(a.min_split_gap)
        .max_samples(a.max_samples)
        .max_leaf_nodes(a.max_leaf_nodes);
    let params = params.check().map_err(bad)?;
    println!(
        "{}: {} rows, {} features -> {} targets ({})",
        table.path,
        data.n_rows(),
        data.n_features(),
        data.n_outputs(),
        targets.join(",")
    );
    if let Some(k) = a.cv {
        let t = Instant::now();
        let bar = TreeBar::new(a.quiet, k * params.n_trees(), &format!("{k}-fold CV"));
        let report = cross_validate_observed(&data, &params, k, a.seed, &Stoppable::new(&bar)?);
        bar.finish();
        let report = report.map_err(bad)?;
        println!(
            "{k}-fold cross-validation (seed {}, {:.1} s):",
            a.seed,
            t.elapsed().as_secs_f64()
        );
        for (i, f) in report.folds.iter().enumerate() {
            println!(
                "  fold {}: R² {:.4}  per target {}",
                i + 1,
                f.mean,
                fmt_r2(&f.per_output, &targets)
            );
        }
        println!(
            "  mean  : R² {:.4}  per target {}",
            report.mean.mean,
            fmt_r2(&report.mean.per_output, &targets)
        );
    }
    let t = Instant::now();
    let bar = TreeBar::new(a.quiet, params.n_trees(), "fit");
    let watch = Stoppable::new(&bar)?;
    let model = params.fit_observed(&data, &watch);
    bar.finish();
    let model = model.map_err(bad)?;
    watch.check()?;
    println!(
        "fitted {} trees ({}) in {:.2} s: {} leaves, {:.1} MiB in memory",
        model.n_trees(),
        if a.depth == 0 {
            "depth unlimited".to_owned()
        } else {
            format!("depth ≤ {}", a.depth)
        },
        t.elapsed().as_secs_f64(),
        model.n_leaves(),
        model.memory_bytes() as f64 / 1_048_576.0
    );
    save_atomically(&a.out, |p| model.save(p))?;
    println!("wrote {}", a.out.display());
    Ok(())
}

fn fmt_r2(values: &[f64], names: &[String]) -> String {
    values
        .iter()
        .zip(names)
        .map(|(v, n)| format!("{n}={v:.4}"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn load(path: &Path) -> Result<Forest, CliError> {
    Forest::load(path).map_err(|e| CliError::BadInput(format!("{}: {e}", path.display())))
}

fn predict(a: &PredictArgs) -> Result<(), CliError> {
    check_outputs(
        &[("MODEL", &a.model), ("--csv", &a.csv)],
        &[("--out", &a.out)],
    )?;
    let model = load(&a.model)?;
    let table = Table::read(&a.csv)?;
    let cols = match model.feature_names() {
        Some(names) => table.columns(names, "feature")?,
        None if table.header.len() == model.n_features() => (0..model.n_features()).collect(),
        None => {
            return Err(CliError::BadInput(format!(
                "{}: the model has no feature names, so the CSV must have exactly its {} columns (it has {})",
                table.path,
                model.n_features(),
                table.header.len()
            )));
        }
    };
    let x = table.matrix(&cols)?;
    let pred = model.predict_par(&x).map_err(bad)?;
    let names: Vec<String> = model.target_names().map_or_else(
        || (0..model.n_outputs()).map(|j| format!("y{j}")).collect(),
        <[String]>::to_vec,
    );
    let mut text = names.join(",");
    text.push('\n');
    for row in pred.iter_rows() {
        let cells: Vec<String> = row.iter().map(f64::to_string).collect();
        let _ = writeln!(text, "{}", cells.join(","));
    }
    write_atomically(&a.out, text.as_bytes())?;
    println!(
        "predicted {} rows of {} -> {}",
        pred.rows(),
        table.path,
        a.out.display()
    );
    Ok(())
}

fn info(a: &InfoArgs) -> Result<(), CliError> {
    let model = load(&a.model)?;
    let size = std::fs::metadata(&a.model).map_or(0, |m| m.len());
    let p = model.params();
    let names: Vec<String> = model.feature_names().map_or_else(
        || (0..model.n_features()).map(|j| format!("x{j}")).collect(),
        <[String]>::to_vec,
    );
    println!("model {} ({size} bytes)", a.model.display());
    println!(
        "  {} features -> {} outputs{}",
        model.n_features(),
        model.n_outputs(),
        model
            .target_names()
            .map_or(String::new(), |t| format!(" ({})", t.join(",")))
    );
    println!(
        "  {} trees, max_depth {}, min_samples_split {}, min_samples_leaf {}, max_features {}, bootstrap {}, max_samples {}, max_leaf_nodes {}, min_split_gap {:e}, seed {}",
        model.n_trees(),
        p.max_depth()
            .map_or("unlimited".to_string(), |d| d.to_string()),
        p.min_samples_split(),
        p.min_samples_leaf(),
        p.max_features(),
        p.bootstrap(),
        p.max_samples()
            .map_or("all rows".to_owned(), |m| m.to_string()),
        p.max_leaf_nodes()
            .map_or("unlimited".to_owned(), |n| n.to_string()),
        p.min_split_gap(),
        p.seed()
    );
    println!(
        "  trained on {} rows; {} internal nodes, {} leaves, deepest leaf at depth {}; {:.1} MiB in memory",
        model.n_train_rows(),
        model.n_internal_nodes(),
        model.n_leaves(),
        model.max_tree_depth(),
        model.memory_bytes() as f64 / 1_048_576.0
    );
    if let Some(oob) = model.oob_r2() {
        println!("  out-of-bag R² {:.4}", oob.mean);
    }
    let mut order: Vec<usize> = (0..model.n_features()).collect();
    let imp = model.feature_importances();
    order.sort_by(|&i, &j| imp[j].total_cmp(&imp[i]));
    println!("  feature importances:");
    for i in order {
        println!("    {:>24}  {:.4}", names[i], imp[i]);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    fn train_csv(dir: &Path) -> PathBuf {
        let mut text = String::from("a,b,noise,y0,y1\n");
        for i in 0..120 {
            let a = f64::from(i) / 120.0;
            let b = f64::from((i * 37) % 120) / 120.0;
            let _ = writeln!(text, "{a},{b},{},{},{}", (i % 3), 2.0 * a + b, a * b);
        }
        write(dir, "train.csv", &text)
    }

    fn fit_args(csv: PathBuf, out: PathBuf) -> FitArgs {
        FitArgs {
            csv,
            targets: "y0,y1".into(),
            features: None,
            trees: 10,
            depth: 30,
            seed: 1,
            threads: Some(1),
            cv: Some(3),
            min_split_gap: 1e-7,
            max_samples: None,
            max_leaf_nodes: None,
            quiet: true,
            out,
        }
    }

    #[test]
    fn the_bounded_memory_flags_reach_the_model() {
        assert_eq!(parse_max_samples("5000"), Ok(MaxSamples::Count(5000)));
        assert_eq!(parse_max_samples("0.25"), Ok(MaxSamples::Fraction(0.25)));
        assert_eq!(parse_max_samples("1e-1"), Ok(MaxSamples::Fraction(0.1)));
        assert!(parse_max_samples("half").is_err());
        let dir = tempfile::tempdir().unwrap();
        let model = dir.path().join("m.bin");
        let args = FitArgs {
            max_samples: Some(MaxSamples::Fraction(0.5)),
            max_leaf_nodes: Some(4),
            cv: None,
            ..fit_args(train_csv(dir.path()), model.clone())
        };
        fit(&args).unwrap();
        let f = Forest::load(&model).unwrap();
        assert_eq!(f.tree_leaf_counts(), [4; 10]);
        assert_eq!(f.params().max_samples(), Some(MaxSamples::Fraction(0.5)));
        // Out of range: bad input naming the parameter, before anything is written.
        let bad = FitArgs {
            max_leaf_nodes: Some(1),
            ..fit_args(train_csv(dir.path()), dir.path().join("n.bin"))
        };
        match fit(&bad) {
            Err(CliError::BadInput(m)) => assert!(m.contains("max_leaf_nodes"), "{m}"),
            other => panic!("expected bad input, got {other:?}"),
        }
        assert!(!dir.path().join("n.bin").exists());
    }

    #[test]
    fn fit_predict_info_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let model = dir.path().join("m.bin");
        fit(&fit_args(train_csv(dir.path()), model.clone())).unwrap();
        // Extra and reordered columns are fine: features are matched by name.
        let rows = write(
            dir.path(),
            "rows.csv",
            "id,noise,b,a\nfirst,0,0.5,0.5\nsecond,1,0.25,0.75\n",
        );
        let out = dir.path().join("pred.csv");
        predict(&PredictArgs {
            model: model.clone(),
            csv: rows,
            out: out.clone(),
        })
        .unwrap();
        let text = std::fs::read_to_string(&out).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "y0,y1");
        assert_eq!(lines.len(), 3);
        let first: Vec<f64> = lines[1].split(',').map(|c| c.parse().unwrap()).collect();
        assert!((first[0] - 1.5).abs() < 0.15, "{first:?}");
        info(&InfoArgs { model }).unwrap();
    }

    fn bad_input(r: Result<(), CliError>) -> String {
        match r {
            Err(CliError::BadInput(m)) => m,
            other => panic!("expected bad input, got {other:?}"),
        }
    }

    #[test]
    fn bad_csv_names_row_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("m.bin");
        let csv = write(dir.path(), "t.csv", "a,b,y0,y1\n1,2,3,4\n1,x,3,4\n");
        let m = bad_input(fit(&fit_args(csv, out.clone())));
        assert!(m.contains("row 2 (line 3)") && m.contains("\"b\""), "{m}");
        let csv = write(dir.path(), "r.csv", "a,b,y0,y1\n1,2,3,4\n1,2,3\n");
        let m = bad_input(fit(&fit_args(csv, out.clone())));
        assert!(
            m.contains("row 2 (line 3) has 3 cells, the header has 4"),
            "{m}"
        );
        let csv = write(dir.path(), "n.csv", "a,b,y0\n1,2,3\n");
        let m = bad_input(fit(&fit_args(csv, out.clone())));
        assert!(m.contains("target column \"y1\""), "{m}");
        let csv = write(dir.path(), "nan.csv", "a,b,y0,y1\n1,NaN,3,4\n");
        let m = bad_input(fit(&fit_args(csv, out.clone())));
        assert!(m.contains("row 1 (line 2)") && m.contains("\"b\""), "{m}");
        let csv = write(dir.path(), "empty.csv", "a,b,y0,y1\n");
        assert!(bad_input(fit(&fit_args(csv, out.clone()))).contains("no data rows"));
        let csv = write(dir.path(), "dup.csv", "a,a,y0,y1\n1,2,3,4\n");
        assert!(bad_input(fit(&fit_args(csv, out.clone()))).contains("appears twice"));
        // Predict: a missing feature column.
        let model = dir.path().join("good.bin");
        fit(&fit_args(train_csv(dir.path()), model.clone())).unwrap();
        let rows = write(dir.path(), "rows.csv", "a,noise\n1,2\n");
        let m = bad_input(predict(&PredictArgs {
            model,
            csv: rows,
            out: dir.path().join("p.csv"),
        }));
        assert!(m.contains("feature column \"b\""), "{m}");
        // A corrupt model file.
        let junk = write(dir.path(), "junk.bin", "not a model at all, clearly");
        assert!(
            bad_input(info(&InfoArgs { model: junk })).contains("model file: not a DXFOREST file")
        );
        // A bad hyper-parameter.
        let mut a = fit_args(train_csv(dir.path()), out);
        a.trees = 0;
        assert!(bad_input(fit(&a)).contains("n_trees"));
    }
}
