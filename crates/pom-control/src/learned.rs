//! The learned map: a random forest over the grasp-frame feature encoding (Sec. III, IV-B).
//!
//! # Step honouring
//!
//! The forest learns ȧ from pairs whose steps Ẋ have the collection's sizes (for the Model O about
//! 1 mm of POM motion). Asked for a much smaller or larger step, a forest returns a training-sized
//! ȧ whatever it is asked: its leaves are averages of training targets. So the map asks the forest
//! for the requested *direction* at the training data's median step size and scales the answer by
//! the requested size over that median (the transition map is smooth, so ȧ is linear in a small
//! Ẋ). A step's size is `sqrt(|Δp|² + (L·|Δφ|)²)` with L = [`STEP_LEVER`]: the displacement of a
//! point L from the grasp-frame origin, so that the tilting steps that move a POM count by what
//! they move it.
//!
//! # Map files
//!
//! A map file is a [`checked_file`] container of kind `DXLEARNM`, format 3:
//!
//! | part | content |
//! |---|---|
//! | header | JSON `{"info": MapInfo, "forest_bytes": n, "feasibility_bytes": m or null}` |
//! | payload | the forest's own model file ([`forest::Forest::to_bytes`], n bytes), then, when `feasibility_bytes` is not null, the feasibility model's part ([`FeasibilityModel::to_bytes`], m bytes) |
//! | last 4 bytes | CRC-32 (IEEE) of all preceding bytes |
//!
//! Three older layouts still load, without a feasibility model. Format 2: the header is
//! [`MapInfo`] as JSON, the payload the forest's file. Format 1: the magic `DXMPMAP1`, the header length n (u32,
//! little-endian), the CRC-32 of the header (u32), the n bytes of JSON, then the forest's file. A
//! bare forest file (before maps had a header) loads with an empty [`MapInfo`]: no rule or hand
//! recorded and no step normalisation.

use std::path::{Path, PathBuf};

use forest::{Dataset, Forest, ForestParams, Matrix};
use grasp_frame::{ContactTriangle, FEATURE_COUNT, FEATURE_NAMES, GraspFrame, Twist, features};
use serde::{Deserialize, Serialize};
use underactuated_energy::ValidityRule;

use crate::feasibility_model::{FeasibilityError, FeasibilityModel};
use crate::map::TransitionMap;

/// Why the learned map could not be trained, loaded or queried.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LearnedMapError {
    /// The forest failed.
    #[error("forest: {0}")]
    Forest(#[from] forest::ForestError),
    /// A model file whose forest does not take the grasp-frame features or give three actuators.
    #[error(
        "the forest takes {features} features and gives {outputs} outputs; a learned map needs {FEATURE_COUNT} and 3"
    )]
    Shape {
        /// Its feature count.
        features: usize,
        /// Its output count.
        outputs: usize,
    },
    /// A map file that is not a sound container (bad magic, version, lengths or checksum).
    #[error("map file: {0}")]
    File(#[from] checked_file::FileError),
    /// A map file whose header is damaged.
    #[error("map file header: {message}")]
    Header {
        /// What is wrong.
        message: String,
    },
    /// The map file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The map file's feasibility part is damaged.
    #[error("map file feasibility part: {0}")]
    Feasibility(#[from] FeasibilityError),
    /// The training rows and targets do not line up.
    #[error("{rows} feature rows but {targets} target rows")]
    Rows {
        /// Feature rows.
        rows: usize,
        /// Target rows.
        targets: usize,
    },
}

/// h: (X, Ẋ, T) → ȧ as a multi-output random forest over [`grasp_frame::features::encode`], with
/// the step normalisation of the module docs and the [`MapInfo`] of its training data.
#[derive(Debug, Clone)]
pub struct LearnedMap {
    forest: Forest,
    info: MapInfo,
    normalise: bool,
    feasibility: Option<FeasibilityModel>,
}

/// The lever of a step's size, m: a rotation Δφ counts as the displacement |Δφ|·L of a point this
/// far from the grasp-frame origin (Table I's POM height, 5 cm).
pub const STEP_LEVER: f64 = 0.05;

/// A step's size for the map's normalisation: `sqrt(|Δp|² + (L·|Δφ|)²)`, m (L = [`STEP_LEVER`]).
#[must_use]
pub fn step_size(step: &Twist) -> f64 {
    (step.translation.norm_squared() + (STEP_LEVER * step.rotation.norm()).powi(2)).sqrt()
}

/// What a map knows of its training data, written in its file's header.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MapInfo {
    /// The validity rule the pairs were collected under (`None`: not recorded).
    pub rule: Option<ValidityRule>,
    /// The name of the hand model the pairs were collected on (`None`: not recorded).
    pub hand: Option<String>,
    /// The median [`step_size`] of the training steps, m (`None`: no normalisation).
    pub reference_step: Option<f64>,
    /// The number of training pairs.
    pub pairs: usize,
    /// For a map adapted to a hand: the observed pairs beside the simulated ones, their weight
    /// and logs (`None`: trained on simulated pairs alone; absent from older files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adapted: Option<crate::adapt::Adaptation>,
}

