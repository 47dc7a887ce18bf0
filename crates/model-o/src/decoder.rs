//! A streaming decoder: bytes in, packets out, resynchronising on garbage.

use crate::crc;
use crate::packet::{BROADCAST_ID, DEFAULT_MAX_LENGTH, HEADER, MAX_ID, PREFIX_LEN, Packet, STATUS};
use crate::stuffing;
use crate::{Error, Result};

/// Decodes Protocol 2.0 packets from a byte stream that may hold garbage, partial and corrupt
/// packets.
///
/// Feed bytes with [`push`](Self::push) and take packets with [`next_packet`](Self::next_packet)
/// (or [`next_into`](Self::next_into), which reuses the packet's buffer). Bytes before a header
/// are dropped (and counted in [`discarded`](Self::discarded)). A header followed by an invalid
/// field — a reserved ID, a LEN below the minimum or above the cap, a bad CRC — yields a typed
/// error and the decoder resumes searching one byte after that header, so a genuine packet that
/// started inside the bad one is still found. A packet whose CRC is valid but whose stuffing is
/// not is consumed whole and reported as [`Error::Stuffing`]. The decoder never panics and never
/// buffers more than one capped packet of undecided bytes.
///
/// # Example
/// ```
/// use model_o::Decoder;
/// let mut decoder = Decoder::new();
/// // Garbage, then the e-manual's ping reply in two pieces.
/// decoder.push(&[0x12, 0xFF, 0x00, 0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07]);
/// assert!(decoder.next_packet().is_none());
/// decoder.push(&[0x00, 0x55, 0x00, 0x06, 0x04, 0x26, 0x65, 0x5D]);
/// let packet = decoder.next_packet().unwrap()?;
/// assert_eq!((packet.id, packet.status_data()), (1, &[0x06, 0x04, 0x26][..]));
/// assert_eq!(decoder.discarded(), 3);
/// # Ok::<(), model_o::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct Decoder {
    buf: Vec<u8>,
    start: usize,
    max_length: usize,
    discarded: u64,
}

impl Default for Decoder {
    fn default() -> Self {
        Self::new()
    }
}

enum Search {
    /// A full header starts at this offset.
    Found(usize),
    /// No header; the last `keep` bytes may start one.
    NotFound { keep: usize },
}

fn find_header(data: &[u8]) -> Search {
    let mut from = 0;
    while let Some(pos) = data[from..].iter().position(|&b| b == 0xFF) {
        let i = from + pos;
        let rest = &data[i..];
        let n = rest.len().min(4);
        if rest[..n] == HEADER[..n] {
            return if n == 4 {
                Search::Found(i)
            } else {
                Search::NotFound { keep: n }
            };
        }
        from = i + 1;
    }
    Search::NotFound { keep: 0 }
}

impl Decoder {
    /// A decoder accepting LEN up to [`DEFAULT_MAX_LENGTH`].
    #[must_use]
    pub fn new() -> Self {
        Self::with_max_length(DEFAULT_MAX_LENGTH)
    }

    /// A decoder accepting LEN up to `max_length` (at least 3, the smallest valid LEN).
    #[must_use]
    pub fn with_max_length(max_length: usize) -> Self {
        Self {
            buf: Vec::with_capacity(256),
            start: 0,
            max_length: max_length.max(3),
            discarded: 0,
        }
    }

