//! Running the Python peers of `tests/peers/` (numpy, scipy, scikit-learn, the ROBOTIS SDK).
//!
//! A peer is a Python script under `tests/peers/` that reads one JSON document on standard input
//! and writes one JSON document on standard output. It runs in the virtual environment
//! `.venv-peers/` that `tests/peers/setup.sh` creates from the pinned `tests/peers/requirements.txt`.
//! Peer tests are `#[ignore]`d so that `cargo test --workspace` stays hermetic; CI runs them with
//! `--include-ignored`.

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};

/// Why a peer could not be run or answered badly.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PeerError {
    /// The venv is missing.
    #[error("the peers venv is missing at {path}: run tests/peers/setup.sh")]
    NoVenv {
        /// Where the interpreter was looked for.
        path: PathBuf,
    },
    /// Starting or talking to the interpreter failed.
    #[error("running peer {script}: {source}")]
    Io {
        /// The script.
        script: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The script exited with an error.
    #[error("peer {script} exited with {status}: {stderr}")]
    Failed {
        /// The script.
        script: String,
        /// Its exit status.
        status: std::process::ExitStatus,
        /// What it printed on standard error.
        stderr: String,
    },
    /// The script's output was not JSON.
    #[error("peer {script} printed invalid JSON: {source}")]
    BadJson {
        /// The script.
        script: String,
        /// The parse error.
        source: serde_json::Error,
    },
}

/// The repository root (where `tests/peers/` and `.venv-peers/` live).
#[must_use]
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The peers venv's Python interpreter.
#[must_use]
pub fn python() -> PathBuf {
    repo_root().join(".venv-peers").join("bin").join("python")
}

/// A `Command` running `tests/peers/<script>` in the peers venv, for peers that need more than one
/// JSON document in and out (a client talking to an emulator, a timing loop).
///
/// # Errors
/// [`PeerError::NoVenv`] when the venv has not been set up.
pub fn command(script: &str) -> Result<Command, PeerError> {
    let python = python();
    if !python.exists() {
        return Err(PeerError::NoVenv { path: python });
    }
    let mut cmd = Command::new(python);
    cmd.arg(repo_root().join("tests").join("peers").join(script));
    Ok(cmd)
}

/// Runs `tests/peers/<script>` with `input` as JSON on standard input and returns its JSON output.
///
/// # Errors
/// A [`PeerError`] if the venv is missing, the script fails or prints something other than JSON.
pub fn run_json(script: &str, input: &serde_json::Value) -> Result<serde_json::Value, PeerError> {
    let io = |source| PeerError::Io {
        script: script.to_owned(),
        source,
    };
    let mut child = command(script)?
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(io)?;
    let payload = serde_json::to_vec(input).map_err(|e| PeerError::BadJson {
        script: script.to_owned(),
        source: e,
    })?;
    {
        let mut stdin = child
            .stdin
            .take()
            .ok_or_else(|| io(std::io::Error::other("no stdin pipe")))?;
        stdin.write_all(&payload).map_err(io)?;
    }
    let out = child.wait_with_output().map_err(io)?;
    if !out.status.success() {
        return Err(PeerError::Failed {
            script: script.to_owned(),
            status: out.status,
            stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        });
    }
    serde_json::from_slice(&out.stdout).map_err(|source| PeerError::BadJson {
        script: script.to_owned(),
        source,
    })
}
