//! The learned feasibility model: trained on a collection's accepted and rejected steps, scored
//! on held-back triangles, queried through the `Feasibility` seam, stored in the map file.

use forest::ForestParams;
use grasp_frame::{ContactTriangle, GraspFrame};
use nalgebra::Isometry3;
use pom_control::{
    Feasibility, FeasibilityError, FeasibilityModel, FeasibilityParams, LearnedMap, LearnedMapError,
};
use underactuated_energy::{
    CollectParams, GraspSettings, HandModel, Pairs, RejectReason, ValidityRule,
};

fn pairs(rule: ValidityRule, n: usize, triangles: usize) -> Pairs {
    let params = CollectParams::new()
        .pairs(n)
        .triangles(triangles)
        .seed(5)
        .settings(GraspSettings::with_rule(rule));
    underactuated_energy::collect(&HandModel::model_o(), &params, &mut ())
        .expect("collects")
        .0
}

fn small_params() -> FeasibilityParams {
    FeasibilityParams::new().trees(16).max_depth(12).seed(2)
}

#[test]
fn a_model_trained_under_the_physical_rule_separates_lost_steps_from_kept_ones() {
    let data = pairs(ValidityRule::physical(), 4_000, 80);
    let model = FeasibilityModel::train(&data, &small_params()).expect("trains");
    let r = model.report();
    let rejected = data.rejected_steps().expect("recorded");
    assert_eq!((r.survived, r.rejected), (4_000, rejected.len()));
    let walks = data.boundary_steps().expect("walked");
    assert_eq!(
        r.train_rows + r.held_back_rows + r.held_back_boundary_rows,
        4_000 + rejected.len() + walks.len()
    );
    assert_eq!(r.boundary_survived, walks.survived_count());
    assert_eq!(r.boundary_survived + r.boundary_lost, walks.len());
    assert_eq!(r.boundary_lost_by_reason, walks.lost());
    assert!(r.held_back_boundary_rows > 0);
    assert_eq!(r.held_back_triangles, 16, "a fifth of 80");
    assert_eq!(r.rule, Some(ValidityRule::physical()));
    assert_eq!(r.kept_by_reason.total(), rejected.len() as u64);
    assert!(r.kept_by_reason.get(RejectReason::JointStop) > 0);
    // Measured on this seed: AUC 0.856 (0.861 before the boundary walks). A model that learned nothing scores an
    // AUC of 0.5, and the constant answer "survives" the held-back share of kept steps.
    let auc = r.roc_auc.expect("both classes held back");
    assert!(auc > 0.8, "AUC {auc}");
    let accuracy = r.accuracy.expect("rows held back");
    let constant = 1.0 - r.held_back_rejected as f64 / r.held_back_rows as f64;
    assert!(
        accuracy >= constant - 0.01,
        "accuracy {accuracy}, constant {constant}"
    );
    // Queries through the seam: a probability, or a typed error.
    let x = GraspFrame::from_pose(Isometry3::translation(0.0, 0.0, 0.1)).expect("frame");
    let t = ContactTriangle::from_sides(0.07, 0.08, 0.075).expect("triangle");
    let p = model
        .survival(&x, &t, &[0.01, 0.0, -0.01])
        .expect("answers");
    assert!((0.0..=1.0).contains(&p), "{p}");
    assert_eq!(model.actuators(), 3);
    assert!(matches!(
        model.survival(&x, &t, &[0.01, 0.0]),
        Err(FeasibilityError::StepLength {
            expected: 3,
            found: 2
        })
    ));
    assert!(matches!(
        model.survival(&x, &t, &[f64::NAN, 0.0, 0.0]),
        Err(FeasibilityError::NonFinite { .. })
    ));
    // The steps of the data score as the model was scored: on average, kept steps above lost.
    let mean = |rows: &mut dyn Iterator<Item = f64>| {
        let v: Vec<f64> = rows.collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let kept = mean(&mut (0..200).map(|i| {
        let (x, _, t) = grasp_frame::features::decode(data.features(i)).expect("row");
        model.survival(&x, &t, data.targets(i)).expect("answers")
    }));
    let lost = mean(&mut (0..rejected.len().min(200)).map(|i| {
        let s = rejected.state(i);
        let mut f = [0.0; 18];
        f[..9].copy_from_slice(&s[..9]);
        f[15..].copy_from_slice(&s[9..]);
        let (x, _, t) = grasp_frame::features::decode(&f).expect("row");
        model.survival(&x, &t, rejected.step(i)).expect("answers")
    }));
    // (0.90 against 0.67 on this seed: trained with the boundary walks, the model is less sure of
    // the collection's own lost steps than one fitted on them alone, 0.3 apart and more.)
    assert!(kept > lost + 0.15, "kept {kept}, lost {lost}");
    // The held-back boundary-walk steps: 0.819 on this seed.
    let walk_auc = r.boundary_roc_auc.expect("both classes held back");
    assert!(walk_auc > 0.75, "boundary AUC {walk_auc}");
}

/// Out of sample (another seed's triangles), on the boundary-walk steps of the steps that meet
/// joint stops and those kept: a model trained with the walks ranks them, one trained on the
/// pairs and lost steps alone hardly does.
#[test]
fn boundary_walks_teach_the_model_the_joint_stops() {
    let data = pairs(ValidityRule::physical(), 3_000, 60);
    let with = FeasibilityModel::train(&data, &small_params()).expect("trains");
    let without = FeasibilityModel::train(&data.clone().with_boundary_steps(None), &small_params())
        .expect("trains");
    let params = CollectParams::new()
        .pairs(500)
        .triangles(10)
        .seed(77)
        .settings(GraspSettings::with_rule(ValidityRule::physical()));
    let test = underactuated_energy::collect(&HandModel::model_o(), &params, &mut ())
        .expect("collects")
        .0;
    let walks = test.boundary_steps().expect("walked");
    let rows: Vec<usize> = (0..walks.len())
        .filter(|&i| {
            walks
                .outcome(i)
                .is_none_or(|r| r == RejectReason::JointStop)
        })
        .collect();
    let labels: Vec<bool> = rows.iter().map(|&i| walks.survived(i)).collect();
    assert!(labels.iter().any(|l| !l) && labels.iter().any(|l| *l));
    let auc = |m: &FeasibilityModel| {
        let scores: Vec<f64> = rows
            .iter()
            .map(|&i| {
                let s = walks.state(i);
                let mut f = [0.0; 18];
                f[..9].copy_from_slice(&s[..9]);
                f[15..].copy_from_slice(&s[9..]);
                let (x, _, t) = grasp_frame::features::decode(&f).expect("row");
                m.survival(&x, &t, walks.step(i)).expect("answers")
            })
            .collect();
        pom_control::roc_auc(&scores, &labels)
            .expect("same lengths")
            .expect("both classes")
    };
    let (a, b) = (auc(&with), auc(&without));
    // 0.888 against 0.500 on these seeds.
    assert!(a > b + 0.05 && a > 0.8, "with walks {a}, without {b}");
}

#[test]
fn training_needs_rejected_steps_and_two_triangles() {
    let data = pairs(ValidityRule::physical(), 200, 4);
    assert!(matches!(
        FeasibilityModel::train(
            &data
                .clone()
                .with_rejected_steps(None)
                .with_boundary_steps(None),
            &small_params()
        ),
        Err(FeasibilityError::NoRejectedSteps)
    ));
    // The boundary walks alone are enough (their steps are kept and lost).
    let walks_only = data.clone().with_rejected_steps(None);
    let m = FeasibilityModel::train(&walks_only, &small_params()).expect("trains");
    assert_eq!(m.report().rejected, 0);
    assert!(m.report().boundary_lost > 0);
    let one = pairs(ValidityRule::physical(), 50, 1);
    assert!(matches!(
        FeasibilityModel::train(&one, &small_params()),
        Err(FeasibilityError::TooFewTriangles { triangles: 1 })
    ));
    assert!(matches!(
        FeasibilityModel::train(&data, &small_params().trees(0)),
        Err(FeasibilityError::InvalidParameter { name: "trees", .. })
    ));
}

/// Under the `paper` rule almost no step is lost: the model trains, and says so by having no AUC.
#[test]
fn under_the_paper_rule_the_held_back_steps_may_be_of_one_class() {
    let data = pairs(ValidityRule::paper(), 400, 10);
    let model = FeasibilityModel::train(&data, &small_params()).expect("trains");
    let r = model.report();
    if r.held_back_rejected == 0 {
        assert_eq!(r.roc_auc, None);
        assert_eq!(r.accuracy, Some(1.0));
    }
}

fn map_with_and_without() -> (LearnedMap, FeasibilityModel) {
    let data = pairs(ValidityRule::physical(), 1_000, 20);
    let map =
        LearnedMap::train_on_pairs(&data, &ForestParams::paper().n_trees(8).seed(1)).expect("map");
    let model = FeasibilityModel::train(&data, &small_params()).expect("feasibility");
    (map, model)
}

#[test]
fn map_files_round_trip_with_and_without_a_feasibility_model() {
    let (map, model) = map_with_and_without();
    let x = GraspFrame::from_pose(Isometry3::translation(0.01, 0.0, 0.11)).expect("frame");
    let t = ContactTriangle::from_sides(0.07, 0.08, 0.075).expect("triangle");
    let step = [0.02, -0.01, 0.005];
    let plain = map.to_bytes().expect("encodes");
    assert_eq!(plain[8], 3);
    let back = LearnedMap::from_bytes(&plain).expect("decodes");
    assert!(back.feasibility().is_none());
    assert_eq!(back.info(), map.info());
    let with = map.clone().with_feasibility(model.clone());
    let bytes = with.to_bytes().expect("encodes");
    let back = LearnedMap::from_bytes(&bytes).expect("decodes");
    let f = back.feasibility().expect("carried");
    assert_eq!(f.report(), model.report());
    // Bit for bit the same answer.
    assert_eq!(
        f.survival(&x, &t, &step).expect("answers").to_bits(),
        model.survival(&x, &t, &step).expect("answers").to_bits()
    );
    assert_eq!(back.forest().to_bytes().ok(), map.forest().to_bytes().ok());
    assert!(back.without_feasibility().feasibility().is_none());
    // Through a file too.
    let path = std::env::temp_dir().join(format!("dexmanip-feas-{}.bin", std::process::id()));
    with.save(&path).expect("saves");
    let loaded = LearnedMap::load(&path);
    std::fs::remove_file(&path).expect("removes");
    assert!(loaded.expect("loads").feasibility().is_some());
}

/// A format-2 file, as the format-2 writer made it (the `MapInfo` JSON header, the forest's file
/// as payload), still loads, without a feasibility model.
#[test]
fn format_2_map_files_still_load() {
    let (map, _) = map_with_and_without();
    let header = serde_json::to_vec(map.info()).expect("json");
    let forest = map.forest().to_bytes().expect("forest");
    let old = checked_file::encode(b"DXLEARNM", 2, &header, &forest);
    let back = LearnedMap::from_bytes(&old).expect("a format-2 file loads");
    assert_eq!(back.info(), map.info());
    assert!(back.feasibility().is_none());
    assert_eq!(back.forest().to_bytes().ok(), Some(forest));
}

#[test]
fn a_damaged_feasibility_part_is_a_typed_error() {
    let (map, model) = map_with_and_without();
    let bytes = map.with_feasibility(model).to_bytes().expect("encodes");
    let file = checked_file::decode(&bytes, b"DXLEARNM", &[3]).expect("container");
    // A flipped byte inside the part, in a sound outer container: the part's own checksum.
    let mut payload = file.payload.to_vec();
    let n = payload.len();
    payload[n - 40] ^= 0x10;
    let out = checked_file::encode(b"DXLEARNM", 3, file.header, &payload);
    assert!(matches!(
        LearnedMap::from_bytes(&out),
        Err(LearnedMapError::Feasibility(FeasibilityError::File(
            checked_file::FileError::ChecksumMismatch { .. }
        )))
    ));
    // A header whose part lengths do not add up to the payload.
    let header = std::str::from_utf8(file.header).expect("json");
    let short = &file.payload[..n - 1];
    let out = checked_file::encode(b"DXLEARNM", 3, header.as_bytes(), short);
    assert!(matches!(
        LearnedMap::from_bytes(&out),
        Err(LearnedMapError::Header { message }) if message.contains("parts of")
    ));
    // A part that is not a feasibility part at all (a forest file in its place).
    let v: serde_json::Value = serde_json::from_slice(file.header).expect("json");
    let forest_bytes = v["forest_bytes"].as_u64().expect("a count") as usize;
    let mut payload = file.payload[..forest_bytes].to_vec();
    payload.extend_from_slice(&file.payload[..forest_bytes]);
    let mut v = v.clone();
    v["feasibility_bytes"] = serde_json::json!(forest_bytes);
    let out = checked_file::encode(
        b"DXLEARNM",
        3,
        &serde_json::to_vec(&v).expect("json"),
        &payload,
    );
    assert!(matches!(
        LearnedMap::from_bytes(&out),
        Err(LearnedMapError::Feasibility(FeasibilityError::File(
            checked_file::FileError::BadMagic { .. }
        )))
    ));
}
