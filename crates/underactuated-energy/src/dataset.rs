//! The action–reaction pairs of Sec. IV-B ([`Pairs`]): features (X, Ẋ, T) and targets ȧ, with a
//! checked binary file format and CSV export. (`forest::Dataset` is the forest's generic training
//! matrix; `LearnedMap::train_on_pairs` turns one into the other.)
//!
//! The file is a [`checked_file`] container of kind `DXMPAIRS` (all integers little-endian):
//!
//! | part | content |
//! |---|---|
//! | magic, version | `DXMPAIRS`, 3 (pairs alone), 4 (pairs and rejected steps), 5 (pairs, rejected steps if any, boundary steps) or [`FORMAT_VERSION`] (6: observed pairs) |
//! | header (16 bytes; 24 in format 4; 32 in format 5; 40 in format 6) | rows (u64), feature columns (u32, 18), target columns (u32, 3); format 4–6: rejected-step rows (u64; in formats 5 and 6 `u64::MAX` for none); format 5 and 6: boundary-step rows (u64; in format 6 `u64::MAX` for none); format 6: the observed logs (u64) |
//! | payload | bincode 2 (standard config) of the serde struct `{features, targets, triangles, provenance}`; format 4–6: then bincode 2 of [`RejectedSteps`] `{states, steps, triangles, reasons, seen}` (formats 5 and 6: when there are any); format 5 and 6: then bincode 2 of [`BoundarySteps`] `{states, steps, triangles, outcomes}` (format 6: when there are any); format 6: then bincode 2 of [`Observed`] `{logs, warning}` |
//! | last 4 bytes | CRC-32 (IEEE) of all preceding bytes |
//!
//! Pairs without rejected or boundary steps ([`Pairs::rejected_steps`] and
//! [`Pairs::boundary_steps`] are `None`) are written as format 3, byte for byte as before format 4
//! existed; pairs with rejected steps alone as format 4, byte for byte as before format 5; pairs
//! with boundary steps as format 5; observed pairs (read from a hand's run logs,
//! [`Pairs::observed`]) as format 6.
//!
//! Versions 1 and 2 (before the shared container) are still read: magic, version, rows (u64),
//! the two column counts (u32), the payload length (u64), the CRC-32 of the payload (u32), then
//! the payload (version 1: without `provenance`).

use std::io::Write;
use std::path::Path;

use grasp_frame::{FEATURE_COUNT, FEATURE_NAMES};
use serde::{Deserialize, Serialize};

use crate::boundary::BoundarySteps;
use crate::error::{EnergyError, Result};
use crate::observed::Observed;
use crate::rule::ValidityRule;
use crate::steps::RejectedSteps;

/// The dataset file's magic bytes.
pub const MAGIC: [u8; 8] = *b"DXMPAIRS";
/// The newest dataset file format version, written for observed pairs (pairs with boundary
/// steps are written as format 5, with rejected steps alone as format 4, pairs alone as format
/// 3; versions 1–5 are read too).
pub const FORMAT_VERSION: u32 = 6;
/// The format of pairs with boundary steps.
const FORMAT_BOUNDARY: u32 = 5;
/// The format of pairs with rejected steps and no boundary steps.
const FORMAT_REJECTED: u32 = 4;
/// Format 5's count of rejected steps when there are none.
const NO_REJECTED: u64 = u64::MAX;
/// The format of pairs without rejected steps.
const FORMAT_PAIRS_ONLY: u32 = 3;
/// The target names: the actuation step of each actuator, rad.
pub const TARGET_NAMES: [&str; 3] = ["da_1", "da_2", "da_3"];
/// The number of targets.
pub const TARGET_COUNT: usize = 3;
/// The fixed header of versions 1 and 2.
const HEADER_LEN_V2: usize = 8 + 4 + 8 + 4 + 4 + 8 + 4;

/// Action–reaction pairs: row i holds the features `grasp_frame::features::encode(X, Ẋ, T)`
/// (18 columns named [`FEATURE_NAMES`]) and the targets ȧ (3 columns named [`TARGET_NAMES`]),
/// plus the index of the contact triangle the pair was collected on (for grouped
/// cross-validation). A collection also records the steps it tried and lost
/// ([`Pairs::rejected_steps`]): each pair is an accepted step, so the two together are every
/// step's outcome, what a feasibility model learns from.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Pairs {
    features: Vec<f64>,
    targets: Vec<f64>,
    triangles: Vec<u32>,
    provenance: Option<Provenance>,
    /// Not part of the serde form (that is the format-3 payload, unchanged); format 4 appends it.
    #[serde(skip)]
    rejected: Option<RejectedSteps>,
    /// Not part of the serde form either; format 5 appends it.
    #[serde(skip)]
    boundary: Option<BoundarySteps>,
    /// Not part of the serde form either; format 6 appends it.
    #[serde(skip)]
    observed: Option<Observed>,
}

