//! What a demo run found: one serde type, written as `results.json` and rendered as `report.md`.

use forest::CvReport;
use pom_control::experiments::{LetterResult, PaperLetter, PaperObject, TableOneRow};
use serde::{Deserialize, Serialize};
use underactuated_energy::{CollectReport, ValidityRule};

use super::params::DemoParams;

/// The paper's 5-fold cross-validated R² (Sec. IV-B).
pub const PAPER_R2: f64 = 0.965;

/// Everything a demo run measured; the report and the plots are drawn from this alone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DemoResults {
    /// The sizes of the run.
    pub params: DemoParams,
    /// One run of the whole pipeline per validity rule, in order (paper, then physical).
    pub runs: Vec<RuleRun>,
    /// The paper's R².
    pub paper_r2: f64,
    /// The paper's Table I.
    pub paper_table_one: Vec<PaperObject>,
    /// The paper's letter table under Fig. 5 (physical hand).
    pub paper_letters: Vec<PaperLetter>,
    /// Wall time of each stage, in order.
    pub stages: Vec<StageTime>,
}

/// The pipeline under one validity rule: pairs collected, a map trained and every experiment run
/// on a plant under that rule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RuleRun {
    /// The validity rule of the collection and of the plant.
    pub rule: ValidityRule,
    /// What the collection did.
    pub collection: CollectReport,
    /// The k-fold cross-validated R² (absent with 0 folds).
    pub r2: Option<CvReport>,
    /// The feasibility model stored in this rule's map file: its held-back accuracy, ROC AUC and
    /// the lost steps by reason (absent in results from before it existed).
    #[serde(default)]
    pub feasibility: Option<pom_control::FeasibilityReport>,
    /// Table I with both maps.
    pub table_one: TableOne,
    /// Letters A–E (Fig. 5) with both maps.
    pub letters: Letters,
    /// "TROS" (Fig. 1) with both maps.
    pub tros: Letters,
    /// All 26 capitals with both maps.
    pub alphabet: Letters,
    /// The letter C while the contacts change (Fig. 7A) with both maps.
    pub contact_change: Letters,
    /// The random-waypoint run (Fig. 4) with the learned map.
    pub random_run: RandomRun,
    /// Letters written with this rule's learned map through the four rendered cameras, beside the
    /// ideal tracker (the first rule of a run only, and only when [`DemoParams::vision`] names
    /// letters).
    #[serde(default)]
    pub vision: Option<VisionLetters>,
    /// The letters by planner: greedy with each map, MPC with the learned map (when its file has a
    /// feasibility model) and the graph planner's oracle bound (absent in results from before the
    /// planners).
    #[serde(default)]
    pub planners: Vec<PlannerRun>,
}

/// What one planner wrote with one map ([`RuleRun::planners`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannerRun {
    /// `greedy`, `mpc` or `graph` (`--planner`).
    pub planner: String,
    /// `learned` or `model`.
    pub map: String,
    /// A–E (Fig. 5).
    pub letters: Vec<LetterResult>,
    /// "TROS" (Fig. 1).
    pub tros: Vec<LetterResult>,
    /// The 26 capitals.
    pub alphabet: Vec<LetterResult>,
    /// The letter C while the contacts change (Fig. 7A).
    pub contact_change: LetterResult,
    /// The letter C on the large, medium and small objects (Fig. 7B–D), in that order.
    pub figure_seven: Vec<LetterResult>,
}

/// Vision in the loop: letters written with the learned map while Alg. 1 observes the simulated
/// hand only through the four rendered cameras (`crate::vision::write_text_vision`), beside the
/// same letters with the ideal `SimTracker`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VisionLetters {
    /// Seed of the cameras' noise (the demo's seed + 1).
    pub seed: u64,
    /// Through the cameras, in the order of [`DemoParams::vision`].
    pub vision: Vec<LetterResult>,
    /// The same letters with the ideal tracker: this rule's learned-map letters of the same run
    /// (A–E from [`RuleRun::letters`], the others from [`RuleRun::alphabet`]).
    pub ideal: Vec<LetterResult>,
}

impl RuleRun {
    /// The rule's name: `paper`, `physical` or `custom` (file and figure names use it).
    #[must_use]
    pub fn name(&self) -> &'static str {
        self.rule.name()
    }
}

/// Table I: our rows with the learned map and with the exact model map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TableOne {
    /// With the learned forest map.
    pub learned: Vec<TableOneRow>,
    /// With the energy model's exact map (the plant's own workspace).
    pub model: Vec<TableOneRow>,
}

/// Written letters with both maps, in the same order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Letters {
    /// With the learned forest map.
    pub learned: Vec<LetterResult>,
    /// With the energy model's exact map.
    pub model: Vec<LetterResult>,
}

/// The first waypoints of one Table I object run with the learned map (as Fig. 4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RandomRun {
    /// The Table I object (1–5).
    pub object: usize,
    /// The start POM, palm frame, m.
    pub start: [f64; 3],
    /// Radius of the waypoint sphere, m.
    pub radius: f64,
    /// Each waypoint's run, in order.
    pub runs: Vec<WaypointRun>,
    /// The reachable bound: goals within d of a POM the start grasp reaches by valid steps
    /// (`None` when not computed).
    #[serde(default)]
    pub reachable: Option<usize>,
}

/// One waypoint of the random-waypoint run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaypointRun {
    /// The goal, palm frame, m.
    pub goal: [f64; 3],
    /// The POM path, palm frame, m (the first point is where the run started).
    pub path: Vec<[f64; 3]>,
    /// Whether ε < d was reached.
    pub reached: bool,
    /// Iterations used.
    pub iterations: usize,
    /// Final distance to the goal, m (−1 when nothing was observed).
    pub error: f64,
    /// Why the run stopped (Alg. 1's termination).
    pub termination: String,
}

/// The wall time of one stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageTime {
    /// The stage.
    pub stage: String,
    /// Seconds.
    pub seconds: f64,
}

impl DemoResults {
    /// The sum of the stage times, s.
    #[must_use]
    pub fn total_seconds(&self) -> f64 {
        self.stages.iter().map(|s| s.seconds).sum()
    }
}