/// The magic of map files.
const MAP_MAGIC: [u8; 8] = *b"DXLEARNM";
/// The map file format this code writes.
const MAP_VERSION: u32 = 3;
/// The format before the feasibility part.
const MAP_VERSION_2: u32 = 2;

/// The header of format 3.
#[derive(Serialize, Deserialize)]
struct HeaderV3 {
    info: MapInfo,
    forest_bytes: u64,
    feasibility_bytes: Option<u64>,
}
/// The magic of format-1 map files.
const MAP_MAGIC_V1: [u8; 8] = *b"DXMPMAP1";
/// The largest header a format-1 map file may declare, bytes.
const MAX_HEADER_V1: usize = 1 << 16;

/// The median step size of feature rows (columns 9–14 are Ẋ), or `None` without positive steps.
fn median_step(features: &[f64]) -> Option<f64> {
    let mut sizes: Vec<f64> = features
        .chunks_exact(FEATURE_COUNT)
        .map(|r| {
            let t = Twist::new(
                nalgebra::Vector3::new(r[9], r[10], r[11]),
                nalgebra::Vector3::new(r[12], r[13], r[14]),
            );
            step_size(&t)
        })
        .filter(|s| s.is_finite() && *s > 0.0)
        .collect();
    if sizes.is_empty() {
        return None;
    }
    let mid = sizes.len() / 2;
    let (_, m, _) = sizes.select_nth_unstable_by(mid, f64::total_cmp);
    Some(*m)
}

impl LearnedMap {
    /// Trains the map on feature rows (each [`FEATURE_COUNT`] long, in [`FEATURE_NAMES`] order)
    /// and actuation targets (3 per row) with `params` (the paper's: [`ForestParams::paper`]).
    ///
    /// # Errors
    /// [`LearnedMapError::Rows`] for mismatched lengths and the forest's errors.
    pub fn train(
        features: Vec<f64>,
        targets: Vec<f64>,
        params: &ForestParams,
    ) -> Result<Self, LearnedMapError> {
        Self::train_observed(features, targets, params, &())
    }

    /// [`LearnedMap::train`], telling `observer` of the fit's progress ([`forest::Observe`]).
    ///
    /// # Errors
    /// As [`LearnedMap::train`].
    pub fn train_observed(
        features: Vec<f64>,
        targets: Vec<f64>,
        params: &impl forest::ParamGuard,
        observer: &impl forest::Observe,
    ) -> Result<Self, LearnedMapError> {
        let info = MapInfo {
            reference_step: median_step(&features),
            pairs: features.len() / FEATURE_COUNT,
            ..MapInfo::default()
        };
        let data = dataset(features, targets)?;
        Ok(Self {
            forest: Forest::fit_observed(&data, params, observer)?,
            info,
            normalise: true,
            feasibility: None,
        })
    }

    /// Trains the map on pairs collected from the energy model (paper: 29,000 pairs).
    ///
    /// # Errors
    /// As [`LearnedMap::train`].
    pub fn train_on_pairs(
        pairs: &underactuated_energy::Pairs,
        params: &ForestParams,
    ) -> Result<Self, LearnedMapError> {
        Self::train_on_pairs_observed(pairs, params, &())
    }

