//! The crate's one error type.

use std::path::PathBuf;

use checked_file::SharedIoError;

/// Why a forest operation refused its input or could not complete.
///
/// Every variant carries the values involved, so a caller can report them or recover.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ForestError {
    /// A hyper-parameter is out of its range.
    #[error("parameter {name} = {value} is invalid: expected {expected}")]
    InvalidParameter {
        /// The parameter's name, as the builder method spells it.
        name: &'static str,
        /// The value given, formatted.
        value: String,
        /// What the parameter must be.
        expected: &'static str,
    },
    /// A matrix's data does not have rows × cols values, or rows have different lengths.
    #[error("{what}: expected {expected} values, found {found}")]
    ShapeMismatch {
        /// What was being built or checked.
        what: &'static str,
        /// The number of values expected.
        expected: usize,
        /// The number found.
        found: usize,
    },
    /// Something that must not be empty is.
    #[error("{what} is empty")]
    Empty {
        /// What was empty.
        what: &'static str,
    },
    /// A value is NaN or infinite, or too large for single precision (features are compared as
    /// `f32`, as scikit-learn does).
    #[error("{what} has a non-finite value {value} at row {row}, column {column}")]
    NonFinite {
        /// Which matrix or input.
        what: &'static str,
        /// The row (0-based).
        row: usize,
        /// The column (0-based).
        column: usize,
        /// The value found.
        value: f64,
    },
    /// A name list has the wrong length.
    #[error("{what}: {found} names for {expected} columns")]
    NameCount {
        /// Which names.
        what: &'static str,
        /// The number of columns.
        expected: usize,
        /// The number of names given.
        found: usize,
    },
    /// More features than the compact layout can index.
    #[error("{found} features, at most {max} are supported")]
    TooManyFeatures {
        /// The number of features.
        found: usize,
        /// The limit.
        max: usize,
    },
    /// A forest too large for the compact layout's 31-bit node and leaf indices.
    #[error("{what}: {found} exceeds the compact layout's limit {max}")]
    TooLarge {
        /// What overflowed (internal nodes or leaf value rows).
        what: &'static str,
        /// How many there are.
        found: usize,
        /// The limit.
        max: usize,
    },
    /// An input row has the wrong number of features.
    #[error("input row has {found} features, the forest takes {expected}")]
    FeatureCount {
        /// The forest's feature count.
        expected: usize,
        /// The row's length.
        found: usize,
    },
    /// An output buffer has the wrong length.
    #[error("output buffer has {found} slots, the forest has {expected} outputs")]
    OutputCount {
        /// The forest's output count.
        expected: usize,
        /// The buffer's length.
        found: usize,
    },
    /// A query value is NaN or infinite.
    #[error("input feature {index} is not finite: {value}")]
    NonFiniteInput {
        /// The feature index (0-based).
        index: usize,
        /// The value given.
        value: f64,
    },
    /// The rayon thread pool could not be built.
    #[error("could not build a thread pool of {threads} threads: {message}")]
    ThreadPool {
        /// The requested thread count.
        threads: usize,
        /// rayon's message.
        message: String,
    },
    /// Reading or writing a model file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error (`source()` is the `std::io::Error` itself; shared so the error stays
        /// `Clone`).
        source: SharedIoError,
    },
    /// A model file that is not a sound container: bad magic, unsupported version, truncated,
    /// trailing bytes, impossible lengths or a checksum mismatch.
    #[error("model file: {0}")]
    File(#[from] checked_file::FileError),
    /// The payload could not be decoded.
    #[error("model payload could not be decoded: {message}")]
    Decode {
        /// bincode's message.
        message: String,
    },
    /// The payload decoded but is not a consistent forest.
    #[error("model is inconsistent: {reason}")]
    Corrupt {
        /// What is wrong.
        reason: String,
    },
    /// The observer asked the fit to stop ([`crate::Observe::interrupted`]): nothing was
    /// fitted (in a cross-validation, the fold's fit that was running).
    #[error("interrupted after {trees_done} of {n_trees} trees")]
    Interrupted {
        /// The trees of the stopped fit that were fully grown.
        trees_done: usize,
        /// The trees the fit was to grow.
        n_trees: usize,
    },
    /// Encoding the model failed.
    #[error("model could not be encoded: {message}")]
    Encode {
        /// bincode's message.
        message: String,
    },
}

/// `Result` with [`ForestError`].
pub type Result<T> = std::result::Result<T, ForestError>;
