//! A collection's size is bounded before anything is allocated: `pairs` at most
//! `collect::MAX_PAIRS` (memory), and at most `collect::MAX_PAIRS_PER_TRIANGLE` per triangle
//! (the coverage check is quadratic per triangle). Before the bounds `10^12` pairs aborted the
//! process and `10^9` over 10 triangles grew to 12 GB.

use underactuated_energy::collect::{MAX_PAIRS, MAX_PAIRS_PER_TRIANGLE};
use underactuated_energy::{CollectParams, EnergyError, HandModel, collect};

fn refused(pairs: usize, triangles: usize) -> EnergyError {
    let params = CollectParams::new().pairs(pairs).triangles(triangles);
    collect(&HandModel::model_o(), &params, &mut ()).unwrap_err()
}

#[test]
fn absurd_pair_counts_are_refused_before_anything_is_collected() {
    for (pairs, triangles) in [
        (1_000_000_000_000, 10),
        (1_000_000_000, 10),
        (MAX_PAIRS + 1, 100_000),
    ] {
        match refused(pairs, triangles) {
            EnergyError::InvalidParameter {
                name,
                value,
                reason,
            } => {
                assert_eq!(name, "pairs");
                assert_eq!(value.to_bits(), (pairs as f64).to_bits());
                assert!(reason.contains("MAX_PAIRS"), "{reason}");
            }
            other => panic!("expected InvalidParameter, got {other:?}"),
        }
    }
    // Under the total bound but over the per-triangle one: more triangles are the answer.
    match refused(MAX_PAIRS_PER_TRIANGLE * 4 + 1, 4) {
        EnergyError::InvalidParameter { name, reason, .. } => {
            assert_eq!(name, "pairs");
            assert!(reason.contains("per triangle"), "{reason}");
        }
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
    assert_eq!((MAX_PAIRS, MAX_PAIRS_PER_TRIANGLE), (10_000_000, 10_000));
}

#[test]
fn a_small_collection_still_collects() {
    let params = CollectParams::new().pairs(8).triangles(4);
    let (d, _) = collect(&HandModel::model_o(), &params, &mut ()).unwrap();
    assert_eq!(d.len(), 8);
}
