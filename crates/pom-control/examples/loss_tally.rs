//! Tallies what ends each Table I waypoint (300 iterations) and each letter A–E under the exact
//! model map: reached, iteration limit, or which check lost the grasp (numbers dropped, joint
//! stops marked upper or lower), with the POM's mean distance from its start when it ended.
//!
//! `cargo run --release -p pom-control --example loss_tally`
//!
//! Variants of the plant and controller, from the environment (for diagnosis only):
//! `FIXED=1` the fingertip normals instead of the object's, `KT=<N/m>` elastic tendons,
//! `MU=<μ>` the friction coefficient, `REST_P=<rad> REST_D=<rad>` the springs' rest angles,
//! `NOLAND=1` no landing step, `ONLY=<letters>` the letters to write, `RULE=paper|physical` the
//! validity rule (default physical).

use std::collections::BTreeMap;

use pom_control::experiments::{
    Plant, TABLE_ONE, TableOneParams, WRITING_OBJECT, WRITING_POM_HEIGHT, start_grasp, triangle,
};
use pom_control::letters::Letter;
use pom_control::sim::{ExactMap, SimError, SimTracker, Simulation};
use pom_control::{PomController, Termination, random_waypoints};
use underactuated_energy::EnergyError;
use underactuated_energy::peer::failure_name;

/// What ended a run: the termination's label, and for a lost grasp the energy model's error
/// kind (read from the typed failure, not from its message), joint stops marked upper or lower.
fn kind(t: &Termination) -> String {
    let Termination::GraspLost(failure) = t else {
        return t.label().to_owned();
    };
    match failure.downcast_ref::<SimError>() {
        Some(SimError::GraspLost(EnergyError::InvalidGrasp { reason })) => {
            format!("lost: invalid grasp, {}", failure_name(reason))
        }
        Some(SimError::GraspLost(EnergyError::JointLimit {
            joint,
            angle,
            lower,
            upper,
            ..
        })) => {
            let side = if (angle - lower).abs() < (angle - upper).abs() {
                "lower"
            } else {
                "upper"
            };
            format!("lost: joint {joint} at its {side} stop")
        }
        Some(SimError::GraspLost(e)) => {
            // The variant's name: `NotConverged { .. }` → `NotConverged`.
            let name = format!("{e:?}");
            let end = name.find([' ', '(', '{']).unwrap_or(name.len());
            format!("lost: {}", &name[..end])
        }
        _ => format!("lost: {failure}"),
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // RULE=paper|physical: the plant's validity rule (default physical, the library's default).
    let rule = match std::env::var("RULE") {
        Ok(name) => name.parse()?,
        Err(_) => underactuated_energy::ValidityRule::physical(),
    };
    let mut plant = Plant::with_rule(rule);
    println!("rule: {rule}");
    if let Some(k) = std::env::var("KT").ok().and_then(|v| v.parse::<f64>().ok()) {
        plant.model = std::sync::Arc::new(plant.model.with_tendon_stiffness(Some(k))?);
    }
    if let (Some(rp), Some(rd)) = (
        std::env::var("REST_P")
            .ok()
            .and_then(|v| v.parse::<f64>().ok()),
        std::env::var("REST_D")
            .ok()
            .and_then(|v| v.parse::<f64>().ok()),
    ) {
        let mut spec = plant.model.spec().clone();
        for f in &mut spec.fingers {
            f.joints[0].rest_angle = rp;
            f.joints[1].rest_angle = rd;
        }
        plant.model = std::sync::Arc::new(spec.build()?);
    }
    if std::env::var("FIXED").is_ok() {
        plant.model = std::sync::Arc::new(plant.model.with_object_normals(false));
    }
    if let Some(mu) = std::env::var("MU").ok().and_then(|v| v.parse::<f64>().ok()) {
        plant.settings.validity = plant.settings.validity.friction(mu);
    }
    let params = TableOneParams::default();
    let mut total: BTreeMap<String, (usize, f64)> = BTreeMap::new();
    for object in &TABLE_ONE {
        let s = object.sides.map(|v| v * 100.0);
        let tri = object.triangle()?;
        let start = start_grasp(&plant, &tri)?;
        let setup = Simulation::new(start.clone(), params.pom_height)?;
        let wps = random_waypoints(
            &setup.start,
            params.radius,
            params.waypoints,
            params.seed + object.object as u64,
        );
        let hand = pom_control::sim::SimHand::new(setup.sim.clone(), setup.max_step)?;
        let tracker = SimTracker::new(setup.sim.clone(), 0.0, 0.0, 0)?;
        let map = ExactMap::new(setup.sim.clone());
        let cp = params
            .control
            .tolerance(params.tolerance)
            .max_iterations(300)
            .land(std::env::var("NOLAND").is_err());
        let mut c = PomController::new(hand, tracker, map, cp)?;
        let mut tally: BTreeMap<String, (usize, f64)> = BTreeMap::new();
        for w in &wps {
            let o = c.reach(w, &mut ())?;
            let pom = setup.sim.borrow().pom_pose().translation.vector;
            let dist = (pom - setup.start.coords).norm();
            let k = kind(&o.termination);
            let e = tally.entry(k.clone()).or_default();
            e.0 += 1;
            e.1 += dist;
            let e = total.entry(k).or_default();
            e.0 += 1;
            e.1 += dist;
            if !o.reached() {
                setup.reset(start.clone());
            }
        }
        println!(
            "object {} T={:?} cm, servo cap {:.4} rad",
            object.object, s, setup.max_step
        );
        for (k, (n, d)) in &tally {
            println!(
                "  {k:100} {n:4}  POM {:.1} mm from start (mean)",
                1000.0 * d / *n as f64
            );
        }
    }
    println!("all objects (300 it.)");
    for (k, (n, d)) in &total {
        println!(
            "  {k:100} {n:4}  POM {:.1} mm from start (mean)",
            1000.0 * d / *n as f64
        );
    }
    for ch in ['A', 'B', 'C', 'D', 'E'] {
        let tri = triangle(WRITING_OBJECT)?;
        let start = start_grasp(&plant, &tri)?;
        let setup = Simulation::new(start, WRITING_POM_HEIGHT)?;
        let letter = Letter::new(ch).ok_or("letter")?;
        if std::env::var("ONLY").is_ok_and(|v| !v.contains(ch)) {
            continue;
        }
        let wps = letter.waypoints_at(&setup.start);
        let hand = pom_control::sim::SimHand::new(setup.sim.clone(), setup.max_step)?;
        let tracker = SimTracker::new(setup.sim.clone(), 0.0, 0.0, 0)?;
        let map = ExactMap::new(setup.sim.clone());
        let cp = pom_control::ControllerParams::new()
            .tolerance(2e-3)
            .max_iterations(300)
            .land(std::env::var("NOLAND").is_err());
        let mut c = PomController::new(hand, tracker, map, cp)?;
        let outs = c.run_waypoints(&wps, &mut ())?;
        print!("letter {ch}: ");
        for (i, o) in outs.iter().enumerate() {
            let pom = setup.sim.borrow().pom_pose().translation.vector;
            print!(
                "wp{i} {} ({} it, ε {:.1} mm, POM {:.1} mm from start); ",
                kind(&o.termination),
                o.iterations,
                o.error * 1000.0,
                (pom - setup.start.coords).norm() * 1000.0
            );
        }
        println!();
    }
    Ok(())
}
