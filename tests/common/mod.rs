//! Helpers shared by the command-line integration tests.

use std::process::{Command, Output};

/// Runs the built `dexmanip` binary with `args` and returns what it printed and its status.
pub(crate) fn dexmanip(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dexmanip"))
        .args(args)
        .output()
        .expect("the binary runs")
}
