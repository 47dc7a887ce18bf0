//! The `dexmanip` command line: one module per subcommand (`collect`, `train`, `eval`, `write`,
//! `workspace`, `run`, …), and the parts several of them share:
//!
//! | module | what it holds |
//! |---|---|
//! | [`experiment`] | [`MapArgs`](experiment::MapArgs), the options of every simulated experiment (`eval …`, `write`): the map, the plant's rule and friction, speed and landing, `--json` |
//! | [`map`] | which map closes the loop ([`ControllerChoice`](map::ControllerChoice)), loading `--map`, what the JSON says of the map beside the plant |
//! | `tables` | the printed Table I and letter table (`eval`, `write`, `report`) |
//! | `args` | value parsers shared by flags (`--rule`) |
//! | `plant` | a hand model file as the simulated plant (`--plant`, `--twin-hand`) |
//! | `limits` | bounds on counts, checked before allocating |
//! | `progress` | the progress bars |
//! | [`out`] | what a closed or full stdout does |
//!
//! Every subcommand returns `Result<(), CliError>`; [`main`] prints the error and maps it to the
//! exit code: 2 for bad input (as clap does for bad usage), 1 for a failure while running.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// `println!` for the command line (it shadows the standard one in every subcommand module):
/// a closed pipe on stdout (EPIPE, as after `| head -1`) ends the process quietly with status
/// 141, as a Unix tool killed by SIGPIPE does; any other failure to write stdout (ENOSPC on
/// `/dev/full`, EIO) is reported on stderr and exits 1. The standard macro panics on both.
macro_rules! println {
    () => {
        $crate::cli::out::line(::std::format_args!(""))
    };
    ($($arg:tt)*) => {
        $crate::cli::out::line(::std::format_args!($($arg)*))
    };
}

/// `eprintln!` that ignores a closed stderr instead of panicking (there is nowhere left to
/// report to).
macro_rules! eprintln {
    ($($arg:tt)*) => {
        $crate::cli::out::err_line(::std::format_args!($($arg)*))
    };
}

pub mod out;

mod args;
mod limits;
pub mod planner;
mod plant;
mod progress;
mod tables;

pub mod experiment;
pub mod map;

pub mod collect;
pub mod demo;
pub mod eval;
pub mod forest;
pub mod grasp;
pub mod pairs;
pub mod run;
pub mod servo;
pub mod track;
pub mod train;
pub mod transfer;
pub mod workspace;
pub mod write;

/// Learning dexterous in-hand manipulation for underactuated hands (Morgan et al.).
#[derive(Debug, Parser)]
#[command(name = "dexmanip", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
// Parsed once per process: the size of the largest variant (`run`'s options) costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Subcommand)]
pub enum Command {
    /// The whole pipeline: collect → train → Table I → letters → report.md and plots.
    Demo(demo::Args),
    /// Collect action-reaction pairs from the energy model (Sec. IV-B).
    Collect(collect::Args),
    /// Train the learned map h: (X, Ẋ, T) → ȧ on collected pairs (prints the k-fold R²);
    /// with `--real`, adapted to a hand by the pairs observed on it.
    Train(train::TrainArgs),
    /// Action–reaction pairs observed on a hand, from its run logs (for `train --real`).
    Pairs(pairs::PairsArgs),
    /// A map adapted to a hand: retrained on its simulated pairs and pairs observed on the hand.
    Refit(train::RefitArgs),
    /// The paper's experiments in simulation: table1, robustness, contact-change.
    #[command(subcommand)]
    Eval(eval::EvalCommand),
    /// Write capital letters with the POM (the handwriting task, Sec. V-B).
    Write(write::WriteArgs),
    /// The grasp frame, contact triangle and virtual radius of three contact points.
    Grasp(grasp::Args),
    /// Random-forest regression on CSV files: fit, predict, info.
    Forest(forest::Args),
    /// The reachable POM set of a grasp under a validity rule (flood fill), with Table I's
    /// waypoints inside it.
    Workspace(workspace::Args),
    /// Dynamixel servos: scan, ping, read, write, monitor, and an emulated bus (emulate).
    Servo(servo::Args),
    /// AprilTag tracking: tags, poses and the hand state from image files; `render` synthetic
    /// frames with ground truth; `calibrate-rig` from a tag board on the palm.
    Track(track::Args),
    /// Alg. 1 on a Model O with cameras, or on its digital twin (`--hand twin`): the letters,
    /// waypoints, random goals or the contact-change C, with a JSON Lines log (docs/physical.md).
    Run(run::Args),
    /// A run log (`dexmanip run --log`) as the demo's letter table, loop figures and plots.
    Report(run::ReportArgs),
}

/// Why a subcommand failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CliError {
    /// The user's input was wrong (exit code 2).
    #[error("{0}")]
    BadInput(String),
    /// Running failed (exit code 1).
    #[error("{0}")]
    Failed(String),
    /// A run was stopped by SIGINT or SIGTERM and ended safely (exit code 130, as a shell
    /// reports a process ended by Ctrl-C).
    #[error("{0}")]
    Interrupted(String),
}

impl From<crate::output::OutputError> for CliError {
    fn from(e: crate::output::OutputError) -> Self {
        if e.is_bad_input() {
            CliError::BadInput(e.to_string())
        } else {
            CliError::Failed(e.to_string())
        }
    }
}

impl CliError {
    /// The process exit code for this error.
    #[must_use]
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::BadInput(_) => 2,
            CliError::Failed(_) => 1,
            CliError::Interrupted(_) => 130,
        }
    }
}

/// Runs a parsed command line.
///
/// # Errors
/// The subcommand's [`CliError`].
pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Demo(args) => demo::run(&args),
        Command::Collect(args) => collect::run(&args),
        Command::Train(args) => train::train(&args),
        Command::Pairs(args) => pairs::run(&args),
        Command::Refit(args) => train::refit(&args),
        Command::Eval(cmd) => eval::eval(&cmd),
        Command::Write(args) => write::write(&args),
        Command::Grasp(args) => grasp::run(&args),
        Command::Servo(args) => servo::run(&args),
        Command::Workspace(args) => workspace::run(&args),
        Command::Forest(args) => forest::run(&args),
        Command::Track(args) => track::run(&args),
        Command::Run(args) => run::run(&args),
        Command::Report(args) => run::report(&args),
    }
}

/// Parses the process's arguments, runs them and returns the exit code.
#[must_use]
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let code = match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::from(err.exit_code())
        }
    };
    out::finish();
    code
}