/// Where a dataset's pairs came from: the hand and the validity rule they were collected under
/// (written by [`crate::collect()`]; `None` for rows pushed by hand or a version-1 file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The hand model's name ([`crate::HandSpec::name`]).
    pub hand: String,
    /// The validity rule of every step.
    pub rule: ValidityRule,
}

/// The version-1 payload (no provenance).
#[derive(Deserialize)]
struct DatasetV1 {
    features: Vec<f64>,
    targets: Vec<f64>,
    triangles: Vec<u32>,
}

impl Pairs {
    /// An empty dataset.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends a row.
    ///
    /// # Errors
    /// [`EnergyError::NonFinite`] for a NaN or infinite value.
    pub fn push(
        &mut self,
        features: &[f64; FEATURE_COUNT],
        targets: &[f64; TARGET_COUNT],
        triangle: u32,
    ) -> Result<()> {
        if !features.iter().chain(targets).all(|v| v.is_finite()) {
            return Err(EnergyError::NonFinite {
                what: "dataset row",
            });
        }
        self.features.extend_from_slice(features);
        self.targets.extend_from_slice(targets);
        self.triangles.push(triangle);
        Ok(())
    }

    /// The hand and rule the pairs were collected under, when known.
    #[must_use]
    pub fn provenance(&self) -> Option<&Provenance> {
        self.provenance.as_ref()
    }

    /// Sets the provenance.
    #[must_use]
    pub fn with_provenance(mut self, provenance: Option<Provenance>) -> Self {
        self.provenance = provenance;
        self
    }

    /// The steps the collection tried and lost, when it recorded them (`None` for pairs from
    /// before rejected steps were recorded, or collected without them).
    #[must_use]
    pub fn rejected_steps(&self) -> Option<&RejectedSteps> {
        self.rejected.as_ref()
    }

    /// Sets the rejected steps.
    #[must_use]
    pub fn with_rejected_steps(mut self, rejected: Option<RejectedSteps>) -> Self {
        self.rejected = rejected;
        self
    }

    /// The steps of the collection's boundary walks, each kept or lost, when it took them
    /// (`None` for pairs from before they were recorded, or collected with
    /// `boundary_per_pair(0)`).
    #[must_use]
    pub fn boundary_steps(&self) -> Option<&BoundarySteps> {
        self.boundary.as_ref()
    }

    /// Sets the boundary steps.
    #[must_use]
    pub fn with_boundary_steps(mut self, boundary: Option<BoundarySteps>) -> Self {
        self.boundary = boundary;
        self
    }

    /// The run logs the pairs were observed in, for pairs read from a hand's logs (`dexmanip
    /// pairs`); `None` for pairs simulated on a model.
    #[must_use]
    pub fn observed(&self) -> Option<&Observed> {
        self.observed.as_ref()
    }

    /// Marks the pairs as observed in `observed`'s logs.
    #[must_use]
    pub fn with_observed(mut self, observed: Option<Observed>) -> Self {
        self.observed = observed;
        self
    }

    pub(crate) fn append(&mut self, other: Pairs) {
        self.features.extend(other.features);
        self.targets.extend(other.targets);
        self.triangles.extend(other.triangles);
        match (&mut self.rejected, other.rejected) {
            (Some(mine), Some(theirs)) => mine.append(theirs),
            (mine @ None, Some(theirs)) => *mine = Some(theirs),
            (_, None) => {}
        }
        match (&mut self.boundary, other.boundary) {
            (Some(mine), Some(theirs)) => mine.append(theirs),
            (mine @ None, Some(theirs)) => *mine = Some(theirs),
            (_, None) => {}
        }
    }

    /// The number of rows.
    #[must_use]
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// True when there are no rows.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Row i's features (18 values); panics if i ≥ len, like slice indexing (see [`Pairs::row`]).
    #[must_use]
    pub fn features(&self, i: usize) -> &[f64] {
        &self.features[i * FEATURE_COUNT..(i + 1) * FEATURE_COUNT]
    }

    /// Row i's targets ȧ (3 values, rad).
    #[must_use]
    pub fn targets(&self, i: usize) -> &[f64] {
        &self.targets[i * TARGET_COUNT..(i + 1) * TARGET_COUNT]
    }

