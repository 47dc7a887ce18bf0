//! CRC-16 of Protocol 2.0: polynomial x¹⁶ + x¹⁵ + x² + 1 (0x8005), initial value 0, not
//! reflected, no final XOR (CRC-16/UMTS, also called CRC-16/BUYPASS).
//!
//! The CRC covers every byte of a packet from the first header byte to the last parameter, after
//! byte stuffing, and is sent low byte first.

/// The 256-entry lookup table, built at compile time from the polynomial.
pub const TABLE: [u16; 256] = build_table();

const POLYNOMIAL: u16 = 0x8005;

const fn build_table() -> [u16; 256] {
    let mut table = [0u16; 256];
    let mut i = 0;
    while i < 256 {
        let mut crc = (i as u16) << 8;
        let mut bit = 0;
        while bit < 8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ POLYNOMIAL
            } else {
                crc << 1
            };
            bit += 1;
        }
        table[i] = crc;
        i += 1;
    }
    table
}

/// Continues a CRC over more bytes (table-driven, one lookup per byte).
#[inline]
#[must_use]
pub fn update(mut crc: u16, data: &[u8]) -> u16 {
    for &byte in data {
        let index = ((crc >> 8) as u8 ^ byte) as usize;
        crc = (crc << 8) ^ TABLE[index];
    }
    crc
}

/// The CRC of `data` from the initial value 0.
///
/// # Example
/// ```
/// // Ping to ID 1 (e-manual): FF FF FD 00 01 03 00 01, CRC 0x4E19 sent as 19 4E.
/// let crc = model_o::crc::crc16(&[0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01]);
/// assert_eq!(crc, 0x4E19);
/// ```
#[inline]
#[must_use]
pub fn crc16(data: &[u8]) -> u16 {
    update(0, data)
}

/// The same CRC computed bit by bit, the definition the table is checked against.
#[must_use]
pub fn crc16_bitwise(data: &[u8]) -> u16 {
    let mut crc: u16 = 0;
    for &byte in data {
        crc ^= u16::from(byte) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ POLYNOMIAL
            } else {
                crc << 1
            };
        }
    }
    crc
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn table_matches_the_published_table() {
        // First and last entries of the table in the e-manual and the ROBOTIS SDK.
        assert_eq!(
            &TABLE[..8],
            &[
                0x0000, 0x8005, 0x800F, 0x000A, 0x801B, 0x001E, 0x0014, 0x8011
            ]
        );
        assert_eq!(
            &TABLE[248..],
            &[
                0x8213, 0x0216, 0x021C, 0x8219, 0x0208, 0x820D, 0x8207, 0x0202
            ]
        );
    }

    #[test]
    fn check_value() {
        // CRC-16/UMTS check value of "123456789".
        assert_eq!(crc16(b"123456789"), 0xFEE8);
        assert_eq!(crc16_bitwise(b"123456789"), 0xFEE8);
    }

    #[test]
    fn empty_is_zero() {
        assert_eq!(crc16(&[]), 0);
    }

    proptest! {
        #[test]
        fn table_equals_bitwise(data in proptest::collection::vec(any::<u8>(), 0..300)) {
            prop_assert_eq!(crc16(&data), crc16_bitwise(&data));
        }

        #[test]
        fn update_is_incremental(data in proptest::collection::vec(any::<u8>(), 0..100), split in 0usize..100) {
            let split = split.min(data.len());
            prop_assert_eq!(update(crc16(&data[..split]), &data[split..]), crc16(&data));
        }
    }
}
