//! End-to-end tests of the forest crate: fitting, the prediction paths, evaluation and files.

use checked_file::FileError;
use forest::{
    Dataset, Forest, ForestError, ForestParams, MAGIC, Matrix, MaxFeatures, cross_validate,
    r2_score,
};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A smooth nonlinear 5 → 2 set with a redundant feature and noise.
fn synthetic(n: usize, seed: u64) -> Dataset {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut x = Vec::new();
    let mut y = Vec::new();
    for _ in 0..n {
        let a: f64 = rng.random_range(-1.0..1.0);
        let b: f64 = rng.random_range(-1.0..1.0);
        let c: f64 = rng.random_range(-1.0..1.0);
        let d: f64 = rng.random_range(-1.0..1.0);
        x.extend([a, b, c, d, a + b]);
        y.push((2.0 * a).sin() + b * c + rng.random_range(-0.02..0.02));
        y.push(d * d - a + rng.random_range(-0.02..0.02));
    }
    Dataset::new(Matrix::new(n, 5, x).unwrap(), Matrix::new(n, 2, y).unwrap()).unwrap()
}

#[test]
fn thread_count_does_not_change_the_model() {
    let data = synthetic(400, 1);
    let p = ForestParams::new().n_trees(12).seed(9);
    let one = p.clone().n_threads(Some(1)).fit(&data).unwrap();
    let two = p.clone().n_threads(Some(2)).fit(&data).unwrap();
    assert!(one.to_bytes().unwrap() == two.to_bytes().unwrap());
    let other_seed = p.seed(10).n_threads(Some(2)).fit(&data).unwrap();
    assert!(one.to_bytes().unwrap() != other_seed.to_bytes().unwrap());
}

#[test]
fn fits_a_smooth_function() {
    let train = synthetic(1500, 2);
    let test = synthetic(500, 3);
    let forest = ForestParams::new().n_trees(30).seed(1).fit(&train).unwrap();
    let pred = forest.predict(test.x()).unwrap();
    let r2 = r2_score(test.y(), &pred).unwrap();
    assert!(r2.mean > 0.85, "test R² {r2:?}");
    // Fully grown trees on bootstrap samples reproduce most training targets closely.
    let fit = r2_score(train.y(), &forest.predict(train.x()).unwrap()).unwrap();
    assert!(fit.mean > 0.97, "train R² {fit:?}");
    assert_eq!(forest.n_trees(), 30);
    assert_eq!(forest.n_leaves(), forest.n_internal_nodes() + 30);
    assert!(forest.memory_bytes() > forest.n_internal_nodes() * 16);
}

#[test]
fn prediction_paths_agree_bit_for_bit() {
    let data = synthetic(300, 4);
    let forest = ForestParams::new().n_trees(11).seed(2).fit(&data).unwrap();
    let q = synthetic(150, 5);
    let batch = forest.predict(q.x()).unwrap();
    let par = forest.predict_par(q.x()).unwrap();
    assert_eq!(batch.as_slice().len(), 300);
    let mut out = [0.0; 2];
    for (i, row) in q.x().iter_rows().enumerate() {
        forest.predict_into(row, &mut out).unwrap();
        for (j, o) in out.iter().enumerate() {
            assert_eq!(o.to_bits(), batch.get(i, j).unwrap().to_bits());
            assert_eq!(o.to_bits(), par.get(i, j).unwrap().to_bits());
        }
        let v = forest.predict_row(row).unwrap();
        assert_eq!(v[0].to_bits(), out[0].to_bits());
    }
}

#[test]
fn single_tree_without_bootstrap_interpolates_training_data() {
    let data = synthetic(200, 6);
    let tree = ForestParams::new()
        .n_trees(1)
        .bootstrap(false)
        .fit(&data)
        .unwrap();
    // Continuous features: every leaf holds one sample, which it predicts exactly.
    let pred = tree.predict(data.x()).unwrap();
    for (a, b) in pred.as_slice().iter().zip(data.y().as_slice()) {
        assert_eq!(a.to_bits(), b.to_bits());
    }
    assert_eq!(tree.n_leaves(), 200);
    assert_eq!(tree.n_value_rows(), 200);
}

