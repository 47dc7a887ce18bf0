//! A plant other than the map's model: `--plant FILE` (`write`, `eval …`, `workspace`) and
//! `--twin-hand FILE` (`run --hand twin`) read a hand model file (docs/model.md §1) as the hand
//! the loop is simulated on, while the map stays what it was trained on.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use pom_control::experiments::Plant;
use underactuated_energy::{EnergyError, HandModel};

use super::CliError;

/// The largest hand model file read, bytes (the Model O's is about 2 KB).
pub(crate) const MAX_MODEL_BYTES: u64 = 1 << 20;

/// Why a plant file was refused (all bad input: exit code 2).
#[derive(Debug, thiserror::Error)]
pub(crate) enum PlantFileError {
    /// The file could not be read (missing, unreadable, too large, not text).
    #[error("{flag} {}: cannot read the hand model file: {message}", path.display())]
    Read {
        /// The flag that named the file.
        flag: &'static str,
        /// The file.
        path: PathBuf,
        /// Why (the I/O error's message or the size limit).
        message: String,
    },
    /// The file is not a valid hand model.
    #[error("{flag} {}: not a valid hand model: {source}", path.display())]
    Invalid {
        /// The flag that named the file.
        flag: &'static str,
        /// The file.
        path: PathBuf,
        /// The energy model's reason.
        #[source]
        source: EnergyError,
    },
    /// The plant's hand is driven by another number of actuators than the map commands.
    #[error(
        "{flag} {}: the plant has {plant} actuators (one per holding finger), but the map \
         commands {map}: a map runs only on a hand with as many actuators as it was trained on",
        path.display()
    )]
    Actuators {
        /// The flag that named the file.
        flag: &'static str,
        /// The file.
        path: PathBuf,
        /// The plant's actuators.
        plant: usize,
        /// The map's actuators.
        map: usize,
    },
}

impl From<PlantFileError> for CliError {
    fn from(e: PlantFileError) -> Self {
        CliError::BadInput(e.to_string())
    }
}

/// Reads the hand model file `path` (named by `flag`) as a plant for a map commanding
/// `map_actuators` actuators.
///
/// A file of fewer than three fingers is refused as an actuator count (the model's
/// `fingers` error), as is a valid hand whose holding fingers are not `map_actuators`.
///
/// # Errors
/// [`PlantFileError`] for a file that cannot be read, is not a valid hand, or has another
/// number of actuators than the map.
pub(crate) fn load_plant_hand(
    flag: &'static str,
    path: &Path,
    map_actuators: usize,
) -> Result<HandModel, PlantFileError> {
    let text = super::limits::read_small_text(path, MAX_MODEL_BYTES).map_err(|message| {
        PlantFileError::Read {
            flag,
            path: path.to_owned(),
            message,
        }
    })?;
    let model = match HandModel::from_json(&text) {
        Ok(m) => m,
        // Fewer fingers than contacts is a hand of fewer actuators: said as such.
        Err(EnergyError::InvalidModel { field, value, .. })
            if field == "fingers" && value.is_finite() && value < map_actuators as f64 =>
        {
            return Err(PlantFileError::Actuators {
                flag,
                path: path.to_owned(),
                plant: value as usize,
                map: map_actuators,
            });
        }
        Err(source) => {
            return Err(PlantFileError::Invalid {
                flag,
                path: path.to_owned(),
                source,
            });
        }
    };
    let plant = model.fingers().len();
    if plant != map_actuators {
        return Err(PlantFileError::Actuators {
            flag,
            path: path.to_owned(),
            plant,
            map: map_actuators,
        });
    }
    Ok(model)
}

/// `plant` with its hand replaced by the file's (`None`: `plant` unchanged, the map's own model).
///
/// # Errors
/// As [`load_plant_hand`].
pub(crate) fn with_plant_file(
    mut plant: Plant,
    flag: &'static str,
    path: Option<&Path>,
    map_actuators: usize,
) -> Result<Plant, PlantFileError> {
    if let Some(path) = path {
        plant.model = Arc::new(load_plant_hand(flag, path, map_actuators)?);
    }
    Ok(plant)
}
