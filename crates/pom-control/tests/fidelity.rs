//! The fidelity work: map files that record their rule, a learned map that honours the requested
//! step, and the reachable workspace.
#![cfg(feature = "experiments")]

use forest::ForestParams;
use grasp_frame::{ContactTriangle, Twist};
use nalgebra::Vector3;
use pom_control::experiments::{MapKind, Plant, TableOneParams, step_honouring, table_one_setup};
use pom_control::workspace::{WorkspaceParams, reachable_set};
use pom_control::{LearnedMap, LearnedMapError, TransitionMap};
use underactuated_energy::{CollectParams, GraspSettings, HandModel, ValidityRule};

/// A small learned map on pairs collected under `rule` (seeded).
fn small_map(rule: ValidityRule) -> LearnedMap {
    let params = CollectParams::new()
        .pairs(2_000)
        .triangles(40)
        .seed(3)
        .settings(GraspSettings::with_rule(rule))
        .boundary_per_pair(0);
    let (pairs, _) =
        underactuated_energy::collect(&HandModel::model_o(), &params, &mut ()).expect("collects");
    LearnedMap::train_on_pairs(&pairs, &ForestParams::paper().n_trees(20).seed(1)).expect("trains")
}

#[test]
fn map_files_record_rule_hand_and_step_and_refuse_a_damaged_header() {
    let map = small_map(ValidityRule::paper());
    let info = map.info().clone();
    assert_eq!(info.rule, Some(ValidityRule::paper()));
    assert_eq!(info.hand.as_deref(), Some("Yale OpenHand Model O"));
    assert_eq!(info.pairs, 2_000);
    let r = info.reference_step.expect("a reference step");
    // The collection's steps move the grasp frame by about a millimetre.
    assert!(r > 2e-4 && r < 5e-3, "{r}");
    let bytes = map.to_bytes().expect("encodes");
    let back = LearnedMap::from_bytes(&bytes).expect("decodes");
    assert_eq!(back.info(), &info);
    // A flipped byte in the header is a typed error, not a map without its header.
    let mut bad = bytes.clone();
    bad[30] ^= 0x40;
    assert!(matches!(
        LearnedMap::from_bytes(&bad),
        Err(LearnedMapError::File(
            checked_file::FileError::ChecksumMismatch { .. }
        ))
    ));
    // A header that claims more bytes than the file has.
    let mut short = bytes[..40].to_vec();
    short[12..16].copy_from_slice(&1000u32.to_le_bytes());
    assert!(matches!(
        LearnedMap::from_bytes(&short),
        Err(LearnedMapError::File(
            checked_file::FileError::Truncated { .. }
        ))
    ));
    // A bare forest file (the format before the header) still loads, with nothing recorded.
    let legacy = LearnedMap::from_bytes(&map.forest().to_bytes().expect("forest bytes"))
        .expect("a bare forest loads");
    assert_eq!(legacy.info().rule, None);
    assert_eq!(legacy.info().reference_step, None);
}

#[test]
fn the_learned_map_scales_its_answer_with_the_request() {
    let map = small_map(ValidityRule::paper());
    let t = ContactTriangle::from_sides(0.073, 0.052, 0.073).expect("triangle");
    let plant = Plant::with_rule(ValidityRule::paper());
    let (start, _, _) =
        table_one_setup(&t, 4, &plant, &TableOneParams::default()).expect("graspable");
    let x = start.frame();
    let step = Twist::new(
        Vector3::new(2e-4, -1e-4, 0.0),
        Vector3::new(0.004, 0.006, 0.0),
    );
    let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
    map.actuation(&x, &step, &t, &mut a).expect("query");
    map.actuation(&x, &step.scaled(0.25), &t, &mut b)
        .expect("query");
    for i in 0..3 {
        assert!(
            (b[i] - 0.25 * a[i]).abs() <= 1e-12 * (1.0 + a[i].abs()),
            "{a:?} {b:?}"
        );
    }
    // Without the normalisation a forest answers a quarter-size request with a training-sized
    // step, not a quarter of it.
    let raw = map.clone().normalise_steps(false);
    let (mut c, mut d) = ([0.0; 3], [0.0; 3]);
    raw.actuation(&x, &step, &t, &mut c).expect("query");
    raw.actuation(&x, &step.scaled(0.25), &t, &mut d)
        .expect("query");
    let norm = |v: &[f64; 3]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!(norm(&d) > 0.5 * norm(&c), "{c:?} {d:?}");
}

#[test]
fn the_learned_map_honours_small_requests_and_the_raw_forest_does_not() {
    let map = small_map(ValidityRule::paper());
    let plant = Plant::with_rule(ValidityRule::paper());
    let run = |m: &LearnedMap, request| {
        step_honouring(&plant, MapKind::Learned(m), request, 4, 8, true).expect("runs")
    };
    let honoured = run(&map, 1e-4);
    assert!(honoured.samples > 50, "{honoured:?}");
    assert!((0.7..=1.4).contains(&honoured.median_ratio), "{honoured:?}");
    let raw = run(&map.clone().normalise_steps(false), 1e-4);
    assert!(raw.median_ratio > 2.0, "{raw:?}");
    // The exact map honours it too.
    let exact = step_honouring(&plant, MapKind::Exact, 1e-4, 4, 8, true).expect("runs");
    assert!((0.9..=1.1).contains(&exact.median_ratio), "{exact:?}");
}

