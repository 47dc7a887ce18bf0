//! The serial transport against the emulator over a real pseudo-terminal.

use std::time::Duration;

use model_o::control_table as ct;
use model_o::emulator::{Emulator, PtyEmulator};
use model_o::{Bus, Error, SerialConfig, SerialTransport, SyncWriteEntry};

fn open(pty: &PtyEmulator) -> Bus<SerialTransport> {
    let config = SerialConfig::new(1_000_000)
        .latency(Duration::from_millis(1))
        .return_delay(Duration::ZERO)
        .margin(Duration::from_millis(500));
    Bus::new(SerialTransport::open(pty.path(), config).expect("serialport 4.10 opens a pty slave"))
}

#[test]
fn serial_transport_talks_to_the_emulator_over_a_pty() {
    let pty = PtyEmulator::spawn(Emulator::new(&[1, 2, 3, 4])).unwrap();
    let mut bus = open(&pty);
    for id in 1..=4 {
        assert_eq!(bus.ping(id).unwrap().model, ct::XM430_W350_MODEL);
    }
    assert_eq!(bus.broadcast_ping().unwrap().len(), 4);
    assert!(matches!(bus.ping(9), Err(Error::Timeout { id: 9, .. })));
    for id in 1..=4 {
        bus.write_item(id, &ct::RETURN_DELAY_TIME, 0).unwrap();
        bus.write_item(id, &ct::TORQUE_ENABLE, 1).unwrap();
    }
    let goals: Vec<[u8; 4]> = (0..4i32).map(|i| (1000 + 100 * i).to_le_bytes()).collect();
    let entries: Vec<SyncWriteEntry<&[u8]>> = (0..4)
        .map(|i| SyncWriteEntry::new(i as u8 + 1, &goals[i][..]))
        .collect();
    bus.sync_write(ct::GOAL_POSITION.address, 4, &entries)
        .unwrap();
    let r = bus
        .fast_sync_read(ct::GOAL_POSITION.address, 4, &[1, 2, 3, 4])
        .unwrap();
    for (i, r) in r.iter().enumerate() {
        assert_eq!(r.as_deref().unwrap(), &goals[i][..]);
    }
    let emu = pty.stop();
    assert_eq!(emu.servo(3).unwrap().get(&ct::GOAL_POSITION), 1200);
}

#[test]
fn echo_suppression_and_late_replies_over_a_pty() {
    // A half-duplex adapter echoes every instruction: with echo suppression the echo is read back
    // and dropped by the transport; without it the bus skips the echoed instruction packet.
    let faults = model_o::emulator::Faults::parse("echo=1").unwrap();
    let pty = PtyEmulator::spawn(Emulator::new(&[1, 2]).with_faults(faults, 1)).unwrap();
    for echo in [true, false] {
        let config = SerialConfig::new(1_000_000)
            .latency(Duration::from_millis(1))
            .margin(Duration::from_millis(500))
            .echo(echo);
        let mut bus = Bus::new(SerialTransport::open(pty.path(), config).unwrap());
        for _ in 0..5 {
            assert_eq!(bus.ping(2).unwrap().id, 2);
            let r = bus
                .fast_sync_read(ct::PRESENT_POSITION.address, 4, &[1, 2])
                .unwrap();
            assert!(r.iter().all(Result::is_ok));
        }
        // Without suppression: 10 echoes, and the echo of the one resynchronising ping sent
        // before the first fast read of a fresh bus.
        assert_eq!(bus.stats().fences, 1);
        assert_eq!(
            bus.stats().ignored,
            if echo { 0 } else { 11 },
            "echo suppression {echo}"
        );
    }
    // A reply later than the deadline (300 ms against a ~7 ms timeout) is a timeout, and is
    // flushed before the next transaction. The margins are wide so a loaded machine cannot turn
    // either outcome around.
    pty.with(|e| {
        *e = e.clone().with_faults(
            model_o::emulator::Faults::parse("delay=1,delay_ms=300").unwrap(),
            2,
        );
    });
    let config = SerialConfig::new(1_000_000)
        .latency(Duration::from_millis(1))
        .margin(Duration::from_millis(5));
    let mut bus = Bus::new(SerialTransport::open(pty.path(), config).unwrap());
    assert!(matches!(bus.ping(1), Err(Error::Timeout { id: 1, .. })));
    pty.with(|e| *e = e.clone().with_faults(model_o::emulator::Faults::none(), 0));
    std::thread::sleep(Duration::from_millis(400));
    assert_eq!(bus.read_item(2, &ct::MODEL_NUMBER).unwrap(), 1020);
    assert_eq!(
        bus.stats().ignored,
        0,
        "the late ping reply was flushed, not decoded"
    );
}

