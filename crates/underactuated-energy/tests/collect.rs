//! Collection: determinism across thread counts, the dataset's contents, parameter errors, and a
//! property that no NaN leaves a public call.

use std::sync::Arc;
use underactuated_energy::Solver;

use grasp_frame::{ContactTriangle, FEATURE_NAMES, features};
use proptest::prelude::*;
use underactuated_energy::{
    CollectParams, EnergyError, Grasp, GraspSettings, HandModel, Observer, Pairs,
    RandomGraspParams, TARGET_NAMES, collect,
};

fn run_in_pool(threads: usize, params: &CollectParams) -> Vec<u8> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    pool.install(|| {
        let (d, _) = collect(&HandModel::model_o(), params, &mut ()).expect("collects");
        d.to_bytes()
    })
}

#[test]
fn same_bytes_for_any_thread_count() {
    let params = CollectParams::new().pairs(150).triangles(40).seed(9);
    let one = run_in_pool(1, &params);
    let two = run_in_pool(2, &params);
    let three = run_in_pool(3, &params);
    assert_eq!(one, two);
    assert_eq!(one, three);
    let other = run_in_pool(2, &params.seed(10));
    assert_ne!(one, other);
}

/// Recording the lost steps changes neither the walk nor the pairs, is the same for any thread
/// count, counts every loss by reason and keeps at most its bound.
#[test]
fn rejected_steps_are_recorded_beside_the_same_pairs() {
    use underactuated_energy::{RejectReason, ValidityRule};
    let physical = GraspSettings::with_rule(ValidityRule::physical());
    let params = CollectParams::new()
        .pairs(400)
        .triangles(10)
        .seed(4)
        .settings(physical)
        .boundary_per_pair(0);
    let m = HandModel::model_o();
    let (with, report) = collect(&m, &params, &mut ()).expect("collects");
    let (without, report0) = collect(&m, &params.rejected_per_pair(0), &mut ()).expect("collects");
    assert_eq!(without.rejected_steps(), None);
    assert_eq!(without.to_bytes()[8], 3, "pairs alone stay format 3");
    assert_eq!(with.clone().with_rejected_steps(None), without);
    let r = with.rejected_steps().expect("recorded");
    assert!(report.lost_steps > 0, "the physical rule loses steps");
    assert_eq!(r.seen().total(), report.lost_steps as u64);
    assert_eq!(report.rejected_by_reason, *r.seen());
    assert_eq!(
        report0.rejected_by_reason,
        *r.seen(),
        "counted without records too"
    );
    assert_eq!(report.rejected_kept, r.len());
    assert!(r.len() <= with.len() && r.len() == report.lost_steps.min(r.len()));
    // A record's state is a state of its triangle: its sides are that triangle's pairs' T.
    for i in 0..r.len() {
        let t = r.triangle(i) as usize;
        let row = with
            .triangle_indices()
            .iter()
            .position(|k| *k as usize == t)
            .expect("the triangle has pairs");
        assert_eq!(&r.state(i)[9..], &with.features(row)[15..]);
        let da = r.step(i);
        let size = (da[0] * da[0] + da[1] * da[1] + da[2] * da[2]).sqrt();
        assert!((0.01 - 1e-12..=0.03 + 1e-12).contains(&size), "{size}");
    }
    assert!(RejectReason::ALL.iter().any(|c| r.seen().get(*c) > 0));
    // Deterministic with the records, whatever the threads.
    assert_eq!(run_in_pool(1, &params), run_in_pool(3, &params));
    // Bounded: a rule that loses many steps keeps at most one per pair with the default.
    let tight = params.step_size(0.2, 0.3).pairs(40).triangles(4);
    let (d, rep) = collect(&m, &tight, &mut ()).expect("collects");
    let kept = d.rejected_steps().expect("recorded").len();
    assert!(kept <= 40 && kept == rep.rejected_kept, "{kept}");
    assert!(
        rep.lost_steps > kept,
        "the bound was met: {} lost",
        rep.lost_steps
    );
    assert_eq!(rep.rejected_by_reason.total(), rep.lost_steps as u64);
    assert!(matches!(
        collect(&m, &params.rejected_per_pair(5), &mut ()),
        Err(EnergyError::InvalidParameter {
            name: "rejected_per_pair",
            ..
        })
    ));
}

#[derive(Default)]
struct Counter {
    started: Option<(usize, usize)>,
    calls: usize,
    last: (usize, usize),
}

