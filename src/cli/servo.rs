//! `dexmanip servo`: talk to Dynamixel Protocol 2.0 servos (scan, ping, read, write, monitor) and
//! serve an emulated bus of XM430-W350s on a pseudo-terminal (emulate).

use std::time::{Duration, Instant};

use model_o::control_table::{self as ct, units};
use model_o::emulator::{Emulator, Faults, PtyEmulator};
use model_o::{Bus, SerialConfig, SerialTransport};

/// The largest adapter latency accepted, ms: an FTDI latency timer goes up to 255 ms.
const MAX_LATENCY_MS: u64 = 1000;

use super::CliError;

/// Arguments of `dexmanip servo`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// What to do.
    #[command(subcommand)]
    pub command: ServoCommand,
}

/// The `servo` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum ServoCommand {
    /// List every servo that answers a broadcast ping.
    Scan(PortArgs),
    /// Ping one servo: model number and firmware.
    Ping(IdArgs),
    /// Read a control-table item (by name) or a raw address range.
    Read(ReadArgs),
    /// Write a control-table item (by name, checked) or raw bytes.
    Write(WriteArgs),
    /// Show present positions live.
    Monitor(MonitorArgs),
    /// Serve emulated XM430-W350s on a pseudo-terminal; prints its path and serves until stopped.
    Emulate(EmulateArgs),
}

/// The serial port.
#[derive(Debug, Clone, clap::Args)]
pub struct PortArgs {
    /// Serial device, e.g. /dev/ttyUSB0 (a U2D2) or the path `servo emulate` printed.
    #[arg(long)]
    pub port: String,
    /// Baud rate, bit/s.
    #[arg(long, default_value_t = 1_000_000, value_parser = clap::value_parser!(u32).range(1..))]
    pub baud: u32,
    /// Adapter latency to allow for, ms, 0..=1000 (16 for an FTDI at its default latency timer;
    /// set to 1 automatically when the timer can be lowered).
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u64).range(0..=MAX_LATENCY_MS))]
    pub latency_ms: u64,
    /// The adapter echoes what it sends (half-duplex without direction control).
    #[arg(long)]
    pub echo: bool,
}

/// A port and one servo.
#[derive(Debug, Clone, clap::Args)]
pub struct IdArgs {
    /// The port.
    #[command(flatten)]
    pub port: PortArgs,
    /// Servo ID, 0..=252.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(0..=252))]
    pub id: u8,
}

/// `servo read`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReadArgs {
    /// Port and servo.
    #[command(flatten)]
    pub target: IdArgs,
    /// Item name, e.g. present_position (default), or use --address and --length.
    #[arg(long)]
    pub item: Option<String>,
    /// Raw start address.
    #[arg(long, requires = "length", conflicts_with = "item")]
    pub address: Option<u16>,
    /// Raw byte count (with --address).
    #[arg(long, requires = "address", value_parser = clap::value_parser!(u16).range(1..=147))]
    pub length: Option<u16>,
}

/// `servo write`.
#[derive(Debug, Clone, clap::Args)]
pub struct WriteArgs {
    /// Port and servo.
    #[command(flatten)]
    pub target: IdArgs,
    /// Item name, e.g. goal_position; --value is its raw value, checked against its range.
    #[arg(long, requires = "value")]
    pub item: Option<String>,
    /// Raw value for --item.
    #[arg(long, allow_hyphen_values = true)]
    pub value: Option<i64>,
    /// Raw start address (with --data).
    #[arg(long, requires = "data", conflicts_with = "item")]
    pub address: Option<u16>,
    /// Raw bytes in hex, e.g. "00 08 00 00".
    #[arg(long)]
    pub data: Option<String>,
    /// Write the ID even when a servo already answers at the new ID (leaves two servos with one
    /// ID: only for separating them by hand afterwards).
    #[arg(long)]
    pub force: bool,
}

/// `servo monitor`.
#[derive(Debug, Clone, clap::Args)]
pub struct MonitorArgs {
    /// The port.
    #[command(flatten)]
    pub port: PortArgs,
    /// Servo IDs, comma-separated.
    #[arg(long, default_value = "1,2,3,4")]
    pub ids: String,
    /// Time between reads, ms (at most 3,600,000).
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(0..=3_600_000))]
    pub period_ms: u64,
    /// Stop after this many reads, at least 1 (default: run until interrupted).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub count: Option<u64>,
}