    /// [`LearnedMap::train_on_pairs`], telling `observer` of the fit's progress.
    ///
    /// # Errors
    /// As [`LearnedMap::train`].
    pub fn train_on_pairs_observed(
        pairs: &underactuated_energy::Pairs,
        params: &ForestParams,
        observer: &impl forest::Observe,
    ) -> Result<Self, LearnedMapError> {
        let mut map = Self::train_observed(
            pairs.feature_matrix().to_vec(),
            pairs.target_matrix().to_vec(),
            params,
            observer,
        )?;
        if let Some(p) = pairs.provenance() {
            map.info.rule = Some(p.rule);
            map.info.hand = Some(p.hand.clone());
        }
        Ok(map)
    }

    /// Seeded shuffled k-fold cross-validated R² of `params` on the data (paper: 5 folds, 0.965).
    ///
    /// # Errors
    /// As [`LearnedMap::train`].
    pub fn cross_validate(
        features: Vec<f64>,
        targets: Vec<f64>,
        params: &ForestParams,
        folds: usize,
        seed: u64,
    ) -> Result<forest::CvReport, LearnedMapError> {
        Self::cross_validate_observed(features, targets, params, folds, seed, &())
    }

    /// [`LearnedMap::cross_validate`], telling `observer` of every fold and tree.
    ///
    /// # Errors
    /// As [`LearnedMap::train`].
    pub fn cross_validate_observed(
        features: Vec<f64>,
        targets: Vec<f64>,
        params: &ForestParams,
        folds: usize,
        seed: u64,
        observer: &impl forest::Observe,
    ) -> Result<forest::CvReport, LearnedMapError> {
        let data = dataset(features, targets)?;
        Ok(forest::cross_validate_observed(
            &data, params, folds, seed, observer,
        )?)
    }

    /// Wraps a fitted forest, checking its shape, with `info` about its training data.
    ///
    /// # Errors
    /// [`LearnedMapError::Shape`] unless it maps [`FEATURE_COUNT`] features to 3 outputs,
    /// [`LearnedMapError::Header`] for a reference step that is not finite and positive.
    pub fn from_forest_with_info(forest: Forest, info: MapInfo) -> Result<Self, LearnedMapError> {
        if forest.n_features() != FEATURE_COUNT || forest.n_outputs() != 3 {
            return Err(LearnedMapError::Shape {
                features: forest.n_features(),
                outputs: forest.n_outputs(),
            });
        }
        if let Some(r) = info.reference_step {
            // At least a nanometre: a smaller (or subnormal) reference would scale queries to
            // infinity.
            if !(r.is_finite() && r >= 1e-9) {
                return Err(LearnedMapError::Header {
                    message: format!("reference step {r} m must be finite and at least 1e-9 m"),
                });
            }
        }
        Ok(Self {
            forest,
            info,
            normalise: true,
            feasibility: None,
        })
    }

    /// Wraps a fitted forest, checking its shape (no [`MapInfo`]: no step normalisation).
    ///
    /// # Errors
    /// [`LearnedMapError::Shape`] unless it maps [`FEATURE_COUNT`] features to 3 outputs.
    pub fn from_forest(forest: Forest) -> Result<Self, LearnedMapError> {
        Self::from_forest_with_info(forest, MapInfo::default())
    }

    /// The forest.
    #[must_use]
    pub fn forest(&self) -> &Forest {
        &self.forest
    }

    /// What the map knows of its training data.
    #[must_use]
    pub fn info(&self) -> &MapInfo {
        &self.info
    }

    pub(crate) fn info_mut(&mut self) -> &mut MapInfo {
        &mut self.info
    }

    /// The same map recording `rule` as the rule of its training pairs (for pairs from a dataset
    /// that did not record one).
    #[must_use]
    pub fn with_rule(mut self, rule: Option<ValidityRule>) -> Self {
        self.info.rule = rule;
        self
    }

    /// The feasibility model stored with the map, if it has one (trained by `dexmanip train`
    /// from pairs that carry rejected steps; maps of formats 1 and 2 have none).
    #[must_use]
    pub fn feasibility(&self) -> Option<&FeasibilityModel> {
        self.feasibility.as_ref()
    }

