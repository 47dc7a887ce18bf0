//! `dexmanip run`: the paper's physical experiments on a Model O with cameras, or on its digital
//! twin (`--hand twin`); and `dexmanip report LOG`. See `docs/physical.md`.

use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use model_o::{Calibration, SerialConfig, SerialTransport, Transport};
use pom_control::experiments::Plant;
use pom_control::{ActuatorLimits, GreedyOrMpc, LearnedMap, Mpc, TransitionMap};

use super::planner::PlannerName;
use serde_json::json;

use super::CliError;
use crate::run::reality::TwinReality;
use crate::run::twin::{Twin, TwinCamera, TwinSettings};
use crate::run::{
    CheckedSettings, EndKind, Header, LogWriter, Operator, OperatorError, RunError, RunEvent,
    RunSettings, RunSummary, Runner, StopFlag, Task, TaskInfo,
};

mod hand;
mod report;
mod units;

use hand::{calibration_json, limits_json, start_hand};
pub use report::{ReportArgs, report};
use units::metres;
/// Arguments of `dexmanip run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The task.
    #[command(subcommand)]
    pub task: TaskCommand,
}

/// The tasks of `dexmanip run`.
#[derive(Debug, clap::Subcommand)]
pub enum TaskCommand {
    /// Write letters (A–Z) with the POM, each centred on the start POM (Sec. V-B).
    Write {
        /// The letters.
        text: String,
        /// Scale of the letters (1: the paper's 9.3 mm tall letters).
        #[arg(long, default_value_t = 1.0)]
        scale: f64,
        /// Offset of the letters' centre from the start POM, mm: `x,y,z`.
        #[arg(long, value_parser = parse_xyz, default_value = "0,0,0")]
        origin_mm: [f64; 3],
        /// The same in metres (the old name; deprecated).
        #[arg(long = "origin", value_parser = parse_xyz, hide = true, conflicts_with = "origin_mm")]
        origin_m: Option<[f64; 3]>,
        /// The hand, cameras, map and log.
        #[command(flatten)]
        common: Common,
    },
    /// Drive the POM through the goals of a CSV file (`x,y,z` in metres, palm frame).
    Waypoints {
        /// The CSV file.
        file: PathBuf,
        /// The hand, cameras, map and log.
        #[command(flatten)]
        common: Common,
    },
    /// Table I-style seeded random goals around the start POM.
    Random {
        /// Goals.
        #[arg(long, default_value_t = 20)]
        n: usize,
        /// Radius of the ball around the start POM, mm.
        #[arg(long, default_value_t = 10.0)]
        radius_mm: f64,
        /// The same in metres (the old name; deprecated).
        #[arg(long = "radius", hide = true, conflicts_with = "radius_mm")]
        radius_m: Option<f64>,
        /// Seed of the goals.
        #[arg(long, default_value_t = 0)]
        goal_seed: u64,
        /// The hand, cameras, map and log.
        #[command(flatten)]
        common: Common,
    },
    /// The letter C while the object is pushed down in the grasp twice (Sec. V-C): the operator
    /// is asked at each change ("push the object down, press Enter"); the twin does it itself.
    ContactChange {
        /// The hand, cameras, map and log.
        #[command(flatten)]
        common: Common,
    },
    /// The paper's collection protocol on the hand (Sec. IV-B): seeded random actuation steps
    /// around the grasp within the limits, re-centring towards the start actuation, logged for
    /// `dexmanip pairs` (docs/transfer.md). `--seed` seeds the steps (and the rendered cameras'
    /// noise).
    Explore {
        /// Steps in all (30 Hz: 1,800 a minute).
        #[arg(long, default_value_t = 1800)]
        steps: usize,
        /// The steps' typical size, rad: sizes uniform in [½, 3⁄2] × this (0.02: the
        /// collection's 0.01–0.03 rad).
        #[arg(long, default_value_t = 0.02)]
        step_rad: f64,
        /// The hand, cameras, map and log.
        #[command(flatten)]
        common: Common,
    },
}

/// `physical` (a Model O on `--port`) or `twin`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum HandChoice {
    /// A Model O on the serial port `--port`.
    Physical,
    /// The digital twin: the servo emulator on a pseudo-terminal, the energy-model plant.
    Twin,
}

/// `rendered`, `ideal` (the twin's) or `v4l2` (real cameras).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CameraChoice {
    /// The twin's four cameras rendered and read by tag-tracker (the twin's default).
    Rendered,
    /// The twin's plant state, exactly.
    Ideal,
    /// The rig's cameras through V4L2 (`--device` per camera; needs the `v4l2` feature).
    V4l2,
}