/// `servo emulate`.
#[derive(Debug, Clone, clap::Args)]
pub struct EmulateArgs {
    /// Number of servos (IDs 1..=N).
    #[arg(long, default_value_t = 4)]
    pub servos: u8,
    /// Nominal baud rate (a pseudo-terminal runs at memory speed whatever it is set to).
    #[arg(long, default_value_t = 1_000_000)]
    pub baud: u32,
    /// Faults: `none`, `all=P`, or `drop=P,crc=P,garbage=P,partial=P,delay=P,echo=P,overload=P[,delay_ms=T]`.
    #[arg(long, default_value = "none")]
    pub faults: String,
    /// Seed of the fault generator.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Stop after this many seconds (default: serve until killed).
    #[arg(long, allow_negative_numbers = true)]
    pub duration_s: Option<f64>,
}

fn failed(e: model_o::Error) -> CliError {
    CliError::Failed(e.to_string())
}

/// Why `path` cannot be a serial port, when it plainly cannot (checked before opening, so the
/// message names the path and what was expected rather than an errno).
fn not_a_port(path: &str) -> Option<String> {
    use std::os::unix::fs::FileTypeExt;
    let expected = "expected a serial device such as /dev/ttyUSB0, or the path `dexmanip servo emulate` printed";
    match std::fs::metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            Some(format!("--port {path}: no such device; {expected}"))
        }
        Err(_) => None,
        Ok(m) if !m.file_type().is_char_device() => {
            let what = if m.is_dir() {
                "a directory"
            } else if m.is_file() {
                "a regular file"
            } else {
                "not a character device"
            };
            Some(format!(
                "--port {path} is {what}, not a serial device; {expected}"
            ))
        }
        Ok(_) => None,
    }
}

fn open(port: &PortArgs) -> Result<Bus<SerialTransport>, CliError> {
    if let Some(why) = not_a_port(&port.port) {
        return Err(CliError::BadInput(why));
    }
    let config = SerialConfig::new(port.baud)
        .latency(Duration::from_millis(port.latency_ms))
        .echo(port.echo);
    SerialTransport::open(&port.port, config)
        .map(Bus::new)
        .map_err(|e| match e {
            model_o::Error::Device { ref source, .. }
                if source.to_string().contains("Not a typewriter")
                    || source.to_string().contains("Inappropriate ioctl") =>
            {
                CliError::BadInput(format!(
                    "--port {} is a character device but not a terminal (serial port); expected a serial device such as /dev/ttyUSB0, or the path `dexmanip servo emulate` printed",
                    port.port
                ))
            }
            model_o::Error::InvalidConfig { .. } => CliError::BadInput(e.to_string()),
            e => CliError::Failed(format!("opening {}: {e}", port.port)),
        })
}

/// A warning line (stderr) for every servo whose replies carried the alert bit, with its
/// decoded Hardware Error Status; returns the alerts.
fn warn_alerts(bus: &mut Bus<SerialTransport>) -> Vec<model_o::Error> {
    let alerted: Vec<u8> = bus.alerts().collect();
    let mut out = Vec::new();
    for id in alerted {
        match bus.check_alert(id) {
            Err(e @ model_o::Error::HardwareAlert { .. }) => {
                eprintln!("warning: {e}; torque is off until the servo is rebooted");
                out.push(e);
            }
            Err(other) => {
                eprintln!(
                    "warning: id {id} reports a hardware alert; its Hardware Error Status could not be read: {other}"
                );
                out.push(model_o::Error::HardwareAlert {
                    id,
                    hardware_error: 0xFF,
                });
            }
            Ok(()) => {}
        }
    }
    out
}

/// Whether a write of `len` bytes at `address` drives the motor (Goal PWM … Goal Position,
/// with the profiles), and so cannot take effect while a shutdown alert holds torque off.
fn drives_motion(address: u16, len: usize) -> bool {
    let (lo, hi) = (ct::GOAL_PWM.address, ct::GOAL_POSITION.range().end);
    address < hi && usize::from(address) + len > usize::from(lo)
}