    /// Appends received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        if self.start == self.buf.len() {
            self.buf.clear();
            self.start = 0;
        } else if self.start > 4096 && self.start * 2 > self.buf.len() {
            self.buf.drain(..self.start);
            self.start = 0;
        }
        self.buf.extend_from_slice(bytes);
    }

    /// Bytes received but not yet decoded (the start of a partial packet, or nothing).
    #[must_use]
    pub fn pending(&self) -> &[u8] {
        &self.buf[self.start..]
    }

    /// Drops every pending byte.
    pub fn clear(&mut self) {
        self.discarded += (self.buf.len() - self.start) as u64;
        self.buf.clear();
        self.start = 0;
    }

    /// How many bytes were skipped as garbage since the decoder was made.
    #[must_use]
    pub fn discarded(&self) -> u64 {
        self.discarded
    }

    fn skip(&mut self, n: usize) {
        self.start += n;
        self.discarded += n as u64;
    }

    /// The next packet, if the buffered bytes hold one.
    ///
    /// `None` means more bytes are needed. `Some(Err(..))` reports a corrupt or invalid packet;
    /// calling again continues after it.
    pub fn next_packet(&mut self) -> Option<Result<Packet>> {
        let mut packet = Packet::default();
        self.next_into(&mut packet).map(|r| r.map(|()| packet))
    }

    /// Like [`next_packet`](Self::next_packet), decoding into `packet` (reusing its parameter
    /// buffer, so a steady stream decodes without allocating).
    ///
    /// # Errors
    /// In the `Some(Err(..))` case: [`Error::InvalidId`], [`Error::TooShort`], [`Error::TooLong`],
    /// [`Error::Crc`] or [`Error::Stuffing`].
    pub fn next_into(&mut self, packet: &mut Packet) -> Option<Result<()>> {
        let data = &self.buf[self.start..];
        match find_header(data) {
            Search::Found(i) => self.skip(i),
            Search::NotFound { keep } => {
                self.skip(data.len() - keep);
                return None;
            }
        }
        let data = &self.buf[self.start..];
        if data.len() < PREFIX_LEN + 1 {
            return None;
        }
        let id = data[4];
        if id > MAX_ID && id != BROADCAST_ID {
            self.skip(1);
            return Some(Err(Error::InvalidId {
                id,
                reason: "received a reserved ID",
            }));
        }
        let length = usize::from(u16::from_le_bytes([data[5], data[6]]));
        let instruction = data[7];
        let min = if instruction == STATUS { 4 } else { 3 };
        if length < min {
            self.skip(1);
            return Some(Err(Error::TooShort { length, min }));
        }
        if length > self.max_length {
            self.skip(1);
            return Some(Err(Error::TooLong {
                length,
                max: self.max_length,
            }));
        }
        let total = PREFIX_LEN + length;
        if data.len() < total {
            return None;
        }
        let computed = crc::crc16(&data[..total - 2]);
        let received = u16::from_le_bytes([data[total - 2], data[total - 1]]);
        if computed != received {
            self.skip(1);
            return Some(Err(Error::Crc { computed, received }));
        }
        let body = &data[PREFIX_LEN + 1..total - 2];
        packet.id = id;
        packet.instruction = instruction;
        packet.params.clear();
        let result = if instruction == STATUS && id == BROADCAST_ID {
            packet.params.extend_from_slice(body);
            Ok(())
        } else {
            stuffing::unstuff_after(usize::from(instruction == 0xFF), body, &mut packet.params)
        };
        self.start += total;
        Some(result)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::packet::{encode_instruction, encode_status};
    use crate::status::StatusError;
    use proptest::prelude::*;

    const PING_REPLY: [u8; 14] = [
        0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x55, 0x00, 0x06, 0x04, 0x26, 0x65, 0x5D,
    ];

    #[test]
    fn decodes_the_e_manual_reply() {
        let mut d = Decoder::new();
        d.push(&PING_REPLY);
        let p = d.next_packet().unwrap().unwrap();
        assert_eq!(p.id, 1);
        assert!(p.is_status());
        assert_eq!(p.status_error(), Some(StatusError::OK));
        assert_eq!(p.status_data(), [0x06, 0x04, 0x26]);
        assert!(d.next_packet().is_none());
        assert_eq!(d.discarded(), 0);
    }

    #[test]
    fn byte_by_byte() {
        let mut d = Decoder::new();
        for (i, b) in PING_REPLY.iter().enumerate() {
            d.push(&[*b]);
            let got = d.next_packet();
            assert_eq!(got.is_some(), i == PING_REPLY.len() - 1);
        }
    }

    #[test]
    fn bad_crc_then_resync() {
        let mut bad = PING_REPLY;
        bad[12] ^= 1;
        let mut d = Decoder::new();
        d.push(&bad);
        d.push(&PING_REPLY);
        assert_eq!(
            d.next_packet(),
            Some(Err(Error::Crc {
                computed: 0x5D65,
                received: 0x5D64
            }))
        );
        assert_eq!(d.next_packet().unwrap().unwrap().id, 1);
        assert_eq!(d.discarded(), 14);
    }

    #[test]
    fn invalid_fields_are_typed() {
        let mut d = Decoder::new();
        d.push(&[0xFF, 0xFF, 0xFD, 0x00, 0xFD, 0x03, 0x00, 0x01]);
        assert_eq!(
            d.next_packet(),
            Some(Err(Error::InvalidId {
                id: 0xFD,
                reason: "received a reserved ID"
            }))
        );
        assert!(d.next_packet().is_none());
        let mut d = Decoder::new();
        d.push(&[0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x02, 0x00, 0x01]);
        assert_eq!(
            d.next_packet(),
            Some(Err(Error::TooShort { length: 2, min: 3 }))
        );
        let mut d = Decoder::new();
        d.push(&[0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x55]);
        assert_eq!(
            d.next_packet(),
            Some(Err(Error::TooShort { length: 3, min: 4 }))
        );
        let mut d = Decoder::with_max_length(10);
        d.push(&[0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x0B, 0x00, 0x55]);
        assert_eq!(
            d.next_packet(),
            Some(Err(Error::TooLong {
                length: 11,
                max: 10
            }))
        );
    }

    #[test]
    fn bad_stuffing_is_typed() {
        // A valid CRC over a status packet whose data holds an unstuffed FF FF FD.
        let mut raw = vec![
            0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x55, 0x00, 0xFF, 0xFF, 0xFD,
        ];
        let crc = crate::crc::crc16(&raw);
        raw.extend_from_slice(&crc.to_le_bytes());
        let mut d = Decoder::new();
        d.push(&raw);
        assert_eq!(d.next_packet(), Some(Err(Error::Stuffing { offset: 4 })));
        assert!(d.pending().is_empty());
    }

    #[test]
    fn partial_header_at_the_end_is_kept() {
        let mut d = Decoder::new();
        d.push(&[1, 2, 3, 0xFF, 0xFF]);
        assert!(d.next_packet().is_none());
        assert_eq!(d.pending(), [0xFF, 0xFF]);
        d.push(&PING_REPLY[2..]);
        assert_eq!(d.next_packet().unwrap().unwrap().id, 1);
    }

    fn arb_packet() -> impl Strategy<Value = Packet> {
        (
            prop_oneof![0u8..=252, Just(254u8)],
            any::<u8>(),
            proptest::collection::vec(prop_oneof![Just(0xFFu8), Just(0xFDu8), any::<u8>()], 0..64),
        )
            .prop_map(|(id, instruction, params)| {
                let mut params = params;
                if instruction == STATUS && params.is_empty() {
                    params.push(0);
                }
                Packet {
                    id,
                    instruction,
                    params,
                }
            })
    }

    proptest! {
        #[test]
        fn decode_of_encode_is_identity(packets in proptest::collection::vec(arb_packet(), 1..8), garbage in proptest::collection::vec(any::<u8>(), 0..20)) {
            let mut stream = garbage.clone();
            for p in &packets {
                p.encode(&mut stream).unwrap();
            }
            let mut d = Decoder::new();
            d.push(&stream);
            let mut got = Vec::new();
            while let Some(r) = d.next_packet() {
                if let Ok(p) = r { got.push(p); }
            }
            // Garbage may by chance hold a header that swallows bytes; the packets after it are
            // still all found, in order, at the end.
            prop_assert!(got.len() >= packets.len() || !garbage.is_empty());
            let tail = &got[got.len().saturating_sub(packets.len())..];
            if garbage.windows(3).all(|w| w != [0xFF, 0xFF, 0xFD]) {
                prop_assert_eq!(tail, &packets[..]);
            }
        }

        #[test]
        fn no_byte_stream_panics(chunks in proptest::collection::vec(proptest::collection::vec(prop_oneof![Just(0xFFu8), Just(0xFDu8), Just(0u8), any::<u8>()], 0..64), 0..16)) {
            let mut d = Decoder::with_max_length(64);
            for chunk in &chunks {
                d.push(chunk);
                while d.next_packet().is_some() {}
                prop_assert!(d.pending().len() <= PREFIX_LEN + 64);
            }
        }

        #[test]
        fn status_round_trip(id in 0u8..=252, err in any::<u8>(), data in proptest::collection::vec(any::<u8>(), 0..32)) {
            let mut out = Vec::new();
            encode_status(id, StatusError::from_byte(err), &data, &mut out).unwrap();
            let mut d = Decoder::new();
            d.push(&out);
            let p = d.next_packet().unwrap().unwrap();
            prop_assert_eq!(p.status_error(), Some(StatusError::from_byte(err)));
            prop_assert_eq!(p.status_data(), &data[..]);
        }

        #[test]
        fn instruction_round_trip(id in 0u8..=252, inst in 0u8..0x55, params in proptest::collection::vec(any::<u8>(), 0..32)) {
            let mut out = Vec::new();
            encode_instruction(id, inst, &params, &mut out).unwrap();
            let mut d = Decoder::new();
            d.push(&out);
            prop_assert_eq!(d.next_packet(), Some(Ok(Packet { id, instruction: inst, params })));
        }
    }
}
