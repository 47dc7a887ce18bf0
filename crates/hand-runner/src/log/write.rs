//! Writing a run log: each record one line, written whole and flushed.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use super::{LogError, Record};

/// Writes a run log: each record one line, written whole and flushed.
#[derive(Debug)]
pub struct LogWriter {
    path: PathBuf,
    file: File,
    line: Vec<u8>,
}

impl LogWriter {
    /// Creates the log at `path` (which must not exist).
    ///
    /// # Errors
    /// [`LogError::Exists`] or [`LogError::Io`].
    pub fn create(path: &Path) -> Result<Self, LogError> {
        let file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(|e| {
                if e.kind() == std::io::ErrorKind::AlreadyExists {
                    LogError::Exists(path.to_owned())
                } else {
                    LogError::Io {
                        path: path.to_owned(),
                        source: e,
                    }
                }
            })?;
        Ok(Self {
            path: path.to_owned(),
            file,
            line: Vec::with_capacity(1024),
        })
    }

    /// The log's path.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends one record as one line (a single `write_all`, then a flush).
    ///
    /// # Errors
    /// [`LogError::Io`].
    pub fn write(&mut self, record: &Record) -> Result<(), LogError> {
        let io = |path: &Path, source| LogError::Io {
            path: path.to_owned(),
            source,
        };
        // A record is plain data (no maps with non-string keys): serialising cannot fail, but an
        // error is reported rather than assumed away. The line's buffer is reused.
        self.line.clear();
        serde_json::to_writer(&mut self.line, record)
            .map_err(|e| io(&self.path, std::io::Error::other(e)))?;
        self.line.push(b'\n');
        self.file
            .write_all(&self.line)
            .map_err(|e| io(&self.path, e))?;
        self.file.flush().map_err(|e| io(&self.path, e))
    }

    /// Flushes the log to the disk (at the end of a run).
    ///
    /// # Errors
    /// [`LogError::Io`].
    pub fn sync(&mut self) -> Result<(), LogError> {
        self.file.sync_all().map_err(|source| LogError::Io {
            path: self.path.clone(),
            source,
        })
    }
}
