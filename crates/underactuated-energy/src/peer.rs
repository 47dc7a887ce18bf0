//! Equilibrium problems exported for an independent solver (scipy's SLSQP in
//! `tests/peers/energy_slsqp.py`), with our solutions and validity verdicts. The JSON schema is
//! documented in `docs/model.md`.

use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{EnergyError, Result};
use crate::grasp::{Grasp, GraspSettings};
use crate::init::RandomGraspParams;
use crate::model::{HandModel, HandSpec};
use crate::solver::{Equilibrium, Solver};

/// One equilibrium problem: minimise the model's energy from `start` subject to the tendons at
/// `actuation`, the triangle `triangle` and the joint limits; plus our answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PeerProblem {
    /// `"model_o"` (square: no freedom), `"three_joint"` (three degrees of freedom for the
    /// energy) or `"model_o_slack"` (the Model O with slack-able tendons, one let out far).
    pub kind: String,
    /// Whether the tendon constraints are inequalities c_i ≥ 0 (slack-able tendons).
    pub slack_tendons: bool,
    /// The hand (the model-file schema).
    pub model: HandSpec,
    /// The start (the previous equilibrium), rad.
    pub start: Vec<f64>,
    /// The actuation a, rad.
    pub actuation: [f64; 3],
    /// The triangle sides T (t_12, t_23, t_31), m.
    pub triangle: [f64; 3],
    /// The friction coefficient of the validity check.
    pub friction: f64,
    /// The condition-number bound of the validity check.
    pub max_condition: f64,
    /// The least contact height of the validity check, m.
    pub min_height: f64,
    /// Our q*, rad.
    pub solution: Vec<f64>,
    /// Our multipliers: tensions then contact forces, N.
    pub multipliers: [f64; 6],
    /// Which of our tendons are taut at q*.
    pub taut: [bool; 3],
    /// Our validity verdict.
    pub valid: bool,
    /// The failed check's name when invalid (`NegativeTension`, `OutsideFrictionCone`, …).
    pub failure: Option<String>,
}

/// `count` problems from `seed`: every fourth on the three-joint hand, every eighth (from the
/// second) on the Model O with slack-able tendons and one tendon let out by 0.1–0.4 rad, the rest
/// on the Model O. Each starts at a random valid grasp and asks for the equilibrium after a random
/// actuation step of size 0.02–0.12 rad (some of which lose validity, so both verdicts occur).
///
/// # Errors
/// The errors of [`Grasp::random`] (not for the built-in models).
pub fn peer_problems(count: usize, seed: u64) -> Result<Vec<PeerProblem>> {
    let model_o = Arc::new(HandModel::model_o());
    let demo = Arc::new(HandModel::three_joint_demo());
    let settings = GraspSettings::default();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut solver = Solver::new();
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let (kind, model) = if out.len() % 4 == 3 {
            ("three_joint", Arc::clone(&demo))
        } else if out.len() % 8 == 1 {
            ("model_o_slack", Arc::clone(&model_o))
        } else {
            ("model_o", Arc::clone(&model_o))
        };
        let slack = kind == "model_o_slack";
        let (grasp, _) = Grasp::random(
            Arc::clone(&model),
            &mut rng,
            &RandomGraspParams::new(),
            settings,
        )?;
        let size: f64 = rng.random_range(0.02..0.12);
        let dir: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let norm = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2])
            .sqrt()
            .max(1e-3);
        let mut a = [0, 1, 2].map(|i| grasp.actuation()[i] + dir[i] / norm * size);
        if slack {
            // Let one tendon out far enough that, taut, it would have to push.
            let f = rng.random_range(0..3usize);
            a[f] -= rng.random_range(0.1..0.4);
        }
        let options = settings.solve.slack_tendons(slack);
        let Ok(eq) = solver.solve(
            &model,
            &grasp.triangle(),
            &a,
            grasp.joint_angles(),
            &options,
        ) else {
            continue;
        };
        // The verdict as a step of the start grasp would give it (with object normals, the
        // start grasp's normals carried with the grasp frame).
        let (valid, failure) = match Grasp::finish(
            Arc::clone(&model),
            grasp.triangle(),
            a,
            eq.clone(),
            settings,
            Some(grasp.contact_normals_in_frame()),
            &mut solver.ws,
        ) {
            Ok(_) => (true, None),
            Err(EnergyError::InvalidGrasp { reason }) => {
                (false, Some(failure_name(&reason).to_owned()))
            }
            Err(_) => continue,
        };
        out.push(PeerProblem {
            kind: kind.to_owned(),
            slack_tendons: slack,
            taut: eq.taut,
            model: model.spec().clone(),
            start: grasp.joint_angles().to_vec(),
            actuation: a,
            triangle: grasp.triangle().sides(),
            friction: 1.0,
            max_condition: 100.0,
            min_height: 0.005,
            multipliers: multipliers6(&eq),
            solution: eq.joint_angles,
            valid,
            failure,
        });
    }
    Ok(out)
}

fn multipliers6(eq: &Equilibrium) -> [f64; 6] {
    let t = eq.tensions;
    let l = eq.contact_forces;
    [t[0], t[1], t[2], l[0], l[1], l[2]]
}

/// The name of a failed check, as the peer reports it.
#[must_use]
pub fn failure_name(f: &crate::validity::Invalidity) -> &'static str {
    use crate::validity::Invalidity as I;
    match f {
        I::IllConditioned { .. } => "IllConditioned",
        I::NegativeTension { .. } => "NegativeTension",
        I::BelowPalm { .. } => "BelowPalm",
        I::NotPressing { .. } => "NotPressing",
        I::OutsideFrictionCone { .. } => "OutsideFrictionCone",
        I::NotStable { .. } => "NotStable",
    }
}