#[test]
fn max_depth_and_leaf_size_are_respected() {
    let data = synthetic(500, 7);
    let f = ForestParams::new()
        .n_trees(3)
        .max_depth(Some(4))
        .fit(&data)
        .unwrap();
    assert_eq!(f.max_tree_depth(), 4);
    assert!(f.n_leaves() <= 3 * 16);
    // One feature per node still grows a valid forest; min_samples_leaf limits the leaf count.
    let g = ForestParams::new()
        .n_trees(2)
        .bootstrap(false)
        .min_samples_leaf(50)
        .max_features(MaxFeatures::Count(1))
        .fit(&data)
        .unwrap();
    assert!(g.n_leaves() <= 2 * 10, "{} leaves", g.n_leaves());
}

#[test]
fn importances_find_the_informative_features() {
    // y depends on feature 0 only; features 1 and 2 are noise.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let rows: Vec<[f64; 3]> = (0..400)
        .map(|_| {
            [
                rng.random_range(0.0..1.0),
                rng.random_range(0.0..1.0),
                rng.random_range(0.0..1.0),
            ]
        })
        .collect();
    let y: Vec<[f64; 1]> = rows.iter().map(|r| [(6.0 * r[0]).sin()]).collect();
    let data = Dataset::new(
        Matrix::from_rows(&rows).unwrap(),
        Matrix::from_rows(&y).unwrap(),
    )
    .unwrap();
    let f = ForestParams::new().n_trees(10).fit(&data).unwrap();
    let imp = f.feature_importances();
    assert!((imp.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    assert!(imp[0] > 0.9, "{imp:?}");
}

#[test]
fn constant_targets_give_single_leaf_trees() {
    let x = Matrix::from_rows(&[[1.0, 2.0], [2.0, 1.0], [3.0, 0.0]]).unwrap();
    let y = Matrix::from_rows(&[[4.0], [4.0], [4.0]]).unwrap();
    let f = ForestParams::new()
        .n_trees(3)
        .fit(&Dataset::new(x, y).unwrap())
        .unwrap();
    assert_eq!(f.n_internal_nodes(), 0);
    assert_eq!(f.feature_importances(), &[0.0, 0.0]);
    assert_eq!(
        f.predict_row(&[9.0, 9.0]).unwrap()[0].to_bits(),
        4.0f64.to_bits()
    );
    assert_eq!(f.max_tree_depth(), 0);
}

#[test]
fn oob_score_is_close_to_test_score() {
    let train = synthetic(800, 8);
    let f = ForestParams::new()
        .n_trees(40)
        .oob_score(true)
        .fit(&train)
        .unwrap();
    let oob = f.oob_r2().unwrap();
    let test = synthetic(400, 9);
    let r2 = r2_score(test.y(), &f.predict(test.x()).unwrap()).unwrap();
    assert!((oob.mean - r2.mean).abs() < 0.05, "oob {oob:?} test {r2:?}");
    assert!(
        ForestParams::new()
            .n_trees(2)
            .fit(&train)
            .unwrap()
            .oob_r2()
            .is_none()
    );
}

#[test]
fn cross_validation_is_seeded() {
    let data = synthetic(300, 10);
    let p = ForestParams::new().n_trees(10);
    let a = cross_validate(&data, &p, 3, 5).unwrap();
    let b = cross_validate(&data, &p, 3, 5).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.folds.len(), 3);
    assert!(a.mean.mean > 0.7, "{a:?}");
    let c = cross_validate(&data, &p, 3, 6).unwrap();
    assert_ne!(a, c);
    for k in [0, 1, 151] {
        assert_eq!(
            cross_validate(&data, &p, k, 0),
            Err(ForestError::InvalidParameter {
                name: "k_folds",
                value: k.to_string(),
                expected: "at least 2 folds, each of at least 2 rows"
            })
        );
    }
}

#[test]
fn query_errors() {
    let data = synthetic(50, 11);
    let f = ForestParams::new().n_trees(2).fit(&data).unwrap();
    let mut out = [0.0; 2];
    assert_eq!(
        f.predict_into(&[0.0; 4], &mut out),
        Err(ForestError::FeatureCount {
            expected: 5,
            found: 4
        })
    );
    assert_eq!(
        f.predict_into(&[0.0; 5], &mut [0.0; 3]),
        Err(ForestError::OutputCount {
            expected: 2,
            found: 3
        })
    );
    let err = f
        .predict_into(&[0.0, 0.0, f64::NAN, 0.0, 0.0], &mut out)
        .unwrap_err();
    assert!(matches!(err, ForestError::NonFiniteInput { index: 2, .. }));
    assert_eq!(
        f.predict_into(&[0.0, 0.0, 0.0, f64::INFINITY, 0.0], &mut out),
        Err(ForestError::NonFiniteInput {
            index: 3,
            value: f64::INFINITY
        })
    );
    let narrow = Matrix::from_rows(&[[0.0; 3]]).unwrap();
    assert_eq!(
        f.predict(&narrow),
        Err(ForestError::FeatureCount {
            expected: 5,
            found: 3
        })
    );
    assert_eq!(
        f.predict_par(&narrow),
        Err(ForestError::FeatureCount {
            expected: 5,
            found: 3
        })
    );
    assert_eq!(
        ForestParams::new()
            .max_features(MaxFeatures::Count(6))
            .fit(&data),
        Err(ForestError::InvalidParameter {
            name: "max_features",
            value: "6".into(),
            expected: "a count between 1 and the number of features"
        })
    );
}

fn small_model() -> Forest {
    let data = synthetic(12, 12)
        .with_feature_names(["a", "b", "c", "d", "e"])
        .unwrap()
        .with_target_names(["u", "v"])
        .unwrap();
    ForestParams::new()
        .n_trees(2)
        .max_depth(Some(3))
        .oob_score(true)
        .fit(&data)
        .unwrap()
}

#[test]
fn model_file_round_trip() {
    let f = small_model();
    let bytes = f.to_bytes().unwrap();
    assert_eq!(&bytes[..8], &MAGIC);
    let g = Forest::from_bytes(&bytes).unwrap();
    assert_eq!(f, g);
    assert_eq!(g.feature_names().unwrap()[4], "e");
    assert_eq!(
        g.target_names().unwrap(),
        &["u".to_string(), "v".to_string()]
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.bin");
    f.save(&path).unwrap();
    assert_eq!(Forest::load(&path).unwrap(), f);
    let missing = dir.path().join("none.bin");
    assert!(matches!(
        Forest::load(&missing),
        Err(ForestError::Io { ref source, .. }) if source.kind() == std::io::ErrorKind::NotFound
    ));
}

#[test]
fn every_flipped_byte_and_every_truncation_is_a_typed_error() {
    let bytes = small_model().to_bytes().unwrap();
    assert!(
        bytes.len() < 4096,
        "keep the model small: {} bytes",
        bytes.len()
    );
    for i in 0..bytes.len() {
        for flip in [0xffu8, 0x01] {
            let mut b = bytes.clone();
            b[i] ^= flip;
            let err = Forest::from_bytes(&b).expect_err("a damaged file must not load");
            assert!(
                matches!(err, ForestError::File(_)),
                "byte {i} ^ {flip:#x}: {err:?}"
            );
        }
    }
    for len in 0..bytes.len() {
        let err = Forest::from_bytes(&bytes[..len]).expect_err("a truncated file must not load");
        assert!(
            matches!(err, ForestError::File(FileError::Truncated { found, .. }) if found == len as u64),
            "length {len}: {err:?}"
        );
    }
    let mut longer = bytes.clone();
    longer.push(0);
    assert_eq!(
        Forest::from_bytes(&longer),
        Err(ForestError::File(FileError::TrailingBytes {
            expected: bytes.len() as u64,
            found: bytes.len() as u64 + 1
        }))
    );
}

#[test]
fn specific_header_errors() {
    let bytes = small_model().to_bytes().unwrap();
    let mut b = bytes.clone();
    b[0] = b'X';
    assert!(matches!(
        Forest::from_bytes(&b),
        Err(ForestError::File(FileError::BadMagic { .. }))
    ));
    let mut b = bytes.clone();
    b[8] = 1;
    assert_eq!(
        Forest::from_bytes(&b),
        Err(ForestError::File(FileError::UnsupportedVersion {
            found: 1,
            supported: 3
        }))
    );
    let mut b = bytes.clone();
    let n = b.len();
    b[n - 1] ^= 0x10;
    assert!(matches!(
        Forest::from_bytes(&b),
        Err(ForestError::File(FileError::ChecksumMismatch { .. }))
    ));
    assert!(matches!(
        Forest::from_bytes(b"NOTMODEL"),
        Err(ForestError::File(FileError::BadMagic { .. }))
    ));
    assert!(matches!(
        Forest::from_bytes(b"XY"),
        Err(ForestError::File(FileError::BadMagic { .. }))
    ));
}

#[test]
fn a_valid_checksum_over_an_inconsistent_payload_is_rejected() {
    // Re-seal a payload whose header disagrees with it: the checksum passes, validation does not.
    let bytes = small_model().to_bytes().unwrap();
    let mut b = bytes[..bytes.len() - 4].to_vec();
    b[24] = 9; // header feature count
    let crc = crc32(&b);
    b.extend_from_slice(&crc.to_le_bytes());
    assert!(matches!(
        Forest::from_bytes(&b),
        Err(ForestError::Corrupt { .. })
    ));
    // A payload that is not a forest at all.
    let mut junk = bytes[..32].to_vec();
    junk[16..24].copy_from_slice(&3u64.to_le_bytes());
    junk.extend_from_slice(&[0xff, 0xff, 0xff]);
    let crc = crc32(&junk);
    junk.extend_from_slice(&crc.to_le_bytes());
    assert!(matches!(
        Forest::from_bytes(&junk),
        Err(ForestError::Decode { .. })
    ));
}

/// CRC-32 (IEEE), bitwise, independent of the crate's implementation.
fn crc32(data: &[u8]) -> u32 {
    let mut crc = 0xffff_ffffu32;
    for &byte in data {
        crc ^= u32::from(byte);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Predictions of a forest lie within the range of its training targets (they are means of
    /// leaf means), and equal across the single-row and batch paths.
    #[test]
    fn predictions_stay_within_target_range(seed in 0u64..1000, q in prop::collection::vec(-2.0f64..2.0, 5)) {
        let data = synthetic(60, seed);
        let f = ForestParams::new().n_trees(4).seed(seed).fit(&data).unwrap();
        let p = f.predict_row(&q).unwrap();
        for j in 0..2 {
            let col: Vec<f64> = data.y().iter_rows().map(|r| r[j]).collect();
            let lo = col.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = col.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            prop_assert!(p[j] >= lo - 1e-12 && p[j] <= hi + 1e-12);
        }
        let m = Matrix::new(1, 5, q.clone()).unwrap();
        let b = f.predict(&m).unwrap();
        prop_assert_eq!(b.get(0, 0).unwrap().to_bits(), p[0].to_bits());
    }

    /// decode ∘ encode = id.
    #[test]
    fn file_round_trip(seed in 0u64..1000) {
        let f = ForestParams::new().n_trees(2).seed(seed).fit(&synthetic(30, seed)).unwrap();
        prop_assert_eq!(Forest::from_bytes(&f.to_bytes().unwrap()).unwrap(), f);
    }
}

#[test]
fn every_row_width_predicts_alike_on_all_paths() {
    // 3, 12, 20, 40 and 70 features take the four padded widths and the unpadded fallback.
    for nf in [3usize, 12, 20, 40, 70] {
        let mut rng = ChaCha8Rng::seed_from_u64(nf as u64);
        let n = 120;
        let x: Vec<f64> = (0..n * nf).map(|_| rng.random_range(-1.0..1.0)).collect();
        let y: Vec<f64> = x
            .chunks(nf)
            .map(|r| r.iter().enumerate().map(|(i, v)| v * (i % 3) as f64).sum())
            .collect();
        let data = Dataset::new(
            Matrix::new(n, nf, x).unwrap(),
            Matrix::new(n, 1, y).unwrap(),
        )
        .unwrap();
        let f = ForestParams::new()
            .n_trees(9)
            .max_features(MaxFeatures::Sqrt)
            .fit(&data)
            .unwrap();
        let batch = f.predict(data.x()).unwrap();
        let par = f.predict_par(data.x()).unwrap();
        for (i, row) in data.x().iter_rows().enumerate() {
            let one = f.predict_row(row).unwrap();
            assert_eq!(
                one[0].to_bits(),
                batch.get(i, 0).unwrap().to_bits(),
                "{nf} features"
            );
            assert_eq!(
                one[0].to_bits(),
                par.get(i, 0).unwrap().to_bits(),
                "{nf} features"
            );
        }
    }
}

#[test]
fn more_trees_than_a_window_predict_alike() {
    // predict_into keeps 256 trees' leaves on the stack at a time: cross a window boundary.
    let data = synthetic(80, 13);
    let f = ForestParams::new()
        .n_trees(300)
        .max_depth(Some(3))
        .fit(&data)
        .unwrap();
    let batch = f.predict(data.x()).unwrap();
    for (i, row) in data.x().iter_rows().enumerate() {
        let one = f.predict_row(row).unwrap();
        assert_eq!(one[1].to_bits(), batch.get(i, 1).unwrap().to_bits());
    }
}

#[test]
fn one_row_fits_a_single_leaf() {
    let x = Matrix::from_rows(&[[1.0, 2.0]]).unwrap();
    let y = Matrix::from_rows(&[[3.0, -4.0]]).unwrap();
    let f = ForestParams::new()
        .n_trees(3)
        .oob_score(true)
        .fit(&Dataset::new(x, y).unwrap())
        .unwrap();
    let p = f.predict_row(&[0.0, 0.0]).unwrap();
    assert_eq!(
        (p[0].to_bits(), p[1].to_bits()),
        (3.0f64.to_bits(), (-4.0f64).to_bits())
    );
    assert!(f.oob_r2().is_none());
    assert_eq!(f.n_leaves(), 3);
}

#[test]
fn any_deserializer_validates() {
    // Through serde_json (which cannot hold the sentinel's +∞, written as null): a damaged
    // forest is refused by deserialization itself, whatever the format.
    let f = small_model();
    let mut v: serde_json::Value = serde_json::to_value(&f).unwrap();
    v["nodes"][0]["threshold"] = serde_json::json!(1.0e30);
    let err = serde_json::from_value::<Forest>(v.clone()).unwrap_err();
    assert!(
        err.to_string().contains("node 0 is not the sentinel"),
        "{err}"
    );
    // A matrix too: its shape and finiteness are checked on the way in.
    let bad = serde_json::json!({"rows": 2, "cols": 2, "data": [1.0, 2.0, 3.0]});
    let err = serde_json::from_value::<Matrix>(bad).unwrap_err();
    assert!(
        err.to_string().contains("expected 4 values, found 3"),
        "{err}"
    );
}

#[test]
fn min_split_gap_decides_which_gaps_split() {
    // Values 1e-8 apart (near 1e-3, where f32 resolves ~1e-10): scikit-learn's 1e-7 gap sees a
    // constant feature and grows no split; a zero gap separates every sample.
    let rows: Vec<[f64; 1]> = (0..40).map(|i| [1e-3 + f64::from(i) * 1e-8]).collect();
    let y: Vec<[f64; 1]> = (0..40).map(|i| [f64::from(i)]).collect();
    let data = Dataset::new(
        Matrix::from_rows(&rows).unwrap(),
        Matrix::from_rows(&y).unwrap(),
    )
    .unwrap();
    let p = ForestParams::new().n_trees(1).bootstrap(false);
    assert_eq!(p.clone().fit(&data).unwrap().n_internal_nodes(), 0);
    let split = p.min_split_gap(0.0).fit(&data).unwrap();
    assert_eq!(split.n_internal_nodes(), 39);
    assert_eq!(split.params().min_split_gap().to_bits(), 0.0f64.to_bits());
}

/// A model file written by the format-2 code (before the shared container and the bounded-memory
/// options; `tests/data/forest-v2.bin`, from the commit before this format) loads as the same
/// forest the present code fits on the same data.
#[test]
fn format_2_files_still_load() {
    let bytes = include_bytes!("data/forest-v2.bin");
    assert_eq!(&bytes[..8], MAGIC);
    assert_eq!(bytes[8], 2);
    let old = Forest::from_bytes(bytes).unwrap();
    let x: Vec<f64> = (0..80)
        .map(|i| ((i * 7919) % 1000) as f64 / 1000.0 - 0.5)
        .collect();
    let y: Vec<f64> = x
        .chunks(2)
        .flat_map(|r| [r[0] + r[1], r[0] * r[1]])
        .collect();
    let data = Dataset::new(
        Matrix::new(40, 2, x).unwrap(),
        Matrix::new(40, 2, y).unwrap(),
    )
    .unwrap()
    .with_feature_names(["a", "b"])
    .unwrap()
    .with_target_names(["s", "p"])
    .unwrap();
    let now = ForestParams::new()
        .n_trees(3)
        .seed(5)
        .max_depth(Some(6))
        .fit(&data)
        .unwrap();
    assert_eq!(old, now);
    assert_eq!(old.params().max_leaf_nodes(), None);
    // Re-saved, it is a format-3 file of the same forest.
    let again = old.to_bytes().unwrap();
    assert_eq!(again[8], 3);
    assert_eq!(Forest::from_bytes(&again).unwrap(), now);
    // Damage to an old file is the same typed error as to a new one.
    let mut b = bytes.to_vec();
    let n = b.len();
    b[n - 9] ^= 1;
    assert!(matches!(
        Forest::from_bytes(&b),
        Err(ForestError::File(FileError::ChecksumMismatch { .. }))
    ));
    assert!(matches!(
        Forest::from_bytes(&bytes[..n - 1]),
        Err(ForestError::File(FileError::Truncated { .. }))
    ));
}