/// What every `dexmanip run` task takes.
#[derive(Debug, Clone, clap::Args)]
pub struct Common {
    /// The hand.
    #[arg(long, value_enum, default_value_t = HandChoice::Physical)]
    pub hand: HandChoice,
    /// The servo bus's serial port (`--hand physical`).
    #[arg(long)]
    pub port: Option<String>,
    /// The bus's baud rate (as `dexmanip servo`'s default; a new XM430 ships at 57,600: see
    /// docs/physical.md).
    #[arg(long, default_value_t = 1_000_000)]
    pub baud: u32,
    /// The adapter's latency to allow for in each reply's timeout, ms (default: 16, an FTDI
    /// adapter's default latency timer, lowered to 1 when the timer can be set; the twin: 2, the
    /// period at which its emulator polls the pseudo-terminal, which has no USB latency timer).
    #[arg(long)]
    pub latency_ms: Option<u64>,
    /// The servos' calibration file (`id zero direction` per servo); the twin's default: IDs 1–4,
    /// zero 2048.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// The tendons' limits, rad: `min,max,max_step` (physical hand; default 0,3,0.05). The twin
    /// uses its plant's ranges and servo cap.
    #[arg(long, value_parser = parse_xyz)]
    pub limits: Option<[f64; 3]>,
    /// The ab/adduction angle held, rad from its calibrated zero (physical hand).
    #[arg(long)]
    pub abduction: Option<f64>,
    /// The object's contact triangle, mm: `a,b,c` (default: the handwriting object, 75, 80,
    /// 78 mm; the contact-change C's first triangle for `contact-change`). The grasp is refused
    /// when T differs from it by more than `--triangle-tolerance-mm`.
    #[arg(long, value_parser = parse_xyz)]
    pub object_mm: Option<[f64; 3]>,
    /// The same in metres (the old name; deprecated).
    #[arg(long = "object", value_parser = parse_xyz, hide = true, conflicts_with = "object_mm")]
    pub object_m: Option<[f64; 3]>,
    /// The object's contact triangle, m (from `--object-mm` or `--object`).
    #[arg(skip)]
    pub object: Option<[f64; 3]>,
    /// The twin's POM height above the grasp frame, mm (default 75, the tag on the handwriting
    /// object; a physical hand's POM is where its object tag is, `--markers`).
    #[arg(long)]
    pub pom_height_mm: Option<f64>,
    /// The same in metres (the old name; deprecated).
    #[arg(long = "pom-height", hide = true, conflicts_with = "pom_height_mm")]
    pub pom_height_m: Option<f64>,
    /// The twin's POM height, m (from `--pom-height-mm` or `--pom-height`).
    #[arg(skip)]
    pub pom_height: Option<f64>,
    /// The cameras.
    #[arg(long, value_enum)]
    pub camera: Option<CameraChoice>,
    /// The rig file (cameras, intrinsics, extrinsics, tag sizes); the twin's default: the
    /// simulated four-camera rig.
    #[arg(long)]
    pub rig: Option<PathBuf>,
    /// The V4L2 device of each camera of the rig, in the rig's order (`--camera v4l2`).
    #[arg(long)]
    pub device: Vec<PathBuf>,
    /// The hand-markers file; default: the Model O's (docs/tracking.md).
    #[arg(long)]
    pub markers: Option<PathBuf>,
    /// The learned map (`dexmanip train`).
    #[arg(long)]
    pub map: PathBuf,
    /// What chooses each step (`--planner greedy|mpc`; `mpc` needs the map file's feasibility
    /// model) and the MPC's parameters.
    #[command(flatten)]
    pub planner: super::planner::PlannerArgs,
    /// The run log to write (JSON Lines; never overwritten).
    #[arg(long)]
    pub log: PathBuf,
    /// Start up, form the grasp, print the state and stop.
    #[arg(long)]
    pub dry_run: bool,
    /// React to the manipulation modes (docs/executor.md): a goal the object is stuck on is
    /// given up (the run goes on), a drop ends the run with the safe stop, a slip restarts the
    /// planner on the new contact triangle. Default: the modes are only logged.
    #[arg(long)]
    pub react_to_modes: bool,
    /// How many frames old each observation is (the cameras' latency, measured on the rig; the
    /// twin's reality says its own, `latency_frames`): above 0, each step is planned from the
    /// observation moved by the motions sent in the last N frames (docs/executor.md). Default 0:
    /// Alg. 1 as written. At most 30.
    #[arg(long, default_value_t = 0)]
    pub camera_latency: usize,
    /// Loop rate, Hz.
    #[arg(long, default_value_t = 30.0)]
    pub rate: f64,
    /// Goal current while closing on the object, A.
    #[arg(long, default_value_t = 0.15)]
    pub form_current: f64,
    /// Goal current during the run, A.
    #[arg(long, default_value_t = 1.0)]
    pub run_current: f64,
    /// Largest difference of a side of the contact triangle from the task's object, mm (at
    /// most 20).
    #[arg(long, default_value_t = 5.0)]
    pub triangle_tolerance_mm: f64,
    /// The same in metres (the old name; deprecated).
    #[arg(
        long = "triangle-tolerance",
        hide = true,
        conflicts_with = "triangle_tolerance_mm"
    )]
    pub triangle_tolerance_m: Option<f64>,
    /// The side tolerance, m (from `--triangle-tolerance-mm` or `--triangle-tolerance`).
    #[arg(skip = 5e-3)]
    pub triangle_tolerance: f64,
    /// Seed of the rendered cameras' noise (and of `explore`'s steps).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The object the twin's plant holds, mm: `a,b,c` (default: `--object-mm`, else the
    /// task's); another than `--object-mm` tests the grasp check.
    #[arg(long, value_parser = parse_xyz)]
    pub twin_object_mm: Option<[f64; 3]>,
    /// The same in metres (the old name; deprecated).
    #[arg(
        long = "twin-object",
        value_parser = parse_xyz,
        hide = true,
        conflicts_with = "twin_object_mm"
    )]
    pub twin_object_m: Option<[f64; 3]>,
    /// The twin's object, m (from `--twin-object-mm` or `--twin-object`).
    #[arg(skip)]
    pub twin_object: Option<[f64; 3]>,
    /// The twin's physics: the energy model's validity rule (`paper` or `physical`); default: the
    /// rule the map's pairs were collected under, as the demo pairs each map with its plant.
    #[arg(long, value_parser = super::args::parse_rule)]
    pub twin_rule: Option<underactuated_energy::ValidityRule>,
    /// The twin's plant: a hand model file (JSON, docs/model.md §1) instead of the built-in
    /// Model O (the map's own model) — the map run on a hand built otherwise than the one it was
    /// trained on. `--twin-rule` (or the map's rule) applies to it; its file's `rule` does not.
    #[arg(long)]
    pub twin_hand: Option<PathBuf>,
    /// What the twin adds of a real hand (docs/twin.md): `nominal` (none, the default),
    /// `realistic` (compliant servos, backlash, tendon friction, rolling fingertips with a 2 mm
    /// bounded slip, 2 frames of camera latency, 1.5 % dropped frames), or a JSON file of the
    /// effects.
    #[arg(long, value_name = "FILE|nominal|realistic")]
    pub twin_reality: Option<String>,
    /// The twin's bus faults once the grasp is formed: `all=P`, or
    /// `drop=P,crc=P,garbage=P,partial=P,delay=P,echo=P,overload=P` (as `dexmanip servo emulate`).
    #[arg(long)]
    pub twin_faults: Option<String>,
    /// Seed of the twin's faults (default 0).
    #[arg(long)]
    pub twin_fault_seed: Option<u64>,
    /// The twin's port vanishes this many seconds after the grasp is formed.
    #[arg(long)]
    pub twin_vanish_after: Option<f64>,
    /// The twin's servo IDs (default 1,2,3,4; leave one out to test a missing servo).
    #[arg(long, value_delimiter = ',')]
    pub twin_ids: Option<Vec<u8>>,
    /// The twin's servos report this model number (to test a wrong model).
    #[arg(long)]
    pub twin_model: Option<i64>,
    /// The twin's servos' Max Position Limit, ticks (to test a calibration that disagrees).
    #[arg(long)]
    pub twin_max_position_limit: Option<i64>,
}

