//! After its first cycle, a `ModelOHand` control cycle (read_actuators + execute) allocates
//! nothing on the client side, counted with a global allocator on the test's own thread alone
//! (the test harness's threads allocate as they like: its "running for over 60 seconds" notice
//! on a loaded machine was counted once, as 4 allocations).
//!
//! The servos are the in-memory emulator. It stands for hardware on the far side of the wire
//! and allocates as it likes, so its allocations — made inside `MemoryTransport::send`, where it
//! processes the request — are counted apart; everything else (encoding, the bus's attribution
//! and decoding, the hand's checks and conversions, the transport's `receive`) is counted.
#![cfg(feature = "hand")]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use model_o::control_table as ct;
use model_o::emulator::{Emulator, MemoryTransport};
use model_o::{BulkReadEntry, Bus, ModelOHand, ModelOParams, Result, Transport};
use pom_control::Hand;

struct Counting;

thread_local! {
    /// Whether this thread's allocations are counted (the test's thread only).
    static COUNTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Allocations of the client side.
static CLIENT: AtomicUsize = AtomicUsize::new(0);
/// Allocations of the emulated servos.
static SERVOS: AtomicUsize = AtomicUsize::new(0);
/// Set while the emulator processes a request.
static IN_SERVOS: AtomicBool = AtomicBool::new(false);

// SAFETY: every call is forwarded unchanged to the system allocator; only counters are added.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if !COUNTED.try_with(std::cell::Cell::get).unwrap_or(false) {
            // Another thread (the harness's): not the control path.
        } else if IN_SERVOS.load(Ordering::SeqCst) {
            SERVOS.fetch_add(1, Ordering::SeqCst);
        } else {
            CLIENT.fetch_add(1, Ordering::SeqCst);
        }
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

/// The emulator, its processing of each request counted apart.
#[derive(Debug)]
struct Servos(MemoryTransport);

impl Transport for Servos {
    fn send(&mut self, packet: &[u8]) -> Result<()> {
        IN_SERVOS.store(true, Ordering::SeqCst);
        let r = self.0.send(packet);
        IN_SERVOS.store(false, Ordering::SeqCst);
        r
    }
    fn receive(&mut self, buf: &mut [u8], deadline: Instant) -> Result<usize> {
        self.0.receive(buf, deadline)
    }
    fn reply_timeout(&self, reply_bytes: usize) -> Duration {
        self.0.reply_timeout(reply_bytes)
    }
}

fn hand(fast_read: bool) -> ModelOHand<Servos> {
    let bus = Bus::new(Servos(MemoryTransport::new(Emulator::new(&[1, 2, 3, 4]))));
    ModelOParams::new()
        .finger_limits(-1.0, 1.0, 0.1)
        .fast_read(fast_read)
        .connect(bus)
        .unwrap()
}

/// `n` cycles stepping the tendons back and forth; returns the last positions read.
fn cycles(hand: &mut ModelOHand<Servos>, n: usize) -> [f64; 3] {
    let mut a = [0.0; 3];
    for k in 0..n {
        hand.read_actuators(&mut a).unwrap();
        let s = if k % 2 == 0 { 0.02 } else { -0.02 };
        hand.execute(&[s, -s, 0.0]).unwrap();
    }
    a
}

fn client() -> usize {
    CLIENT.load(Ordering::SeqCst)
}

#[test]
fn a_steady_control_cycle_allocates_nothing() {
    COUNTED.with(|c| c.set(true));
    for fast_read in [true, false] {
        let mut hand = hand(fast_read);
        cycles(&mut hand, 1);
        let (before, servos_before, cycles_before) =
            (client(), SERVOS.load(Ordering::SeqCst), hand.stats().cycles);
        let a = cycles(&mut hand, 1000);
        let allocated = client() - before;
        assert_eq!(
            allocated, 0,
            "fast_read {fast_read}: {allocated} allocations in 1000 cycles"
        );
        // The cycles ran: every goal was sent, the positions are real, and the servos worked
        // (their allocations were counted apart, not lost).
        assert_eq!(hand.stats().cycles - cycles_before, 1000);
        assert_eq!(hand.stats().retries, 0);
        assert!(a.iter().all(|x| x.abs() < 0.1), "{a:?}");
        assert!(SERVOS.load(Ordering::SeqCst) > servos_before);
    }

    // The bus's other multi-servo reads, through their callbacks, allocate nothing either.
    let mut hand = hand(true);
    let entries = [1u8, 2, 3, 4].map(|id| BulkReadEntry {
        id,
        address: ct::PRESENT_POSITION.address,
        length: 4,
    });
    let bus = hand.bus_mut();
    let mut ok = 0;
    let read_all = |bus: &mut Bus<Servos>, ok: &mut usize| {
        bus.bulk_read_cb(&entries, |_, r| *ok += usize::from(r.is_ok()))
            .unwrap();
        bus.fast_bulk_read_cb(&entries, |_, r| *ok += usize::from(r.is_ok()))
            .unwrap();
    };
    read_all(bus, &mut ok);
    let before = client();
    for _ in 0..100 {
        read_all(bus, &mut ok);
    }
    assert_eq!(client() - before, 0);
    assert_eq!(ok, 101 * 8);

    // The counter sees allocations: the Vec-returning convenience allocates.
    let before = client();
    let r = bus
        .sync_read(ct::PRESENT_POSITION.address, 4, &[1, 2])
        .unwrap();
    assert!(client() > before && r.iter().all(Result::is_ok));
}
