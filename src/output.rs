//! Every file the command line and the demo write goes through here: checked before the work,
//! written atomically.
//!
//! The rules (`docs/reliability.md`):
//! - **Atomic outputs.** A file is written to a temporary sibling (`.NAME.PID.N.tmp`, same
//!   directory, so the rename is atomic), synced, then renamed over the target
//!   ([`checked_file::save_atomically`]). A failed write —
//!   disk full, `ulimit -f`, a killed process — leaves the previous file untouched, and the
//!   temporary file is removed.
//! - **Distinct paths.** An output may not be one of the command's inputs, nor another of its
//!   outputs (compared as files: the same inode through a link, or the same canonical path).
//! - **Checked first.** Every output's directory must exist and accept a new file before any
//!   work starts, so a bad path fails in milliseconds, not after a cross-validation.

use std::io;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// Why an output cannot be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// An output path that cannot be written (bad input: nothing was done).
    #[error("{flag} {path}: {reason}")]
    Unusable {
        /// The flag or argument naming the path.
        flag: String,
        /// The path.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// An output that is also an input or another output (bad input: nothing was done).
    #[error("{output} {path} is the same file as {other}: refusing to overwrite it")]
    SamePath {
        /// The output's flag.
        output: String,
        /// The output's path.
        path: PathBuf,
        /// The flag of the input or output it coincides with.
        other: String,
    },
    /// Writing or renaming failed (the previous file, if any, is untouched).
    #[error("writing {path}: {reason}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

impl OutputError {
    /// Whether the error is the user's (exit code 2) rather than a failure while writing.
    #[must_use]
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, OutputError::Write { .. })
    }
}

/// Runs `save` on a fresh temporary sibling of `path`, syncs it, then renames it over `path`;
/// the temporary file is removed on every failure (the workspace's one atomic writer,
/// [`checked_file::save_atomically`]). `io_error` turns a create, sync or rename failure into
/// `E`.
///
/// # Errors
/// The error of `save`, or `io_error`'s when creating, syncing or renaming fails.
pub fn save_atomically_with<E>(
    path: &Path,
    save: impl FnOnce(&Path) -> Result<(), E>,
    io_error: impl FnOnce(&Path, io::Error) -> E,
) -> Result<(), E> {
    checked_file::save_atomically(path, save, |e| io_error(path, e))
}

/// [`save_atomically_with`] for a `save` whose error is displayed.
///
/// # Errors
/// [`OutputError::Write`] naming `path`.
pub fn save_atomically<E: std::fmt::Display>(
    path: &Path,
    save: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), OutputError> {
    let write = |p: &Path, reason: String| OutputError::Write {
        path: p.to_path_buf(),
        reason,
    };
    save_atomically_with(
        path,
        |tmp| save(tmp).map_err(|e| write(path, e.to_string())),
        |p, e| write(p, e.to_string()),
    )
}

/// Writes `bytes` to `path` atomically.
///
/// # Errors
/// [`OutputError::Write`] naming `path`.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    save_atomically(path, |tmp| std::fs::write(tmp, bytes))
}

/// What identifies a file: its device and inode when it exists, else its canonical path (the
/// canonical parent joined with the name).
#[derive(Debug, PartialEq, Eq)]
enum Identity {
    Inode(u64, u64),
    Path(PathBuf),
}

fn identity(path: &Path) -> Option<Identity> {
    if let Ok(m) = std::fs::metadata(path) {
        return Some(Identity::Inode(m.dev(), m.ino()));
    }
    let parent = parent_of(path);
    let canonical = std::fs::canonicalize(parent).ok()?;
    Some(Identity::Path(canonical.join(path.file_name()?)))
}