fn parse_xyz(s: &str) -> Result<[f64; 3], String> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|f| f.trim().parse::<f64>()).collect();
    match v {
        Ok(v) if v.len() == 3 && v.iter().all(|x| x.is_finite()) => Ok([v[0], v[1], v[2]]),
        _ => Err(format!("expected three finite numbers a,b,c, got {s:?}")),
    }
}

fn bad(e: impl std::fmt::Display) -> CliError {
    CliError::BadInput(e.to_string())
}

/// Asks a person at the keyboard for each contact change, watching the stop flag.
struct Keyboard;

impl Operator for Keyboard {
    fn contact_change(&mut self, k: usize, stop: &StopFlag) -> Result<(), OperatorError> {
        eprintln!(
            "contact change {}: push the object down in the grasp, then press Enter",
            k + 1
        );
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut line = String::new();
            let _ = tx.send(std::io::stdin().read_line(&mut line));
        });
        loop {
            if stop.requested() {
                return Err(OperatorError::Interrupted);
            }
            match rx.recv_timeout(std::time::Duration::from_millis(50)) {
                Ok(Ok(n)) if n > 0 => return Ok(()),
                Ok(_) => {
                    return Err(OperatorError::failed(std::io::Error::new(
                        std::io::ErrorKind::UnexpectedEof,
                        "standard input closed before the change was confirmed",
                    )));
                }
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(OperatorError::failed(std::io::Error::other(
                        "standard input failed",
                    )));
                }
            }
        }
    }
}

