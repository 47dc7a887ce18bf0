//! `--planner` and MPC's flags, shared by every command that closes Alg. 1's loop (`write`,
//! `eval table1`, `workspace --controller`, `run`, `demo`).

use pom_control::GraphParams;
use pom_control::MpcParams;
use pom_control::experiments::PlannerKind;

use super::CliError;

/// What chooses each step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PlannerName {
    /// Alg. 1's own step: straight towards the goal through the map (the paper's).
    #[default]
    Greedy,
    /// Model-predictive control: candidate moves rolled out over the map and the map file's
    /// feasibility model, stepping around what greedy walks into (docs/planning.md).
    Mpc,
    /// Simulation only: a path through the reachable set's actuation lattice, the oracle bound.
    Graph,
}

impl PlannerName {
    /// The name the flag and the JSON use.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Greedy => "greedy",
            Self::Mpc => "mpc",
            Self::Graph => "graph",
        }
    }
}

/// `--planner` and the MPC's parameters.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct PlannerArgs {
    /// What chooses each step: `greedy` (Alg. 1), `mpc` (looks ahead over the map and the map
    /// file's feasibility model) or `graph` (simulation only: the reachable set's lattice, the
    /// oracle bound). See docs/planning.md.
    #[arg(long, value_enum, default_value_t = PlannerName::Greedy)]
    pub planner: PlannerName,
    /// MPC: moves per rollout H (1–50; default 4).
    #[arg(long)]
    pub horizon: Option<usize>,
    /// MPC: the least survival probability of a step it sends, in (0, 1) (default 0.9).
    #[arg(long)]
    pub min_survival: Option<f64>,
    /// MPC: the cost of risk, mm per unit of −ln(survival) (default 1).
    #[arg(long)]
    pub risk_weight_mm: Option<f64>,
    /// MPC: iterations without progress before a goal is given up as unreachable (default 10).
    #[arg(long)]
    pub patience: Option<usize>,
    /// MPC: seeded random candidate moves beside the structured ones (0–1024; default 0).
    #[arg(long)]
    pub mpc_samples: Option<usize>,
    /// MPC: the seed of its random parts (default 0).
    #[arg(long)]
    pub planner_seed: Option<u64>,
}

impl PlannerArgs {
    /// The MPC flags that were given, by name.
    fn given(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        if self.horizon.is_some() {
            v.push("--horizon");
        }
        if self.min_survival.is_some() {
            v.push("--min-survival");
        }
        if self.risk_weight_mm.is_some() {
            v.push("--risk-weight-mm");
        }
        if self.patience.is_some() {
            v.push("--patience");
        }
        if self.mpc_samples.is_some() {
            v.push("--mpc-samples");
        }
        if self.planner_seed.is_some() {
            v.push("--planner-seed");
        }
        v
    }

    /// The MPC's parameters (`None` for another planner), checked.
    ///
    /// # Errors
    /// [`CliError::BadInput`] for a bad value, or an MPC flag with another planner.
    pub(crate) fn mpc_params(&self) -> Result<Option<MpcParams>, CliError> {
        if self.planner != PlannerName::Mpc {
            if let Some(flag) = self.given().first() {
                return Err(CliError::BadInput(format!(
                    "{flag} is a parameter of --planner mpc, not of --planner {}",
                    self.planner.name()
                )));
            }
            return Ok(None);
        }
        let d = MpcParams::default();
        let p = MpcParams {
            horizon: self.horizon.unwrap_or(d.horizon),
            samples: self.mpc_samples.unwrap_or(d.samples),
            min_survival: self.min_survival.unwrap_or(d.min_survival),
            risk_weight: self.risk_weight_mm.map_or(d.risk_weight, |mm| mm / 1000.0),
            patience: self.patience.unwrap_or(d.patience),
            seed: self.planner_seed.unwrap_or(d.seed),
            ..d
        };
        p.validate()
            .map_err(|e| CliError::BadInput(format!("--planner mpc: {e}")))?;
        Ok(Some(p))
    }
}

impl PlannerArgs {
    /// The experiments' planner choice.
    ///
    /// # Errors
    /// As [`PlannerArgs::mpc_params`].
    pub(crate) fn kind(&self) -> Result<PlannerKind, CliError> {
        let mpc = self.mpc_params()?;
        Ok(match self.planner {
            PlannerName::Greedy => PlannerKind::Greedy,
            PlannerName::Mpc => PlannerKind::Mpc(mpc.unwrap_or_default()),
            PlannerName::Graph => PlannerKind::Graph(GraphParams::default()),
        })
    }
}

impl PlannerArgs {
    /// Refuses `--planner mpc` with a learned map whose file has no feasibility model (`None`:
    /// the model map, whose plant answers exactly), before any work.
    ///
    /// # Errors
    /// [`CliError::BadInput`] saying how to get a map with one.
    pub(crate) fn check_map(&self, map: Option<&pom_control::LearnedMap>) -> Result<(), CliError> {
        if self.planner == PlannerName::Mpc && map.is_some_and(|m| m.feasibility().is_none()) {
            return Err(CliError::BadInput(
                "--planner mpc: the map has no feasibility model: collect the pairs again with \
                 this version's `dexmanip collect` (it records the steps that lose the grasp), \
                 then `dexmanip train`"
                    .into(),
            ));
        }
        Ok(())
    }
}
