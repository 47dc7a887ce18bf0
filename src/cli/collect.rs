//! `dexmanip collect`: action–reaction pairs from the energy model (Sec. IV-B).

use std::path::{Path, PathBuf};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use underactuated_energy::{
    CollectParams, GraspSettings, HandModel, Observer, ValidityParams, collect,
};

use super::CliError;
use crate::output::{check_outputs, save_atomically};

/// Arguments of `dexmanip collect`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Number of action–reaction pairs.
    #[arg(long, default_value_t = 29_000)]
    pub pairs: usize,
    /// Number of random contact triangles (virtual radius 3.5–5.5 cm).
    #[arg(long, default_value_t = 500)]
    pub triangles: usize,
    /// Seed; the same seed gives the same file whatever the number of threads.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The dataset file to write (bincode behind a checked header).
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the pairs as CSV with a header row.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// A hand model file (JSON, see docs/model.md); the Model O by default.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Smallest and largest Euclidean step size |Δa|, rad.
    #[arg(long, num_args = 2, value_names = ["MIN", "MAX"], default_values_t = [0.01, 0.03])]
    pub step: Vec<f64>,
    /// Friction coefficient μ of the contacts (grasp validity: forces within atan μ of the
    /// fingertip normal).
    #[arg(long, default_value_t = 1.0)]
    pub friction: f64,
    /// The validity rule of every step (default: the model file's `rule`, else `paper`):
    /// `paper` (Eq. 9 as written: force closure when the
    /// grasp is formed, no joint stops) or `physical` (joint stops, force checks every step).
    #[arg(long, value_parser = super::args::parse_rule)]
    pub rule: Option<underactuated_energy::ValidityRule>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

struct Bar(ProgressBar);

impl Observer for Bar {
    fn started(&mut self, triangles: usize, _pairs: usize) {
        self.0.set_length(triangles as u64);
    }
    fn progress(&mut self, triangles_done: usize, pairs_done: usize) {
        self.0.set_position(triangles_done as u64);
        self.0.set_message(format!("{pairs_done} pairs"));
    }
}

/// The largest hand model file read, bytes (the Model O's is about 2 KB).
const MAX_MODEL_BYTES: u64 = 1 << 20;