/// After a write: warn about alerts; a motion write to an alerted servo fails (exit 1).
fn after_write(
    bus: &mut Bus<SerialTransport>,
    id: u8,
    address: u16,
    len: usize,
) -> Result<(), CliError> {
    let alerts = warn_alerts(bus);
    if drives_motion(address, len) {
        if let Some(e) = alerts
            .iter()
            .find(|e| matches!(e, model_o::Error::HardwareAlert { id: a, .. } if *a == id))
        {
            return Err(CliError::Failed(format!(
                "the write was stored but cannot take effect: {e}; torque is off until the servo is rebooted"
            )));
        }
    }
    Ok(())
}

/// Refuses a write that would put a second servo on an ID already answering (unless forced).
fn check_new_id(
    bus: &mut Bus<SerialTransport>,
    id: u8,
    new_id: u8,
    force: bool,
) -> Result<(), CliError> {
    if force || new_id == id {
        return Ok(());
    }
    if new_id > model_o::MAX_ID {
        return Err(CliError::BadInput(format!(
            "new id {new_id} is outside 0..=252"
        )));
    }
    match bus.ping(new_id) {
        Ok(info) => Err(CliError::BadInput(format!(
            "{}; pass --force to write it anyway",
            model_o::Error::IdInUse {
                id: new_id,
                model: info.model
            }
        ))),
        Err(model_o::Error::Timeout { .. }) => Ok(()),
        Err(e) => Err(failed(e)),
    }
}

fn parse_ids(text: &str) -> Result<Vec<u8>, CliError> {
    let ids: Vec<u8> = text
        .split(',')
        .map(|s| {
            s.trim()
                .parse::<u8>()
                .ok()
                .filter(|&id| id <= model_o::MAX_ID)
                .ok_or_else(|| CliError::BadInput(format!("bad servo id {s:?} (0..=252)")))
        })
        .collect::<Result<_, _>>()?;
    for (i, id) in ids.iter().enumerate() {
        if ids[..i].contains(id) {
            return Err(CliError::BadInput(format!(
                "--ids {text:?} names id {id} twice"
            )));
        }
    }
    Ok(ids)
}

fn parse_hex(text: &str) -> Result<Vec<u8>, CliError> {
    let clean: String = text.chars().filter(|c| c.is_ascii_hexdigit()).collect();
    if clean.is_empty()
        || clean.len() % 2 != 0
        || clean.len()
            != text
                .chars()
                .filter(|c| !c.is_whitespace() && *c != ',')
                .count()
    {
        return Err(CliError::BadInput(format!("bad hex bytes {text:?}")));
    }
    (0..clean.len())
        .step_by(2)
        .map(|i| {
            u8::from_str_radix(&clean[i..i + 2], 16)
                .map_err(|_| CliError::BadInput(format!("bad hex bytes {text:?}")))
        })
        .collect()
}

fn item(name: &str) -> Result<&'static ct::Item, CliError> {
    ct::item_named(name).ok_or_else(|| {
        let names: Vec<&str> = ct::ITEMS.iter().map(|i| i.name).collect();
        CliError::BadInput(format!(
            "unknown item {name:?}; items: {}",
            names.join(", ")
        ))
    })
}

