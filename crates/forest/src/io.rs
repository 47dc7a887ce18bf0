//! Model files: a [`checked_file`] container of kind `DXFOREST`.
//!
//! | part | content |
//! |---|---|
//! | magic, version | `DXFOREST`, [`FORMAT_VERSION`] (3) |
//! | header (8 bytes) | feature count, output count: u32 little-endian each |
//! | payload | the [`Forest`] in bincode 2 (standard configuration, serde) |
//! | last 4 bytes | CRC-32 (IEEE) of all preceding bytes |
//!
//! Reading checks the container (magic, version, lengths, checksum: [`ForestError::File`]), then
//! decodes, then checks the forest's consistency (every reference in range and pointing forward,
//! so no walk can loop or index out of bounds, and the parameters in range) and the header's
//! counts against the payload's. A damaged file is always one of the typed errors, never a panic
//! or a different model.
//!
//! Format 2 (before the shared container, and before `max_samples` and `max_leaf_nodes`) is
//! still read: the same magic and version field, then the two counts, the payload length (u64),
//! the payload and the CRC-32 of all preceding bytes, without a header-length field.

use std::path::Path;

use checked_file::{FileError, u32_at, u64_at};

use crate::error::{ForestError, Result};
use crate::forest::{Forest, ForestFields, ForestFieldsV2, Tables};
use crate::layout::{LEAF, Node};

/// The first eight bytes of a model file.
pub const MAGIC: [u8; 8] = *b"DXFOREST";

/// The model format version this build writes (and the newest it reads; format 2 is read too).
pub const FORMAT_VERSION: u32 = 3;

/// Format 2's fixed header: magic, version, two counts, payload length.
const HEADER_V2: usize = 28;

impl Forest {
    /// The model file's bytes.
    ///
    /// # Errors
    /// [`ForestError::Encode`] if bincode fails (it does not for a fitted forest).
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let payload =
            bincode::serde::encode_to_vec(self, bincode::config::standard()).map_err(|e| {
                ForestError::Encode {
                    message: e.to_string(),
                }
            })?;
        let mut header = [0u8; 8];
        header[..4].copy_from_slice(&(self.n_features as u32).to_le_bytes());
        header[4..].copy_from_slice(&(self.n_outputs as u32).to_le_bytes());
        Ok(checked_file::encode(
            &MAGIC,
            FORMAT_VERSION,
            &header,
            &payload,
        ))
    }

    /// A forest from model file bytes (format 3, or format 2).
    ///
    /// # Errors
    /// [`ForestError::File`] for a file that is not a sound model container (bad magic,
    /// unsupported version, truncated, trailing bytes, checksum mismatch),
    /// [`ForestError::Decode`] or [`ForestError::Corrupt`] for a payload that is not a
    /// consistent forest.
    pub fn from_bytes(bytes: &[u8]) -> Result<Forest> {
        if bytes.starts_with(&MAGIC) && u32_at(bytes, 8) == Some(2) {
            return from_bytes_v2(bytes);
        }
        let file = checked_file::decode(bytes, &MAGIC, &[FORMAT_VERSION])?;
        if file.header.len() != 8 {
            return Err(ForestError::Corrupt {
                reason: format!("header of {} bytes, expected 8", file.header.len()),
            });
        }
        let counts = (
            u32_at(file.header, 0).unwrap_or(0) as usize,
            u32_at(file.header, 4).unwrap_or(0) as usize,
        );
        let fields: ForestFields = decode_payload(file.payload)?;
        checked_counts(Forest::try_from(fields)?, counts)
    }

    /// Writes the model file atomically ([`checked_file::write_atomically`]: a temporary
    /// sibling, synced and renamed; nothing is left behind on failure).
    ///
    /// # Errors
    /// [`ForestError::Io`] if the file cannot be written.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        checked_file::write_atomically(path, &self.to_bytes()?).map_err(io_error(path))
    }

    /// Reads a model file.
    ///
    /// # Errors
    /// [`ForestError::Io`] if the file cannot be read, else as [`Forest::from_bytes`].
    pub fn load(path: impl AsRef<Path>) -> Result<Forest> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(io_error(path))?;
        Self::from_bytes(&bytes)
    }

    /// Checks that the tables form a forest that every query can walk safely.
    pub(crate) fn validate(&self) -> Result<()> {
        let corrupt = |reason: String| Err(ForestError::Corrupt { reason });
        let (nf, k) = (self.n_features, self.n_outputs);
        if nf == 0 || k == 0 || nf > crate::forest::MAX_FEATURES {
            return corrupt(format!("{nf} features, {k} outputs"));
        }
        if self.roots.is_empty() {
            return corrupt("no trees".into());
        }
        if self.values.len() % k != 0 || self.values.len() / k < self.n_train {
            return corrupt(format!("{} leaf values for {k} outputs", self.values.len()));
        }
        if let Some(v) = self.values.iter().find(|v| !v.is_finite()) {
            return corrupt(format!("non-finite leaf value {v}"));
        }
        let n_rows = self.values.len() / k;
        // Blocks are only ever built from nodes that passed these checks.
        if let Tables::Nodes(nodes) = &self.tables {
            let n_nodes = nodes.len();
            let ok_ref = |r: u32, after: Option<usize>| {
                if r & LEAF != 0 {
                    ((r & !LEAF) as usize) < n_rows
                } else {
                    r > 0 && (r as usize) < n_nodes && after.is_none_or(|a| r as usize > a)
                }
            };
            if nodes.first() != Some(&Node::SENTINEL) {
                return corrupt("node 0 is not the sentinel".into());
            }
            for (i, n) in nodes.iter().enumerate().skip(1) {
                if n.feature as usize >= nf || n.threshold.is_nan() {
                    return corrupt(format!("node {i}: feature {} of {nf}", n.feature));
                }
                if !ok_ref(n.left, Some(i)) || !ok_ref(n.right, Some(i)) {
                    return corrupt(format!("node {i}: child out of range or backwards"));
                }
            }
            if let Some(r) = self.roots.iter().find(|&&r| !ok_ref(r, None)) {
                return corrupt(format!("root {r:#x} out of range"));
            }
        }
        if self.importances.len() != nf || self.importances.iter().any(|v| !v.is_finite()) {
            return corrupt(format!(
                "{} importances or a non-finite one",
                self.importances.len()
            ));
        }
        let names_ok = |n: &Option<Vec<String>>, len| n.as_ref().is_none_or(|v| v.len() == len);
        if !names_ok(&self.feature_names, nf) || !names_ok(&self.target_names, k) {
            return corrupt("name count differs from column count".into());
        }
        if self.oob.as_ref().is_some_and(|r| r.per_output.len() != k) {
            return corrupt("out-of-bag R² has the wrong length".into());
        }
        Ok(())
    }
}

