//! Which map closes the loop: the learned map of `--map` or the energy model's exact map, and
//! what every experiment's JSON says of it beside the plant (rule and hand, mismatches warned).

use std::path::{Path, PathBuf};

use pom_control::LearnedMap;
use pom_control::experiments::{MapKind, Plant};
use serde::Serialize;
use underactuated_energy::ValidityRule;

use super::CliError;

/// Which map closes the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ControllerChoice {
    /// The learned forest (`--map`).
    Learned,
    /// The energy model's exact map (an oracle upper bound).
    Model,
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

/// The experiments' [`Controller`] for a loaded map (`None`: the model map).
pub(crate) fn controller(map: &Option<LearnedMap>) -> MapKind<'_> {
    map.as_ref().map_or(MapKind::Exact, MapKind::Learned)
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
    /// The simulated plant's hand (its model's name).
    pub(crate) plant_hand: String,
    /// The hand model file the plant was read from (`--plant`; omitted: the built-in Model O,
    /// the map's own model).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(crate) plant_file: Option<String>,
    /// True when the map was trained on another hand than the plant's.
    pub(crate) hand_mismatch: bool,
    /// What chose each step (`--planner`).
    pub(crate) planner: super::planner::PlannerName,
}

impl RunInfo {
    /// The same, stepped by `planner`.
    pub(crate) fn planned(mut self, planner: super::planner::PlannerName) -> Self {
        self.planner = planner;
        self
    }
}

/// The run's [`RunInfo`] for `plant` (read from `plant_file`, `None`: the built-in Model O);
/// warns loudly on stderr when the map's rule or hand is not the plant's.
pub(crate) fn run_info(
    map: &Option<LearnedMap>,
    plant: &Plant,
    plant_file: Option<&Path>,
) -> RunInfo {
    let plant_rule = plant.rule();
    let info = map.as_ref().map(|m| m.info().clone()).unwrap_or_default();
    let rule_mismatch = info.rule.is_some_and(|r| r != plant_rule);
    let plant_hand = plant.model.spec().name.clone();
    let hand_mismatch = info.hand.as_ref().is_some_and(|h| *h != plant_hand);
    if let (true, Some(file)) = (hand_mismatch, plant_file) {
        eprintln!(
            "note: the map was trained on pairs of the hand {:?}; the plant is {plant_hand:?} \
             from {}: the run tests the map on a hand it was not trained on",
            info.hand.as_deref().unwrap_or_default(),
            file.display()
        );
    } else if hand_mismatch {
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
        plant_file: plant_file.map(|p| p.display().to_string()),
        hand_mismatch,
        planner: super::planner::PlannerName::Greedy,
    }
}
