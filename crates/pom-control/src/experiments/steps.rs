//! How well a map honours the requested step size (`docs/fidelity.md`).

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use super::paper::TABLE_ONE;
use super::table_one::{TableOneParams, table_one_setup};
use super::{ExperimentError, MapKind, PlannerKind, Plant, controller};
use crate::controller::ControllerParams;
use crate::observe::ControlObserver;
use crate::outcome::Outcome;

/// How well a map honours the requested step size: the achieved POM step over the requested one,
/// per iteration of Alg. 1, over Table I's objects ([`step_honouring`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepHonouring {
    /// The requested POM step, m per iteration.
    pub request: f64,
    /// The median ratio achieved / requested.
    pub median_ratio: f64,
    /// The 10th percentile of the ratio.
    pub p10: f64,
    /// The 90th percentile of the ratio.
    pub p90: f64,
    /// Iterations measured (the ratios are 0 when none was).
    pub samples: usize,
}

#[derive(Debug, Default)]
struct StepWatch {
    request: f64,
    last: Option<(Point3<f64>, f64)>,
    ratios: Vec<f64>,
}

impl ControlObserver for StepWatch {
    fn on_pom(&mut self, _i: usize, pom: &Point3<f64>, e: f64) {
        if let Some((prev, prev_e)) = self.last {
            // Only iterations whose reference was the full request (far from the goal).
            if prev_e > 2.0 * self.request {
                self.ratios.push((pom - prev).norm() / self.request);
            }
        }
        self.last = Some((*pom, e));
    }
    fn on_outcome(&mut self, _goal: &Point3<f64>, _o: &Outcome) {
        self.last = None;
    }
}

/// Measures how the achieved POM step follows the requested one: for each of Table I's objects,
/// `waypoints` of its seeded waypoints are each approached for up to `iterations` iterations from
/// the start grasp, with a reference of exactly `request` metres per iteration (no slowing, no
/// landing), and every iteration whose reference was the full request gives achieved / requested.
///
/// `servo_cap`: whether the simulated servos limit each actuator's step as in every other run
/// ([`crate::sim::servo_step_cap`], 1.5 mm of POM motion for the strongest actuator alone), or
/// execute what the map asks (the map's own step, up to the actuator ranges).
///
/// # Errors
/// [`ExperimentError`] for a bad request or a plant that cannot grasp an object.
pub fn step_honouring(
    plant: &Plant,
    map: MapKind<'_>,
    request: f64,
    waypoints: usize,
    iterations: usize,
    servo_cap: bool,
) -> Result<StepHonouring, ExperimentError> {
    let params = TableOneParams {
        waypoints: waypoints.max(1),
        ..TableOneParams::default()
    };
    let control = ControllerParams::new()
        .speed(request)
        .slow_radius(1e-9)
        .min_fraction(1.0)
        .land(false)
        .tolerance(params.tolerance)
        .max_iterations(iterations.max(1));
    control.validate()?;
    let mut ratios = Vec::new();
    for object in &TABLE_ONE {
        let (start, mut setup, goals) =
            table_one_setup(&object.triangle()?, object.object, plant, &params)?;
        if !servo_cap {
            setup.max_step = 1.0;
        }
        // Greedy: what is measured is the map's answer to Alg. 1's own reference.
        let mut c = controller(&setup, plant, map, control, &PlannerKind::Greedy)?;
        for w in &goals {
            setup.reset(start.clone());
            let mut watch = StepWatch {
                request,
                ..StepWatch::default()
            };
            c.reach(w, &mut watch)?;
            ratios.extend(watch.ratios);
        }
    }
    ratios.sort_by(f64::total_cmp);
    let at = |q: f64| {
        if ratios.is_empty() {
            0.0
        } else {
            ratios[((ratios.len() - 1) as f64 * q).round() as usize]
        }
    };
    Ok(StepHonouring {
        request,
        median_ratio: at(0.5),
        p10: at(0.1),
        p90: at(0.9),
        samples: ratios.len(),
    })
}