#[test]
fn the_reachable_set_holds_the_start_and_shrinks_under_the_physical_rule() {
    let t = ContactTriangle::from_sides(0.073, 0.052, 0.073).expect("triangle");
    let params = TableOneParams {
        waypoints: 50,
        ..TableOneParams::default()
    };
    let fill = |rule| {
        let plant = Plant::with_rule(rule);
        let (start, setup, waypoints) = table_one_setup(&t, 4, &plant, &params).expect("graspable");
        let pom = setup.sim.borrow().pom;
        let wp = WorkspaceParams {
            spacing: 2e-3,
            region_radius: 0.012,
            ..WorkspaceParams::default()
        };
        let set = reachable_set(&start, &pom, &setup.start, &wp).expect("fills");
        (set, setup.start, waypoints)
    };
    let (paper, centre, _) = fill(ValidityRule::paper());
    let (physical, _, _) = fill(ValidityRule::physical());
    assert!(paper.contains(&centre, 1e-6), "the start POM is reached");
    assert!(!paper.truncated);
    assert!(
        paper.poms.len() > 2 * physical.poms.len(),
        "{} vs {}",
        paper.poms.len(),
        physical.poms.len()
    );
    let f_paper = paper.fraction_of_ball(&centre, 0.01, 1e-3, 500, 1);
    let f_physical = physical.fraction_of_ball(&centre, 0.01, 1e-3, 500, 1);
    assert!(f_paper > f_physical, "{f_paper} vs {f_physical}");
    assert!(f_paper > 0.5, "{f_paper}");
    // Bad parameters are typed errors.
    let (start, setup, _) =
        table_one_setup(&t, 4, &Plant::with_rule(ValidityRule::paper()), &params).expect("grasp");
    let pom = setup.sim.borrow().pom;
    let bad = WorkspaceParams {
        spacing: 0.0,
        ..WorkspaceParams::default()
    };
    assert!(matches!(
        reachable_set(&start, &pom, &setup.start, &bad),
        Err(pom_control::workspace::WorkspaceError::Parameter(
            pom_control::ControlError::InvalidParameter {
                name: "spacing",
                ..
            }
        ))
    ));
}

#[test]
fn a_map_header_whose_rule_contradicts_itself_is_refused() {
    let map = small_map(ValidityRule::physical());
    let bytes = map.to_bytes().expect("encodes");
    let file = checked_file::decode(&bytes, b"DXLEARNM", &[3]).expect("a map container");
    let header = std::str::from_utf8(file.header).expect("JSON");
    assert!(header.contains(r#""name":"physical""#), "{header}");
    // A header that calls the physical rule's parts "paper", in a sound container.
    let lying = header.replace(r#""name":"physical""#, r#""name":"paper""#);
    let out = checked_file::encode(b"DXLEARNM", 3, lying.as_bytes(), file.payload);
    match LearnedMap::from_bytes(&out) {
        Err(LearnedMapError::Header { message }) => {
            assert!(message.contains("contradictory"), "{message}");
        }
        other => panic!("expected a header error, got {other:?}"),
    }
}

#[test]
fn degenerate_balls_give_no_waypoints_and_no_hang() {
    use pom_control::random_waypoints;
    let c = nalgebra::Point3::new(0.0, 0.0, 0.1);
    assert!(random_waypoints(&c, 0.0, 10, 1).is_empty());
    assert!(random_waypoints(&c, f64::NAN, 10, 1).is_empty());
    assert!(random_waypoints(&nalgebra::Point3::new(f64::NAN, 0.0, 0.0), 0.01, 10, 1).is_empty());
    // A tiny ball still gives its points (distinct relative to its radius).
    let tiny = random_waypoints(&c, 1e-7, 50, 1);
    assert_eq!(tiny.len(), 50);
    assert!(tiny.iter().all(|p| (p - c).norm() <= 1e-7 + 1e-18));
}

#[test]
fn a_map_header_with_a_vanishing_reference_step_is_refused() {
    let map = small_map(ValidityRule::paper());
    let mut info = map.info().clone();
    info.reference_step = Some(5e-324);
    assert!(matches!(
        LearnedMap::from_forest_with_info(map.forest().clone(), info),
        Err(LearnedMapError::Header { .. })
    ));
}

/// A format-1 map file (`DXMPMAP1` around a format-2 forest) written by the code before the
/// shared container (`tests/data/map-v1.bin`) loads with its header, and predicts what the
/// present code's map trained on the same rows predicts.
#[test]
fn format_1_map_files_written_by_the_old_code_still_load() {
    let bytes = include_bytes!("data/map-v1.bin");
    assert_eq!(&bytes[..8], b"DXMPMAP1");
    let old = LearnedMap::from_bytes(bytes).expect("a format-1 map loads");
    assert_eq!(old.info().rule, Some(ValidityRule::paper()));
    assert_eq!(old.info().pairs, 60);
    let x: Vec<f64> = (0..60 * 18)
        .map(|i| ((i * 7919) % 1000) as f64 / 1000.0 - 0.5)
        .collect();
    let t: Vec<f64> = x
        .chunks(18)
        .flat_map(|r| [r[9], r[10] - r[11], 0.5 * r[12]])
        .collect();
    let now = LearnedMap::train(
        x,
        t,
        &ForestParams::new().n_trees(2).seed(1).max_depth(Some(5)),
    )
    .expect("trains")
    .with_rule(Some(ValidityRule::paper()));
    assert_eq!(old.info(), now.info());
    assert_eq!(old.forest(), now.forest());
    // Saved again, it is a format-2 map of the same content.
    let again = LearnedMap::from_bytes(&old.to_bytes().expect("encodes")).expect("decodes");
    assert_eq!(again.info(), now.info());
    assert_eq!(again.forest(), now.forest());
    // A damaged old header is still refused.
    let mut bad = bytes.to_vec();
    bad[20] ^= 0x40;
    assert!(matches!(
        LearnedMap::from_bytes(&bad),
        Err(LearnedMapError::Header { .. })
    ));
}