#[test]
fn a_port_that_goes_away_says_so() {
    let pty = PtyEmulator::spawn(Emulator::new(&[1])).unwrap();
    let path = pty.path().to_owned();
    let mut bus = open(&pty);
    assert_eq!(bus.ping(1).unwrap().id, 1);
    drop(pty);
    let err = bus.ping(1).unwrap_err();
    assert!(
        matches!(&err, Error::PortGone { device, .. } if *device == path),
        "{err:?}"
    );
    assert!(
        err.to_string().starts_with(&format!(
            "serial port {path} is gone (unplugged, or the emulator serving it stopped)"
        )),
        "{err}"
    );
}

/// The Model O over a pty with a digital twin alongside: while the hand runs its cycle, another
/// thread reads the shafts and presses a load on one; then the emulator vanishes mid-run and
/// every call of the hand fails promptly with a typed error instead of hanging or returning a
/// stale position.
#[cfg(feature = "hand")]
#[test]
fn a_hand_whose_emulator_vanishes_mid_run_fails_promptly() {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::time::Instant;

    use model_o::ModelOParams;
    use model_o::emulator::{Load, LoadDirection};
    use pom_control::Hand;

    let pty = PtyEmulator::spawn(Emulator::new(&[1, 2, 3, 4])).unwrap();
    let mut hand = ModelOParams::new()
        .finger_limits(0.0, 1.0, 0.05)
        .current_based(0.5)
        .connect(open(&pty))
        .unwrap();
    let running = AtomicBool::new(true);
    let mut a = [0.0; 3];
    std::thread::scope(|scope| {
        let twin = scope.spawn(|| {
            let mut seen = 0;
            while running.load(Ordering::Relaxed) {
                let shaft = pty.with(|e| e.servo(1).map(|s| s.position()));
                assert!(shaft.is_some_and(f64::is_finite));
                seen += 1;
                pty.with(|e| {
                    let load = Load::new(2100.0, 0.002, LoadDirection::Increasing).unwrap();
                    e.servo_mut(1).unwrap().set_load(Some(load));
                });
                std::thread::sleep(Duration::from_millis(1));
            }
            seen
        });
        for _ in 0..40 {
            hand.read_actuators(&mut a).unwrap();
            let step = a.map(|x| (0.5 - x).clamp(-0.05, 0.05));
            hand.execute(&step).unwrap();
            std::thread::sleep(Duration::from_millis(2));
        }
        running.store(false, Ordering::Relaxed);
        assert!(twin.join().unwrap() > 0);
    });
    // The load reached the servo through the bus: tendon 1 carries current.
    std::thread::sleep(Duration::from_millis(300));
    let currents = hand.present_currents().unwrap();
    assert!(
        currents[0] > 0.1 && currents[1].abs() < 1e-9,
        "{currents:?}"
    );

    pty.vanish();
    assert!(!pty.is_running());
    let gone = |e: &Error| matches!(e, Error::PortGone { .. });
    let t = Instant::now();
    let mut b = [f64::NAN; 3];
    let err = hand.read_actuators(&mut b).unwrap_err();
    assert!(gone(&err), "{err:?}");
    assert!(
        b.iter().all(|x| x.is_nan()),
        "no position was written: {b:?}"
    );
    let err = hand.execute(&[0.0; 3]).unwrap_err();
    assert!(gone(&err), "{err:?}");
    let err = hand.present_currents().unwrap_err();
    assert!(gone(&err), "{err:?}");
    let err = hand.shutdown().unwrap_err();
    assert!(gone(&err), "{err:?}");
    // Four failing calls well inside one reply timeout each (500 ms margin here).
    assert!(
        t.elapsed() < Duration::from_millis(400),
        "{:?}",
        t.elapsed()
    );
    // The twin can still inspect the final state.
    assert!(pty.with(|e| e.servo(1).unwrap().get(&ct::GOAL_CURRENT)) > 0);
    drop(hand); // nothing is written after shutdown, and nothing hangs
}