fn parent_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Checks that `path` can be created or replaced: not a directory, its directory exists and
/// accepts a new file (probed by creating and removing one).
///
/// # Errors
/// [`OutputError::Unusable`] naming the flag, the path and the reason.
pub fn check_writable(flag: &str, path: &Path) -> Result<(), OutputError> {
    let bad = |reason: String| OutputError::Unusable {
        flag: flag.to_owned(),
        path: path.to_path_buf(),
        reason,
    };
    if path.file_name().is_none() {
        return Err(bad("is not a file name".into()));
    }
    if path.is_dir() {
        return Err(bad("is a directory; expected a file path".into()));
    }
    let dir = parent_of(path);
    match std::fs::metadata(dir) {
        Err(e) => return Err(bad(format!("directory {} is unusable: {e}", dir.display()))),
        Ok(m) if !m.is_dir() => {
            return Err(bad(format!("{} is not a directory", dir.display())));
        }
        Ok(_) => {}
    }
    let probe = dir.join(format!(".dexmanip-probe.{}", std::process::id()));
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
        .and_then(|_| std::fs::remove_file(&probe))
        .map_err(|e| bad(format!("cannot create files in {}: {e}", dir.display())))
}

/// Checks a command's outputs before it starts: each writable ([`check_writable`]), none the
/// same file as an input or as another output. `inputs` and `outputs` are (flag, path) pairs.
///
/// # Errors
/// [`OutputError::Unusable`] or [`OutputError::SamePath`].
pub fn check_outputs(
    inputs: &[(&str, &Path)],
    outputs: &[(&str, &Path)],
) -> Result<(), OutputError> {
    let ids: Vec<(&str, Option<Identity>)> = inputs
        .iter()
        .map(|(flag, p)| (*flag, identity(p)))
        .collect();
    let mut seen = ids;
    for (flag, path) in outputs {
        check_writable(flag, path)?;
        let id = identity(path);
        if let Some((other, _)) = seen.iter().find(|(_, o)| id.is_some() && *o == id) {
            return Err(OutputError::SamePath {
                output: (*flag).to_owned(),
                path: path.to_path_buf(),
                other: (*other).to_owned(),
            });
        }
        seen.push((flag, id));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_save_keeps_the_old_file_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.bin");
        write_atomically(&path, b"good").unwrap();
        let err = save_atomically(&path, |tmp| {
            std::fs::write(tmp, b"ha").and_then(|()| Err(io::Error::other("disk full")))
        })
        .unwrap_err();
        assert_eq!(
            err.to_string(),
            format!("writing {}: disk full", path.display())
        );
        assert_eq!(std::fs::read(&path).unwrap(), b"good");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, [std::ffi::OsString::from("a.bin")]);
    }

    #[test]
    fn outputs_are_checked_before_the_work() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in.bin");
        std::fs::write(&input, b"x").unwrap();
        let out = dir.path().join("out.bin");
        check_outputs(&[("input", &input)], &[("--out", &out)]).unwrap();
        let same = dir.path().join(".").join("in.bin");
        assert!(matches!(
            check_outputs(&[("PAIRS", &input)], &[("--out", &same)]),
            Err(OutputError::SamePath { output, other, .. }) if output == "--out" && other == "PAIRS"
        ));
        assert!(matches!(
            check_outputs(&[], &[("--out", &out), ("--csv", &dir.path().join("out.bin"))]),
            Err(OutputError::SamePath { output, other, .. }) if output == "--csv" && other == "--out"
        ));
        let e = check_outputs(&[], &[("--out", Path::new("/proc/x"))]).unwrap_err();
        assert!(e.is_bad_input());
        assert!(
            e.to_string()
                .starts_with("--out /proc/x: cannot create files in /proc"),
            "{e}"
        );
        let e = check_outputs(&[], &[("--out", dir.path())]).unwrap_err();
        assert!(
            e.to_string()
                .ends_with("is a directory; expected a file path"),
            "{e}"
        );
        let e = check_outputs(&[], &[("--out", &input.join("x"))]).unwrap_err();
        assert!(e.to_string().contains("is not a directory"), "{e}");
    }
}
