//! Any byte stream, split anywhere, must decode without panicking, never buffer more than one
//! capped packet, and every packet it yields must re-encode to bytes that decode to itself.
#![no_main]

use libfuzzer_sys::fuzz_target;
use model_o::{Decoder, Instruction};

fuzz_target!(|data: &[u8]| {
    let split = data.first().map_or(0, |&b| usize::from(b)).min(data.len());
    let mut decoder = Decoder::with_max_length(300);
    for chunk in [&data[..split], &data[split..]] {
        decoder.push(chunk);
        while let Some(result) = decoder.next_packet() {
            if let Ok(packet) = result {
                let _ = Instruction::parse(&packet);
                let mut out = Vec::new();
                if packet.encode(&mut out).is_ok() {
                    let mut again = Decoder::new();
                    again.push(&out);
                    assert_eq!(again.next_packet(), Some(Ok(packet)));
                }
            }
        }
        assert!(decoder.pending().len() <= 7 + 300);
    }
});
