//! The demo's one error type.

use std::path::PathBuf;

/// Why the demo could not run or write its results.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DemoError {
    /// The output directory cannot be used (it is a file, or cannot be created).
    #[error("output directory {path}: {reason}")]
    OutDir {
        /// The path given.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A demo parameter is out of range.
    #[error("demo parameter {name} = {value} is invalid: {reason}")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// The value given.
        value: String,
        /// What it must satisfy.
        reason: &'static str,
    },
    /// Collecting pairs from the energy model failed.
    #[error("collection: {0}")]
    Collect(#[from] underactuated_energy::EnergyError),
    /// Training or cross-validating the learned map failed.
    #[error("learned map: {0}")]
    Learn(#[from] pom_control::LearnedMapError),
    /// Training the feasibility model failed.
    #[error("feasibility model: {0}")]
    Feasibility(#[from] pom_control::FeasibilityError),
    /// A simulated experiment could not run.
    #[error("experiment: {0}")]
    Experiment(#[from] pom_control::experiments::ExperimentError),
    /// Alg. 1 refused its parameters or a goal.
    #[error("control: {0}")]
    Control(#[from] pom_control::ControlError),
    /// The letters through the rendered cameras could not be set up.
    #[error("vision in the loop: {0}")]
    Vision(#[from] crate::vision::VisionError),
    /// A plot could not be drawn or encoded.
    #[error("plot {name}: {reason}")]
    Plot {
        /// The plot's file stem.
        name: String,
        /// What failed.
        reason: String,
    },
    /// A file could not be written or read.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What failed.
        reason: String,
    },
}

impl From<crate::plot::PlotError> for DemoError {
    /// A figure that cannot be drawn or encoded is [`DemoError::Plot`], a file that cannot be
    /// written [`DemoError::Io`], with the same text.
    fn from(e: crate::plot::PlotError) -> Self {
        use crate::plot::PlotError;
        match e {
            PlotError::Io { path, source } => DemoError::Io {
                path,
                reason: source.to_string(),
            },
            PlotError::Draw { name, reason } => DemoError::Plot { name, reason },
            PlotError::Encode { name, source } => DemoError::Plot {
                name,
                reason: source.to_string(),
            },
            PlotError::Font => DemoError::Plot {
                name: "font".into(),
                reason: "the embedded DejaVu Sans cannot be parsed".into(),
            },
        }
    }
}

/// `Result` with [`DemoError`].
pub type Result<T> = std::result::Result<T, DemoError>;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::PlotError;

    #[test]
    fn plot_errors_keep_their_text_and_kind() {
        let draw = PlotError::Draw {
            name: "table_one_paper".into(),
            reason: "no ink".into(),
        };
        let text = draw.to_string();
        let e = DemoError::from(draw);
        assert!(
            matches!(&e, DemoError::Plot { name, reason } if name == "table_one_paper" && reason == "no ink")
        );
        assert_eq!(e.to_string(), text);
        let io = PlotError::Io {
            path: "plots/a.png".into(),
            source: std::io::Error::other("disk full"),
        };
        let text = io.to_string();
        let e = DemoError::from(io);
        assert!(
            matches!(&e, DemoError::Io { path, reason } if path.as_os_str() == "plots/a.png" && reason == "disk full")
        );
        assert_eq!(e.to_string(), text);
        let font = DemoError::from(PlotError::Font);
        assert!(matches!(&font, DemoError::Plot { name, .. } if name == "font"));
        assert_eq!(font.to_string(), PlotError::Font.to_string());
    }
}