/// The emulator's thread held off for 300 ms (as a loaded machine's scheduler may hold it): on
/// a plain serial transport with a few milliseconds' timeout the reply is lost; on the pty's own
/// transport, which waits on the emulator's time, it is not, while a reply the emulator really
/// drops is still a timeout at the deadline.
#[test]
fn the_ptys_transport_waits_on_the_emulators_time_not_the_schedulers() {
    use std::time::Instant;

    let pty = PtyEmulator::spawn(Emulator::new(&[1, 2])).unwrap();
    let config = SerialConfig::new(1_000_000)
        .latency(Duration::from_millis(1))
        .return_delay(Duration::ZERO);
    // Holds the emulator's lock (its thread cannot serve meanwhile): says when it has it, and
    // lets go when `until` says so or, without `until`, after 300 ms; returns the instant just
    // before it let go. Sequenced by channels, not by sleeps, so that a loaded scheduler cannot
    // reorder it.
    let stall = |pty: &PtyEmulator,
                 held: std::sync::mpsc::Sender<()>,
                 until: Option<std::sync::mpsc::Receiver<()>>| {
        pty.with(|_| {
            held.send(()).unwrap();
            match until {
                Some(rx) => rx.recv().unwrap(),
                None => std::thread::sleep(Duration::from_millis(300)),
            }
            Instant::now()
        })
    };
    let mut plain = Bus::new(SerialTransport::open(pty.path(), config).unwrap());
    std::thread::scope(|s| {
        let (held, is_held) = std::sync::mpsc::channel();
        let (release, until) = std::sync::mpsc::channel();
        s.spawn(|| stall(&pty, held, Some(until)));
        is_held.recv().unwrap();
        let reply = plain.ping(1);
        release.send(()).unwrap();
        assert!(
            matches!(reply, Err(Error::Timeout { id: 1, .. })),
            "the plain transport's few milliseconds run out while the emulator is held: {reply:?}"
        );
    });
    drop(plain);
    std::thread::sleep(Duration::from_millis(100));

    let mut bus = Bus::new(pty.transport(config).unwrap());
    assert_eq!(bus.ping(1).unwrap().id, 1);
    std::thread::scope(|s| {
        let (held, is_held) = std::sync::mpsc::channel();
        let staller = s.spawn(|| stall(&pty, held, None));
        is_held.recv().unwrap();
        assert_eq!(
            bus.ping(2).unwrap().id,
            2,
            "the reply came when the emulator did"
        );
        let replied = Instant::now();
        let released = staller.join().unwrap();
        assert!(
            replied >= released,
            "the reply came {:?} before the emulator was let go",
            released - replied
        );
    });
    assert_eq!(bus.transport().stalls(), 0);
    // A servo that is not there: a timeout, found as soon as the emulator has had the ping.
    let t = Instant::now();
    assert!(matches!(bus.ping(7), Err(Error::Timeout { id: 7, .. })));
    assert!(
        t.elapsed() < model_o::emulator::PTY_STALL_LIMIT,
        "{:?}",
        t.elapsed()
    );
    // Injected drops and late replies are timeouts at the deadline, as on a real bus, and a late
    // reply is flushed before the next transaction.
    for spec in ["drop=1", "delay=1,delay_ms=200"] {
        pty.with(|e| e.set_faults(model_o::emulator::Faults::parse(spec).unwrap(), 1));
        assert!(
            matches!(bus.ping(1), Err(Error::Timeout { id: 1, .. })),
            "{spec}"
        );
        pty.with(|e| e.set_faults(model_o::emulator::Faults::none(), 0));
        assert_eq!(bus.read_item(2, &ct::MODEL_NUMBER).unwrap(), 1020, "{spec}");
    }
    assert_eq!(
        bus.stats().ignored,
        0,
        "nothing late was decoded as a reply"
    );
    assert_eq!(bus.transport().stalls(), 0);
    // Echo suppression is a half-duplex adapter's: refused on a pseudo-terminal.
    assert!(matches!(
        pty.transport(config.echo(true)),
        Err(Error::InvalidConfig { .. })
    ));
}

