//! The options every simulated experiment shares (`dexmanip eval …`, `dexmanip write`): the map,
//! the plant's rule and friction, the controller's speed and landing, and the `--json` output.

use std::path::{Path, PathBuf};

use pom_control::experiments::{Plant, WritingParams};
use pom_control::{ControllerParams, LearnedMap, TransitionMap};
use serde::Serialize;
use underactuated_energy::ValidityRule;

use super::CliError;
use super::args::parse_rule;
use super::map::{ControllerChoice, load_learned};
use super::planner::PlannerArgs;
use super::plant::with_plant_file;
use crate::output::{check_outputs, write_atomically};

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
    /// The simulated plant's hand: a hand model file (JSON, docs/model.md §1) instead of the
    /// map's own model, the built-in Model O — a map run on a hand built otherwise than the one
    /// it was trained on. `--rule` and `--friction` apply to it (its file's `rule` does not).
    #[arg(long)]
    pub plant: Option<PathBuf>,
    /// What chooses each step (`--planner`) and the MPC's parameters.
    #[command(flatten)]
    pub planner: PlannerArgs,
}

impl MapArgs {
    /// The letters' parameters with these options.
    pub(crate) fn writing_params(&self) -> Result<WritingParams, CliError> {
        let d = WritingParams::default();
        Ok(WritingParams {
            control: self.control(d.control.speed)?,
            planner: self.planner.kind()?,
            ..d
        })
    }

    /// The simulated plant: the hand of `--plant` (else the built-in Model O) under `--rule`,
    /// with `--friction`, for `map` (`None`: the model map).
    pub(crate) fn plant(&self, map: &Option<LearnedMap>) -> Result<Plant, CliError> {
        let actuators = map.as_ref().map_or(3, TransitionMap::actuators);
        let mut plant = with_plant_file(
            Plant::with_rule(self.rule),
            "--plant",
            self.plant.as_deref(),
            actuators,
        )?;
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

    /// Alg. 1's parameters: `--speed-mm` (else `default_speed`, m per iteration) and `--no-land`.
    pub(crate) fn control(&self, default_speed: f64) -> Result<ControllerParams, CliError> {
        let speed = self.speed_mm.map_or(default_speed, |mm| mm / 1000.0);
        let p = ControllerParams::new().speed(speed).land(!self.no_land);
        p.validate()
            .map_err(|e| CliError::BadInput(format!("--speed-mm: {e}")))?;
        Ok(p)
    }
}

/// The learned map of `--map` for `--controller learned` (`None` for the model map).
pub(crate) fn load_map(args: &MapArgs) -> Result<Option<LearnedMap>, CliError> {
    let map = load_learned(args.controller, &args.map)?;
    args.planner.check_map(map.as_ref())?;
    Ok(map)
}

/// Writes `value` as pretty JSON to `path`, atomically (nothing without `--json`).
pub(crate) fn write_json(path: &Option<PathBuf>, value: &impl Serialize) -> Result<(), CliError> {
    let Some(path) = path else { return Ok(()) };
    let text = serde_json::to_string_pretty(value).map_err(|e| CliError::Failed(e.to_string()))?;
    Ok(write_atomically(path, text.as_bytes())?)
}

/// Checks `--json` against `--map`, `--plant` and its directory, before any work.
pub(crate) fn check_json(args: &MapArgs) -> Result<(), CliError> {
    let mut inputs: Vec<(&str, &Path)> = args.map.iter().map(|m| ("--map", m.as_path())).collect();
    inputs.extend(args.plant.iter().map(|p| ("--plant", p.as_path())));
    let outputs: Vec<(&str, &Path)> = args.json.iter().map(|j| ("--json", j.as_path())).collect();
    Ok(check_outputs(&inputs, &outputs)?)
}