/// Runs `dexmanip run`.
///
/// # Errors
/// [`CliError::BadInput`] for bad arguments and files (nothing moved); [`CliError::Failed`] or
/// [`CliError::Interrupted`] for a run that ended early (the log says why).
pub fn run(args: &Args) -> Result<(), CliError> {
    let (task, common) = match &args.task {
        TaskCommand::Write {
            text,
            scale,
            origin_mm,
            origin_m,
            common,
        } => (
            Task::Write {
                text: text.clone(),
                scale: *scale,
                origin: metres(
                    Some(*origin_mm).filter(|_| origin_m.is_none()),
                    *origin_m,
                    "--origin",
                    "--origin-mm",
                )
                .unwrap_or([0.0; 3]),
            },
            common,
        ),
        TaskCommand::Waypoints { file, common } => {
            (Task::waypoint_file(file).map_err(bad)?, common)
        }
        TaskCommand::Random {
            n,
            radius_mm,
            radius_m,
            goal_seed,
            common,
        } => (
            Task::Random {
                n: *n,
                radius: metres(
                    Some([*radius_mm]).filter(|_| radius_m.is_none()),
                    radius_m.map(|v| [v]),
                    "--radius",
                    "--radius-mm",
                )
                .map_or(0.01, |[v]| v),
                seed: *goal_seed,
            },
            common,
        ),
        TaskCommand::ContactChange { common } => (Task::ContactChange, common),
        TaskCommand::Explore {
            steps,
            step_rad,
            common,
        } => {
            if common.planner.planner != PlannerName::Greedy {
                return Err(bad(
                    "explore chooses its own steps: --planner is for the goal-driven tasks",
                ));
            }
            (
                Task::Explore {
                    steps: *steps,
                    seed: common.seed,
                    step_rad: *step_rad,
                },
                common,
            )
        }
    };
    let common = &common.in_metres();
    task.validate().map_err(bad)?;
    // The stop flag first: a Ctrl-C from here on goes through the safe stop.
    let stop = StopFlag::on_signals().map_err(|e| CliError::Failed(e.to_string()))?;
    let settings = RunSettings {
        rate_hz: common.rate,
        form_current: common.form_current,
        run_current: common.run_current,
        triangle_tolerance: common.triangle_tolerance,
        dry_run: common.dry_run,
        object: common.object,
        control: RunSettings::default()
            .control
            .modes(pom_control::ModeParams::new().react(common.react_to_modes))
            .latency(common.camera_latency),
        form_timeout: if common.hand == HandChoice::Twin {
            crate::run::twin::TWIN_FORM_TIMEOUT
        } else {
            RunSettings::default().form_timeout
        },
        ..RunSettings::default()
    };
    let settings = settings.check().map_err(bad)?;
    if let Some(ms) = common.latency_ms
        && ms > 1000
    {
        return Err(bad(format!("--latency-ms {ms}: at most 1000 ms")));
    }
    let calibration = match &common.calibration {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| bad(format!("cannot read {}: {e}", p.display())))?;
            Calibration::parse(&text).map_err(|e| bad(format!("{}: {e}", p.display())))?
        }
        None if common.hand == HandChoice::Twin => Calibration::default(),
        None => {
            return Err(bad(
                "--calibration cal.txt is needed for a physical hand (the servos' zero and \
                 direction; see docs/physical.md)",
            ));
        }
    };
    let map = LearnedMap::load(&common.map)
        .map_err(|e| bad(format!("cannot load the map {}: {e}", common.map.display())))?;
    // Checked before anything opens.
    common.planner.mpc_params()?;
    common.planner.check_map(Some(&map))?;
    if common.planner.planner == PlannerName::Graph {
        return Err(bad(
            "--planner graph searches the simulated plant's energy model, which a hand run does \
             not have: use --planner mpc (or `dexmanip write --planner graph` in simulation)",
        ));
    }
    let plant = match common.twin_rule.or(map.info().rule) {
        Some(rule) => Plant::with_rule(rule),
        None => Plant::nominal(),
    };
    let plant = super::plant::with_plant_file(
        plant,
        "--twin-hand",
        common.twin_hand.as_deref(),
        map.actuators(),
    )?;
    if let (Some(twin), Some(trained)) = (common.twin_rule, map.info().rule)
        && twin != trained
    {
        eprintln!(
            "warning: the map {} was trained on pairs collected under the {} rule, but the \
             twin's plant runs under the {} rule: the run tests the map on a plant it was not \
             trained for",
            common.map.display(),
            trained.name(),
            twin.name()
        );
    }
    let hand_name = plant.model.spec().name.clone();
    if let Some(h) = &map.info().hand
        && *h != hand_name
    {
        // A plant file is a deliberate transfer test; the built-in Model O is a mistake.
        let Some(file) = &common.twin_hand else {
            return Err(bad(format!(
                "the map {} was trained on the hand {h:?}, not the {hand_name}",
                common.map.display()
            )));
        };
        eprintln!(
            "note: the map {} was trained on the hand {h:?}; the twin's plant is {hand_name:?} \
             from {}: the run tests the map on a hand it was not trained on",
            common.map.display(),
            file.display()
        );
    }
    let (task_sides, task_height) = task.object();
    let sides = common.object.unwrap_or(task_sides);
    let pom_height = common.pom_height.unwrap_or(task_height);
    if !(pom_height.is_finite() && pom_height > 0.0 && pom_height < 0.5) {
        return Err(bad(format!(
            "--pom-height-mm {}: need mm in (0, 500)",
            pom_height * 1e3
        )));
    }
    let markers = match &common.markers {
        Some(p) => tag_tracker::HandMarkers::load(p).map_err(bad)?,
        None => tag_tracker::HandMarkers::model_o(),
    };
    let rig = match &common.rig {
        Some(p) => Some(tag_tracker::Rig::load(p).map_err(bad)?),
        None => None,
    };
    // Every marker's tag must have a size in the rig, or its pose cannot be found: said now,
    // before anything moves, rather than when the closed hand waits for its contacts.
    if let (Some(rig), Some(path)) = (&rig, &common.rig) {
        let tags = markers
            .fingers()
            .iter()
            .map(|f| ("finger", f.tag))
            .chain([("object", markers.object().tag)]);
        let missing: Vec<String> = tags
            .filter(|(_, id)| rig.tags().get(*id).is_none())
            .map(|(what, id)| format!("{what} tag {id}"))
            .collect();
        if !missing.is_empty() {
            return Err(bad(format!(
                "{}: the rig gives no size for the {} (tags: sizes by ID, or a default size), \
                 so the tracker cannot find {}",
                path.display(),
                missing.join(", "),
                if missing.len() == 1 {
                    "its pose"
                } else {
                    "their poses"
                }
            )));
        }
    }
    let mut inputs = vec![("--map", common.map.as_path())];
    inputs.extend(
        common
            .twin_hand
            .iter()
            .map(|p| ("--twin-hand", p.as_path())),
    );
    let reality_file = common
        .twin_reality
        .as_deref()
        .filter(|r| TwinReality::preset(r).is_none())
        .map(Path::new);
    inputs.extend(reality_file.map(|p| ("--twin-reality", p)));
    crate::output::check_outputs(&inputs, &[("--log", common.log.as_path())])?;
    if common.log.exists() {
        return Err(bad(format!(
            "{} exists already: a run log is never overwritten",
            common.log.display()
        )));
    }
    let prepared = Prepared {
        task: &task,
        common,
        settings,
        calibration,
        map: &map,
        stop: &stop,
    };
    match common.hand {
        HandChoice::Twin => run_twin(&prepared, &plant, sides, pom_height, rig, markers),
        HandChoice::Physical => run_physical(&prepared, rig, markers),
    }
}

