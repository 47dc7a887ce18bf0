//! The `dexmanip` command line.

use std::process::ExitCode;

fn main() -> ExitCode {
    dexmanip::cli::main()
}
