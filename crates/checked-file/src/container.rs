//! The container layout (see the crate docs) and its errors.

/// The bytes before the header: magic, version, header length, payload length.
pub const PREFIX_LEN: usize = 24;

/// The largest header a container may declare, bytes.
pub const MAX_HEADER: usize = 1 << 20;

/// Why a container's bytes were refused. One set of names for every file kind; the
/// payload's own decoding errors are the caller's.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum FileError {
    /// The file does not start with the expected magic.
    BadMagic {
        /// The magic of the kind being read.
        expected: [u8; 8],
        /// The first bytes found (up to 8).
        found: Vec<u8>,
    },
    /// The file's format version is not one this build reads.
    UnsupportedVersion {
        /// The version in the file.
        found: u32,
        /// The newest version this build reads (and writes).
        supported: u32,
    },
    /// The file is shorter than its lengths say.
    Truncated {
        /// The bytes needed.
        expected: u64,
        /// The bytes present.
        found: u64,
    },
    /// The file is longer than its lengths say.
    TrailingBytes {
        /// The bytes expected.
        expected: u64,
        /// The bytes present.
        found: u64,
    },
    /// A declared length is impossible (a header above [`MAX_HEADER`], lengths that overflow).
    BadLength {
        /// What the length is of.
        what: &'static str,
        /// The length declared.
        found: u64,
    },
    /// The stored checksum does not match the file's contents.
    ChecksumMismatch {
        /// The CRC-32 stored in the file.
        stored: u32,
        /// The CRC-32 of the bytes read.
        computed: u32,
    },
}

impl std::fmt::Display for FileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FileError::BadMagic { expected, found } => write!(
                f,
                "not a {} file (it starts with {found:02x?})",
                String::from_utf8_lossy(expected)
            ),
            FileError::UnsupportedVersion { found, supported } => write!(
                f,
                "format version {found} is not supported (this build reads up to {supported})"
            ),
            FileError::Truncated { expected, found } => {
                write!(f, "truncated: {found} bytes, expected {expected}")
            }
            FileError::TrailingBytes { expected, found } => {
                write!(f, "trailing bytes: {found} bytes, expected {expected}")
            }
            FileError::BadLength { what, found } => {
                write!(f, "impossible {what} length {found}")
            }
            FileError::ChecksumMismatch { stored, computed } => write!(
                f,
                "checksum mismatch: stored {stored:08x}, computed {computed:08x}"
            ),
        }
    }
}

impl std::error::Error for FileError {}

/// A decoded container: its version, header and payload, borrowed from the file's bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Contents<'a> {
    /// The format version.
    pub version: u32,
    /// The kind-defined header.
    pub header: &'a [u8],
    /// The payload.
    pub payload: &'a [u8],
}

