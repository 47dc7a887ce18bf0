//! The model-sensitivity study of `docs/fidelity.md`: Table I under each validity rule and with
//! one choice of the Model O changed at a time.

use std::sync::Arc;

use serde::{Deserialize, Serialize};
use underactuated_energy::{GraspSettings, HandModel, ValidityRule};

use super::paper::TABLE_ONE;
use super::table_one::{TABLE_ONE_SPEED, TableOneParams, TableOneRow, table_one_maps};
use super::{ExperimentError, MapKind, Plant};
use crate::controller::ControllerParams;
use crate::learned::LearnedMap;

/// One configuration of the sensitivity study (`docs/fidelity.md`): a hand model, a validity
/// rule and a Table I speed.
#[derive(Debug, Clone)]
pub struct SensitivityCase {
    /// What differs from the baseline, for the table.
    pub label: String,
    /// The plant (and the hand the learned map's pairs are collected on).
    pub model: HandModel,
    /// The rule of the collection and the plant.
    pub rule: ValidityRule,
    /// Table I's speed, m per iteration.
    pub speed: f64,
}

/// The Model O preset with `edit` applied to its spec.
fn model_o_with(
    edit: impl Fn(&mut underactuated_energy::HandSpec),
) -> Result<HandModel, ExperimentError> {
    let mut spec = HandModel::model_o().spec().clone();
    edit(&mut spec);
    Ok(spec.build()?)
}

/// The sensitivity study's configurations: each rule on the URDF's Model O at Table I's speed,
/// then one choice changed at a time — the speed (1 mm), the distal travel (2.0 rad), the
/// per-step checks (force closure at formation with joint stops, with and without the tension
/// check), the proximal springs' rest (upright, π/2), and the bases and proximal link of the
/// preset before the URDF (thumb (0, 40) mm, fingers (±26, −30.4) mm, 62.5 mm, distal travel
/// π/2, proximal π).
///
/// # Errors
/// [`ExperimentError::Energy`] if a variant is not a valid model (it always is).
pub fn sensitivity_cases() -> Result<Vec<SensitivityCase>, ExperimentError> {
    use underactuated_energy::ForceChecks;
    let urdf = HandModel::model_o();
    let (paper, physical) = (ValidityRule::paper(), ValidityRule::physical());
    let distal_2 = model_o_with(|s| {
        for f in &mut s.fingers {
            f.joints[1].upper = 2.0;
        }
    })?;
    let upright = model_o_with(|s| {
        for f in &mut s.fingers {
            f.joints[0].rest_angle = std::f64::consts::FRAC_PI_2;
        }
    })?;
    let before = model_o_with(|s| {
        let bases = [[0.0, 0.040], [0.026, -0.0304], [-0.026, -0.0304]];
        for (f, b) in s.fingers.iter_mut().zip(bases) {
            f.base[0] = b[0];
            f.base[1] = b[1];
            f.closing_azimuth = (-b[1]).atan2(-b[0]);
            f.joints[0].link_length = 0.0625;
            f.joints[0].upper = std::f64::consts::PI;
            f.joints[1].upper = std::f64::consts::FRAC_PI_2;
        }
    })?;
    let formation_stops = ValidityRule::custom(ForceChecks::AtFormation, true, true)?;
    let formation_stops_no_tension = ValidityRule::custom(ForceChecks::AtFormation, true, false)?;
    let case = |label: &str, model: &HandModel, rule, speed| SensitivityCase {
        label: label.to_owned(),
        model: model.clone(),
        rule,
        speed,
    };
    let v = TABLE_ONE_SPEED;
    Ok(vec![
        case("paper rule, URDF Model O", &urdf, paper, v),
        case("physical rule, URDF Model O", &urdf, physical, v),
        case("paper rule, 1 mm per iteration", &urdf, paper, 1e-3),
        case("physical rule, 1 mm per iteration", &urdf, physical, 1e-3),
        case(
            "physical rule, distal travel 2.0 rad",
            &distal_2,
            physical,
            v,
        ),
        case(
            "force closure at formation, joint stops, tension every step",
            &urdf,
            formation_stops,
            v,
        ),
        case(
            "force closure at formation, joint stops, no tension check",
            &urdf,
            formation_stops_no_tension,
            v,
        ),
        case(
            "force closure at formation, joint stops, no tension check, distal 2.0 rad",
            &distal_2,
            formation_stops_no_tension,
            v,
        ),
        case(
            "paper rule, proximal rest upright (π/2)",
            &upright,
            paper,
            v,
        ),
        case(
            "physical rule, proximal rest upright (π/2)",
            &upright,
            physical,
            v,
        ),
        case(
            "paper rule, bases and ranges before the URDF",
            &before,
            paper,
            v,
        ),
        case(
            "physical rule, bases and ranges before the URDF (the landed tree's Model O)",
            &before,
            physical,
            v,
        ),
    ])
}

/// One row of the sensitivity table: Table I totals (of 5 × `waypoints`) at 100 and 300
/// iterations with the learned map and the oracle, and the reachable bound.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensitivityRow {
    /// The configuration.
    pub label: String,
    /// Its rule.
    pub rule: ValidityRule,
    /// Table I's speed, m per iteration.
    pub speed: f64,
    /// Waypoints run (all objects).
    pub waypoints: usize,
    /// Learned map: completed at 100 and 300 iterations.
    pub learned: [usize; 2],
    /// Exact model map: completed at 100 and 300 iterations.
    pub model: [usize; 2],
    /// Waypoints inside the reachable set.
    pub reachable: usize,
}

/// Runs one sensitivity case: collects `pairs` pairs on the case's hand under its rule, trains
/// the forest with `forest`, and runs Table I (`waypoints` per object, seeded) with the learned
/// and the exact map, with the reachable bound.
///
/// # Errors
/// The collection's, the forest's and the experiments' errors.
pub fn sensitivity_row(
    case: &SensitivityCase,
    pairs: usize,
    forest: &forest::ForestParams,
    waypoints: usize,
    seed: u64,
) -> Result<SensitivityRow, ExperimentError> {
    let collect = underactuated_energy::CollectParams::new()
        .pairs(pairs)
        .triangles((pairs / 58).max(1))
        .seed(seed)
        .settings(GraspSettings::with_rule(case.rule))
        // The map alone is trained: no boundary walks (the pairs are the same bytes).
        .boundary_per_pair(0);
    let (data, _) = underactuated_energy::collect(&case.model, &collect, &mut ())?;
    let map = LearnedMap::train_on_pairs(&data, forest)?;
    let plant = Plant {
        model: Arc::new(case.model.clone()),
        settings: GraspSettings::with_rule(case.rule),
        ..Plant::nominal()
    };
    let params = TableOneParams {
        waypoints,
        seed: seed + 1,
        control: ControllerParams::new().speed(case.speed),
        ..TableOneParams::default()
    };
    let rows = table_one_maps(
        &plant,
        &[MapKind::Learned(&map), MapKind::Exact],
        &params,
        &|_| {},
    )?;
    let sum = |rows: &[TableOneRow], budget: usize| -> usize {
        rows.iter()
            .map(|r| {
                if budget == 100 {
                    r.completed_100
                } else {
                    r.completed_300
                }
            })
            .sum()
    };
    Ok(SensitivityRow {
        label: case.label.clone(),
        rule: case.rule,
        speed: case.speed,
        waypoints: waypoints * TABLE_ONE.len(),
        learned: [sum(&rows[0], 100), sum(&rows[0], 300)],
        model: [sum(&rows[1], 100), sum(&rows[1], 300)],
        reachable: rows[0].iter().filter_map(|r| r.reachable).sum(),
    })
}