    /// Row i's features and targets, or `None` past the end (the non-panicking form of
    /// [`Pairs::features`] and [`Pairs::targets`]).
    #[must_use]
    pub fn row(&self, i: usize) -> Option<(&[f64], &[f64])> {
        (i < self.len()).then(|| (self.features(i), self.targets(i)))
    }

    /// Row i's triangle index.
    #[must_use]
    pub fn triangle(&self, i: usize) -> u32 {
        self.triangles[i]
    }

    /// All features, row-major (len × 18).
    #[must_use]
    pub fn feature_matrix(&self) -> &[f64] {
        &self.features
    }

    /// All targets, row-major (len × 3).
    #[must_use]
    pub fn target_matrix(&self) -> &[f64] {
        &self.targets
    }

    /// All triangle indices.
    #[must_use]
    pub fn triangle_indices(&self) -> &[u32] {
        &self.triangles
    }

    /// The feature names.
    #[must_use]
    pub fn feature_names() -> [&'static str; FEATURE_COUNT] {
        FEATURE_NAMES
    }

    /// The target names.
    #[must_use]
    pub fn target_names() -> [&'static str; TARGET_COUNT] {
        TARGET_NAMES
    }

    /// The file bytes: the container with the shape header and the bincode payload (format 3
    /// without rejected steps, 4 with them).
    #[must_use]
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut payload = bincode::serde::encode_to_vec(self, bincode::config::standard())
            .expect("a Pairs of plain vectors always encodes");
        let mut header = Vec::with_capacity(24);
        header.extend_from_slice(&(self.len() as u64).to_le_bytes());
        header.extend_from_slice(&(FEATURE_COUNT as u32).to_le_bytes());
        header.extend_from_slice(&(TARGET_COUNT as u32).to_le_bytes());
        let version = match (&self.rejected, &self.boundary, &self.observed) {
            (None, None, None) => {
                return checked_file::encode(&MAGIC, FORMAT_PAIRS_ONLY, &header, &payload);
            }
            (Some(_), None, None) => FORMAT_REJECTED,
            (_, Some(_), None) => FORMAT_BOUNDARY,
            (_, _, Some(_)) => FORMAT_VERSION,
        };
        header.extend_from_slice(
            &self
                .rejected
                .as_ref()
                .map_or(NO_REJECTED, |r| r.len() as u64)
                .to_le_bytes(),
        );
        if let Some(rejected) = &self.rejected {
            payload.extend(
                bincode::serde::encode_to_vec(rejected, bincode::config::standard())
                    .expect("rejected steps of plain vectors always encode"),
            );
        }
        if let Some(boundary) = &self.boundary {
            header.extend_from_slice(&(boundary.len() as u64).to_le_bytes());
            payload.extend(
                bincode::serde::encode_to_vec(boundary, bincode::config::standard())
                    .expect("boundary steps of plain vectors always encode"),
            );
        } else if version == FORMAT_VERSION {
            header.extend_from_slice(&NO_REJECTED.to_le_bytes());
        }
        if let Some(observed) = &self.observed {
            header.extend_from_slice(&(observed.logs.len() as u64).to_le_bytes());
            payload.extend(
                bincode::serde::encode_to_vec(observed, bincode::config::standard())
                    .expect("strings and counts always encode"),
            );
        }
        checked_file::encode(&MAGIC, version, &header, &payload)
    }

    /// Reads the file bytes (versions 3 and 4, or the layout of versions 1 and 2), checking
    /// magic, version, length, checksum and shape.
    ///
    /// # Errors
    /// [`EnergyError::File`] for a file that is not a sound container,
    /// [`EnergyError::CorruptDataset`] for a payload that does not decode or match its shape.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let version = checked_file::u32_at(bytes, 8);
        if bytes.starts_with(&MAGIC) && matches!(version, Some(1 | 2)) {
            return from_bytes_v2(bytes);
        }
        let file = checked_file::decode(
            bytes,
            &MAGIC,
            &[
                FORMAT_PAIRS_ONLY,
                FORMAT_REJECTED,
                FORMAT_BOUNDARY,
                FORMAT_VERSION,
            ],
        )?;
        let h = file.header;
        let expected = match file.version {
            FORMAT_VERSION => 40,
            FORMAT_BOUNDARY => 32,
            FORMAT_REJECTED => 24,
            _ => 16,
        };
        let (Some(rows), Some(fc), Some(tc), true) = (
            checked_file::u64_at(h, 0),
            checked_file::u32_at(h, 8),
            checked_file::u32_at(h, 12),
            h.len() == expected,
        ) else {
            return Err(EnergyError::CorruptDataset {
                message: format!("header of {} bytes, expected {expected}", h.len()),
            });
        };
        let mut rejected_rows = checked_file::u64_at(h, 16);
        let mut boundary_rows = checked_file::u64_at(h, 24);
        let observed_logs = checked_file::u64_at(h, 32);
        let mut rest = file.payload;
        if file.version >= FORMAT_BOUNDARY && rejected_rows == Some(NO_REJECTED) {
            rejected_rows = None;
        }
        if file.version == FORMAT_VERSION && boundary_rows == Some(NO_REJECTED) {
            boundary_rows = None;
        }
        let mut data = decode_payload(&mut rest, file.version, rows, fc, tc, rejected_rows)?;
        if let Some(n) = boundary_rows {
            let (boundary, used): (BoundarySteps, usize) =
                bincode::serde::decode_from_slice(rest, bincode::config::standard()).map_err(
                    |e| EnergyError::CorruptDataset {
                        message: e.to_string(),
                    },
                )?;
            boundary
                .check()
                .map_err(|message| EnergyError::CorruptDataset { message })?;
            if boundary.len() as u64 != n {
                return Err(EnergyError::CorruptDataset {
                    message: format!(
                        "{} boundary steps in the payload, the header says {n}",
                        boundary.len()
                    ),
                });
            }
            rest = &rest[used..];
            data.boundary = Some(boundary);
        }
        if let Some(n) = observed_logs {
            let (observed, used): (Observed, usize) =
                bincode::serde::decode_from_slice(rest, bincode::config::standard()).map_err(
                    |e| EnergyError::CorruptDataset {
                        message: e.to_string(),
                    },
                )?;
            if observed.logs.len() as u64 != n {
                return Err(EnergyError::CorruptDataset {
                    message: format!(
                        "{} observed logs in the payload, the header says {n}",
                        observed.logs.len()
                    ),
                });
            }
            rest = &rest[used..];
            data.observed = Some(observed);
        }
        if !rest.is_empty() {
            return Err(EnergyError::CorruptDataset {
                message: format!("{} bytes after the payload's last part", rest.len()),
            });
        }
        Ok(data)
    }

    /// Writes the dataset file atomically ([`checked_file::write_atomically`]).
    ///
    /// # Errors
    /// [`EnergyError::Io`].
    pub fn save(&self, path: &Path) -> Result<()> {
        checked_file::write_atomically(path, &self.to_bytes()).map_err(io_error(path))
    }

    /// Reads a dataset file.
    ///
    /// # Errors
    /// [`EnergyError::Io`] and the errors of [`Pairs::from_bytes`].
    pub fn load(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(io_error(path))?;
        Self::from_bytes(&bytes)
    }

    /// Writes CSV: a header row naming every column (the 18 features, `da_1..da_3`, then
    /// `triangle`), SI units (m, rad), one row per pair.
    ///
    /// # Errors
    /// [`EnergyError::Csv`].
    pub fn write_csv<W: Write>(&self, writer: W) -> Result<()> {
        let mut w = csv::Writer::from_writer(writer);
        let err = |e: csv::Error| EnergyError::Csv {
            source: csv_io(e).into(),
        };
        let mut header: Vec<&str> = FEATURE_NAMES.to_vec();
        header.extend(TARGET_NAMES);
        header.push("triangle");
        w.write_record(&header).map_err(err)?;
        let mut record = Vec::with_capacity(header.len());
        for i in 0..self.len() {
            record.clear();
            record.extend(
                self.features(i)
                    .iter()
                    .chain(self.targets(i))
                    .map(|v| format!("{v:e}")),
            );
            record.push(self.triangles[i].to_string());
            w.write_record(&record).map_err(err)?;
        }
        w.flush().map_err(|e| EnergyError::Csv { source: e.into() })
    }

    /// Writes CSV to a file (see [`Pairs::write_csv`]).
    ///
    /// # Errors
    /// [`EnergyError::Io`].
    pub fn to_csv(&self, path: &Path) -> Result<()> {
        checked_file::save_atomically(
            path,
            |tmp| {
                let file = std::fs::File::create(tmp).map_err(io_error(path))?;
                self.write_csv(std::io::BufWriter::new(file))
                    .map_err(|e| match e {
                        EnergyError::Csv { source } => EnergyError::Io {
                            path: path.to_path_buf(),
                            source,
                        },
                        other => other,
                    })
            },
            io_error(path),
        )
    }
}

