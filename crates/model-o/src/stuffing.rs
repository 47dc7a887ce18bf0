//! Byte stuffing: inside the instruction and parameter fields, every FF FF FD is sent as
//! FF FF FD FD, so the header pattern FF FF FD 00 can never appear inside a packet.
//!
//! The sender inserts the extra FD after each FF FF FD of the original bytes (the LEN field counts
//! the stuffed length and the CRC covers the stuffed bytes); the receiver checks the CRC, then
//! removes the FD that follows each FF FF FD of the original bytes.

use crate::{Error, Result};

/// Appends `original` to `out` with byte stuffing applied; returns how many FD bytes were added.
pub fn stuff_into(original: &[u8], out: &mut Vec<u8>) -> usize {
    let mut added = 0;
    let mut ff_run = 0usize;
    out.reserve(original.len());
    for &byte in original {
        out.push(byte);
        if byte == 0xFD && ff_run >= 2 {
            out.push(0xFD);
            added += 1;
        }
        ff_run = if byte == 0xFF { ff_run + 1 } else { 0 };
    }
    added
}

/// `original` with byte stuffing applied.
///
/// # Example
/// ```
/// use model_o::stuffing::{stuff, unstuff};
/// let stuffed = stuff(&[0x03, 0xFF, 0xFF, 0xFD, 0x01]);
/// assert_eq!(stuffed, [0x03, 0xFF, 0xFF, 0xFD, 0xFD, 0x01]);
/// assert_eq!(unstuff(&stuffed).unwrap(), [0x03, 0xFF, 0xFF, 0xFD, 0x01]);
/// ```
#[must_use]
pub fn stuff(original: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(original.len() + 2);
    stuff_into(original, &mut out);
    out
}

/// The number of bytes `original` takes once stuffed.
#[must_use]
pub fn stuffed_len(original: &[u8]) -> usize {
    let mut len = original.len();
    let mut ff_run = 0usize;
    for &byte in original {
        if byte == 0xFD && ff_run >= 2 {
            len += 1;
        }
        ff_run = if byte == 0xFF { ff_run + 1 } else { 0 };
    }
    len
}

/// Appends `stuffed` with the stuffing removed to `out`.
///
/// # Errors
/// [`Error::Stuffing`] when an FF FF FD is not followed by the stuffing FD (including at the end).
pub fn unstuff_into(stuffed: &[u8], out: &mut Vec<u8>) -> Result<()> {
    unstuff_after(0, stuffed, out)
}

/// Like [`unstuff_into`] for bytes that follow `ff_run` consecutive FF bytes of the same stuffed
/// stream (a packet's parameters follow its instruction byte, which counts).
///
/// # Errors
/// [`Error::Stuffing`], with the offset relative to `stuffed`.
pub fn unstuff_after(ff_run: usize, stuffed: &[u8], out: &mut Vec<u8>) -> Result<()> {
    out.reserve(stuffed.len());
    let mut ff_run = ff_run;
    let mut i = 0;
    while i < stuffed.len() {
        let byte = stuffed[i];
        out.push(byte);
        if byte == 0xFD && ff_run >= 2 {
            if stuffed.get(i + 1) != Some(&0xFD) {
                return Err(Error::Stuffing { offset: i + 1 });
            }
            i += 1;
        }
        ff_run = if byte == 0xFF { ff_run + 1 } else { 0 };
        i += 1;
    }
    Ok(())
}

/// `stuffed` with the stuffing removed.
///
/// # Errors
/// [`Error::Stuffing`] when an FF FF FD is not followed by the stuffing FD.
pub fn unstuff(stuffed: &[u8]) -> Result<Vec<u8>> {
    let mut out = Vec::with_capacity(stuffed.len());
    unstuff_into(stuffed, &mut out)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn known_cases() {
        assert_eq!(stuff(&[0xFF, 0xFF, 0xFD]), [0xFF, 0xFF, 0xFD, 0xFD]);
        assert_eq!(
            stuff(&[0xFF, 0xFF, 0xFF, 0xFD]),
            [0xFF, 0xFF, 0xFF, 0xFD, 0xFD]
        );
        assert_eq!(
            stuff(&[0xFF, 0xFF, 0xFD, 0xFD]),
            [0xFF, 0xFF, 0xFD, 0xFD, 0xFD]
        );
        assert_eq!(
            stuff(&[0xFF, 0xFF, 0xFD, 0xFF, 0xFF, 0xFD]),
            [0xFF, 0xFF, 0xFD, 0xFD, 0xFF, 0xFF, 0xFD, 0xFD]
        );
        assert_eq!(stuff(&[0xFF, 0xFD, 0xFF, 0xFD]), [0xFF, 0xFD, 0xFF, 0xFD]);
        assert_eq!(stuff(&[]), Vec::<u8>::new());
    }

    #[test]
    fn missing_stuffing_is_an_error() {
        assert_eq!(
            unstuff(&[0xFF, 0xFF, 0xFD]),
            Err(Error::Stuffing { offset: 3 })
        );
        assert_eq!(
            unstuff(&[0x01, 0xFF, 0xFF, 0xFD, 0x00]),
            Err(Error::Stuffing { offset: 4 })
        );
    }

    proptest! {
        #[test]
        fn stuffing_is_invertible(data in proptest::collection::vec(prop_oneof![Just(0xFFu8), Just(0xFDu8), any::<u8>()], 0..200)) {
            let stuffed = stuff(&data);
            prop_assert_eq!(stuffed.len(), stuffed_len(&data));
            prop_assert_eq!(unstuff(&stuffed).unwrap(), data);
        }

        #[test]
        fn stuffed_never_contains_a_header(data in proptest::collection::vec(prop_oneof![Just(0xFFu8), Just(0xFDu8), Just(0u8), any::<u8>()], 0..200)) {
            let stuffed = stuff(&data);
            prop_assert!(!stuffed.windows(4).any(|w| w == [0xFF, 0xFF, 0xFD, 0x00]));
        }
    }
}
