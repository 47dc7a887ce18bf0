//! Robustness to model error (the paper's sim-to-real claim): Table I's completion with a map
//! learned on the nominal model, on plants whose springs, links or tracker differ.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::paper::TABLE_ONE;
use super::table_one::{TableOneParams, table_one_run_with, table_one_setup};
use super::{ExperimentError, MapKind, Plant};

/// One plant of the robustness experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobustnessRow {
    /// What differs from the nominal model.
    pub plant: String,
    /// Waypoints completed within 300 iterations, over the five Table I objects.
    pub completed_300: usize,
    /// Waypoints run.
    pub waypoints: usize,
    /// Completion, %.
    pub percent: f64,
    /// Drop from the nominal plant, percentage points (positive = worse).
    pub drop_pp: f64,
}

/// The variants of the robustness experiment (the paper's sim-to-real claim): the nominal plant,
/// spring constants ±30 %, link lengths ±3 % and tracker noise of 0.3 mm.
///
/// # Errors
/// The energy model's errors for an invalid scaling.
pub fn robustness_plants(base: &Plant, seed: u64) -> Result<Vec<(String, Plant)>, ExperimentError> {
    use underactuated_energy::Scale;
    let nominal = base.model.as_ref();
    let scaled = |name: &str, scale: Scale| -> Result<(String, Plant), ExperimentError> {
        let model = Arc::new(nominal.scaled(scale)?);
        Ok((
            name.to_owned(),
            // The base plant's rule, friction and tracker: only the model is scaled.
            Plant {
                model,
                ..base.clone()
            },
        ))
    };
    let one = Scale::default();
    Ok(vec![
        ("nominal".to_owned(), base.clone()),
        scaled(
            "springs +30%",
            Scale {
                stiffness: 1.3,
                ..one
            },
        )?,
        scaled(
            "springs −30%",
            Scale {
                stiffness: 0.7,
                ..one
            },
        )?,
        scaled(
            "links +3%",
            Scale {
                length: 1.03,
                ..one
            },
        )?,
        scaled(
            "links −3%",
            Scale {
                length: 0.97,
                ..one
            },
        )?,
        (
            "tracker noise 0.3 mm".to_owned(),
            Plant {
                noise: 3e-4,
                seed,
                ..base.clone()
            },
        ),
    ])
}

/// Table I's completion at 300 iterations for each plant of [`robustness_plants`], with the map
/// learned on the nominal model. A plant that cannot grasp an object counts that object's
/// waypoints as missed.
///
/// # Errors
/// As [`robustness_plants`].
pub fn robustness(
    base: &Plant,
    map: MapKind<'_>,
    params: &TableOneParams,
) -> Result<Vec<RobustnessRow>, ExperimentError> {
    let mut rows = Vec::new();
    let mut nominal_percent = None;
    for (name, plant) in robustness_plants(base, params.seed)? {
        let mut completed = 0;
        for object in &TABLE_ONE {
            let Ok((start, setup, waypoints)) = object
                .triangle()
                .map_err(ExperimentError::from)
                .and_then(|t| table_one_setup(&t, object.object, &plant, params))
            else {
                continue;
            };
            let cp = params
                .control
                .tolerance(params.tolerance)
                .max_iterations(300);
            completed += table_one_run_with(
                &setup,
                &start,
                &plant,
                map,
                &params.planner,
                &waypoints,
                cp,
                &mut (),
            )?
            .completed;
        }
        let total = params.waypoints * TABLE_ONE.len();
        let percent = 100.0 * completed as f64 / total as f64;
        let base = *nominal_percent.get_or_insert(percent);
        rows.push(RobustnessRow {
            plant: name,
            completed_300: completed,
            waypoints: total,
            percent,
            drop_pp: base - percent,
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use underactuated_energy::ValidityRule;

    #[test]
    fn every_variant_keeps_the_base_plants_rule_and_differs_only_where_it_says() {
        let base = Plant::with_rule(ValidityRule::paper());
        assert_ne!(
            base.settings,
            Plant::nominal().settings,
            "a base unlike the default"
        );
        let plants = robustness_plants(&base, 7).unwrap();
        assert_eq!(plants.len(), 6);
        for (name, p) in &plants {
            assert_eq!(
                p.settings, base.settings,
                "{name}: the base's rule and friction"
            );
        }
        // The tracker-noise variant is the base's model with noise; the scaled ones keep the
        // base's perfect tracker.
        let (_, noisy) = plants.last().unwrap();
        assert!(Arc::ptr_eq(&noisy.model, &base.model));
        assert!((noisy.noise - 3e-4).abs() < 1e-18 && noisy.seed == 7);
        for (name, p) in &plants[1..5] {
            assert!(
                !Arc::ptr_eq(&p.model, &base.model),
                "{name}: a scaled model"
            );
            assert!(p.noise.abs() < 1e-18, "{name}");
        }
    }
}