/// Runs `dexmanip collect`.
///
/// # Errors
/// [`CliError::BadInput`] for a bad model file or parameters, [`CliError::Failed`] when the
/// collection or a write fails.
pub fn run(args: &Args) -> Result<(), CliError> {
    let inputs: Vec<(&str, &Path)> = args
        .model
        .iter()
        .map(|m| ("--model", m.as_path()))
        .collect();
    let mut outputs = vec![("--out", args.out.as_path())];
    outputs.extend(args.csv.iter().map(|c| ("--csv", c.as_path())));
    super::limits::check_memory(
        "--pairs",
        args.pairs,
        super::limits::BYTES_PER_PAIR,
        "a pair",
    )?;
    check_outputs(&inputs, &outputs)?;
    let model = match &args.model {
        None => HandModel::model_o(),
        Some(path) => {
            let text = super::limits::read_small_text(path, MAX_MODEL_BYTES)
                .map_err(|e| CliError::BadInput(format!("--model {}: {e}", path.display())))?;
            HandModel::from_json(&text)
                .map_err(|e| CliError::BadInput(format!("{}: {e}", path.display())))?
        }
    };
    let rule = args
        .rule
        .or(model.rule())
        .unwrap_or_else(underactuated_energy::ValidityRule::paper);
    let (lo, hi) = (args.step[0], args.step[1]);
    let params = CollectParams::new()
        .pairs(args.pairs)
        .triangles(args.triangles)
        .seed(args.seed)
        .step_size(lo, hi)
        .settings(GraspSettings {
            validity: ValidityParams::new().friction(args.friction),
            ..GraspSettings::with_rule(rule)
        });
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(args.triangles as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} triangles, {msg} [{elapsed_precise}]")
            .map_err(|e| CliError::Failed(e.to_string()))?,
    );
    let mut observer = Bar(bar);
    let start = Instant::now();
    let (data, report) = collect(&model, &params, &mut observer).map_err(|e| match e {
        underactuated_energy::EnergyError::InvalidParameter { .. } => {
            CliError::BadInput(e.to_string())
        }
        underactuated_energy::EnergyError::NoValidStep { .. } => {
            CliError::BadInput(format!("{e} (try a smaller --step)"))
        }
        other => CliError::Failed(other.to_string()),
    })?;
    let wall = start.elapsed();
    observer.0.finish_and_clear();
    save_atomically(&args.out, |p| data.save(p))?;
    if let Some(csv) = &args.csv {
        save_atomically(csv, |p| data.to_csv(p))?;
    }
    println!("rule: {rule}");
    println!("pairs: {}", report.pairs);
    if report.redrawn_triangles > 0 {
        println!(
            "triangles: {} ({} asked for + {} re-drawn: a triangle whose grasp loses too many steps in a row is replaced by a new one)",
            report.triangles, args.triangles, report.redrawn_triangles
        );
    } else {
        println!("triangles: {}", report.triangles);
    }
    println!("rejected grasps: {}", report.rejected_grasps);
    println!("lost steps: {}", report.lost_steps);
    if report.lost_steps > 0 {
        println!(
            "lost steps by reason: {} ({} kept as rejected-step records beside the pairs)",
            report.rejected_by_reason, report.rejected_kept
        );
    }
    if report.boundary_steps > 0 {
        println!(
            "boundary walks: {} steps recorded kept or lost (lost: {})",
            report.boundary_steps, report.boundary_lost
        );
    }
    println!(
        "mean step: {:.3} mm, {:.3} deg",
        report.mean_step_translation * 1000.0,
        report.mean_step_rotation.to_degrees()
    );
    println!(
        "coverage: mean spread {:.2} mm, neighbour distance {:.3} mm, nearest triangle {:.2} mm",
        report.coverage.mean_spread * 1000.0,
        report.coverage.mean_neighbour_distance * 1000.0,
        report.coverage.mean_triangle_neighbour * 1000.0
    );
    println!("wall time: {:.3} s", wall.as_secs_f64());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(dir: &std::path::Path) -> Args {
        Args {
            pairs: 40,
            triangles: 4,
            seed: 1,
            out: dir.join("pairs.bin"),
            csv: Some(dir.join("pairs.csv")),
            model: None,
            step: vec![0.01, 0.03],
            friction: 1.0,
            rule: None,
            quiet: true,
        }
    }

    #[test]
    fn writes_the_dataset_and_csv() {
        let dir = tempfile::tempdir().expect("tempdir");
        let a = args(dir.path());
        run(&a).expect("collects");
        let d = underactuated_energy::Pairs::load(&a.out).expect("reads back");
        assert_eq!(d.len(), 40);
        let csv = std::fs::read_to_string(dir.path().join("pairs.csv")).expect("csv");
        assert_eq!(csv.lines().count(), 41);
    }

    #[test]
    fn bad_input_exits_with_2() {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut a = args(dir.path());
        a.pairs = 2;
        let err = run(&a).unwrap_err();
        assert!(
            matches!(&err, CliError::BadInput(m) if m.contains("pairs")),
            "{err}"
        );
        assert_eq!(err.exit_code(), 2);
        let mut a = args(dir.path());
        a.friction = -1.0;
        let err = run(&a).unwrap_err();
        assert!(
            matches!(&err, CliError::BadInput(m) if m.contains("friction")),
            "{err}"
        );
        let model = dir.path().join("hand.json");
        std::fs::write(
            &model,
            HandModel::model_o().to_json().replacen("0.178", "-1", 1),
        )
        .expect("write");
        let mut a = args(dir.path());
        a.model = Some(model);
        let err = run(&a).unwrap_err();
        assert!(
            matches!(&err, CliError::BadInput(m) if m.contains("fingers[0].joints[0].stiffness")),
            "{err}"
        );
    }
}