/// What every run takes, read and checked before anything opens.
struct Prepared<'a> {
    task: &'a Task,
    common: &'a Common,
    settings: CheckedSettings,
    calibration: Calibration,
    map: &'a LearnedMap,
    stop: &'a StopFlag,
}

/// The hand's port and limits, and what the log's header says of the hand and the tracker.
struct Wiring<'a> {
    port: &'a str,
    /// The twin whose pseudo-terminal `port` is (its bus then runs on the emulator's time).
    twin: Option<&'a Twin>,
    limits: [ActuatorLimits; 3],
    hand_json: serde_json::Value,
    tracker_json: serde_json::Value,
}

fn run_twin(
    p: &Prepared<'_>,
    plant: &Plant,
    sides: [f64; 3],
    pom_height: f64,
    rig: Option<tag_tracker::Rig>,
    markers: tag_tracker::HandMarkers,
) -> Result<(), CliError> {
    let (common, calibration) = (p.common, p.calibration);
    if common.port.is_some() {
        return Err(bad(
            "--port is for a physical hand: the twin opens its own pseudo-terminal",
        ));
    }
    if common.limits.is_some() || common.abduction.is_some() || !common.device.is_empty() {
        return Err(bad(
            "--limits, --abduction and --device are for a physical hand: the twin uses its \
             plant's ranges, holds ab/adduction at 0 and renders its own cameras",
        ));
    }
    let camera = match common.camera.unwrap_or(CameraChoice::Rendered) {
        CameraChoice::Rendered => TwinCamera::Rendered { seed: common.seed },
        CameraChoice::Ideal => TwinCamera::Ideal,
        CameraChoice::V4l2 => {
            return Err(bad(
                "the twin has no V4L2 cameras: --camera rendered or ideal",
            ));
        }
    };
    let faults = match &common.twin_faults {
        Some(spec) => Some((
            model_o::emulator::Faults::parse(spec)
                .map_err(|e| bad(format!("--twin-faults {spec:?}: {e}")))?,
            common.twin_fault_seed.unwrap_or(0),
        )),
        None => None,
    };
    if let Some(v) = common.twin_vanish_after
        && !(v.is_finite() && v >= 0.0)
    {
        return Err(bad(format!("--twin-vanish-after {v}: need seconds ≥ 0")));
    }
    let reality = match common.twin_reality.as_deref() {
        Some(arg) => {
            TwinReality::parse(arg).map_err(|e| bad(format!("--twin-reality {arg}: {e}")))?
        }
        None => TwinReality::nominal(),
    };
    let twin_settings = TwinSettings {
        camera,
        faults,
        vanish_after: common.twin_vanish_after,
        ids: common.twin_ids.clone().unwrap_or_else(|| vec![1, 2, 3, 4]),
        model_number: common.twin_model,
        max_position_limit: common.twin_max_position_limit,
        rig,
        markers,
        reality: reality.clone(),
    };
    let held = common.twin_object.unwrap_or(sides);
    let twin = Twin::new(plant, held, pom_height, calibration, &twin_settings)
        .map_err(|e| CliError::Failed(e.to_string()))?;
    let mut tracker = twin
        .tracker(camera)
        .map_err(|e| CliError::Failed(e.to_string()))?;
    let hand_json = json!({"kind": "twin", "port": twin.port(),
        "calibration": calibration_json(&calibration), "limits": limits_json(&twin.limits()),
        "faults": common.twin_faults, "fault_seed": common.twin_fault_seed.unwrap_or(0),
        "rule": plant.rule().name(),
        "map_hand": p.map.info().hand, "plant_hand": plant.model.spec().name,
        "plant_file": common.twin_hand.as_ref().map(|f| f.display().to_string()),
        "vanish_after_s": common.twin_vanish_after, "reality": reality});
    let tracker_json = json!({"kind": match camera {
            TwinCamera::Ideal => "twin ideal",
            TwinCamera::Rendered { .. } => "twin rendered",
        }, "seed": common.seed, "rig": common.rig.as_ref().map(|p| p.display().to_string()),
        "markers": common.markers.as_ref().map(|p| p.display().to_string())});
    let mut operator = twin.operator();
    let wiring = Wiring {
        port: twin.port(),
        twin: Some(&twin),
        limits: twin.limits(),
        hand_json,
        tracker_json,
    };
    let end = execute(p, wiring, &mut tracker, &mut operator)?;
    let injected = twin.fault_counts().total();
    if injected > 0 {
        eprintln!("the twin injected {injected} bus faults");
    }
    let (frames, dropped) = tracker.frames();
    if dropped > 0 {
        eprintln!("the twin's cameras dropped {dropped} of {frames} frames");
    }
    finish(&end, &common.log)
}

