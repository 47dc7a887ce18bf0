//! `dexmanip write`: capital letters written with the POM (the handwriting task, Sec. V-B), with
//! the simulation's state or the rendered cameras as the tracker.

use pom_control::experiments::{self, LetterResult};
use serde::Serialize;

use super::CliError;
use super::experiment::{MapArgs, check_json, load_map, write_json};
use super::map::{RunInfo, controller, run_info};
use super::tables::print_letters;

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

#[derive(Debug, Serialize)]
struct LettersJson {
    run: RunInfo,
    letters: Vec<LetterResult>,
}

/// Runs `dexmanip write`.
///
/// # Errors
/// [`CliError::BadInput`] for a character outside A–Z, a missing map or a bad `--plant`.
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
    let plant = args.map.plant(&learned)?;
    let info =
        run_info(&learned, &plant, args.map.plant.as_deref()).planned(args.map.planner.planner);
    let params = args.map.writing_params()?;
    let letters = match args.tracker {
        TrackerChoice::Ideal => {
            experiments::write_text(&args.text, &plant, controller(&learned), &params, &mut ())
                .map_err(|e| CliError::Failed(e.to_string()))?
        }
        TrackerChoice::Vision => crate::vision::write_text_vision(
            &args.text,
            &plant,
            learned.as_ref(),
            &params,
            args.seed,
        )
        .map_err(|e| CliError::Failed(e.to_string()))?,
    };
    print_letters(&letters);
    write_json(&args.map.json, &LettersJson { run: info, letters })
}
