//! `dexmanip demo`: the whole pipeline in one command (see [`crate::demo`]).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

use super::CliError;
use crate::demo::{self, DemoError, DemoObserver, DemoParams};

/// Arguments of `dexmanip demo`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Where to write the dataset, the model, results.json, report.md and plots/.
    #[arg(long, default_value = "dexmanip-out")]
    pub out: PathBuf,
    /// A small run (3,000 pairs, 30 trees, 3 folds, 100 waypoints per object) of a few seconds.
    #[arg(long)]
    pub quick: bool,
    /// Seed of the collection and the forest (Table I's waypoints use seed + 1).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Override the number of pairs.
    #[arg(long)]
    pub pairs: Option<usize>,
    /// Override the number of triangles.
    #[arg(long)]
    pub triangles: Option<usize>,
    /// Override the number of trees.
    #[arg(long)]
    pub trees: Option<usize>,
    /// Override the folds of the cross-validation (0 skips it).
    #[arg(long)]
    pub folds: Option<usize>,
    /// Override the Table I waypoints per object.
    #[arg(long)]
    pub waypoints: Option<usize>,
    /// The letters written with the first rule's learned map through the four rendered cameras
    /// (default A–E, none with --quick; `--vision ''` skips the camera run).
    #[arg(long)]
    pub vision: Option<String>,
    /// Run one validity rule only (`paper` or `physical`); both by default.
    #[arg(long, value_parser = super::args::parse_rule)]
    pub rule: Option<underactuated_energy::ValidityRule>,
    /// No progress bars (stage times are still printed).
    #[arg(long)]
    pub quiet: bool,
}

impl Args {
    /// The demo's sizes from the flags.
    pub fn params(&self) -> DemoParams {
        let mut p = if self.quick {
            DemoParams::quick()
        } else {
            DemoParams::paper()
        }
        .seed(self.seed)
        .rule(self.rule);
        if let Some(n) = self.pairs {
            p = p.pairs(n);
        }
        if let Some(n) = self.triangles {
            p = p.triangles(n);
        }
        if let Some(n) = self.trees {
            p = p.trees(n);
        }
        if let Some(n) = self.folds {
            p = p.folds(n);
        }
        if let Some(letters) = &self.vision {
            p = p.vision(letters);
        }
        if let Some(n) = self.waypoints {
            let random_run = p.random_run.min(n);
            p = p.waypoints(n).random_run(random_run);
        }
        p
    }
}

/// Draws a bar (known length) or a spinner per stage and prints each stage's time.
struct Bars {
    quiet: bool,
    bar: Option<ProgressBar>,
}

impl DemoObserver for Bars {
    fn stage_started(&mut self, stage: &str, steps: Option<usize>) {
        if self.quiet {
            return;
        }
        let (bar, template) = match steps {
            Some(n) => (
                ProgressBar::new(n as u64),
                "{prefix:28} {bar:30} {pos}/{len} {msg} [{elapsed_precise}]",
            ),
            None => (
                ProgressBar::new_spinner(),
                "{prefix:28} {spinner} {msg} [{elapsed_precise}]",
            ),
        };
        if let Ok(style) = ProgressStyle::with_template(template) {
            bar.set_style(style);
        }
        bar.set_prefix(stage.to_owned());
        if steps.is_none() {
            bar.enable_steady_tick(Duration::from_millis(120));
        }
        self.bar = Some(bar);
    }

    fn stage_progress(&mut self, done: usize, message: &str) {
        if let Some(bar) = &self.bar {
            bar.set_position(done as u64);
            bar.set_message(message.to_owned());
        }
    }

    fn stage_finished(&mut self, stage: &str, seconds: f64) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
        println!("{stage:28} {seconds:8.2} s");
    }
}