fn run_physical(
    p: &Prepared<'_>,
    rig: Option<tag_tracker::Rig>,
    markers: tag_tracker::HandMarkers,
) -> Result<(), CliError> {
    let (common, calibration) = (p.common, p.calibration);
    let port = common
        .port
        .as_deref()
        .ok_or_else(|| bad("--port /dev/ttyUSB0 is needed for a physical hand (or --hand twin)"))?;
    if common.twin_faults.is_some()
        || common.twin_rule.is_some()
        || common.twin_hand.is_some()
        || common.twin_reality.is_some()
        || common.twin_fault_seed.is_some()
        || common.twin_object.is_some()
        || common.pom_height.is_some()
        || common.twin_ids.is_some()
        || common.twin_vanish_after.is_some()
        || common.twin_model.is_some()
        || common.twin_max_position_limit.is_some()
    {
        return Err(bad(
            "the --twin-… options and --pom-height are for --hand twin",
        ));
    }
    let rig = rig.ok_or_else(|| bad("--rig rig.yaml is needed for a physical hand's cameras"))?;
    match common.camera.unwrap_or(CameraChoice::V4l2) {
        CameraChoice::V4l2 => {}
        other => {
            return Err(bad(format!(
                "--camera {other:?} is the twin's: a physical hand's cameras are --camera v4l2"
            )));
        }
    }
    if common.device.len() != rig.cameras().len() {
        return Err(bad(format!(
            "the rig has {} cameras: give one --device per camera, in the rig's order ({} given)",
            rig.cameras().len(),
            common.device.len()
        )));
    }
    let [min, max, max_step] = common.limits.unwrap_or([0.0, 3.0, 0.05]);
    let l = ActuatorLimits::new(min, max, max_step)
        .map_err(|e| bad(format!("--limits {min},{max},{max_step}: {e}")))?;
    let limits = [l; 3];
    let hand_json = json!({"kind": "physical", "port": port, "baud": common.baud,
        "abduction_rad": common.abduction.unwrap_or(0.0), "latency_ms": common.latency_ms,
        "calibration": calibration_json(&calibration), "limits": limits_json(&limits)});
    let tracker_json = json!({"kind": "v4l2", "devices": common.device,
        "rig": common.rig.as_ref().map(|p| p.display().to_string()),
        "markers": common.markers.as_ref().map(|p| p.display().to_string())});
    let wiring = Wiring {
        port,
        twin: None,
        limits,
        hand_json,
        tracker_json,
    };
    physical_cameras(p, wiring, rig, markers)
}

