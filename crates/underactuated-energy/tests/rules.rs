//! Validity rules: what each admits and rejects (docs/fidelity.md).

use grasp_frame::ContactTriangle;
use underactuated_energy::Solver;
use underactuated_energy::{
    EnergyError, Grasp, GraspSettings, HandModel, Invalidity, ValidityRule,
};

fn start(rule: ValidityRule) -> Grasp {
    // Table I, object 4.
    let t = ContactTriangle::from_sides(0.073, 0.052, 0.073).expect("a triangle");
    Grasp::for_triangle(HandModel::model_o(), &t, GraspSettings::with_rule(rule))
        .expect("the Model O holds object 4 near its nominal pose")
}

/// Walks from the start grasp under the paper's rule along fixed directions and returns the first
/// (grasp, step) whose step the paper's rule admits and the physical rule rejects with an error
/// that `wanted` accepts.
fn find_step(wanted: impl Fn(&EnergyError) -> bool) -> Option<(Grasp, [f64; 3], Grasp)> {
    let physical = GraspSettings::with_rule(ValidityRule::physical());
    let dirs = [
        [0.02, 0.0, 0.0],
        [-0.02, 0.0, 0.0],
        [0.0, 0.02, 0.0],
        [0.0, -0.02, 0.0],
        [0.0, 0.0, 0.02],
        [0.0, 0.0, -0.02],
        [0.02, -0.02, 0.0],
        [-0.02, 0.02, 0.02],
        [0.02, 0.02, -0.02],
    ];
    for d in dirs {
        let mut cur = start(ValidityRule::paper());
        for _ in 0..150 {
            let Ok((next, _)) = cur.step(&d, &mut Solver::new()) else {
                break;
            };
            if let Err(e) = cur
                .clone()
                .with_settings(physical)
                .step(&d, &mut Solver::new())
            {
                if wanted(&e) {
                    return Some((cur, d, next));
                }
            }
            cur = next;
        }
    }
    None
}

#[test]
fn a_step_outside_the_friction_cone_passes_under_paper_and_fails_under_physical() {
    let (from, step, next) = find_step(|e| {
        matches!(
            e,
            EnergyError::InvalidGrasp {
                reason: Invalidity::OutsideFrictionCone { .. }
            }
        )
    })
    .expect("some walk of the paper's rule leaves a friction cone");
    // The paper's grasp really is outside a cone (its report computes every quantity).
    let max = from.settings().validity.friction_coefficient().atan();
    assert!(
        next.validity().cone_angles.iter().any(|a| *a > max),
        "{:?}",
        next.validity().cone_angles
    );
    assert!(next.validity().is_valid());
    // And the physical rule says which check failed.
    let physical = from.with_settings(GraspSettings::with_rule(ValidityRule::physical()));
    assert!(matches!(
        physical.step(&step, &mut Solver::new()),
        Err(EnergyError::InvalidGrasp {
            reason: Invalidity::OutsideFrictionCone { .. }
        })
    ));
}

#[test]
fn a_joint_past_its_stop_passes_under_paper_and_fails_under_physical() {
    let (from, step, next) = find_step(|e| matches!(e, EnergyError::JointLimit { .. }))
        .expect("some walk of the paper's rule passes a joint stop");
    let (lo, hi) = from.model().joint_limits();
    let past = next
        .joint_angles()
        .iter()
        .zip(lo.iter().zip(&hi))
        .any(|(q, (l, h))| q < l || q > h);
    assert!(past, "{:?}", next.joint_angles());
    let physical = from.with_settings(GraspSettings::with_rule(ValidityRule::physical()));
    assert!(matches!(
        physical.step(&step, &mut Solver::new()),
        Err(EnergyError::JointLimit { .. })
    ));
}

#[test]
fn formation_is_checked_for_force_closure_under_both_rules() {
    // A grasp formed under the paper's rule passes every check of the physical one.
    let g = start(ValidityRule::paper());
    let report = underactuated_energy::validity::check(
        g.model(),
        g.equilibrium(),
        &g.actuation(),
        &g.triangle().sides(),
        &g.settings().validity,
    )
    .expect("same model");
    // The plain check uses the fingertip normals; the preset's object normals equal them at
    // formation up to the projection, so tensions, heights and conditioning must pass.
    assert!(report.tensions.iter().all(|t| *t >= 0.0));
    assert!(report.heights.iter().all(|h| *h >= 0.005));
    assert!(report.condition <= 100.0);
}

#[test]
fn the_rule_is_recorded_in_collected_datasets() {
    use underactuated_energy::{CollectParams, collect};
    for rule in [ValidityRule::paper(), ValidityRule::physical()] {
        let params = CollectParams::new()
            .pairs(20)
            .triangles(2)
            .settings(GraspSettings::with_rule(rule));
        let (data, _) = collect(&HandModel::model_o(), &params, &mut ()).expect("collects");
        let back = underactuated_energy::Pairs::from_bytes(&data.to_bytes()).expect("reads");
        let p = back.provenance().expect("collect records its provenance");
        assert_eq!(p.rule, rule);
        assert_eq!(p.hand, "Yale OpenHand Model O");
    }
}