/// Runs `dexmanip demo`.
///
/// # Errors
/// [`CliError::BadInput`] for a bad `--out` or bad sizes (exit code 2), [`CliError::Failed`] when
/// a stage fails.
pub fn run(args: &Args) -> Result<(), CliError> {
    let params = args.params();
    // Checked before the output folder is made.
    super::limits::check_memory(
        "--pairs",
        params.pairs,
        super::limits::BYTES_PER_PAIR,
        "a pair",
    )?;
    super::limits::check_memory(
        "--waypoints",
        params.waypoints,
        super::limits::BYTES_PER_WAYPOINT,
        "a waypoint",
    )?;
    let start = Instant::now();
    let mut bars = Bars {
        quiet: args.quiet,
        bar: None,
    };
    let existed = args.out.exists();
    let results = demo::run(&params, &args.out, &mut bars).map_err(|e| {
        if !existed {
            // A run that fails leaves no half-made output folder behind.
            let _ = std::fs::remove_dir_all(&args.out);
        }
        match e {
            DemoError::OutDir { .. } | DemoError::InvalidParameter { .. } => {
                CliError::BadInput(e.to_string())
            }
            other => CliError::Failed(other.to_string()),
        }
    })?;
    let total = start.elapsed().as_secs_f64();
    for run in &results.runs {
        let sum = |rows: &[pom_control::experiments::TableOneRow],
                   f: fn(&pom_control::experiments::TableOneRow) -> usize| {
            rows.iter().map(f).sum::<usize>()
        };
        let t = &run.table_one;
        let of = sum(&t.learned, |r| r.waypoints);
        if let Some(cv) = &run.r2 {
            println!(
                "{}: R² ({}-fold) {:.4} (paper: {})",
                run.name(),
                cv.folds.len(),
                cv.mean.mean,
                results.paper_r2
            );
        }
        println!(
            "{}: Table I, 100 / 300 iterations: learned {}/{} of {of}, model map {}/{}, reachable bound {} (paper: 1427/2088 of 2500)",
            run.name(),
            sum(&t.learned, |r| r.completed_100),
            sum(&t.learned, |r| r.completed_300),
            sum(&t.model, |r| r.completed_100),
            sum(&t.model, |r| r.completed_300),
            if t.learned.iter().all(|r| r.reachable.is_some()) {
                sum(&t.learned, |r| r.reachable.unwrap_or(0)).to_string()
            } else {
                "not computed".to_owned()
            },
        );
        let written =
            |ls: &[pom_control::experiments::LetterResult]| ls.iter().filter(|l| l.reached).count();
        println!(
            "{}: written to the end (learned / model): A–E {}/{} of 5, TROS {}/{} of 4, A–Z {}/{} of 26",
            run.name(),
            written(&run.letters.learned),
            written(&run.letters.model),
            written(&run.tros.learned),
            written(&run.tros.model),
            written(&run.alphabet.learned),
            written(&run.alphabet.model),
        );
        if let Some(v) = &run.vision {
            let mean = |ls: &[pom_control::experiments::LetterResult]| {
                1000.0 * ls.iter().map(|l| l.error_mean).sum::<f64>() / ls.len().max(1) as f64
            };
            let paper: Vec<f64> = v
                .vision
                .iter()
                .filter_map(|l| results.paper_letters.iter().find(|p| p.letter == l.letter))
                .map(|p| p.error_mean)
                .collect();
            let paper = if paper.len() == v.vision.len() {
                format!(
                    "{:.2} mm",
                    1000.0 * paper.iter().sum::<f64>() / paper.len().max(1) as f64
                )
            } else {
                "—".to_owned()
            };
            println!(
                "{}: through the cameras (learned map): {} {}/{} written, mean waypoint error {:.2} mm (ideal tracker {}/{}, {:.2} mm; paper {paper})",
                run.name(),
                v.vision.iter().map(|l| l.letter).collect::<String>(),
                written(&v.vision),
                v.vision.len(),
                mean(&v.vision),
                written(&v.ideal),
                v.ideal.len(),
                mean(&v.ideal),
            );
        }
    }
    println!("report: {}", args.out.join("report.md").display());
    println!("total {total:.2} s");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(out: PathBuf) -> Args {
        Args {
            out,
            quick: true,
            seed: 0,
            pairs: None,
            triangles: None,
            trees: None,
            folds: None,
            waypoints: None,
            rule: None,
            vision: None,
            quiet: true,
        }
    }

    #[test]
    fn flags_override_the_preset() {
        let mut a = args(PathBuf::from("x"));
        assert_eq!(a.params(), DemoParams::quick());
        a.quick = false;
        assert_eq!(a.params(), DemoParams::paper());
        a.trees = Some(7);
        a.waypoints = Some(4);
        a.vision = Some("C".into());
        let p = a.params();
        assert_eq!((p.trees, p.waypoints, p.random_run), (7, 4, 4));
        assert_eq!(p.vision, "C");
        a.vision = Some(String::new());
        assert!(
            a.params().vision.is_empty(),
            "--vision '' skips the camera run"
        );
    }

    #[test]
    fn a_file_as_out_is_bad_input() {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = dir.path().join("file");
        std::fs::write(&file, b"x").expect("write");
        let err = run(&args(file.clone())).unwrap_err();
        assert_eq!(err.exit_code(), 2);
        assert!(
            matches!(&err, CliError::BadInput(m) if m.contains("not a directory")),
            "{err}"
        );
        let mut a = args(dir.path().join("out"));
        a.folds = Some(1);
        let err = run(&a).unwrap_err();
        assert!(
            matches!(&err, CliError::BadInput(m) if m.contains("folds")),
            "{err}"
        );
    }
}
