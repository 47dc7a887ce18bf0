//! Every subcommand with a closed stdout (as after `| head -0`) exits quietly with status 141,
//! never a panic; with a full stdout (`> /dev/full`) it reports the error and exits 1.

use std::process::{Command, Stdio};

use model_o::emulator::{Emulator, PtyEmulator};

use crate::common;

use common::{fixtures, s};

const BIN: &str = env!("CARGO_BIN_EXE_dexmanip");

/// The write end of a pipe whose read end is already closed: every write to it is EPIPE.
fn closed_pipe() -> Stdio {
    let mut reader = Command::new("true")
        .stdin(Stdio::piped())
        .spawn()
        .expect("`true` runs");
    let writer = reader.stdin.take().expect("piped stdin");
    reader.wait().expect("`true` exits");
    Stdio::from(writer)
}

fn run(args: &[&str], stdout: Stdio) -> (Option<i32>, String) {
    let out = Command::new(BIN)
        .args(args)
        .stdout(stdout)
        .stderr(Stdio::piped())
        .output()
        .expect("the binary runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn every_subcommand_survives_a_closed_or_full_stdout() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (pairs, map, csv, model) = (
        d.join("pairs.bin"),
        d.join("map.bin"),
        d.join("t.csv"),
        d.join("f.bin"),
    );
    fixtures(d);
    let pty = PtyEmulator::spawn(Emulator::new(&[1, 2])).unwrap();
    let port = pty.path().to_owned();
    let fresh = |name: &str| s(&d.join(name)).to_owned();
    let commands: Vec<Vec<String>> = [
        vec!["grasp", "--contacts", "0,0,0.1; 0.06,0,0.1; 0.03,-0.05,0.1"],
        vec![
            "grasp",
            "--contacts",
            "0,0,0.1; 0.06,0,0.1; 0.03,-0.05,0.1",
            "--json",
        ],
        vec![
            "collect",
            "--pairs",
            "40",
            "--triangles",
            "2",
            "--quiet",
            "--out",
            &fresh("c.bin"),
        ],
        vec![
            "train",
            s(&pairs),
            "--out",
            &fresh("m2.bin"),
            "--trees",
            "2",
            "--depth",
            "4",
            "--cv",
            "2",
        ],
        vec!["eval", "table1", "--map", s(&map), "--waypoints", "1"],
        vec!["eval", "robustness", "--map", s(&map), "--waypoints", "1"],
        vec!["eval", "contact-change", "--map", s(&map)],
        vec![
            "eval",
            "steps",
            "--controller",
            "model",
            "--waypoints",
            "1",
            "--iterations",
            "1",
            "--requests-mm",
            "1",
        ],
        vec![
            "workspace",
            "--object",
            "1",
            "--waypoints",
            "2",
            "--spacing-mm",
            "5",
        ],
        // It prints its header before the work, so both runs end at once.
        vec![
            "eval",
            "sensitivity",
            "--waypoints",
            "1",
            "--pairs",
            "58",
            "--trees",
            "1",
        ],
        vec!["write", "I", "--controller", "model"],
        vec![
            "forest",
            "fit",
            "--csv",
            s(&csv),
            "--targets",
            "y",
            "--trees",
            "2",
            "--out",
            &fresh("f2.bin"),
        ],
        vec![
            "forest",
            "predict",
            s(&model),
            "--csv",
            s(&csv),
            "--out",
            &fresh("p.csv"),
        ],
        vec!["forest", "info", s(&model)],
        vec![
            "demo",
            "--quick",
            "--quiet",
            "--pairs",
            "60",
            "--triangles",
            "3",
            "--trees",
            "2",
            "--folds",
            "0",
            "--waypoints",
            "1",
            "--out",
            &fresh("demo"),
        ],
        vec!["servo", "scan", "--port", &port],
        vec!["servo", "ping", "--port", &port],
        vec!["servo", "read", "--port", &port],
        vec![
            "servo", "write", "--port", &port, "--item", "led", "--value", "1",
        ],
        vec![
            "servo",
            "monitor",
            "--port",
            &port,
            "--ids",
            "1,2",
            "--period-ms",
            "1",
        ],
        vec!["servo", "emulate", "--duration-s", "5"],
        vec!["--help"],
        vec!["--version"],
    ]
    .iter()
    .map(|c| c.iter().map(|a| (*a).to_owned()).collect())
    .collect();
    // The commands are independent processes: they run on a few threads at once (the ones on
    // the emulator's port one after another, on one thread, as one bus has one master).
    let (on_bus, others): (Vec<_>, Vec<_>) = commands.iter().partition(|c| c.contains(&port));
    let next = std::sync::atomic::AtomicUsize::new(0);
    std::thread::scope(|scope| {
        scope.spawn(|| on_bus.iter().for_each(|c| check(c)));
        for _ in 0..3 {
            scope.spawn(|| {
                while let Some(c) =
                    others.get(next.fetch_add(1, std::sync::atomic::Ordering::Relaxed))
                {
                    check(c);
                }
            });
        }
    });
}

/// One command with a closed stdout, then (but for clap's own `--help` and `--version`) with a
/// full one.
fn check(args: &[String]) {
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, stderr) = run(&args, closed_pipe());
    assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    // `--help` and `--version` are clap's own: they exit 0 on a closed pipe.
    let quiet = if args[0].starts_with("--") { 0 } else { 141 };
    assert_eq!(code, Some(quiet), "{args:?} with a closed stdout: {stderr}");
    assert!(!stderr.contains("error"), "{args:?}: {stderr}");
    if args[0].starts_with("--") {
        return;
    }
    let full = std::fs::File::options()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let (code, stderr) = run(&args, Stdio::from(full));
    assert_eq!(code, Some(1), "{args:?} to /dev/full: {stderr}");
    assert!(
        stderr.contains("error: writing to stdout: No space left on device"),
        "{args:?}: {stderr}"
    );
}