impl Observer for Counter {
    fn started(&mut self, triangles: usize, pairs: usize) {
        self.started = Some((triangles, pairs));
    }
    fn progress(&mut self, triangles_done: usize, pairs_done: usize) {
        self.calls += 1;
        self.last = (triangles_done, pairs_done);
    }
}

#[test]
fn dataset_rows_are_steps_of_their_triangles() {
    let params = CollectParams::new().pairs(101).triangles(5).seed(3);
    let mut obs = Counter::default();
    let (d, report) = collect(&HandModel::model_o(), &params, &mut obs).expect("collects");
    assert_eq!(obs.started, Some((5, 101)));
    assert_eq!(obs.last, (5, 101));
    assert!(obs.calls >= 1);
    assert_eq!(d.len(), 101);
    assert_eq!(report.pairs, 101);
    assert_eq!(report.triangles, 5 + report.redrawn_triangles);
    // 101 = 5 × 20 + 1: the first triangle takes the extra pair.
    assert_eq!(d.triangle_indices().iter().filter(|t| **t == 0).count(), 21);
    assert_eq!(Pairs::feature_names(), FEATURE_NAMES);
    assert_eq!(Pairs::target_names(), TARGET_NAMES);
    for i in 0..d.len() {
        let (x, step, t) = features::decode(d.features(i)).expect("valid features");
        let r = t.virtual_radius();
        assert!((0.035..=0.055).contains(&r));
        assert!(x.origin().z > 0.05);
        let da = d.targets(i);
        let size = (da[0] * da[0] + da[1] * da[1] + da[2] * da[2]).sqrt();
        assert!((0.01 - 1e-12..=0.03 + 1e-12).contains(&size), "{size}");
        assert!(step.translation.norm() < 0.005);
    }
    assert!(report.mean_step_translation > 0.0 && report.mean_step_rotation > 0.0);
    assert!(report.coverage.mean_spread > 0.0);
    // Save, load, CSV.
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("pairs.bin");
    d.save(&path).expect("writes");
    assert_eq!(Pairs::load(&path).expect("reads"), d);
    let csv = dir.path().join("pairs.csv");
    d.to_csv(&csv).expect("writes");
    let text = std::fs::read_to_string(&csv).expect("reads");
    assert_eq!(text.lines().count(), 102);
    let missing = dir.path().join("none.bin");
    assert!(matches!(
        Pairs::load(&missing).unwrap_err(),
        EnergyError::Io { .. }
    ));
}

#[test]
fn bad_collection_parameters_are_named() {
    let m = HandModel::model_o();
    assert_eq!(
        collect(&m, &CollectParams::new().triangles(0), &mut ()).unwrap_err(),
        EnergyError::InvalidParameter {
            name: "triangles",
            value: 0.0,
            reason: "must be at least 1"
        }
    );
    assert_eq!(
        collect(&m, &CollectParams::new().pairs(3).triangles(4), &mut ()).unwrap_err(),
        EnergyError::InvalidParameter {
            name: "pairs",
            value: 3.0,
            reason: "must be at least the number of triangles"
        }
    );
    assert_eq!(
        collect(
            &m,
            &CollectParams::new()
                .pairs(4)
                .triangles(4)
                .step_size(0.0, 0.1),
            &mut ()
        )
        .unwrap_err(),
        EnergyError::InvalidParameter {
            name: "step_size",
            value: 0.0,
            reason: "need 0 < min ≤ max < ∞"
        }
    );
    assert_eq!(
        collect(
            &m,
            &CollectParams::new()
                .pairs(4)
                .triangles(4)
                .grasp(RandomGraspParams::new().spread(-1.0)),
            &mut ()
        )
        .unwrap_err(),
        EnergyError::InvalidParameter {
            name: "spread",
            value: -1.0,
            reason: "must be finite and positive"
        }
    );
}