    /// The same map with `model` as its feasibility model (written in its file).
    #[must_use]
    pub fn with_feasibility(mut self, model: FeasibilityModel) -> Self {
        self.feasibility = Some(model);
        self
    }

    /// The same map without a feasibility model.
    #[must_use]
    pub fn without_feasibility(mut self) -> Self {
        self.feasibility = None;
        self
    }

    /// Whether queries are normalised to the training step size (the default when the
    /// reference step is known; see the module docs). Off, the forest is asked the raw step, as
    /// before the normalisation existed: for measurements only.
    #[must_use]
    pub fn normalise_steps(mut self, on: bool) -> Self {
        self.normalise = on;
        self
    }

    /// The map file's bytes (format 3): the container of the JSON header, the forest's file
    /// and the feasibility model's part, if any.
    ///
    /// # Errors
    /// The forest's and the feasibility model's encoding errors.
    pub fn to_bytes(&self) -> Result<Vec<u8>, LearnedMapError> {
        let mut payload = self.forest.to_bytes()?;
        let forest_bytes = payload.len() as u64;
        let feasibility_bytes = match &self.feasibility {
            Some(model) => {
                let part = model.to_bytes()?;
                payload.extend_from_slice(&part);
                Some(part.len() as u64)
            }
            None => None,
        };
        let header = serde_json::to_vec(&HeaderV3 {
            info: self.info.clone(),
            forest_bytes,
            feasibility_bytes,
        })
        .map_err(|e| LearnedMapError::Header {
            message: e.to_string(),
        })?;
        Ok(checked_file::encode(
            &MAP_MAGIC,
            MAP_VERSION,
            &header,
            &payload,
        ))
    }

    /// Reads a map file's bytes (format 3; format 2, format 1, or a bare forest file's, with an
    /// empty [`MapInfo`], without a feasibility model).
    ///
    /// # Errors
    /// [`LearnedMapError::File`] for a damaged container, [`LearnedMapError::Header`] for a
    /// damaged header (parts' lengths that do not add up to the payload among them), the forest's
    /// file errors, [`LearnedMapError::Shape`] for a forest of another shape, and
    /// [`LearnedMapError::Feasibility`] for a damaged feasibility part.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, LearnedMapError> {
        if bytes.starts_with(&MAP_MAGIC_V1) {
            return Self::from_bytes_v1(bytes);
        }
        if !bytes.starts_with(&MAP_MAGIC) {
            return Self::from_forest(Forest::from_bytes(bytes)?);
        }
        let header_error = |e: serde_json::Error| LearnedMapError::Header {
            message: e.to_string(),
        };
        let file = checked_file::decode(bytes, &MAP_MAGIC, &[MAP_VERSION_2, MAP_VERSION])?;
        if file.version == MAP_VERSION_2 {
            let info: MapInfo = serde_json::from_slice(file.header).map_err(header_error)?;
            return Self::from_forest_with_info(Forest::from_bytes(file.payload)?, info);
        }
        let header: HeaderV3 = serde_json::from_slice(file.header).map_err(header_error)?;
        let total = header
            .forest_bytes
            .checked_add(header.feasibility_bytes.unwrap_or(0));
        if total != Some(file.payload.len() as u64) {
            return Err(LearnedMapError::Header {
                message: format!(
                    "parts of {} + {:?} bytes in a payload of {}",
                    header.forest_bytes,
                    header.feasibility_bytes,
                    file.payload.len()
                ),
            });
        }
        // Fits: the sum is the payload's length.
        let (forest, part) = file.payload.split_at(header.forest_bytes as usize);
        let map = Self::from_forest_with_info(Forest::from_bytes(forest)?, header.info)?;
        Ok(match header.feasibility_bytes {
            Some(_) => map.with_feasibility(FeasibilityModel::from_bytes(part)?),
            None => map,
        })
    }

    /// Reads a format-1 map file (`DXMPMAP1`).
    fn from_bytes_v1(bytes: &[u8]) -> Result<Self, LearnedMapError> {
        let bad = |message: String| LearnedMapError::Header { message };
        if bytes.len() < 16 {
            return Err(bad(format!("truncated: {} bytes", bytes.len())));
        }
        let len = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes")) as usize;
        let crc = u32::from_le_bytes(bytes[12..16].try_into().expect("4 bytes"));
        if len > MAX_HEADER_V1 || bytes.len() < 16 + len {
            return Err(bad(format!(
                "declares {len} header bytes, the file holds {}",
                bytes.len().saturating_sub(16)
            )));
        }
        let header = &bytes[16..16 + len];
        let found = crc32fast::hash(header);
        if found != crc {
            return Err(bad(format!(
                "checksum mismatch: header {crc:#010x}, bytes {found:#010x}"
            )));
        }
        let info: MapInfo = serde_json::from_slice(header).map_err(|e| bad(e.to_string()))?;
        Self::from_forest_with_info(Forest::from_bytes(&bytes[16 + len..])?, info)
    }

    /// Saves the map file (header and forest) atomically ([`checked_file::write_atomically`]).
    ///
    /// # Errors
    /// [`LearnedMapError::Io`] when the file cannot be written.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), LearnedMapError> {
        let path = path.as_ref();
        checked_file::write_atomically(path, &self.to_bytes()?).map_err(|source| {
            LearnedMapError::Io {
                path: path.to_path_buf(),
                source,
            }
        })
    }

    /// Loads a map saved by [`LearnedMap::save`] (or a bare forest file).
    ///
    /// # Errors
    /// [`LearnedMapError::Io`] when the file cannot be read, else as [`LearnedMap::from_bytes`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self, LearnedMapError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| LearnedMapError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(&bytes)
    }
}

