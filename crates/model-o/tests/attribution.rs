//! Reply attribution under faults: thousands of mixed reads and writes, with late (delayed),
//! echoed, cut and garbled replies, and every value the bus returns is the emulator's register
//! at that moment — zero wrong values.
//!
//! The in-memory emulator delivers a delayed reply at the worst moment: after the next request
//! is sent, ahead of that request's own reply. Several items of the same size hold different
//! values, so a late reply taken for the next request's reply would be caught.

use std::time::Duration;

use model_o::control_table::{self as ct, Item};
use model_o::emulator::{Emulator, Faults, MemoryTransport, PtyEmulator};
use model_o::{BulkReadEntry, Bus, Error, SerialConfig, SerialTransport, Transport};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const IDS: [u8; 3] = [1, 2, 3];

/// RAM and EEPROM items a client reads; same-size items hold different values.
fn items() -> [&'static Item; 10] {
    [
        &ct::RETURN_DELAY_TIME,
        &ct::OPERATING_MODE,
        &ct::STATUS_RETURN_LEVEL,
        &ct::LED,
        &ct::POSITION_P_GAIN,
        &ct::POSITION_I_GAIN,
        &ct::VELOCITY_LIMIT,
        &ct::PROFILE_VELOCITY,
        &ct::PROFILE_ACCELERATION,
        &ct::GOAL_POSITION,
    ]
}