/// Reads the layout of versions 1 and 2 (magic and version already seen).
fn from_bytes_v2(bytes: &[u8]) -> Result<Pairs> {
    use checked_file::{FileError, u32_at, u64_at};
    let len = bytes.len() as u64;
    let (Some(version), Some(rows), Some(fc), Some(tc), Some(payload_len), Some(crc)) = (
        u32_at(bytes, 8),
        u64_at(bytes, 12),
        u32_at(bytes, 20),
        u32_at(bytes, 24),
        u64_at(bytes, 28),
        u32_at(bytes, 36),
    ) else {
        return Err(FileError::Truncated {
            expected: HEADER_LEN_V2 as u64,
            found: len,
        }
        .into());
    };
    checked_file::check_length(len, HEADER_LEN_V2 as u64, payload_len)?;
    let payload = &bytes[HEADER_LEN_V2..];
    let computed = crc32fast::hash(payload);
    if computed != crc {
        return Err(FileError::ChecksumMismatch {
            stored: crc,
            computed,
        }
        .into());
    }
    let mut rest = payload;
    let data = decode_payload(&mut rest, version, rows, fc, tc, None)?;
    if !rest.is_empty() {
        return Err(EnergyError::CorruptDataset {
            message: format!("payload does not match the header's {rows} rows"),
        });
    }
    Ok(data)
}