/// Runs `dexmanip servo`.
///
/// # Errors
/// [`CliError::BadInput`] for bad arguments, [`CliError::Failed`] when the bus fails.
pub fn run(args: &Args) -> Result<(), CliError> {
    match &args.command {
        ServoCommand::Scan(port) => {
            let mut bus = open(port)?;
            let scan = bus.scan().map_err(failed)?;
            println!(
                "{} servo(s) at {} bit/s on {}",
                scan.found.len(),
                port.baud,
                port.port
            );
            for f in &scan.found {
                println!(
                    "id {:3}  model {:5}  firmware {}",
                    f.id, f.model, f.firmware
                );
            }
            if scan.unreadable > 0 {
                eprintln!(
                    "warning: {} repl{} could not be read (bad CRC or cut short): servos may be missing from this list; scan again",
                    scan.unreadable,
                    if scan.unreadable == 1 { "y" } else { "ies" }
                );
            }
            warn_alerts(&mut bus);
            Ok(())
        }
        ServoCommand::Ping(t) => {
            let mut bus = open(&t.port)?;
            let f = bus.ping(t.id).map_err(failed)?;
            println!("id {}  model {}  firmware {}", f.id, f.model, f.firmware);
            warn_alerts(&mut bus);
            Ok(())
        }
        ServoCommand::Read(r) => {
            let mut bus = open(&r.target.port)?;
            let id = r.target.id;
            if let (Some(address), Some(length)) = (r.address, r.length) {
                let data = bus.read(id, address, length).map_err(failed)?;
                let hex: Vec<String> = data.iter().map(|b| format!("{b:02X}")).collect();
                println!(
                    "id {id} [{address}..{}): {}",
                    u32::from(address) + u32::from(length),
                    hex.join(" ")
                );
            } else {
                let it = item(r.item.as_deref().unwrap_or("present_position"))?;
                let v = bus.read_item(id, it).map_err(failed)?;
                let extra = if it.unit == "0.088°" {
                    format!("  ({:.4} rad)", units::ticks_to_rad(v))
                } else if it.unit.is_empty() {
                    String::new()
                } else {
                    format!("  (× {})", it.unit)
                };
                println!("id {id} {} = {v}{extra}", it.name);
            }
            warn_alerts(&mut bus);
            Ok(())
        }
        ServoCommand::Write(w) => {
            let mut bus = open(&w.target.port)?;
            let id = w.target.id;
            if let (Some(address), Some(data)) = (w.address, &w.data) {
                let bytes = parse_hex(data)?;
                let id_address = ct::ID.address;
                if address <= id_address
                    && usize::from(address) + bytes.len() > usize::from(id_address)
                {
                    check_new_id(
                        &mut bus,
                        id,
                        bytes[usize::from(id_address - address)],
                        w.force,
                    )?;
                }
                bus.write(id, address, &bytes).map_err(failed)?;
                println!("id {id}: wrote {} byte(s) at {address}", bytes.len());
                after_write(&mut bus, id, address, bytes.len())
            } else if let (Some(name), Some(value)) = (&w.item, w.value) {
                let it = item(name)?;
                if it.address == ct::ID.address {
                    let new_id = u8::try_from(value)
                        .ok()
                        .filter(|&v| v <= model_o::MAX_ID)
                        .ok_or_else(|| {
                            CliError::BadInput(format!("ID = {value} is outside 0..=252"))
                        })?;
                    check_new_id(&mut bus, id, new_id, w.force)?;
                }
                match bus.write_item(id, it, value) {
                    Ok(()) => println!("id {id} {} = {value}", it.name),
                    Err(
                        e @ (model_o::Error::OutOfRange { .. } | model_o::Error::ReadOnly { .. }),
                    ) => {
                        return Err(CliError::BadInput(e.to_string()));
                    }
                    Err(e) => return Err(failed(e)),
                }
                let reply_id = if it.address == ct::ID.address {
                    value as u8
                } else {
                    id
                };
                after_write(&mut bus, reply_id, it.address, usize::from(it.size))
            } else {
                Err(CliError::BadInput(
                    "give --item and --value, or --address and --data".into(),
                ))
            }
        }
        ServoCommand::Monitor(m) => {
            let ids = parse_ids(&m.ids)?;
            let mut bus = open(&m.port)?;
            let period = Duration::from_millis(m.period_ms);
            let mut n = 0u64;
            let mut warned = false;
            println!("present positions (rad) of ids {:?}; Ctrl-C stops", ids);
            loop {
                let start = Instant::now();
                // One status packet per servo (Sync Read), so a silent servo does not hide the
                // others as it would in a combined Fast Sync Read reply.
                let results = bus
                    .sync_read(ct::PRESENT_POSITION.address, 4, &ids)
                    .map_err(failed)?;
                let cells: Vec<String> = ids
                    .iter()
                    .zip(results)
                    .map(
                        |(id, r)| match r.and_then(|d| ct::PRESENT_POSITION.decode(&d)) {
                            Ok(t) => format!("{id}: {:+.4}", units::ticks_to_rad(t)),
                            Err(e) => format!("{id}: ({e})"),
                        },
                    )
                    .collect();
                println!("{}", cells.join("  "));
                if !warned && bus.alerts().next().is_some() {
                    warned = true;
                    warn_alerts(&mut bus);
                }
                n += 1;
                if m.count.is_some_and(|c| n >= c) {
                    return Ok(());
                }
                std::thread::sleep(period.saturating_sub(start.elapsed()));
            }
        }
        ServoCommand::Emulate(e) => {
            if e.servos == 0 || e.servos > model_o::MAX_ID {
                return Err(CliError::BadInput(format!(
                    "--servos {} must be 1..=252",
                    e.servos
                )));
            }
            if let Some(d) = e.duration_s {
                if !(d.is_finite() && d > 0.0) {
                    return Err(CliError::BadInput(format!(
                        "--duration-s {d} must be a positive number of seconds"
                    )));
                }
            }
            let faults =
                Faults::parse(&e.faults).map_err(|err| CliError::BadInput(err.to_string()))?;
            let ids: Vec<u8> = (1..=e.servos).collect();
            let pty = PtyEmulator::spawn(Emulator::new(&ids).with_faults(faults, e.seed))
                .map_err(failed)?;
            println!("{}", pty.path());
            eprintln!(
                "serving {} emulated XM430-W350 (ids 1..={}, nominal {} bit/s, faults {}) on {}",
                e.servos,
                e.servos,
                e.baud,
                e.faults,
                pty.path()
            );
            let start = Instant::now();
            while pty.is_running()
                && e.duration_s
                    .is_none_or(|d| start.elapsed().as_secs_f64() < d)
            {
                std::thread::sleep(Duration::from_millis(50));
            }
            let counts = pty.stop().fault_counts();
            eprintln!(
                "served {} transactions, {} faulted",
                counts.transactions,
                counts.total()
            );
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn port(path: &str) -> PortArgs {
        PortArgs {
            port: path.into(),
            baud: 1_000_000,
            latency_ms: 50,
            echo: false,
        }
    }

    #[test]
    fn commands_against_the_emulator() {
        let pty = PtyEmulator::spawn(Emulator::new(&[1, 2])).unwrap();
        let p = port(pty.path());
        run(&Args {
            command: ServoCommand::Scan(p.clone()),
        })
        .unwrap();
        let target = IdArgs {
            port: p.clone(),
            id: 2,
        };
        run(&Args {
            command: ServoCommand::Ping(target.clone()),
        })
        .unwrap();
        run(&Args {
            command: ServoCommand::Write(WriteArgs {
                target: target.clone(),
                item: Some("LED".into()),
                value: Some(1),
                address: None,
                data: None,
                force: false,
            }),
        })
        .unwrap();
        let err = run(&Args {
            command: ServoCommand::Write(WriteArgs {
                target: target.clone(),
                item: Some("torque_enable".into()),
                value: Some(3),
                address: None,
                data: None,
                force: false,
            }),
        })
        .unwrap_err();
        assert!(matches!(err, CliError::BadInput(_)));
        run(&Args {
            command: ServoCommand::Read(ReadArgs {
                target: target.clone(),
                item: None,
                address: Some(64),
                length: Some(2),
            }),
        })
        .unwrap();
        run(&Args {
            command: ServoCommand::Monitor(MonitorArgs {
                port: p.clone(),
                ids: "1,2".into(),
                period_ms: 1,
                count: Some(2),
            }),
        })
        .unwrap();
        let err = run(&Args {
            command: ServoCommand::Ping(IdArgs { port: p, id: 7 }),
        })
        .unwrap_err();
        assert!(matches!(err, CliError::Failed(_)));
        assert_eq!(pty.stop().servo(2).unwrap().get(&ct::LED), 1);
    }

    #[test]
    fn bad_input() {
        assert!(parse_ids("1,x").is_err());
        assert!(parse_ids("253").is_err());
        assert_eq!(parse_hex("00 08 0a").unwrap(), [0, 8, 10]);
        assert!(parse_hex("0g").is_err());
        assert!(item("nope").is_err());
    }
}
