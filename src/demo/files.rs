//! The output directory and atomic writes: a failed run leaves no half-written file.

use std::path::Path;

use super::error::{DemoError, Result};

/// Creates `dir` (and `dir/plots`) if needed; refuses a path that is a file or cannot be created
/// or written.
///
/// # Errors
/// [`DemoError::OutDir`] naming the path and the reason.
pub fn prepare_out_dir(dir: &Path) -> Result<()> {
    let bad = |reason: String| DemoError::OutDir {
        path: dir.to_path_buf(),
        reason,
    };
    if dir.exists() && !dir.is_dir() {
        return Err(bad("exists and is not a directory".into()));
    }
    std::fs::create_dir_all(dir.join("plots")).map_err(|e| bad(format!("cannot create: {e}")))?;
    let probe = dir.join(".dexmanip-write-probe");
    std::fs::write(&probe, b"")
        .and_then(|()| std::fs::remove_file(&probe))
        .map_err(|e| bad(format!("cannot write: {e}")))
}

fn io(path: &Path, e: impl std::fmt::Display) -> DemoError {
    DemoError::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// Writes `bytes` to `path` through a temporary sibling and a rename.
///
/// # Errors
/// [`DemoError::Io`] when the write or the rename fails (the temporary file is removed).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    save_atomically(path, |tmp| {
        std::fs::write(tmp, bytes).map_err(|e| io(tmp, e))
    })
}

/// Runs `save` on a temporary sibling of `path`, then renames it over `path` (the one atomic
/// writer of the project, [`crate::output::save_atomically_with`]).
///
/// # Errors
/// The error of `save`, or [`DemoError::Io`] when the rename fails (the temporary file is
/// removed either way).
pub fn save_atomically(path: &Path, save: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    crate::output::save_atomically_with(path, save, io)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_is_not_an_output_directory() {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = dir.path().join("f");
        std::fs::write(&file, b"x").expect("write");
        match prepare_out_dir(&file) {
            Err(DemoError::OutDir { path, reason }) => {
                assert_eq!(path, file);
                assert_eq!(reason, "exists and is not a directory");
            }
            other => panic!("expected OutDir, got {other:?}"),
        }
        let below = file.join("sub");
        assert!(matches!(
            prepare_out_dir(&below),
            Err(DemoError::OutDir { path, reason }) if path == below && reason.starts_with("cannot create")
        ));
        prepare_out_dir(&dir.path().join("new/out")).expect("creates nested directories");
        assert!(dir.path().join("new/out/plots").is_dir());
    }

    #[test]
    fn writes_replace_whole_files_and_failures_leave_nothing() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("a.txt");
        write_atomically(&path, b"one").expect("write");
        write_atomically(&path, b"two").expect("rewrite");
        assert_eq!(std::fs::read(&path).expect("read"), b"two");
        let err = save_atomically(&path, |tmp| {
            std::fs::write(tmp, b"half").expect("write");
            Err(DemoError::Io {
                path: tmp.to_path_buf(),
                reason: "boom".into(),
            })
        })
        .unwrap_err();
        assert!(matches!(err, DemoError::Io { reason, .. } if reason == "boom"));
        assert_eq!(std::fs::read(&path).expect("read"), b"two");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .expect("list")
            .map(|e| e.expect("entry").file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("a.txt")]);
    }
}