/// The error of a file operation on `path`.
fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> ForestError + '_ {
    move |source| ForestError::Io {
        path: path.to_path_buf(),
        source: source.into(),
    }
}

/// Decodes a bincode payload that must be used whole.
fn decode_payload<T: serde::de::DeserializeOwned>(payload: &[u8]) -> Result<T> {
    let (value, used): (T, usize) =
        bincode::serde::decode_from_slice(payload, bincode::config::standard()).map_err(|e| {
            ForestError::Decode {
                message: e.to_string(),
            }
        })?;
    if used != payload.len() {
        return Err(ForestError::Corrupt {
            reason: format!("payload decoded from {used} of {} bytes", payload.len()),
        });
    }
    Ok(value)
}

/// The forest, if its counts are the header's.
fn checked_counts(forest: Forest, (features, outputs): (usize, usize)) -> Result<Forest> {
    if forest.n_features != features || forest.n_outputs != outputs {
        return Err(ForestError::Corrupt {
            reason: format!(
                "header says {features} features and {outputs} outputs, payload {} and {}",
                forest.n_features, forest.n_outputs
            ),
        });
    }
    Ok(forest)
}

/// Reads a format-2 file (its magic and version already seen).
fn from_bytes_v2(bytes: &[u8]) -> Result<Forest> {
    let len = bytes.len() as u64;
    let (Some(features), Some(outputs), Some(payload_len)) =
        (u32_at(bytes, 12), u32_at(bytes, 16), u64_at(bytes, 20))
    else {
        return Err(FileError::Truncated {
            expected: HEADER_V2 as u64 + 4,
            found: len,
        }
        .into());
    };
    checked_file::check_length(len, HEADER_V2 as u64 + 4, payload_len)?;
    let body = &bytes[..bytes.len() - 4];
    let stored = u32_at(bytes, body.len()).unwrap_or(0);
    let computed = crc32fast::hash(body);
    if stored != computed {
        return Err(FileError::ChecksumMismatch { stored, computed }.into());
    }
    let fields: ForestFieldsV2 = decode_payload(&body[HEADER_V2..])?;
    checked_counts(
        Forest::try_from(ForestFields::try_from(fields)?)?,
        (features as usize, outputs as usize),
    )
}

#[cfg(test)]
mod tests {
    use std::error::Error as _;

    use super::*;

    #[test]
    fn a_missing_file_is_an_io_error_naming_the_path_with_the_io_error_as_source() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("none.bin");
        let err = Forest::load(&path).expect_err("there is no file");
        assert!(matches!(&err, ForestError::Io { path: p, .. } if *p == path));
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
