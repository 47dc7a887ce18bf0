//! `dexmanip report`: a run log as the demo's letter table, loop figures and plots.

use std::path::{Path, PathBuf};

use super::bad;
use crate::cli::{CliError, tables};

/// Arguments of `dexmanip report`.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// The run log (`dexmanip run --log`).
    pub log: PathBuf,
    /// Write the letters' figure (`letters.png`, `letters.svg`) into this directory.
    #[arg(long)]
    pub plots: Option<PathBuf>,
    /// Write the report as JSON here (SI units).
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// Runs `dexmanip report`.
///
/// # Errors
/// [`CliError::BadInput`] for a log that cannot be read or has no iterations (nothing written).
/// A log damaged after its header is reported up to the damage, with a warning.
pub fn report(args: &ReportArgs) -> Result<(), CliError> {
    let mut outputs: Vec<(&str, &Path)> = Vec::new();
    if let Some(j) = &args.json {
        outputs.push(("--json", j));
    }
    crate::output::check_outputs(&[("LOG", args.log.as_path())], &outputs)?;
    let r = crate::run::report::RunReport::read(&args.log).map_err(bad)?;
    if let Some(cut) = &r.log_cut {
        eprintln!("warning: {}: {cut}", args.log.display());
    }
    println!(
        "{} run: {}",
        r.task,
        r.end
            .as_deref()
            .unwrap_or("no end record (the run was killed)")
    );
    tables::print_letters(&r.segments);
    if !r.not_started.is_empty() {
        println!("not started: {}", r.not_started.join(", "));
    }
    let f = &r.loop_figures;
    println!(
        "loop: {} iterations, {} late ({:.2} %); own time per iteration median {:.2} ms, p99 {:.2} ms; \
         runner overhead (beyond bus and vision) median {:.3} ms, p99 {:.3} ms; twin simulation median {:.1} ms",
        f.iterations,
        f.late,
        f.late_fraction * 100.0,
        f.work_median_s * 1e3,
        f.work_p99_s * 1e3,
        f.overhead_median_s * 1e3,
        f.overhead_p99_s * 1e3,
        f.sim_median_s * 1e3
    );
    let m = &f.modes;
    println!(
        "modes: {} normal, {} slip, {} stuck, {} drop ({} iterations logged without a mode)",
        m.normal, m.slip, m.stuck, m.drop, f.unclassified
    );
    if let Some(dir) = &args.plots {
        std::fs::create_dir_all(dir)
            .map_err(|e| bad(format!("cannot create {}: {e}", dir.display())))?;
        crate::plot::draw_letters(&r.segments, dir, "letters")
            .map_err(|e| CliError::Failed(e.to_string()))?;
    }
    if let Some(j) = &args.json {
        let text = serde_json::to_string_pretty(&r).map_err(|e| CliError::Failed(e.to_string()))?;
        crate::output::write_atomically(j, text.as_bytes())?;
    }
    Ok(())
}