/// Decodes the pairs (and, given their count, the rejected steps) at the start of `payload`, of
/// format `version`, checks them against the header's shape and advances `payload` past them.
fn decode_payload(
    payload: &mut &[u8],
    version: u32,
    rows: u64,
    fc: u32,
    tc: u32,
    rejected_rows: Option<u64>,
) -> Result<Pairs> {
    if fc as usize != FEATURE_COUNT || tc as usize != TARGET_COUNT {
        return Err(EnergyError::CorruptDataset {
            message: format!(
                "shape {fc} features + {tc} targets, expected {FEATURE_COUNT} + {TARGET_COUNT}"
            ),
        });
    }
    let corrupt = |e: bincode::error::DecodeError| EnergyError::CorruptDataset {
        message: e.to_string(),
    };
    let (mut data, mut used): (Pairs, usize) = if version == 1 {
        let (v1, used): (DatasetV1, usize) =
            bincode::serde::decode_from_slice(payload, bincode::config::standard())
                .map_err(corrupt)?;
        let data = Pairs {
            features: v1.features,
            targets: v1.targets,
            triangles: v1.triangles,
            provenance: None,
            rejected: None,
            boundary: None,
            observed: None,
        };
        (data, used)
    } else {
        bincode::serde::decode_from_slice(payload, bincode::config::standard()).map_err(corrupt)?
    };
    if let Some(n) = rejected_rows {
        let (rejected, more): (RejectedSteps, usize) = bincode::serde::decode_from_slice(
            &payload[used.min(payload.len())..],
            bincode::config::standard(),
        )
        .map_err(corrupt)?;
        rejected
            .check()
            .map_err(|message| EnergyError::CorruptDataset { message })?;
        if rejected.len() as u64 != n {
            return Err(EnergyError::CorruptDataset {
                message: format!(
                    "{} rejected steps in the payload, the header says {n}",
                    rejected.len()
                ),
            });
        }
        used += more;
        data.rejected = Some(rejected);
    }
    if used > payload.len()
        || data.len() as u64 != rows
        || data.features.len() != data.len() * FEATURE_COUNT
        || data.targets.len() != data.len() * TARGET_COUNT
    {
        return Err(EnergyError::CorruptDataset {
            message: format!("payload does not match the header's {rows} rows"),
        });
    }
    if !data
        .features
        .iter()
        .chain(&data.targets)
        .all(|v| v.is_finite())
    {
        return Err(EnergyError::CorruptDataset {
            message: "non-finite value".into(),
        });
    }
    *payload = &payload[used..];
    Ok(data)
}

/// The error of a file operation on `path`.
fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> EnergyError + '_ {
    move |source| EnergyError::Io {
        path: path.to_path_buf(),
        source: source.into(),
    }
}

