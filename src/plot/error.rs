//! The plots' one error type.

use std::path::PathBuf;

/// Why a figure could not be drawn, encoded or written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// The embedded font cannot be parsed (a broken build, never the user's input).
    #[error("plot font: the embedded DejaVu Sans cannot be parsed")]
    Font,
    /// plotters could not draw the figure. Its errors are generic over the backend (SVG or
    /// bitmap), so their text is kept.
    #[error("plot {name}: {reason}")]
    Draw {
        /// The figure's file stem or path.
        name: String,
        /// What plotters reported.
        reason: String,
    },
    /// The bitmap could not be encoded as PNG.
    #[error("plot {name}: {source}")]
    Encode {
        /// The figure's file stem or path.
        name: String,
        /// The encoder's error.
        #[source]
        source: png::EncodingError,
    },
    /// A file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What failed.
        #[source]
        source: std::io::Error,
    },
}

/// `Result` with [`PlotError`].
pub type Result<T> = std::result::Result<T, PlotError>;
