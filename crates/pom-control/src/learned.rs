//! The learned map: a random forest over the grasp-frame feature encoding (Sec. III, IV-B).

use std::path::Path;

use forest::{Dataset, Forest, ForestParams, Matrix};
use grasp_frame::{ContactTriangle, FEATURE_COUNT, FEATURE_NAMES, GraspFrame, Twist, features};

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
    /// The training rows and targets do not line up.
    #[error("{rows} feature rows but {targets} target rows")]
    Rows {
        /// Feature rows.
        rows: usize,
        /// Target rows.
        targets: usize,
    },
}

/// h: (X, Ẋ, T) → ȧ as a multi-output random forest over [`grasp_frame::features::encode`].
#[derive(Debug, Clone)]
pub struct LearnedMap {
    forest: Forest,
}

/// The names of the learned map's outputs: one actuator step per finger, rad.
pub const TARGET_NAMES: [&str; 3] = ["da_1", "da_2", "da_3"];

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
        let data = dataset(features, targets)?;
        Ok(Self {
            forest: Forest::fit(&data, params)?,
        })
    }

    /// Trains the map on pairs collected from the energy model (paper: 29,000 pairs).
    ///
    /// # Errors
    /// As [`LearnedMap::train`].
    pub fn train_on_pairs(
        pairs: &underactuated_energy::Dataset,
        params: &ForestParams,
    ) -> Result<Self, LearnedMapError> {
        Self::train(
            pairs.feature_matrix().to_vec(),
            pairs.target_matrix().to_vec(),
            params,
        )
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
        let data = dataset(features, targets)?;
        Ok(forest::cross_validate(&data, params, folds, seed)?)
    }

    /// Wraps a fitted forest, checking its shape.
    ///
    /// # Errors
    /// [`LearnedMapError::Shape`] unless it maps [`FEATURE_COUNT`] features to 3 outputs.
    pub fn from_forest(forest: Forest) -> Result<Self, LearnedMapError> {
        if forest.n_features() != FEATURE_COUNT || forest.n_outputs() != 3 {
            return Err(LearnedMapError::Shape {
                features: forest.n_features(),
                outputs: forest.n_outputs(),
            });
        }
        Ok(Self { forest })
    }

    /// The forest.
    #[must_use]
    pub fn forest(&self) -> &Forest {
        &self.forest
    }

    /// Saves the map (the forest's versioned, checksummed file).
    ///
    /// # Errors
    /// The forest's I/O errors.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), LearnedMapError> {
        Ok(self.forest.save(path)?)
    }

    /// Loads a map saved by [`LearnedMap::save`].
    ///
    /// # Errors
    /// The forest's file errors, and [`LearnedMapError::Shape`] for a forest of another shape.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, LearnedMapError> {
        Self::from_forest(Forest::load(path)?)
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
        .with_target_names(TARGET_NAMES)?)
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
        let f = features::encode(grasp, step, triangle);
        Ok(self.forest.predict_into(&f, out)?)
    }
}