fn dataset(features: Vec<f64>, targets: Vec<f64>) -> Result<Dataset, LearnedMapError> {
    let rows = features.len() / FEATURE_COUNT;
    if targets.len() / 3 != rows || features.len() % FEATURE_COUNT != 0 || targets.len() % 3 != 0 {
        return Err(LearnedMapError::Rows {
            rows,
            targets: targets.len() / 3,
        });
    }
    let x = Matrix::new(rows, FEATURE_COUNT, features)?;
    let y = Matrix::new(rows, 3, targets)?;
    Ok(Dataset::new(x, y)?
        .with_feature_names(FEATURE_NAMES)?
        .with_target_names(underactuated_energy::TARGET_NAMES)?)
}

impl TransitionMap for LearnedMap {
    type Error = LearnedMapError;

    fn actuators(&self) -> usize {
        3
    }

    fn actuation(
        &self,
        grasp: &GraspFrame,
        step: &Twist,
        triangle: &ContactTriangle,
        out: &mut [f64],
    ) -> Result<(), Self::Error> {
        let size = step_size(step);
        match self.info.reference_step {
            Some(r) if self.normalise && size > 1e-15 && size.is_finite() => {
                let scale = size / r;
                let f = features::encode(grasp, &step.scaled(1.0 / scale), triangle);
                self.forest.predict_into(&f, out)?;
                for v in out.iter_mut() {
                    *v *= scale;
                }
            }
            _ => self
                .forest
                .predict_into(&features::encode(grasp, step, triangle), out)?,
        }
        Ok(())
    }
}

#[cfg(test)]
mod io_tests {
    use std::error::Error as _;

    use super::*;

    #[test]
    fn a_missing_map_file_is_an_io_error_naming_the_path_with_the_io_error_as_source() {
        let path = std::env::temp_dir()
            .join(format!("dexmanip-no-such-dir-{}", std::process::id()))
            .join("map.bin");
        let err = LearnedMap::load(&path).expect_err("there is no file");
        assert!(matches!(&err, LearnedMapError::Io { path: p, .. } if *p == path));
        assert!(
            err.to_string()
                .starts_with(&format!("{}: ", path.display())),
            "{err}"
        );
        let io = err
            .source()
            .and_then(|s| s.downcast_ref::<std::io::Error>())
            .expect("the source is the std::io::Error");
        assert_eq!(io.kind(), std::io::ErrorKind::NotFound);
    }
}