/// The rig's V4L2 cameras as the tracker, then the run (a build without the `v4l2` feature
/// refuses, before anything opens).
fn physical_cameras(
    p: &Prepared<'_>,
    wiring: Wiring<'_>,
    rig: tag_tracker::Rig,
    markers: tag_tracker::HandMarkers,
) -> Result<(), CliError> {
    #[cfg(feature = "v4l2")]
    {
        let source = tag_tracker::V4l2Source::open(&p.common.device, &rig)
            .map_err(|e| CliError::Failed(format!("cameras: {e}")))?;
        let rig_tracker =
            tag_tracker::RigTracker::new(rig, tag_tracker::TrackConfig::default()).map_err(bad)?;
        let mut tracker = tag_tracker::VisionTracker::new(source, rig_tracker, markers, 0.01);
        let end = execute(p, wiring, &mut tracker, &mut Keyboard)?;
        finish(&end, &p.common.log)
    }
    #[cfg(not(feature = "v4l2"))]
    {
        let _ = (p, wiring, rig, markers, Keyboard);
        Err(bad(
            "this dexmanip was built without camera support: build it with \
             `cargo build --release --features v4l2` (needs libclang; docs/physical.md)",
        ))
    }
}

/// Starts the log, the hand, and the run; returns the end record.
fn execute<T: crate::run::RunTracker>(
    p: &Prepared<'_>,
    wiring: Wiring<'_>,
    tracker: &mut T,
    operator: &mut dyn Operator,
) -> Result<RunSummary, CliError> {
    let (task, common, map, stop) = (p.task, p.common, p.map, p.stop);
    let settings = p.settings.clone();
    let (calibration, port, limits) = (p.calibration, wiring.port, wiring.limits);
    let (hand_json, tracker_json) = (wiring.hand_json, wiring.tracker_json);
    let failed = |e: RunError| CliError::Failed(e.to_string());
    let mut log = LogWriter::create(&common.log).map_err(bad)?;
    let header = header(task, common, map, hand_json, tracker_json);
    let currents = [settings.form_current, settings.run_current];
    let mut runner = Runner::start(&mut log, header, settings, stop.clone()).map_err(bad)?;
    let abduction = common.abduction.unwrap_or(0.0);
    let mut config = SerialConfig::new(common.baud);
    let twin_latency = (common.hand == HandChoice::Twin).then_some(2);
    if let Some(ms) = common.latency_ms.or(twin_latency) {
        config = config.latency(std::time::Duration::from_millis(ms));
    }
    let open = || -> model_o::Result<Box<dyn Transport>> {
        Ok(match wiring.twin {
            // The twin's emulator shares the machine with everything else: its replies are
            // awaited on its own time, not the scheduler's (`model_o::emulator::PtyTransport`).
            Some(twin) => Box::new(twin.transport(config)?),
            None => Box::new(SerialTransport::open(port, config)?),
        })
    };
    match start_hand(port, open, calibration, limits, currents, abduction, stop) {
        Ok((mut hand, statuses)) => {
            runner.event(RunEvent::Startup(statuses)).map_err(failed)?;
            let mut planner = planner(common, map).map_err(bad)?;
            runner
                .run_planned(&mut hand, tracker, map, &mut planner, task, operator)
                .map_err(failed)
        }
        Err(e) => runner.abandon(e).map_err(failed),
    }
}