/// RAM items the test writes (torque stays off, so nothing moves on its own).
fn writable() -> [(&'static Item, i64, i64); 5] {
    [
        (&ct::LED, 0, 1),
        (&ct::POSITION_P_GAIN, 0, 16383),
        (&ct::PROFILE_VELOCITY, 0, 32767),
        (&ct::PROFILE_ACCELERATION, 0, 32767),
        (&ct::GOAL_POSITION, 0, 4095),
    ]
}

fn emulator() -> Emulator {
    let mut emu = Emulator::new(&IDS);
    for &id in &IDS {
        let s = emu.servo_mut(id).unwrap();
        s.set_item(&ct::RETURN_DELAY_TIME, 10 + i64::from(id));
        s.set_item(&ct::POSITION_I_GAIN, 100 + i64::from(id));
        s.set_item(&ct::VELOCITY_LIMIT, 200 + i64::from(id));
    }
    emu
}

fn register<T: Transport>(
    bus: &Bus<T>,
    id: u8,
    item: &Item,
    emu: impl Fn(&Bus<T>) -> Emulator,
) -> i64 {
    emu(bus).servo(id).unwrap().get(item)
}

#[derive(Debug, Default)]
struct Tally {
    values: usize,
    errors: usize,
    wrong: Vec<String>,
}

/// Runs `n` random operations; checks every value returned against the emulator's registers.
fn run<T: Transport>(
    bus: &mut Bus<T>,
    n: usize,
    seed: u64,
    emu: impl Fn(&Bus<T>) -> Emulator + Copy,
) -> Tally {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let items = items();
    let writable = writable();
    let mut t = Tally::default();
    let check = |t: &mut Tally, bus: &Bus<T>, id: u8, item: &Item, got: i64, what: &str| {
        t.values += 1;
        let want = register(bus, id, item, emu);
        if got != want {
            t.wrong.push(format!(
                "{what}: id {id} {} = {got}, register {want}",
                item.name
            ));
        }
    };
    for _ in 0..n {
        let id = IDS[rng.random_range(0..IDS.len())];
        match rng.random_range(0..10) {
            0..=3 => {
                let item = items[rng.random_range(0..items.len())];
                match bus.read_item(id, item) {
                    Ok(v) => check(&mut t, bus, id, item, v, "read"),
                    Err(e) => {
                        assert!(e.is_communication(), "{e:?}");
                        t.errors += 1;
                    }
                }
            }
            4..=6 => {
                let (item, lo, hi) = writable[rng.random_range(0..writable.len())];
                let v = rng.random_range(lo..=hi);
                match bus.write_item(id, item, v) {
                    // An acknowledged write has taken effect.
                    Ok(()) => check(&mut t, bus, id, item, v, "write"),
                    Err(e) => {
                        assert!(e.is_communication(), "{e:?}");
                        t.errors += 1;
                    }
                }
            }
            7 => {
                let item = items[rng.random_range(0..items.len())];
                let r = bus
                    .sync_read(item.address, u16::from(item.size), &IDS)
                    .unwrap();
                for (&id, r) in IDS.iter().zip(r) {
                    match r.and_then(|d| item.decode(&d)) {
                        Ok(v) => check(&mut t, bus, id, item, v, "sync read"),
                        Err(e) => {
                            assert!(e.is_communication(), "{e:?}");
                            t.errors += 1;
                        }
                    }
                }
            }
            8 => {
                let item = items[rng.random_range(0..items.len())];
                let r = bus
                    .fast_sync_read(item.address, u16::from(item.size), &IDS)
                    .unwrap();
                for (&id, r) in IDS.iter().zip(r) {
                    match r.and_then(|d| item.decode(&d)) {
                        Ok(v) => check(&mut t, bus, id, item, v, "fast sync read"),
                        Err(e) => {
                            assert!(e.is_communication(), "{e:?}");
                            t.errors += 1;
                        }
                    }
                }
            }
            _ => {
                let chosen: Vec<&Item> = IDS
                    .iter()
                    .map(|_| items[rng.random_range(0..items.len())])
                    .collect();
                let entries: Vec<BulkReadEntry> = IDS
                    .iter()
                    .zip(&chosen)
                    .map(|(&id, it)| BulkReadEntry {
                        id,
                        address: it.address,
                        length: u16::from(it.size),
                    })
                    .collect();
                let fast = rng.random_bool(0.5);
                let r = if fast {
                    bus.fast_bulk_read(&entries).unwrap()
                } else {
                    bus.bulk_read(&entries).unwrap()
                };
                for ((&id, it), r) in IDS.iter().zip(&chosen).zip(r) {
                    match r.and_then(|d| it.decode(&d)) {
                        Ok(v) => check(&mut t, bus, id, it, v, "bulk read"),
                        Err(e) => {
                            assert!(e.is_communication(), "{e:?}");
                            t.errors += 1;
                        }
                    }
                }
            }
        }
    }
    t
}

#[test]
fn no_wrong_value_in_thousands_of_faulted_transactions() {
    let faults =
        Faults::parse("delay=0.12,echo=0.05,partial=0.06,garbage=0.06,crc=0.03,drop=0.03").unwrap();
    let mut bus = Bus::new(MemoryTransport::new(emulator().with_faults(faults, 11)));
    let t = run(&mut bus, 6000, 5, |b| b.transport().emulator().clone());
    let counts = bus.transport().emulator().fault_counts();
    eprintln!("{t:?} {:?} {counts:?}", bus.stats());
    assert!(
        t.wrong.is_empty(),
        "{} wrong values: {:#?}",
        t.wrong.len(),
        &t.wrong[..t.wrong.len().min(20)]
    );
    assert!(
        counts.of(model_o::emulator::FaultKind::Delay) > 500,
        "{counts:?}"
    );
    // Most operations still returned their value (a third of the transactions are faulted and
    // an operation is up to four transactions).
    assert!(t.values > 2 * t.errors, "{t:?}");
    assert!(bus.stats().fences > 0);
}

#[test]
fn a_late_reply_is_never_the_next_reply() {
    // The probe: every reply is late once, then the line is clean. The read of Operating
    // Mode must not return the late Return Delay Time (both are one byte).
    let faults = Faults::parse("delay=1").unwrap();
    let mut bus = Bus::new(MemoryTransport::new(emulator().with_faults(faults, 1)));
    assert!(matches!(
        bus.read_item(1, &ct::RETURN_DELAY_TIME),
        Err(Error::Timeout { id: 1, .. })
    ));
    let emu = bus.transport_mut().emulator_mut();
    *emu = emu.clone().with_faults(Faults::none(), 0);
    assert_eq!(bus.read_item(1, &ct::OPERATING_MODE), Ok(3));
    assert_eq!(bus.read_item(1, &ct::RETURN_DELAY_TIME), Ok(11));
    assert!(
        bus.stats().ignored > 0,
        "the late reply was seen and dropped"
    );
}

#[test]
fn unattributable_requests_are_refused_not_guessed() {
    // Every reply late, always: nothing can be attributed, so nothing is returned as data.
    let faults = Faults::parse("delay=1").unwrap();
    let mut bus = Bus::new(MemoryTransport::new(emulator().with_faults(faults, 1)));
    for k in 0..50 {
        let r = bus.read_item(2, &ct::OPERATING_MODE);
        assert!(
            matches!(
                r,
                Err(Error::Timeout { .. } | Error::Unattributed { id: 2, .. })
            ),
            "{k}: {r:?}"
        );
        let r = bus.write_item(2, &ct::LED, k % 2);
        assert!(
            matches!(
                r,
                Err(Error::Timeout { .. } | Error::Unattributed { id: 2, .. })
            ),
            "{k}: {r:?}"
        );
    }
}

#[test]
fn no_wrong_value_over_a_pty_with_late_replies() {
    // The same check end to end: the serial transport on a pseudo-terminal, replies 20 ms late
    // against a ~3 ms timeout. Real time, so fewer operations.
    let faults =
        Faults::parse("delay=0.15,delay_ms=20,echo=0.05,partial=0.05,garbage=0.05").unwrap();
    let pty = PtyEmulator::spawn(emulator().with_faults(faults, 3)).unwrap();
    let config = SerialConfig::new(1_000_000)
        .latency(Duration::from_millis(1))
        .return_delay(Duration::ZERO)
        .margin(Duration::from_millis(1));
    let mut bus = Bus::new(SerialTransport::open(pty.path(), config).unwrap());
    // The register is read after the call returns; the emulator thread is idle then (one
    // transaction at a time), and torque is off, so nothing changes between.
    let t = run_pty(&mut bus, 400, 9, &pty);
    eprintln!("{t:?} {:?}", bus.stats());
    assert!(
        t.wrong.is_empty(),
        "{} wrong values: {:#?}",
        t.wrong.len(),
        &t.wrong[..t.wrong.len().min(20)]
    );
    assert!(t.values > 200, "{t:?}");
}

fn run_pty(bus: &mut Bus<SerialTransport>, n: usize, seed: u64, pty: &PtyEmulator) -> Tally {
    // The closure must be `Copy`: capture a plain reference.
    run(bus, n, seed, |_| pty.with(|e| e.clone()))
}
