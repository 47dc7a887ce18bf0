//! An I/O error that error types which are `Clone` and `PartialEq` can hold.

use std::fmt;
use std::io;
use std::ops::Deref;
use std::sync::Arc;

/// An [`io::Error`] shared behind an [`Arc`], so that an error enum holding it can stay `Clone`
/// and `PartialEq` (which `io::Error` is not) and still keep the I/O error whole: its kind, its OS
/// error number, its message.
///
/// It dereferences to the `io::Error` (`kind()`, `raw_os_error()`, `get_ref()`); two are equal
/// when their kinds and messages are. The dexmanip crates' file errors hold one as their source:
/// `Io { path, source }` with the message `"{path}: {source}"`, as `tag_tracker::TagError::Io`
/// holds a plain `io::Error`.
///
/// It does not implement [`std::error::Error`] itself, on purpose: an enum deriving
/// `thiserror::Error` with a `#[source] source: SharedIoError` field then returns the `io::Error`
/// itself from `source()` (thiserror's method call reaches it through [`Deref`]), so a caller's
/// `source().downcast_ref::<std::io::Error>()` finds it, as it would a plain `io::Error` field.
///
/// # Example
/// ```
/// use checked_file::SharedIoError;
///
/// #[derive(Debug, Clone, PartialEq, thiserror::Error)]
/// enum MyError {
///     #[error("{path}: {source}")]
///     Io { path: std::path::PathBuf, source: SharedIoError },
/// }
///
/// let path = std::path::Path::new("/nonexistent/file");
/// let e = std::fs::read(path).map_err(|e| MyError::Io { path: path.into(), source: e.into() });
/// let e = e.unwrap_err();
/// assert!(e.to_string().starts_with("/nonexistent/file: "));
/// let io = std::error::Error::source(&e).and_then(|s| s.downcast_ref::<std::io::Error>());
/// assert_eq!(io.map(std::io::Error::kind), Some(std::io::ErrorKind::NotFound));
/// assert_eq!(e.clone(), e);
/// ```
#[derive(Clone)]
pub struct SharedIoError(Arc<io::Error>);

impl SharedIoError {
    /// The I/O error.
    #[must_use]
    pub fn get(&self) -> &io::Error {
        &self.0
    }
}

impl From<io::Error> for SharedIoError {
    fn from(e: io::Error) -> Self {
        Self(Arc::new(e))
    }
}

impl Deref for SharedIoError {
    type Target = io::Error;

    fn deref(&self) -> &io::Error {
        &self.0
    }
}

impl AsRef<io::Error> for SharedIoError {
    fn as_ref(&self) -> &io::Error {
        &self.0
    }
}

impl PartialEq for SharedIoError {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
            || (self.0.kind() == other.0.kind() && self.0.to_string() == other.0.to_string())
    }
}

impl fmt::Debug for SharedIoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(&*self.0, f)
    }
}

impl fmt::Display for SharedIoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&*self.0, f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, PartialEq, thiserror::Error)]
    enum E {
        #[error("{path}: {source}")]
        Io {
            path: std::path::PathBuf,
            source: SharedIoError,
        },
    }

    #[test]
    fn a_derived_source_is_the_io_error_itself() {
        let e = E::Io {
            path: "a/b".into(),
            source: io::Error::new(io::ErrorKind::NotFound, "gone").into(),
        };
        assert_eq!(e.to_string(), "a/b: gone");
        let source = std::error::Error::source(&e).expect("the io::Error is the source");
        let io = source.downcast_ref::<io::Error>().expect("an io::Error");
        assert_eq!(io.kind(), io::ErrorKind::NotFound);
        assert_eq!(io.to_string(), "gone");
    }

    #[test]
    fn equal_by_kind_and_message() {
        let a = SharedIoError::from(io::Error::new(io::ErrorKind::NotFound, "x"));
        assert_eq!(a, a.clone());
        assert_eq!(a, io::Error::new(io::ErrorKind::NotFound, "x").into());
        assert_ne!(a, io::Error::new(io::ErrorKind::NotFound, "y").into());
        assert_ne!(a, io::Error::other("x").into());
        assert_eq!(format!("{a:?}"), format!("{:?}", a.get()));
    }
}
