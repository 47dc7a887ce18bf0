//! model-o's figures: codec throughput, 10⁶ fuzzed decoder inputs, the computed wire time of a
//! control cycle per baud rate, and the measured round trip to the emulator over a pty.
//!
//! Run: `cargo bench -p model-o --bench protocol` (prints every figure; nothing is asserted
//! except that no input panics the decoder).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::hint::black_box;
use std::time::{Duration, Instant};

use model_o::control_table as ct;
use model_o::emulator::{Emulator, PtyEmulator};
use model_o::fast::{self, Expected};
use model_o::packet::{self, Packet};
use model_o::{
    Bus, Decoder, Instruction, SerialConfig, SerialTransport, StatusError, SyncWriteEntry,
};
use pom_control::Hand;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

thread_local! {
    /// Heap allocations made by this thread (a pty emulator serves from its own thread).
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

/// The system allocator, counting the allocations of each thread.
struct Counting;

// SAFETY: every call is forwarded unchanged to the system allocator; only a thread-local counter
// (const-initialised, no destructor, so it never allocates) is added.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: the caller's layout contract is passed on as is.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

/// One `ModelOHand` control cycle: read the actuators, then a small step back and forth.
/// `false` when it failed (over a pty on a loaded machine a reply can miss its deadline).
fn hand_cycle<T: model_o::Transport>(hand: &mut model_o::ModelOHand<T>, k: usize) -> bool {
    let mut a = [0.0; 3];
    let s = if k % 2 == 0 { 0.01 } else { -0.01 };
    hand.read_actuators(&mut a).is_ok() && hand.execute(&[s, -s, s]).is_ok()
}

/// Median and p90 of `f` over `n` runs after a warm-up, µs, the allocations per successful run
/// of this thread in steady state, and the failed runs.
fn time_cycles(n: usize, f: &mut dyn FnMut(usize) -> bool) -> (f64, f64, f64, usize) {
    for k in 0..50 {
        f(k);
    }
    let mut times: Vec<f64> = Vec::with_capacity(n);
    let (mut allocs, mut failed) = (0, 0);
    for k in 0..n {
        let a = allocations();
        let t = Instant::now();
        let ok = f(k);
        let dt = t.elapsed().as_secs_f64() * 1e6;
        if ok {
            allocs += allocations() - a;
        } else {
            failed += 1;
        }
        times.push(dt);
    }
    times.sort_by(f64::total_cmp);
    let ok = (n - failed).max(1);
    (
        times[n / 2],
        times[n * 9 / 10],
        allocs as f64 / ok as f64,
        failed,
    )
}

/// The emulator for start-up, then canned replies: the client's own cost per cycle, without
/// the emulator's.
#[derive(Debug)]
struct Replay {
    emulator: model_o::emulator::MemoryTransport,
    /// The Fast Sync Read reply of the four servos, once switched to canned replies.
    canned: Option<Vec<u8>>,
    rx: Vec<u8>,
    read: usize,
}

impl model_o::Transport for Replay {
    fn send(&mut self, packet: &[u8]) -> model_o::Result<()> {
        let Some(canned) = &self.canned else {
            return self.emulator.send(packet);
        };
        self.rx.clear();
        self.read = 0;
        if packet.get(7) == Some(&model_o::instruction::code::FAST_SYNC_READ) {
            self.rx.extend_from_slice(canned);
        }
        Ok(())
    }
    fn receive(&mut self, buf: &mut [u8], deadline: Instant) -> model_o::Result<usize> {
        if self.canned.is_none() {
            return self.emulator.receive(buf, deadline);
        }
        let n = (self.rx.len() - self.read).min(buf.len());
        buf[..n].copy_from_slice(&self.rx[self.read..self.read + n]);
        self.read += n;
        Ok(n)
    }
    fn reply_timeout(&self, reply_bytes: usize) -> Duration {
        self.emulator.reply_timeout(reply_bytes)
    }
}

fn cycle_packets() -> (Vec<u8>, Vec<u8>, Vec<u8>) {
    let ids = [1u8, 2, 3, 4];
    let mut write = Vec::new();
    Instruction::SyncWrite {
        address: ct::GOAL_POSITION.address,
        length: 4,
        entries: ids
            .iter()
            .map(|&id| SyncWriteEntry {
                id,
                data: vec![0x00, 0x08, 0, 0],
            })
            .collect(),
    }
    .encode(model_o::BROADCAST_ID, &mut write)
    .unwrap();
    let mut read = Vec::new();
    Instruction::FastSyncRead {
        address: ct::PRESENT_POSITION.address,
        length: 4,
        ids: ids.to_vec(),
    }
    .encode(model_o::BROADCAST_ID, &mut read)
    .unwrap();
    let expected: Vec<Expected> = ids.iter().map(|&id| Expected { id, length: 4 }).collect();
    let mut reply = Vec::new();
    let start = fast::begin(&expected, &mut reply);
    for &id in &ids {
        fast::push_block(start, id, StatusError::OK, &[0x10, 0x08, 0, 0], &mut reply);
    }
    (write, read, reply)
}

fn mb_s(bytes: usize, t: Duration) -> f64 {
    bytes as f64 / t.as_secs_f64() / 1e6
}

fn main() {
    // --- encode throughput: 4-byte read replies (15 bytes each) and the cycle's sync write.
    let n = 2_000_000;
    let mut out = Vec::with_capacity(64);
    let t = Instant::now();
    let mut total = 0usize;
    for i in 0..n {
        out.clear();
        let v = (i as u32).to_le_bytes();
        packet::encode_status((i % 4) as u8 + 1, StatusError::OK, &v, &mut out).unwrap();
        total += out.len();
        black_box(&out);
    }
    let dt = t.elapsed();
    println!(
        "encode: {n} status packets, {:.1} MB/s, {:.0} ns/packet",
        mb_s(total, dt),
        dt.as_nanos() as f64 / n as f64
    );

    // --- decode throughput: a stream of status packets and fast replies, pushed in 4 KiB chunks.
    let (write, read, reply) = cycle_packets();
    let mut stream = Vec::new();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    while stream.len() < 8 << 20 {
        let v: u32 = rng.random_range(0..4096);
        packet::encode_status(
            rng.random_range(1..5),
            StatusError::OK,
            &v.to_le_bytes(),
            &mut stream,
        )
        .unwrap();
        stream.extend_from_slice(&reply);
    }
    let packets_in = {
        let mut d = Decoder::new();
        d.push(&stream);
        let mut k = 0;
        while let Some(r) = d.next_packet() {
            r.unwrap();
            k += 1;
        }
        k
    };
    let reps = 5;
    let mut decoder = Decoder::new();
    let mut packet = Packet::default();
    let t = Instant::now();
    let mut decoded = 0usize;
    for _ in 0..reps {
        for chunk in stream.chunks(4096) {
            decoder.push(chunk);
            while let Some(r) = decoder.next_into(&mut packet) {
                if r.is_ok() {
                    decoded += 1;
                }
            }
        }
    }
    let dt = t.elapsed();
    assert_eq!(decoded, packets_in * reps);
    println!(
        "decode: {} packets in {:.1} MB, {:.1} MB/s (target ≥ 200 MB/s)",
        decoded,
        (stream.len() * reps) as f64 / 1e6,
        mb_s(stream.len() * reps, dt)
    );
    // Garbage-only stream (resynchronisation speed).
    let garbage: Vec<u8> = (0..8 << 20).map(|_| rng.random_range(0..0xFF)).collect();
    let t = Instant::now();
    for chunk in garbage.chunks(4096) {
        decoder.push(chunk);
        while decoder.next_into(&mut packet).is_some() {}
    }
    println!(
        "decode garbage: {:.1} MB/s",
        mb_s(garbage.len(), t.elapsed())
    );

    // --- 10⁶ fuzzed inputs: random chunks biased towards header bytes, some valid packets mutated.
    let inputs = 1_000_000;
    let t = Instant::now();
    let mut produced = 0u64;
    let mut errors = 0u64;
    let mut d = Decoder::with_max_length(256);
    let alphabet = [0xFFu8, 0xFD, 0x00, 0x55, 0x01, 0x03];
    for i in 0..inputs {
        let len = rng.random_range(0..48);
        let mut input: Vec<u8> = (0..len)
            .map(|_| {
                if rng.random_bool(0.5) {
                    alphabet[rng.random_range(0..alphabet.len())]
                } else {
                    rng.random()
                }
            })
            .collect();
        if i % 4 == 0 {
            // A valid packet with one byte flipped.
            let mut p = reply.clone();
            let k = rng.random_range(0..p.len());
            p[k] ^= 1 << rng.random_range(0..8);
            input.extend_from_slice(&p);
        }
        if i % 1000 == 0 {
            d = Decoder::with_max_length(256);
        }
        d.push(&input);
        while let Some(r) = d.next_packet() {
            match r {
                Ok(_) => produced += 1,
                Err(_) => errors += 1,
            }
        }
    }
    println!(
        "fuzz: {inputs} random inputs, no panic, {produced} packets and {errors} typed errors, {:.2} s",
        t.elapsed().as_secs_f64()
    );

    // --- computed wire time of one cycle: sync write of 4 goals + fast sync read of 4 positions.
    let bytes = write.len() + read.len() + reply.len();
    println!(
        "cycle: sync write {} B + fast sync read {} B + reply {} B = {} B (10 bits/B), return delay 0",
        write.len(),
        read.len(),
        reply.len(),
        bytes
    );
    println!("  baud       wire time   + 2×1 ms USB latency   + 2×16 ms USB latency");
    for baud in [
        57_600u32, 115_200, 1_000_000, 2_000_000, 3_000_000, 4_000_000, 4_500_000,
    ] {
        let wire = model_o::byte_time(bytes, baud);
        println!(
            "  {baud:>9}  {:>8.1} µs   {:>8.2} ms             {:>8.2} ms",
            wire.as_secs_f64() * 1e6,
            (wire + Duration::from_millis(2)).as_secs_f64() * 1e3,
            (wire + Duration::from_millis(32)).as_secs_f64() * 1e3
        );
    }

    // --- measured round trip over a pseudo-terminal.
    let pty = PtyEmulator::spawn(Emulator::new(&[1, 2, 3, 4])).unwrap();
    let config = SerialConfig::new(4_000_000)
        .latency(Duration::from_millis(1))
        .return_delay(Duration::ZERO);
    let mut bus = Bus::new(SerialTransport::open(pty.path(), config).unwrap());
    for id in 1..=4 {
        bus.write_item(id, &ct::RETURN_DELAY_TIME, 0).unwrap();
    }
    let mut measure = |name: &str, f: &mut dyn FnMut(&mut Bus<SerialTransport>) -> bool| {
        for _ in 0..50 {
            f(&mut bus);
        }
        let mut failed = 0;
        let mut times: Vec<f64> = (0..2000)
            .map(|_| {
                let t = Instant::now();
                failed += usize::from(!f(&mut bus));
                t.elapsed().as_secs_f64() * 1e6
            })
            .collect();
        times.sort_by(f64::total_cmp);
        println!(
            "pty round trip, {name}: median {:.0} µs, p90 {:.0} µs, p99 {:.0} µs (target median ≤ 1000 µs), {failed} of 2000 failed",
            times[times.len() / 2],
            times[times.len() * 9 / 10],
            times[times.len() * 99 / 100]
        );
    };
    measure("ping", &mut |b| b.ping(1).is_ok());
    let goals = [[0u8, 8, 0, 0]; 4];
    measure("cycle (sync write + fast sync read, 4 servos)", &mut |b| {
        let entries: [SyncWriteEntry<[u8; 4]>; 4] =
            std::array::from_fn(|i| SyncWriteEntry::new(i as u8 + 1, goals[i]));
        b.sync_write(ct::GOAL_POSITION.address, 4, &entries).is_ok()
            && b.fast_sync_read(ct::PRESENT_POSITION.address, 4, &[1, 2, 3, 4])
                .is_ok_and(|r| r.iter().all(Result::is_ok))
    });
    drop(bus);
    drop(pty);

    // --- a ModelOHand control cycle (read_actuators + execute), in memory and over a pty.
    let limits = model_o::ModelOParams::new().finger_limits(-1.0, 1.0, 0.1);
    let mut hand = limits
        .clone()
        .connect(Bus::new(model_o::emulator::MemoryTransport::new(
            Emulator::new(&[1, 2, 3, 4]),
        )))
        .unwrap();
    let (median, p90, allocs, failed) = time_cycles(20_000, &mut |k| hand_cycle(&mut hand, k));
    println!(
        "hand cycle, in-memory emulator: median {median:.2} µs, p90 {p90:.2} µs, \
         {allocs:.1} allocations per cycle (client and emulator), {failed} of 20000 failed"
    );
    drop(hand);
    let mut hand = limits
        .clone()
        .connect(Bus::new(Replay {
            emulator: model_o::emulator::MemoryTransport::new(Emulator::new(&[1, 2, 3, 4])),
            canned: None,
            rx: Vec::new(),
            read: 0,
        }))
        .unwrap();
    // Every servo at 2048 ticks (0 rad): the steps stay inside the limits.
    let expected: Vec<Expected> = (1..=4).map(|id| Expected { id, length: 4 }).collect();
    let mut canned = Vec::new();
    let start = fast::begin(&expected, &mut canned);
    for id in 1..=4 {
        fast::push_block(
            start,
            id,
            StatusError::OK,
            &2048i32.to_le_bytes(),
            &mut canned,
        );
    }
    hand.bus_mut().transport_mut().canned = Some(canned);
    let (median, p90, allocs, failed) = time_cycles(200_000, &mut |k| hand_cycle(&mut hand, k));
    println!(
        "hand cycle, canned replies (the client alone): median {median:.2} µs, p90 {p90:.2} µs, \
         {allocs:.1} allocations per cycle, {failed} of 200000 failed"
    );
    drop(hand);
    let pty = PtyEmulator::spawn(Emulator::new(&[1, 2, 3, 4])).unwrap();
    let bus = Bus::new(SerialTransport::open(pty.path(), config).unwrap());
    let Ok(mut hand) = limits.connect(bus) else {
        println!(
            "hand cycle, pty emulator: start-up failed (a reply missed its deadline under load)"
        );
        return;
    };
    let (median, p90, allocs, failed) = time_cycles(2000, &mut |k| hand_cycle(&mut hand, k));
    println!(
        "hand cycle, pty emulator: median {median:.0} µs, p90 {p90:.0} µs, \
         {allocs:.1} allocations per successful cycle on the client thread, {failed} of 2000 failed"
    );
    drop(hand);
    drop(pty);
}
