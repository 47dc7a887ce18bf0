//! `dexmanip servo` end to end against the emulator on a pseudo-terminal: late replies are never
//! taken for the next command's reply, hardware alerts are shown, ID changes are checked, nothing
//! is dropped silently, and bad input exits 2.

use crate::common;

use common::dexmanip;
use model_o::control_table as ct;
use model_o::emulator::{Emulator, Faults, PtyEmulator};

fn text(out: &[u8]) -> String {
    String::from_utf8_lossy(out).into_owned()
}

#[test]
fn a_late_reply_is_never_printed_as_the_next_reads_value() {
    // The probe: `read --item return_delay_time` times out (its reply comes 45 ms late),
    // and the next `read --item operating_mode` printed `Operating Mode = 250` — the late reply.
    let pty = PtyEmulator::spawn(Emulator::new(&[1])).unwrap();
    let port = pty.path().to_owned();
    for round in 0..8 {
        pty.with(|e| {
            *e = e
                .clone()
                .with_faults(Faults::parse("delay=1,delay_ms=45").unwrap(), round);
        });
        let out = dexmanip(&[
            "servo",
            "read",
            "--port",
            &port,
            "--item",
            "return_delay_time",
        ]);
        assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
        pty.with(|e| *e = e.clone().with_faults(Faults::none(), 0));
        let out = dexmanip(&["servo", "read", "--port", &port, "--item", "operating_mode"]);
        let stdout = text(&out.stdout);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        assert_eq!(stdout.trim(), "id 1 Operating Mode = 3", "round {round}");
    }
}

#[test]
fn hardware_alerts_are_shown_and_fail_motion_writes() {
    let pty = PtyEmulator::spawn(Emulator::new(&[1, 2])).unwrap();
    pty.with(|e| e.servo_mut(1).unwrap().trip(ct::hardware_error::OVERLOAD));
    let port = pty.path().to_owned();
    let warning = "warning: id 1: hardware error status 0x20 (overload); torque is off until the servo is rebooted";
    for args in [
        vec!["servo", "ping", "--port", &port],
        vec!["servo", "read", "--port", &port, "--item", "led"],
        vec![
            "servo", "monitor", "--port", &port, "--ids", "1,2", "--count", "1",
        ],
        vec!["servo", "scan", "--port", &port],
    ] {
        let out = dexmanip(&args);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{args:?}: {}",
            text(&out.stderr)
        );
        assert!(
            text(&out.stderr).contains(warning),
            "{args:?}: {}",
            text(&out.stderr)
        );
    }
    // A goal cannot take effect with torque off: exit 1, saying why.
    let out = dexmanip(&[
        "servo",
        "write",
        "--port",
        &port,
        "--item",
        "goal_position",
        "--value",
        "2000",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains(
            "error: the write was stored but cannot take effect: id 1: hardware error status 0x20 (overload)"
        ),
        "{}",
        text(&out.stderr)
    );
    // A servo without an alert says nothing.
    let out = dexmanip(&["servo", "ping", "--port", &port, "--id", "2"]);
    assert_eq!(
        (out.status.code(), text(&out.stderr)),
        (Some(0), String::new())
    );
}

#[test]
fn id_changes_expect_the_new_id_and_refuse_duplicates() {
    let pty = PtyEmulator::spawn(Emulator::new(&[1, 2])).unwrap();
    let port = pty.path().to_owned();
    let out = dexmanip(&[
        "servo", "write", "--port", &port, "--id", "1", "--item", "id", "--value", "5",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert_eq!(text(&out.stdout).trim(), "id 1 ID = 5");
    assert!(pty.with(|e| e.servo(5).is_some()));
    let out = dexmanip(&[
        "servo", "write", "--port", &port, "--id", "5", "--item", "id", "--value", "2",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        text(&out.stderr).trim(),
        "error: id 2 is already taken by a servo (model 1020) on this bus: two servos with one ID cannot be told apart; pass --force to write it anyway"
    );
    assert!(pty.with(|e| e.servo(5).is_some()), "nothing was written");
    // The raw form is checked too.
    let out = dexmanip(&[
        "servo",
        "write",
        "--port",
        &port,
        "--id",
        "5",
        "--address",
        "7",
        "--data",
        "02",
    ]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn scan_counts_unreadable_replies_and_monitor_names_each_servo() {
    // One reply of the broadcast ping has a bad CRC.
    let pty = PtyEmulator::spawn(
        Emulator::new(&[1, 2, 3]).with_faults(Faults::parse("crc=1").unwrap(), 0),
    )
    .unwrap();
    let port = pty.path().to_owned();
    let out = dexmanip(&["servo", "scan", "--port", &port]);
    assert_eq!(out.status.code(), Some(0));
    assert!(
        text(&out.stdout).starts_with("2 servo(s)"),
        "{}",
        text(&out.stdout)
    );
    assert!(
        text(&out.stderr).contains(
            "warning: 1 reply could not be read (bad CRC or cut short): servos may be missing from this list; scan again"
        ),
        "{}",
        text(&out.stderr)
    );
    pty.with(|e| *e = e.clone().with_faults(Faults::none(), 0));
    // An absent first servo: labelled by its own ID, and the others are still read.
    let out = dexmanip(&[
        "servo", "monitor", "--port", &port, "--ids", "7,1", "--count", "1",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let line = text(&out.stdout).lines().nth(1).unwrap().to_owned();
    assert!(line.starts_with("7: (id 7: no reply"), "{line}");
    assert!(line.contains("  1: +3.1416"), "{line}");
    assert!(!line.contains("254"), "{line}");
}

#[test]
fn bad_servo_input_exits_2() {
    let pty = PtyEmulator::spawn(Emulator::new(&[1])).unwrap();
    let port = pty.path().to_owned();
    let file = tempfile::NamedTempFile::new().unwrap();
    let file = file.path().to_str().unwrap().to_owned();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["servo", "ping", "--port", &port, "--id", "253"],
            "--id",
        ),
        (
            vec!["servo", "ping", "--port", &port, "--id", "254"],
            "--id",
        ),
        (
            vec!["servo", "ping", "--port", &port, "--baud", "0"],
            "--baud",
        ),
        (
            vec![
                "servo",
                "ping",
                "--port",
                &port,
                "--latency-ms",
                "18446744073709551615",
            ],
            "--latency-ms",
        ),
        (
            vec!["servo", "ping", "--port", &file],
            "is a regular file, not a serial device; expected a serial device",
        ),
        (
            vec!["servo", "ping", "--port", "/dev/null"],
            "--port /dev/null is a character device but not a terminal",
        ),
        (
            vec!["servo", "ping", "--port", "/nonexistent/tty"],
            "--port /nonexistent/tty: no such device",
        ),
        (
            vec!["servo", "monitor", "--port", &port, "--ids", "1,1"],
            "names id 1 twice",
        ),
        (
            vec!["servo", "monitor", "--port", &port, "--count", "0"],
            "--count",
        ),
        (
            vec!["servo", "read", "--port", &port, "--length", "4"],
            "--address",
        ),
        (
            vec!["servo", "emulate", "--duration-s", "NaN"],
            "--duration-s NaN",
        ),
        (
            vec!["servo", "emulate", "--duration-s", "-1"],
            "--duration-s -1",
        ),
        (
            vec!["servo", "emulate", "--faults", "all=2"],
            "must be in 0..=1",
        ),
    ];
    for (args, says) in cases {
        let out = dexmanip(&args);
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
    }
}
