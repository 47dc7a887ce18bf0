//! Checks shared by the integration tests.

use grasp_frame::{GraspFrame, Twist};
use nalgebra::Vector3;
use std::sync::Arc;
use underactuated_energy::Solver;

use underactuated_energy::{Grasp, GraspSettings, HandModel, RandomGraspParams};

/// Every column of `g`'s transition map (∂X/∂a) equals central differences of the solver's
/// grasp frame to `tol_rel` of the column's largest entry.
pub(crate) fn transition_map_matches_central_differences(g: &Grasp, tol_rel: f64) {
    let map = g.transition_map(&mut Solver::new()).expect("valid grasp");
    let h = 1e-6;
    for act in 0..3 {
        let mut up = g.actuation();
        up[act] += h;
        let mut dn = g.actuation();
        dn[act] -= h;
        let frame_at = |a: [f64; 3]| {
            let eq = Solver::new()
                .solve(
                    g.model(),
                    &g.triangle(),
                    &a,
                    g.joint_angles(),
                    &g.settings().solve_options(),
                )
                .expect("small step converges");
            let p = g.model().contacts(&eq.joint_angles).expect("valid q");
            GraspFrame::from_contacts(p[0], p[1], p[2]).expect("valid contacts")
        };
        let tw = Twist::between(frame_at(dn).pose(), frame_at(up).pose()).scaled(1.0 / (2.0 * h));
        let col = map.column(act);
        let fd = Vector3::new(tw.translation.x, tw.translation.y, tw.translation.z);
        let fr = tw.rotation;
        let scale = col.amax();
        for r in 0..3 {
            assert!(
                (col[r] - fd[r]).abs() <= tol_rel * scale,
                "act {act} row {r}: {} vs {}",
                col[r],
                fd[r]
            );
            assert!(
                (col[3 + r] - fr[r]).abs() <= tol_rel * scale,
                "act {act} row {}: {} vs {}",
                3 + r,
                col[3 + r],
                fr[r]
            );
        }
    }
}

/// A random valid grasp of `model` with the default parameters and settings, seeded.
pub(crate) fn random_grasp(model: Arc<HandModel>, seed: u64) -> Grasp {
    Grasp::random_seeded(
        model,
        seed,
        &RandomGraspParams::new(),
        GraspSettings::default(),
    )
    .expect("a random grasp is found")
}
