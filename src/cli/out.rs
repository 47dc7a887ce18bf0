//! Writing the command line's output: what a closed or full stdout does.
//!
//! The rule (see `docs/reliability.md`): a closed pipe (EPIPE) is the reader saying it has seen
//! enough, so the process ends at once, quietly, with status 141 (128 + SIGPIPE, what a shell
//! shows for a Unix tool killed by SIGPIPE); any other write error — no space (ENOSPC), an I/O
//! error — is a failure: one line on stderr and exit 1. Files a command writes are atomic
//! (written whole or not at all), so ending early never leaves a truncated output.

use std::fmt;
use std::io::{self, Write};

/// The exit status after a closed stdout: 128 + SIGPIPE.
pub const BROKEN_PIPE_STATUS: i32 = 141;

/// Writes one line to stdout, handling a closed or failing stdout as the module says.
pub fn line(args: fmt::Arguments<'_>) {
    let mut out = io::stdout().lock();
    let result = out
        .write_fmt(args)
        .and_then(|()| out.write_all(b"\n"))
        .and_then(|()| out.flush());
    if let Err(e) = result {
        drop(out);
        fail(&e);
    }
}

/// Writes one line to stderr; a closed stderr is ignored.
pub fn err_line(args: fmt::Arguments<'_>) {
    let mut err = io::stderr().lock();
    let _ = err.write_fmt(args).and_then(|()| err.write_all(b"\n"));
}

/// Flushes stdout at exit, handling an error as [`line()`] does.
pub fn finish() {
    if let Err(e) = io::stdout().flush() {
        fail(&e);
    }
}

fn fail(e: &io::Error) -> ! {
    if e.kind() == io::ErrorKind::BrokenPipe {
        std::process::exit(BROKEN_PIPE_STATUS);
    }
    err_line(format_args!("error: writing to stdout: {e}"));
    std::process::exit(1);
}

/// Says on stderr that the flag `old` is deprecated in favour of `new` (`how`: what changes, e.g.
/// "the same value, in cm"). The old name keeps working: the note does not change the exit code.
/// The rule it serves (docs/reliability.md): every length on the command line carries its unit in
/// the flag's name.
pub fn deprecated(old: &str, new: &str, how: &str) {
    err_line(format_args!(
        "note: {old} is deprecated: use {new} ({how}); {old} will be removed in a later release"
    ));
}