fn all_finite(g: &Grasp) -> bool {
    let eq = g.equilibrium();
    eq.joint_angles
        .iter()
        .chain(&eq.tensions)
        .chain(&eq.contact_forces)
        .all(|v| v.is_finite())
        && g.contacts()
            .iter()
            .all(|p| p.coords.iter().all(|c| c.is_finite()))
        && g.transition_map(&mut Solver::new())
            .is_ok_and(|m| m.iter().all(|v| v.is_finite()))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn no_nan_leaves_a_step(seed in 0u64..1000, da in prop::array::uniform3(-0.5f64..0.5)) {
        let g = Grasp::random_seeded(Arc::new(HandModel::model_o()), seed, &RandomGraspParams::new(), GraspSettings::default())
            .expect("random grasp");
        prop_assert!(all_finite(&g));
        match g.step(&da, &mut Solver::new()) {
            Ok((next, twist)) => {
                prop_assert!(all_finite(&next));
                prop_assert!(twist.is_finite());
            }
            Err(e) => prop_assert!(!format!("{e}").contains("NaN"), "{e}"),
        }
    }

    #[test]
    fn no_nan_leaves_a_triangle_grasp(a in 0.02f64..0.12, b in 0.02f64..0.12, c in 0.02f64..0.12) {
        if let Ok(t) = ContactTriangle::from_sides(a, b, c) {
            match Grasp::for_triangle(Arc::new(HandModel::model_o()), &t, GraspSettings::default()) {
                Ok(g) => prop_assert!(all_finite(&g)),
                Err(e) => prop_assert!(!format!("{e:?}").contains("NaN"), "{e:?}"),
            }
        }
    }
}

/// The boundary walks change neither the walk nor the pairs, record `boundary_per_pair` steps
/// per pair kept and lost, reach the joint stops far more often than the pairs' walk, round-trip
/// through the file (format 5) and are bounded.
#[test]
fn boundary_walks_record_kept_and_lost_steps_beside_the_same_pairs() {
    use underactuated_energy::{RejectReason, ValidityRule};
    let physical = GraspSettings::with_rule(ValidityRule::physical());
    let params = CollectParams::new()
        .pairs(400)
        .triangles(10)
        .seed(4)
        .settings(physical);
    let m = HandModel::model_o();
    let (with, report) = collect(&m, &params, &mut ()).expect("collects");
    let (without, report0) = collect(&m, &params.boundary_per_pair(0), &mut ()).expect("collects");
    assert_eq!(without.boundary_steps(), None);
    assert_eq!(
        without.to_bytes()[8],
        4,
        "pairs and rejected steps stay format 4"
    );
    assert_eq!(with.clone().with_boundary_steps(None), without);
    assert_eq!(
        with.clone().with_boundary_steps(None).to_bytes(),
        without.to_bytes()
    );
    assert_eq!(report0.boundary_steps, 0);
    let b = with.boundary_steps().expect("recorded");
    assert_eq!(b.len(), 4 * 400, "the default, 4 a pair");
    assert_eq!(report.boundary_steps, b.len());
    assert_eq!(report.boundary_lost, b.lost());
    let lost = b.len() - b.survived_count();
    assert!(
        lost > 0 && b.survived_count() > 0,
        "{lost} of {} lost",
        b.len()
    );
    let stops = b.lost().get(RejectReason::JointStop);
    let walk_stops = report.rejected_by_reason.get(RejectReason::JointStop);
    assert!(
        stops > 5 * walk_stops.max(1),
        "boundary walks {stops} joint stops, the pairs' walk {walk_stops}"
    );
    // Each triangle's records are its own, of the collection's step sizes (a fifth of a random
    // direction added does not change a size: it is drawn after).
    for i in 0..b.len() {
        let t = b.triangle(i) as usize;
        let row = with
            .triangle_indices()
            .iter()
            .position(|k| *k as usize == t)
            .expect("the triangle has pairs");
        assert_eq!(&b.state(i)[9..], &with.features(row)[15..]);
        let da = b.step(i);
        let size = (da[0] * da[0] + da[1] * da[1] + da[2] * da[2]).sqrt();
        assert!((0.01 - 1e-12..=0.03 + 1e-12).contains(&size), "{size}");
    }
    let bytes = with.to_bytes();
    assert_eq!(bytes[8], 5, "format 5 with boundary steps");
    assert_eq!(Pairs::from_bytes(&bytes).expect("reads"), with);
    // Without rejected steps too.
    let walks_only = with.clone().with_rejected_steps(None);
    let back = Pairs::from_bytes(&walks_only.to_bytes()).expect("reads");
    assert_eq!(back.rejected_steps(), None);
    assert_eq!(back, walks_only);
    assert_eq!(run_in_pool(1, &params), run_in_pool(3, &params));
    assert!(matches!(
        collect(&m, &params.boundary_per_pair(9), &mut ()),
        Err(EnergyError::InvalidParameter {
            name: "boundary_per_pair",
            ..
        })
    ));
}