/// The little-endian u32 at `offset` of `bytes`, if there are four bytes there.
#[must_use]
pub fn u32_at(bytes: &[u8], offset: usize) -> Option<u32> {
    let b = bytes.get(offset..offset.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// The little-endian u64 at `offset` of `bytes`, if there are eight bytes there.
#[must_use]
pub fn u64_at(bytes: &[u8], offset: usize) -> Option<u64> {
    let b = bytes.get(offset..offset.checked_add(8)?)?;
    let mut a = [0u8; 8];
    a.copy_from_slice(b);
    Some(u64::from_le_bytes(a))
}

/// Checks that a file of `found` bytes is exactly `fixed` bytes of framing plus a payload of
/// `payload` bytes — the one length check of the container and of the readers of older layouts.
///
/// # Errors
/// [`FileError::BadLength`] when the sum overflows, [`FileError::Truncated`] for a shorter file,
/// [`FileError::TrailingBytes`] for a longer one.
pub fn check_length(found: u64, fixed: u64, payload: u64) -> Result<(), FileError> {
    let expected = payload.checked_add(fixed).ok_or(FileError::BadLength {
        what: "payload",
        found: payload,
    })?;
    if found < expected {
        return Err(FileError::Truncated { expected, found });
    }
    if found > expected {
        return Err(FileError::TrailingBytes { expected, found });
    }
    Ok(())
}

/// The container bytes of a file of kind `magic`, format `version`.
///
/// # Panics
/// Never for headers up to [`MAX_HEADER`] bytes; a longer header is a caller's bug (headers are
/// shapes and small records), refused by [`decode`] — so it is asserted here.
#[must_use]
pub fn encode(magic: &[u8; 8], version: u32, header: &[u8], payload: &[u8]) -> Vec<u8> {
    assert!(
        header.len() <= MAX_HEADER,
        "a container header is at most MAX_HEADER bytes"
    );
    let mut out = Vec::with_capacity(PREFIX_LEN + header.len() + payload.len() + 4);
    out.extend_from_slice(magic);
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&(header.len() as u32).to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(header);
    out.extend_from_slice(payload);
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// Checks `bytes` as a container of kind `magic` in one of the `readable` versions (the last
/// is the newest) and returns its parts.
///
/// # Errors
/// [`FileError::BadMagic`], [`FileError::UnsupportedVersion`], [`FileError::Truncated`],
/// [`FileError::BadLength`], [`FileError::TrailingBytes`], [`FileError::ChecksumMismatch`], in
/// the order they are checked.
pub fn decode<'a>(
    bytes: &'a [u8],
    magic: &[u8; 8],
    readable: &[u32],
) -> Result<Contents<'a>, FileError> {
    check_magic(bytes, magic)?;
    let version = check_version(bytes, readable)?;
    let len = bytes.len() as u64;
    let (Some(h), Some(p)) = (u32_at(bytes, 12), u64_at(bytes, 16)) else {
        return Err(FileError::Truncated {
            expected: PREFIX_LEN as u64 + 4,
            found: len,
        });
    };
    if h as usize > MAX_HEADER {
        return Err(FileError::BadLength {
            what: "header",
            found: u64::from(h),
        });
    }
    check_length(len, PREFIX_LEN as u64 + u64::from(h) + 4, p)?;
    // The whole file is in memory, so every length below fits in usize.
    let body_end = bytes.len() - 4;
    check_crc(bytes, body_end)?;
    let header_end = PREFIX_LEN + h as usize;
    Ok(Contents {
        version,
        header: &bytes[PREFIX_LEN..header_end],
        payload: &bytes[header_end..body_end],
    })
}

/// [`FileError::BadMagic`] unless `bytes` starts with `magic` (a prefix of it when shorter).
pub(crate) fn check_magic(bytes: &[u8], magic: &[u8; 8]) -> Result<(), FileError> {
    let n = bytes.len().min(8);
    if bytes[..n] != magic[..n] {
        return Err(FileError::BadMagic {
            expected: *magic,
            found: bytes[..n].to_vec(),
        });
    }
    Ok(())
}

/// The version at bytes 8..12, one of `readable`.
fn check_version(bytes: &[u8], readable: &[u32]) -> Result<u32, FileError> {
    let Some(version) = u32_at(bytes, 8) else {
        return Err(FileError::Truncated {
            expected: PREFIX_LEN as u64 + 4,
            found: bytes.len() as u64,
        });
    };
    if !readable.contains(&version) {
        return Err(FileError::UnsupportedVersion {
            found: version,
            supported: readable.iter().copied().max().unwrap_or(0),
        });
    }
    Ok(version)
}

/// [`FileError::ChecksumMismatch`] unless the u32 after `bytes[..body_end]` is its CRC-32.
fn check_crc(bytes: &[u8], body_end: usize) -> Result<(), FileError> {
    let stored = u32_at(bytes, body_end).unwrap_or(0);
    let computed = crc32fast::hash(&bytes[..body_end]);
    if stored != computed {
        return Err(FileError::ChecksumMismatch { stored, computed });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const M: &[u8; 8] = b"TESTKIND";

    #[test]
    fn round_trips_and_lays_out_as_documented() {
        let bytes = encode(M, 7, b"hdr", b"payload!");
        assert_eq!(&bytes[..8], M);
        assert_eq!(u32_at(&bytes, 8), Some(7));
        assert_eq!(u32_at(&bytes, 12), Some(3));
        assert_eq!(u64_at(&bytes, 16), Some(8));
        assert_eq!(&bytes[24..27], b"hdr");
        assert_eq!(&bytes[27..35], b"payload!");
        assert_eq!(bytes.len(), 24 + 3 + 8 + 4);
        assert_eq!(u32_at(&bytes, 35), Some(crc32fast::hash(&bytes[..35])));
        let c = decode(&bytes, M, &[6, 7]).unwrap();
        assert_eq!(
            (c.version, c.header, c.payload),
            (7, &b"hdr"[..], &b"payload!"[..])
        );
        let empty = encode(M, 1, b"", b"");
        assert_eq!(decode(&empty, M, &[1]).unwrap().payload, b"");
    }

    #[test]
    fn every_damage_is_its_error() {
        let bytes = encode(M, 2, b"h", b"body");
        assert_eq!(
            decode(b"NOTAKIND...", M, &[2]),
            Err(FileError::BadMagic {
                expected: *M,
                found: b"NOTAKIND".to_vec()
            })
        );
        assert_eq!(
            decode(b"TEX", M, &[2]),
            Err(FileError::BadMagic {
                expected: *M,
                found: b"TEX".to_vec()
            })
        );
        assert_eq!(
            decode(b"TEST", M, &[2]),
            Err(FileError::Truncated {
                expected: 28,
                found: 4
            })
        );
        assert_eq!(
            decode(&bytes, M, &[1]),
            Err(FileError::UnsupportedVersion {
                found: 2,
                supported: 1
            })
        );
        let n = bytes.len() as u64;
        assert_eq!(
            decode(&bytes[..bytes.len() - 1], M, &[2]),
            Err(FileError::Truncated {
                expected: n,
                found: n - 1
            })
        );
        let mut long = bytes.clone();
        long.push(0);
        assert_eq!(
            decode(&long, M, &[2]),
            Err(FileError::TrailingBytes {
                expected: n,
                found: n + 1
            })
        );
        let mut huge = bytes.clone();
        huge[16..24].copy_from_slice(&u64::MAX.to_le_bytes());
        assert_eq!(
            decode(&huge, M, &[2]),
            Err(FileError::BadLength {
                what: "payload",
                found: u64::MAX
            })
        );
        let mut big_header = bytes.clone();
        big_header[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(
            decode(&big_header, M, &[2]),
            Err(FileError::BadLength { what: "header", .. })
        ));
        // Every single-bit flip after the version is caught by a length or the checksum.
        for i in 12..bytes.len() {
            let mut v = bytes.clone();
            v[i] ^= 0x10;
            assert!(decode(&v, M, &[2]).is_err(), "flip at {i} went unnoticed");
        }
        let mut v = bytes.clone();
        v[25] ^= 1;
        let stored = u32_at(&bytes, bytes.len() - 4).unwrap();
        assert_eq!(
            decode(&v, M, &[2]),
            Err(FileError::ChecksumMismatch {
                stored,
                computed: crc32fast::hash(&v[..v.len() - 4])
            })
        );
    }
}