/// A wait past [`PTY_STALL_LIMIT`] (on a loaded machine the emulator's thread was found blocked
/// in its read for seconds, once 18.7 s, 2026-12-20, while the kernel worker that moves a
/// pseudo-terminal's bytes stood runnable but unrun) is a timeout, and leaves the transport in step
/// with the emulator: the request the emulator had not taken up still counts as sent, so the
/// transactions after it wait on the emulator's time as before. (Taking the counts afresh from
/// the emulator's, as the transport once did, left them a request apart for the rest of the run:
/// each request then counted as taken up the moment it was sent, and any later delay of the
/// emulator's thread was a timeout at the deadline; a twin's forming failed with "no reply
/// within 6760 µs (0 bytes received)".)
///
/// [`PTY_STALL_LIMIT`]: model_o::emulator::PTY_STALL_LIMIT
#[test]
fn a_stall_past_the_limit_leaves_the_pty_transport_in_step() {
    use model_o::emulator::PTY_STALL_LIMIT;
    use std::sync::mpsc::channel;
    use std::time::Instant;

    let pty = PtyEmulator::spawn(Emulator::new(&[1, 2])).unwrap();
    let config = SerialConfig::new(1_000_000)
        .latency(Duration::from_millis(1))
        .return_delay(Duration::ZERO);
    let mut bus = Bus::new(pty.transport(config).unwrap());
    let read = |bus: &mut Bus<model_o::emulator::PtyTransport>, ids: &[u8]| {
        bus.sync_read(ct::PRESENT_POSITION.address, 4, ids).unwrap()
    };
    assert!(read(&mut bus, &[1, 2]).iter().all(Result::is_ok));
    let transactions = || pty.with(|e| e.fault_counts().transactions);
    let before = transactions();

    // The emulator held past the hang guard (its thread has the request, or has not read it
    // yet: either way it has not answered): a timeout for every servo, then let go.
    std::thread::scope(|s| {
        let (held, is_held) = channel();
        let (release, until) = channel::<()>();
        let pty = &pty;
        s.spawn(move || {
            pty.with(|_| {
                held.send(()).unwrap();
                until.recv().unwrap();
            });
        });
        is_held.recv().unwrap();
        let t = Instant::now();
        let stalled = read(&mut bus, &[1, 2]);
        release.send(()).unwrap();
        assert!(t.elapsed() >= PTY_STALL_LIMIT, "{:?}", t.elapsed());
        assert!(
            stalled
                .iter()
                .all(|r| matches!(r, Err(Error::Timeout { .. }))),
            "{stalled:?}"
        );
    });
    assert_eq!(bus.transport().stalls(), 1);
    // The emulator answers the stalled request once let go (a late reply).
    while transactions() == before {
        std::thread::sleep(Duration::from_millis(1));
    }
    // The bus resynchronises the servos that timed out (a fence each) before it reads them.
    let replies = read(&mut bus, &[1, 2]);
    assert!(replies.iter().all(Result::is_ok), "{replies:?}");

    // Held again, for less than the hang guard: the transport waits for it.
    std::thread::scope(|s| {
        let (held, is_held) = channel();
        let pty = &pty;
        let staller = s.spawn(move || {
            pty.with(|_| {
                held.send(()).unwrap();
                std::thread::sleep(Duration::from_millis(300));
                Instant::now()
            })
        });
        is_held.recv().unwrap();
        let replies = read(&mut bus, &[1, 2]);
        let replied = Instant::now();
        let released = staller.join().unwrap();
        assert!(
            replies.iter().all(Result::is_ok),
            "the replies come when the emulator does: {replies:?}"
        );
        assert!(replied >= released);
    });
    assert_eq!(bus.transport().stalls(), 1);
    // A servo that is not there is still a timeout as soon as the emulator has had the request.
    let t = Instant::now();
    let replies = read(&mut bus, &[1, 3]);
    assert!(replies[0].is_ok(), "{replies:?}");
    assert!(matches!(replies[1], Err(Error::Timeout { id: 3, .. })));
    assert!(t.elapsed() < PTY_STALL_LIMIT, "{:?}", t.elapsed());
    assert_eq!(bus.transport().stalls(), 1);
}
