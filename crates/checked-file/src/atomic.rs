//! Replacing a file atomically: a temporary sibling, synced, renamed over the target.

use std::fs::{File, OpenOptions};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A temporary file that is removed when dropped, unless it was renamed into place.
struct Temporary {
    path: PathBuf,
    armed: bool,
}

impl Drop for Temporary {
    fn drop(&mut self) {
        if self.armed {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Creates a fresh temporary sibling of `path`: `.NAME.PID.N.tmp` in the same directory (so
/// that the rename stays within one file system), N counting within the process, created
/// exclusively so that no other writer's temporary file is touched.
fn temporary_for(path: &Path) -> io::Result<Temporary> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "not a file name"))?
        .to_string_lossy()
        .into_owned();
    loop {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = path.with_file_name(format!(".{name}.{}.{n}.tmp", std::process::id()));
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(_) => {
                return Ok(Temporary {
                    path: tmp,
                    armed: true,
                });
            }
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {}
            Err(e) => return Err(e),
        }
    }
}

/// Runs `save` on a fresh temporary sibling of `path` (an empty file that `save` overwrites),
/// syncs it to disk, renames it over `path` and syncs the directory. On any failure — `save`'s
/// error, a failed sync or rename, or a panic in `save` — the temporary file is removed and
/// `path` is untouched. `io_error` turns the writer's own I/O failures (creating, syncing,
/// renaming) into `E`.
///
/// # Errors
/// The error of `save`, or `io_error`'s.
pub fn save_atomically<E>(
    path: &Path,
    save: impl FnOnce(&Path) -> Result<(), E>,
    io_error: impl FnOnce(io::Error) -> E,
) -> Result<(), E> {
    let mut tmp = match temporary_for(path) {
        Ok(t) => t,
        Err(e) => return Err(io_error(e)),
    };
    save(&tmp.path)?;
    let commit = File::open(&tmp.path)
        .and_then(|f| f.sync_all())
        .and_then(|()| std::fs::rename(&tmp.path, path));
    if let Err(e) = commit {
        return Err(io_error(e));
    }
    tmp.armed = false;
    // The rename is durable once the directory is synced; a directory that cannot be opened or
    // synced (some file systems refuse) leaves the new file in place all the same.
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically (see [`save_atomically`]).
///
/// # Errors
/// The I/O error of creating, writing, syncing or renaming the temporary file.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> io::Result<()> {
    save_atomically(path, |tmp| std::fs::write(tmp, bytes), |e| e)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn replaces_the_whole_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.bin");
        write_atomically(&path, b"first").unwrap();
        write_atomically(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        assert_eq!(names(dir.path()), ["a.bin"]);
    }

    #[test]
    fn a_failing_writer_leaves_the_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.bin");
        write_atomically(&path, b"good").unwrap();
        let r: Result<(), String> = save_atomically(
            &path,
            |tmp| {
                std::fs::write(tmp, b"half").unwrap();
                Err("disk full".into())
            },
            |e| e.to_string(),
        );
        assert_eq!(r, Err("disk full".to_owned()));
        assert_eq!(std::fs::read(&path).unwrap(), b"good");
        assert_eq!(names(dir.path()), ["a.bin"]);
    }

    #[test]
    fn a_failed_sync_or_rename_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        // The writer removes its file: syncing it fails.
        let path = dir.path().join("b.bin");
        let r = save_atomically(
            &path,
            |tmp| std::fs::remove_file(tmp).map_err(|e| e.kind()),
            |e| e.kind(),
        );
        assert_eq!(r, Err(io::ErrorKind::NotFound));
        // The target is a non-empty directory: the rename fails.
        let target = dir.path().join("d");
        std::fs::create_dir(&target).unwrap();
        std::fs::write(target.join("inside"), b"x").unwrap();
        assert!(write_atomically(&target, b"bytes").is_err());
        assert!(target.join("inside").exists());
        assert_eq!(names(dir.path()), ["d"]);
    }

    #[test]
    fn a_panicking_writer_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.bin");
        let caught = std::panic::catch_unwind(|| {
            let _ = save_atomically(
                &path,
                |tmp| -> Result<(), io::Error> {
                    std::fs::write(tmp, b"half").unwrap();
                    panic!("writer bug");
                },
                |e| e,
            );
        });
        assert!(caught.is_err());
        assert!(names(dir.path()).is_empty());
    }

    #[test]
    fn an_unusable_directory_is_an_error_before_writing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("missing").join("x.bin");
        let mut called = false;
        let r = save_atomically(
            &path,
            |_| {
                called = true;
                Ok(())
            },
            |e| e.kind(),
        );
        assert_eq!(r, Err(io::ErrorKind::NotFound));
        assert!(!called);
        assert!(write_atomically(Path::new("/"), b"x").is_err());
    }
}
