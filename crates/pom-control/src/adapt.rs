//! Adapting a learned map to the hand it runs on: the simulated pairs it was trained on plus
//! pairs observed on the hand (`dexmanip pairs`, `underactuated_energy::Observed`), the observed
//! ones counted `weight` times.
//!
//! The forest has no sample weights; a pair counted W times is W copies of its row. In a
//! bootstrap of as many draws as rows that is what a sample weight of W is: each copy is drawn
//! like any row, so the pair is drawn W times as often as a simulated one, and a leaf's average
//! weighs it W times. Where the hand was observed its pairs outnumber the simulated ones nearby
//! and decide the leaves; elsewhere the simulated pairs keep the map as it was — the map is
//! retrained on both, not fine-tuned on the observed pairs alone, which is what forgets
//! (`docs/transfer.md`).

use serde::{Deserialize, Serialize};
use underactuated_energy::Pairs;

use crate::learned::{LearnedMap, LearnedMapError};

/// The default weight of an observed pair: 5 (`docs/transfer.md`, "Learning from the hand": a
/// 10-minute explore of a few thousand pairs then weighs about as much as the paper's 29,000
/// simulated ones, and A–E on a mismatched hand improved up to 5 and no further).
pub const DEFAULT_REAL_WEIGHT: usize = 5;

/// The largest weight of an observed pair: 1,000 (the rows are copied, so the weight is memory).
pub const MAX_REAL_WEIGHT: usize = 1000;

/// What an adapted map was trained on besides its simulated pairs, in its file's header
/// ([`MapInfo::adapted`](crate::MapInfo::adapted)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Adaptation {
    /// The simulated pairs.
    pub sim_pairs: usize,
    /// The observed pairs.
    pub real_pairs: usize,
    /// How many times each observed pair counted.
    pub real_weight: usize,
    /// The run logs the observed pairs came from.
    pub logs: Vec<String>,
    /// The hands those logs drove.
    pub hands: Vec<String>,
    /// The observed pairs' own warning (logs of different hands or rules mixed on purpose).
    pub warning: Option<String>,
}

/// Why a map could not be adapted.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AdaptError {
    /// The "observed" pairs are not marked as read from a hand's logs.
    #[error(
        "the observed pairs do not come from a hand's run logs (they record no logs: pairs of \
         `dexmanip collect` are simulated; make observed pairs with `dexmanip pairs`)"
    )]
    NotObserved,
    /// No observed pairs.
    #[error("no observed pairs")]
    Empty,
    /// A weight outside 1 to [`MAX_REAL_WEIGHT`].
    #[error("a real weight of {weight}: need 1 to {MAX_REAL_WEIGHT}")]
    Weight {
        /// The weight asked for.
        weight: usize,
    },
    /// Observed and simulated pairs of different validity rules.
    #[error(
        "the simulated pairs were collected under the {sim} rule, the observed ones under {real}"
    )]
    Rule {
        /// The simulated pairs' rule.
        sim: String,
        /// The observed pairs' rule.
        real: String,
    },
    /// Simulated pairs other than the ones the map was trained on ([`LearnedMap::refit`]).
    #[error("the map was trained on {expected}; the simulated pairs given are {found}")]
    NotTheMapsPairs {
        /// What the map's header says.
        expected: String,
        /// What the pairs are.
        found: String,
    },
    /// Training failed.
    #[error(transparent)]
    Learned(#[from] LearnedMapError),
}

/// Checks the two sets and returns the adaptation they make.
fn adaptation(sim: &Pairs, real: &Pairs, weight: usize) -> Result<Adaptation, AdaptError> {
    if !(1..=MAX_REAL_WEIGHT).contains(&weight) {
        return Err(AdaptError::Weight { weight });
    }
    let observed = real.observed().ok_or(AdaptError::NotObserved)?;
    if real.is_empty() {
        return Err(AdaptError::Empty);
    }
    let name = |p: &Pairs| p.provenance().map_or("unrecorded", |p| p.rule.name());
    if name(sim) != name(real) {
        return Err(AdaptError::Rule {
            sim: name(sim).to_owned(),
            real: name(real).to_owned(),
        });
    }
    let mut hands: Vec<String> = Vec::new();
    for l in &observed.logs {
        if !hands.contains(&l.hand) {
            hands.push(l.hand.clone());
        }
    }
    Ok(Adaptation {
        sim_pairs: sim.len(),
        real_pairs: real.len(),
        real_weight: weight,
        logs: observed.logs.iter().map(|l| l.path.clone()).collect(),
        hands,
        warning: observed.warning.clone(),
    })
}

impl LearnedMap {
    /// Trains a map on the simulated pairs `sim` and the observed pairs `real`, each observed pair
    /// counted `weight` times (see the module docs); its header records both
    /// ([`MapInfo::adapted`](crate::MapInfo::adapted)) and the simulated pairs' rule and hand.
    ///
    /// # Errors
    /// [`AdaptError`]: pairs not observed, none, a weight out of range, another rule, and
    /// the forest's errors.
    pub fn train_adapted_observed(
        sim: &Pairs,
        real: &Pairs,
        weight: usize,
        params: &impl forest::ParamGuard,
        observer: &impl forest::Observe,
    ) -> Result<Self, AdaptError> {
        let adapted = adaptation(sim, real, weight)?;
        let mut features = Vec::with_capacity((sim.len() + weight * real.len()) * 18);
        features.extend_from_slice(sim.feature_matrix());
        let mut targets = Vec::with_capacity((sim.len() + weight * real.len()) * 3);
        targets.extend_from_slice(sim.target_matrix());
        for _ in 0..weight {
            features.extend_from_slice(real.feature_matrix());
            targets.extend_from_slice(real.target_matrix());
        }
        let mut map = Self::train_observed(features, targets, params, observer)?;
        let info = map.info_mut();
        info.pairs = sim.len() + real.len();
        if let Some(p) = sim.provenance() {
            info.rule = Some(p.rule);
            info.hand = Some(p.hand.clone());
        }
        info.adapted = Some(adapted);
        Ok(map)
    }

    /// [`LearnedMap::train_adapted_observed`] with this map's forest parameters and feasibility
    /// model: `sim` must be the pairs the map was trained on (their count, hand and rule are
    /// checked against its header; the map file holds no training rows).
    ///
    /// # Errors
    /// [`AdaptError::NotTheMapsPairs`], and as [`LearnedMap::train_adapted_observed`].
    pub fn refit(
        &self,
        sim: &Pairs,
        real: &Pairs,
        weight: usize,
        observer: &impl forest::Observe,
    ) -> Result<Self, AdaptError> {
        let info = self.info();
        let trained_on = info.adapted.as_ref().map_or(info.pairs, |a| a.sim_pairs);
        let describe = |n: usize, hand: Option<&str>, rule: Option<&str>| {
            format!(
                "{n} pairs of the hand {:?} under the {} rule",
                hand.unwrap_or("unrecorded"),
                rule.unwrap_or("unrecorded")
            )
        };
        let expected = describe(
            trained_on,
            info.hand.as_deref(),
            info.rule.as_ref().map(|r| r.name()),
        );
        let found = describe(
            sim.len(),
            sim.provenance().map(|p| p.hand.as_str()),
            sim.provenance().map(|p| p.rule.name()),
        );
        if expected != found {
            return Err(AdaptError::NotTheMapsPairs { expected, found });
        }
        let params = self.forest().params().clone();
        let map = Self::train_adapted_observed(sim, real, weight, &params, observer)?;
        Ok(match self.feasibility() {
            Some(f) => map.with_feasibility(f.clone()),
            None => map,
        })
    }
}