/// The planner `--planner` names, over the map's feasibility model (checked when the map was
/// loaded).
fn planner<'m>(
    common: &Common,
    map: &'m LearnedMap,
) -> Result<GreedyOrMpc<&'m pom_control::FeasibilityModel>, String> {
    match (common.planner.mpc_params(), map.feasibility()) {
        (Ok(None), _) => Ok(GreedyOrMpc::Greedy),
        (Ok(Some(p)), Some(f)) => Mpc::new(f, p)
            .map(|m| GreedyOrMpc::Mpc(Box::new(m)))
            .map_err(|e| e.to_string()),
        (Ok(Some(_)), None) => Err("the map has no feasibility model".into()),
        (Err(e), _) => Err(e.to_string()),
    }
}

fn header(
    task: &Task,
    common: &Common,
    map: &LearnedMap,
    hand: serde_json::Value,
    tracker: serde_json::Value,
) -> Header {
    let (task_sides, task_height) = task.object();
    let sides = common.object.unwrap_or(task_sides);
    let pom_height = common.pom_height.unwrap_or(task_height);
    let map_path = common.map.as_path();
    Header {
        version: crate::run::log::LOG_VERSION,
        program: format!("dexmanip {}", env!("CARGO_PKG_VERSION")),
        started_unix: SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64()),
        task: TaskInfo {
            kind: task.kind().to_owned(),
            description: task.describe(),
            triangle_sides: sides,
            pom_height,
        },
        map: json!({
            "path": map_path.display().to_string(),
            "info": map.info(),
            "planner": common.planner.planner.name(),
            "mpc": common.planner.mpc_params().ok().flatten(),
        }),
        hand,
        tracker,
        settings: serde_json::Value::Null,
    }
}

/// Prints how the run ended and maps it to the exit status.
fn finish(summary: &RunSummary, log: &Path) -> Result<(), CliError> {
    let end = &summary.end;
    if end.kind == EndKind::Refused {
        println!("{}: nothing moved; log {}", end.reason, log.display());
        return Err(CliError::BadInput(end.reason.clone()));
    }
    if let (true, Some(g)) = (end.reason == "dry run", &summary.grasp) {
        let mm = |v: &[f64]| -> String {
            v.iter()
                .map(|x| format!("{:.1}", x * 1e3))
                .collect::<Vec<_>>()
                .join(", ")
        };
        println!(
            "grasp formed: contact triangle T sides {} mm",
            mm(&g.triangle)
        );
        println!("POM at ({}) mm, palm frame", mm(&g.pom));
        println!(
            "grasp frame X at ({}) mm, rotation vector ({:.4}, {:.4}, {:.4}) rad",
            mm(&g.x[..3]),
            g.x[3],
            g.x[4],
            g.x[5]
        );
    }
    println!(
        "{}: {} of {} goals reached, {} iterations ({} late), released: {}, torque off: {}; log {}",
        end.reason,
        end.reached,
        end.attempted,
        end.iterations,
        end.late,
        end.released,
        end.torque_off,
        log.display()
    );
    match end.kind {
        // A run whose safe stop failed did not end well, however its goals went.
        EndKind::Completed if !end.safe_completion() => Err(CliError::Failed(format!(
            "the run completed but the safe stop did not: released {}, torque off {}{} (log {})",
            end.released,
            end.torque_off,
            end.stop_errors
                .iter()
                .map(|e| format!("; {e}"))
                .collect::<String>(),
            log.display()
        ))),
        EndKind::Completed => Ok(()),
        EndKind::Interrupted => Err(CliError::Interrupted(end.reason.clone())),
        _ => Err(CliError::Failed(format!(
            "the run ended early: {} (log {})",
            end.reason,
            log.display()
        ))),
    }
}
