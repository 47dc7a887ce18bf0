//! Model files: a fixed header, the bincode payload, and a CRC-32 of everything before it.
//!
//! | bytes | content |
//! |---|---|
//! | 0..8 | magic `DXFOREST` |
//! | 8..12 | format version, u32 little-endian ([`FORMAT_VERSION`]) |
//! | 12..16 | feature count, u32 LE |
//! | 16..20 | output count, u32 LE |
//! | 20..28 | payload length, u64 LE |
//! | 28..28+len | the [`Forest`] in bincode 2 (standard configuration, serde) |
//! | last 4 | CRC-32 (IEEE) of all preceding bytes, u32 LE |
//!
//! Reading checks, in order: length, magic, version, exact length, checksum, decoding, then the
//! forest's consistency (every reference in range and pointing forward, so no walk can loop or
//! index out of bounds) and the header's counts against the payload's. A damaged file is always
//! one of the typed errors, never a panic or a different model.

use std::path::Path;

use crate::error::{ForestError, Result};
use crate::forest::{Forest, ForestFields, Tables};
use crate::layout::{LEAF, Node};

/// The first eight bytes of a model file.
pub const MAGIC: [u8; 8] = *b"DXFOREST";

/// The model format version this build writes and reads.
pub const FORMAT_VERSION: u32 = 2;

const HEADER: usize = 28;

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
        let mut out = Vec::with_capacity(HEADER + payload.len() + 4);
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(self.n_features as u32).to_le_bytes());
        out.extend_from_slice(&(self.n_outputs as u32).to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&payload);
        let crc = crc32fast::hash(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        Ok(out)
    }

    /// A forest from model file bytes.
    ///
    /// # Errors
    /// [`ForestError::BadMagic`], [`ForestError::Truncated`], [`ForestError::TrailingBytes`],
    /// [`ForestError::UnsupportedVersion`], [`ForestError::ChecksumMismatch`],
    /// [`ForestError::Decode`] or [`ForestError::Corrupt`].
    pub fn from_bytes(bytes: &[u8]) -> Result<Forest> {
        if bytes.len() >= 8 && bytes[..8] != MAGIC {
            let mut found = [0u8; 8];
            found.copy_from_slice(&bytes[..8]);
            return Err(ForestError::BadMagic { found });
        }
        if bytes.len() < HEADER + 4 {
            if bytes.len() < 8 && bytes[..] != MAGIC[..bytes.len()] {
                let mut found = [0u8; 8];
                found[..bytes.len()].copy_from_slice(bytes);
                return Err(ForestError::BadMagic { found });
            }
            return Err(ForestError::Truncated {
                expected: HEADER + 4,
                found: bytes.len(),
            });
        }
        let u32_at =
            |i: usize| u32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
        let version = u32_at(8);
        if version != FORMAT_VERSION {
            return Err(ForestError::UnsupportedVersion {
                found: version,
                supported: FORMAT_VERSION,
            });
        }
        let (h_features, h_outputs) = (u32_at(12) as usize, u32_at(16) as usize);
        let mut len = [0u8; 8];
        len.copy_from_slice(&bytes[20..28]);
        let payload_len = u64::from_le_bytes(len);
        let expected = usize::try_from(payload_len)
            .ok()
            .and_then(|l| l.checked_add(HEADER + 4))
            .unwrap_or(usize::MAX);
        if bytes.len() < expected {
            return Err(ForestError::Truncated {
                expected,
                found: bytes.len(),
            });
        }
        if bytes.len() > expected {
            return Err(ForestError::TrailingBytes {
                expected,
                found: bytes.len(),
            });
        }
        let body = &bytes[..expected - 4];
        let stored = u32_at(expected - 4);
        let computed = crc32fast::hash(body);
        if stored != computed {
            return Err(ForestError::ChecksumMismatch { stored, computed });
        }
        let (fields, used): (ForestFields, usize) =
            bincode::serde::decode_from_slice(&body[HEADER..], bincode::config::standard())
                .map_err(|e| ForestError::Decode {
                    message: e.to_string(),
                })?;
        if used != body.len() - HEADER {
            return Err(ForestError::Corrupt {
                reason: format!(
                    "payload decoded from {used} of {} bytes",
                    body.len() - HEADER
                ),
            });
        }
        let forest = Forest::try_from(fields)?;
        if forest.n_features != h_features || forest.n_outputs != h_outputs {
            return Err(ForestError::Corrupt {
                reason: format!(
                    "header says {h_features} features and {h_outputs} outputs, payload {} and {}",
                    forest.n_features, forest.n_outputs
                ),
            });
        }
        Ok(forest)
    }

    /// Writes the model file.
    ///
    /// # Errors
    /// [`ForestError::Io`] if the file cannot be written.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        std::fs::write(path, self.to_bytes()?).map_err(|e| io_error(path, &e))
    }

    /// Reads a model file.
    ///
    /// # Errors
    /// [`ForestError::Io`] if the file cannot be read, else as [`Forest::from_bytes`].
    pub fn load(path: impl AsRef<Path>) -> Result<Forest> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| io_error(path, &e))?;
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

fn io_error(path: &Path, e: &std::io::Error) -> ForestError {
    ForestError::Io {
        path: path.display().to_string(),
        kind: e.kind(),
        message: e.to_string(),
    }
}