/// csv's error as an `io::Error`: the writer's own when it is one, else csv's error inside one of
/// kind `Other` (its `get_ref()` is the `csv::Error`).
fn csv_io(e: csv::Error) -> std::io::Error {
    if !e.is_io_error() {
        return std::io::Error::other(e);
    }
    match e.into_kind() {
        csv::ErrorKind::Io(io) => io,
        // `is_io_error` holds for `ErrorKind::Io` alone; kept total all the same.
        kind => std::io::Error::other(format!("{kind:?}")),
    }
}

#[cfg(test)]
mod tests {
    use checked_file::FileError;

    use super::*;

    fn sample() -> Pairs {
        let mut d = Pairs::new();
        for i in 0..5 {
            let f: [f64; 18] = std::array::from_fn(|k| (i * 18 + k) as f64 * 1e-3);
            d.push(&f, &[0.01 * i as f64, -0.02, 0.003], i as u32 / 2)
                .expect("finite");
        }
        d
    }

    /// The layout of versions 1 and 2 around `payload`.
    fn old_layout(version: u32, rows: u64, payload: &[u8]) -> Vec<u8> {
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&version.to_le_bytes());
        bytes.extend_from_slice(&rows.to_le_bytes());
        bytes.extend_from_slice(&18u32.to_le_bytes());
        bytes.extend_from_slice(&3u32.to_le_bytes());
        bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        bytes.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
        bytes.extend_from_slice(payload);
        bytes
    }

    #[test]
    fn version_1_files_are_read_without_provenance() {
        #[derive(serde::Serialize)]
        struct V1<'a> {
            features: &'a [f64],
            targets: &'a [f64],
            triangles: &'a [u32],
        }
        let d = sample();
        let payload = bincode::serde::encode_to_vec(
            V1 {
                features: d.feature_matrix(),
                targets: d.target_matrix(),
                triangles: d.triangle_indices(),
            },
            bincode::config::standard(),
        )
        .expect("encodes");
        let back = Pairs::from_bytes(&old_layout(1, 5, &payload)).expect("a version-1 file reads");
        assert_eq!(back.feature_matrix(), d.feature_matrix());
        assert_eq!(back.provenance(), None);
        // And a version-3 file keeps its provenance.
        let p = Provenance {
            hand: "h".into(),
            rule: ValidityRule::paper(),
        };
        let with = d.with_provenance(Some(p.clone()));
        let back = Pairs::from_bytes(&with.to_bytes()).expect("reads");
        assert_eq!(back.provenance(), Some(&p));
    }

    /// A file written by the version-2 code (`tests/data/pairs-v2.bin`, from the commit before
    /// the shared container) reads as the same pairs.
    #[test]
    fn version_2_files_written_by_the_old_code_are_read() {
        let bytes = include_bytes!("../tests/data/pairs-v2.bin");
        assert_eq!(bytes[8], 2);
        let back = Pairs::from_bytes(bytes).expect("a version-2 file reads");
        let expected = sample().with_provenance(Some(Provenance {
            hand: "model-o".into(),
            rule: ValidityRule::paper(),
        }));
        assert_eq!(back, expected);
        let mut b = bytes.to_vec();
        let n = b.len();
        b[n - 1] ^= 1;
        assert!(matches!(
            Pairs::from_bytes(&b),
            Err(EnergyError::File(FileError::ChecksumMismatch { .. }))
        ));
        assert_eq!(
            Pairs::from_bytes(&bytes[..n - 2]),
            Err(EnergyError::File(FileError::Truncated {
                expected: n as u64,
                found: n as u64 - 2
            }))
        );
    }

    #[test]
    fn round_trips_and_rejects_bad_files() {
        let d = sample();
        assert_eq!(d.row(4).map(|(_, t)| t[0]), Some(0.04));
        assert!(d.row(5).is_none());
        let bytes = d.to_bytes();
        assert_eq!(&bytes[..8], b"DXMPAIRS");
        assert_eq!(bytes[8], 3);
        assert_eq!(Pairs::from_bytes(&bytes).expect("own bytes"), d);
        assert_eq!(
            Pairs::from_bytes(b"NOTADATASET").unwrap_err(),
            EnergyError::File(FileError::BadMagic {
                expected: MAGIC,
                found: b"NOTADATA".to_vec()
            })
        );
        let mut v = bytes.clone();
        v[8] = 9;
        assert_eq!(
            Pairs::from_bytes(&v).unwrap_err(),
            EnergyError::File(FileError::UnsupportedVersion {
                found: 9,
                supported: FORMAT_VERSION
            })
        );
        let n = bytes.len() as u64;
        let short = &bytes[..bytes.len() - 3];
        assert_eq!(
            Pairs::from_bytes(short).unwrap_err(),
            EnergyError::File(FileError::Truncated {
                expected: n,
                found: n - 3
            })
        );
        let mut v = bytes.clone();
        v[40] ^= 0xff;
        assert!(matches!(
            Pairs::from_bytes(&v).unwrap_err(),
            EnergyError::File(FileError::ChecksumMismatch { .. })
        ));
        // A sound container whose shape is not the pairs': 17 feature columns.
        let payload = &bytes[24 + 16..bytes.len() - 4];
        let mut header = bytes[24..40].to_vec();
        header[8] = 17;
        let v = checked_file::encode(&MAGIC, 3, &header, payload);
        assert!(matches!(
            Pairs::from_bytes(&v).unwrap_err(),
            EnergyError::CorruptDataset { .. }
        ));
        let mut d2 = Pairs::new();
        assert_eq!(
            d2.push(&[f64::NAN; 18], &[0.0; 3], 0).unwrap_err(),
            EnergyError::NonFinite {
                what: "dataset row"
            }
        );
    }

    fn rejected() -> RejectedSteps {
        use crate::steps::RejectReason;
        let mut r = RejectedSteps::new();
        for i in 0..3 {
            let state: [f64; 12] = std::array::from_fn(|k| (i * 12 + k) as f64 * 1e-3);
            let reason = [RejectReason::JointStop, RejectReason::FrictionCone][i % 2];
            r.push(&state, &[0.02, -0.01 * i as f64, 0.0], i as u32, reason)
                .expect("finite");
        }
        r
    }

    fn boundary() -> BoundarySteps {
        use crate::steps::RejectReason;
        let mut b = BoundarySteps::new();
        for i in 0..4 {
            let state: [f64; 12] = std::array::from_fn(|k| (i * 12 + k) as f64 * 2e-3);
            let outcome = [None, Some(RejectReason::JointStop)][i % 2];
            b.push(&state, &[0.01, 0.02 * i as f64, 0.0], i as u32, outcome)
                .expect("finite");
        }
        b
    }

    #[test]
    fn pairs_with_boundary_steps_are_format_5_and_damaged_ones_are_typed_errors() {
        let d = sample().with_rejected_steps(Some(rejected()));
        let four = d.to_bytes();
        let with = d.clone().with_boundary_steps(Some(boundary()));
        let bytes = with.to_bytes();
        assert_eq!(bytes[8], 5);
        let back = Pairs::from_bytes(&bytes).expect("format 5 reads");
        assert_eq!(back, with);
        assert_eq!(back.boundary_steps().map(BoundarySteps::len), Some(4));
        // Its payload begins with format 4's: the pairs and rejected steps, then the walks.
        let f4 = checked_file::decode(&four, &MAGIC, &[4]).expect("format 4");
        let f5 = checked_file::decode(&bytes, &MAGIC, &[5]).expect("format 5");
        assert!(f5.payload.starts_with(f4.payload));
        assert_eq!(&f5.header[..24], f4.header);
        // Without rejected steps: the count says none.
        let walks = sample().with_boundary_steps(Some(boundary()));
        let w = walks.to_bytes();
        let file = checked_file::decode(&w, &MAGIC, &[5]).expect("format 5");
        assert_eq!(checked_file::u64_at(file.header, 16), Some(u64::MAX));
        assert_eq!(Pairs::from_bytes(&w).expect("reads"), walks);
        // A header that miscounts the walks, one of format 4's length, a payload cut inside the
        // walks, bytes after the last part.
        let mut header = f5.header.to_vec();
        header[24] = 9;
        let v = checked_file::encode(&MAGIC, 5, &header, f5.payload);
        assert!(matches!(
            Pairs::from_bytes(&v),
            Err(EnergyError::CorruptDataset { message }) if message.contains("header says 9")
        ));
        let v = checked_file::encode(&MAGIC, 5, &f5.header[..24], f5.payload);
        assert!(matches!(
            Pairs::from_bytes(&v),
            Err(EnergyError::CorruptDataset { message }) if message.contains("expected 32")
        ));
        let v = checked_file::encode(&MAGIC, 5, f5.header, &f5.payload[..f5.payload.len() - 3]);
        assert!(matches!(
            Pairs::from_bytes(&v),
            Err(EnergyError::CorruptDataset { .. })
        ));
        let mut longer = f5.payload.to_vec();
        longer.push(0);
        let v = checked_file::encode(&MAGIC, 5, f5.header, &longer);
        assert!(matches!(
            Pairs::from_bytes(&v),
            Err(EnergyError::CorruptDataset { message }) if message.contains("after the payload")
        ));
    }

    #[test]
    fn pairs_without_rejected_steps_are_format_3_byte_for_byte_and_with_them_format_4() {
        let d = sample();
        let plain = d.to_bytes();
        assert_eq!(plain[8], 3);
        // The format-3 payload is the serde form of the pairs alone, as before format 4.
        let file = checked_file::decode(&plain, &MAGIC, &[3]).expect("format 3");
        assert_eq!(
            file.payload,
            bincode::serde::encode_to_vec(&d, bincode::config::standard()).expect("encodes")
        );
        let with = d.clone().with_rejected_steps(Some(rejected()));
        let bytes = with.to_bytes();
        assert_eq!(bytes[8], 4);
        let back = Pairs::from_bytes(&bytes).expect("format 4 reads");
        assert_eq!(back, with);
        assert_eq!(back.rejected_steps().map(RejectedSteps::len), Some(3));
        assert_eq!(
            Pairs::from_bytes(&plain).expect("reads").rejected_steps(),
            None
        );
        // A sound container whose header miscounts the rejected steps.
        let file = checked_file::decode(&bytes, &MAGIC, &[4]).expect("format 4");
        let mut header = file.header.to_vec();
        header[16] = 7;
        let v = checked_file::encode(&MAGIC, 4, &header, file.payload);
        assert!(matches!(
            Pairs::from_bytes(&v),
            Err(EnergyError::CorruptDataset { message }) if message.contains("header says 7")
        ));
        // A format-4 header of format 3's length.
        let v = checked_file::encode(&MAGIC, 4, &header[..16], file.payload);
        assert!(matches!(
            Pairs::from_bytes(&v),
            Err(EnergyError::CorruptDataset { message }) if message.contains("expected 24")
        ));
        // A payload cut inside the rejected steps.
        let n = file.payload.len();
        let v = checked_file::encode(&MAGIC, 4, file.header, &file.payload[..n - 5]);
        assert!(matches!(
            Pairs::from_bytes(&v),
            Err(EnergyError::CorruptDataset { .. })
        ));
    }

    #[test]
    fn saving_is_atomic_and_csv_too() {
        let dir = tempfile::tempdir().expect("tempdir");
        let bin = dir.path().join("p.bin");
        let csv = dir.path().join("p.csv");
        sample().save(&bin).expect("saves");
        sample().to_csv(&csv).expect("writes csv");
        assert_eq!(Pairs::load(&bin).expect("loads"), sample());
        let mut names: Vec<_> = std::fs::read_dir(dir.path())
            .expect("lists")
            .map(|e| e.expect("entry").file_name())
            .collect();
        names.sort();
        assert_eq!(names, ["p.bin", "p.csv"]);
        assert!(matches!(
            sample().save(&dir.path().join("no/such/dir.bin")),
            Err(EnergyError::Io { .. })
        ));
    }

    #[test]
    fn a_missing_file_is_an_io_error_naming_the_path_with_the_io_error_as_source() {
        use std::error::Error as _;
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("none.bin");
        let err = Pairs::load(&path).expect_err("there is no file");
        assert!(matches!(&err, EnergyError::Io { path: p, .. } if *p == path));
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

    #[test]
    fn a_failing_writer_is_a_csv_error_with_its_io_error_as_source() {
        use std::error::Error as _;
        struct Full;
        impl Write for Full {
            fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
                Err(std::io::Error::new(std::io::ErrorKind::StorageFull, "full"))
            }
            fn flush(&mut self) -> std::io::Result<()> {
                Ok(())
            }
        }
        let err = sample().write_csv(Full).expect_err("the writer fails");
        let io = err
            .source()
            .and_then(|s| s.downcast_ref::<std::io::Error>())
            .expect("the source is the std::io::Error");
        assert_eq!(io.kind(), std::io::ErrorKind::StorageFull);
        assert!(matches!(err, EnergyError::Csv { .. }), "{err}");
    }

    #[test]
    fn csv_has_a_header_row() {
        let d = sample();
        let mut out = Vec::new();
        d.write_csv(&mut out).expect("in memory");
        let text = String::from_utf8(out).expect("utf-8");
        let mut lines = text.lines();
        let header = lines.next().expect("header");
        assert!(header.starts_with("x_ox,x_oy,x_oz"));
        assert!(header.ends_with("t_12,t_23,t_31,da_1,da_2,da_3,triangle"));
        assert_eq!(lines.count(), 5);
    }
}
