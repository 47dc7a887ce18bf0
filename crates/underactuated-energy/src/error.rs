//! The crate's one error type.

use std::path::PathBuf;

use checked_file::SharedIoError;
use grasp_frame::GraspError;

use crate::validity::Invalidity;

/// Why a model, a solve, a grasp or a dataset operation refused its input or failed.
///
/// Every variant carries the values involved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EnergyError {
    /// A model field is out of its domain. `field` is the path of the field in the model file,
    /// e.g. `fingers[1].joints[0].stiffness`.
    #[error("invalid model field {field} = {value}: {reason}")]
    InvalidModel {
        /// The path of the field.
        field: String,
        /// Its value (NaN when the problem is a count).
        value: f64,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A model file is not valid JSON or does not match the schema: `field` is the path of the
    /// first bad field (a missing, unknown or wrongly typed one), `None` for malformed JSON, whose
    /// message gives the line and column.
    #[error("model file: {}{message}", field.as_ref().map(|f| format!("{f}: ")).unwrap_or_default())]
    ModelFile {
        /// The path of the bad field, e.g. `fingers[1].joints[0].stiffness`.
        field: Option<String>,
        /// What is wrong (with the parser's message).
        message: String,
    },
    /// A parameter of a solver, a validity check or a collection is out of its domain.
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A slice had the wrong length.
    #[error("{what}: expected {expected} values, found {found}")]
    DimensionMismatch {
        /// What was passed.
        what: &'static str,
        /// The length needed.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// An input value is NaN or infinite.
    #[error("{what} is not finite")]
    NonFinite {
        /// What was passed.
        what: &'static str,
    },
    /// A contact point is not in its finger's plane, so the finger cannot reach it.
    #[error(
        "contact {finger} is {distance:e} m out of finger {finger}'s plane (tolerance {tolerance:e} m)"
    )]
    OutOfPlane {
        /// The finger (0-based; finger i holds contact p(i+1)).
        finger: usize,
        /// The distance to the plane, m.
        distance: f64,
        /// The tolerance, m.
        tolerance: f64,
    },
    /// A contact point is out of a finger's reach.
    #[error(
        "contact {finger} is {distance} m from the finger base, outside its reach [{min}, {max}] m"
    )]
    Unreachable {
        /// The finger (0-based).
        finger: usize,
        /// The distance from the proximal pivot to the contact point, m.
        distance: f64,
        /// The shortest reach, m.
        min: f64,
        /// The longest reach, m.
        max: f64,
    },
    /// A joint angle is outside its limits (inverse kinematics, or an equilibrium that would need
    /// the joint beyond its stop while every constraint stays active).
    #[error(
        "finger {finger} joint {joint} at {angle} rad is outside its limits [{lower}, {upper}] rad"
    )]
    JointLimit {
        /// The finger (0-based).
        finger: usize,
        /// The joint within the finger (0 = proximal).
        joint: usize,
        /// The angle, rad.
        angle: f64,
        /// The lower limit, rad.
        lower: f64,
        /// The upper limit, rad.
        upper: f64,
    },
    /// An actuator position is outside the range that the joint limits allow.
    #[error("actuator {actuator} at {value} rad is outside [{min}, {max}] rad")]
    ActuationOutOfRange {
        /// The actuator (0-based, = finger).
        actuator: usize,
        /// The requested position, rad.
        value: f64,
        /// The lowest position, rad.
        min: f64,
        /// The highest position, rad.
        max: f64,
    },
    /// The minimiser did not reach the tolerance.
    #[error(
        "the equilibrium solve did not converge in {iterations} iterations (residual {residual:e})"
    )]
    NotConverged {
        /// Iterations used.
        iterations: usize,
        /// The last KKT residual (max-norm of constraint and stationarity residuals).
        residual: f64,
    },
    /// The KKT matrix became singular (a singular configuration, e.g. a fully stretched finger
    /// or contacts whose constraint gradients are dependent).
    #[error("singular KKT system at iteration {iteration}")]
    Singular {
        /// The iteration at which the factorisation failed.
        iteration: usize,
    },
    /// The equilibrium was found but the grasp is not valid.
    #[error("invalid grasp: {reason}")]
    InvalidGrasp {
        /// Which check failed, with its values.
        reason: Invalidity,
    },
    /// A validity rule name that is not a preset.
    #[error("unknown validity rule {name:?}: the rules are paper and physical")]
    UnknownRule {
        /// The name given.
        name: String,
    },
    /// A validity rule whose parts contradict each other or its name.
    #[error("contradictory validity rule: {message}")]
    ContradictoryRule {
        /// What contradicts what.
        message: String,
    },
    /// A random grasp could not be found.
    #[error("no valid random grasp in {attempts} attempts ({rejected})")]
    NoGraspFound {
        /// Attempts made.
        attempts: usize,
        /// Which check rejected the draws.
        rejected: GraspRejections,
    },
    /// Collection could not take a valid step from any grasp of a triangle (the loop is bounded
    /// so that impossible settings end here instead of running for ever).
    #[error(
        "triangle {triangle}: no valid step of {min}–{max} rad in {attempts} attempts from {grasps} grasps; last rejection: {last}"
    )]
    NoValidStep {
        /// The triangle's index.
        triangle: usize,
        /// Smallest step size, rad.
        min: f64,
        /// Largest step size, rad.
        max: f64,
        /// Steps tried.
        attempts: usize,
        /// Grasps they were tried from.
        grasps: usize,
        /// Why the last step was rejected.
        last: Box<EnergyError>,
    },
    /// A triangle or frame error from `grasp-frame` (impossible triangle, degenerate contacts).
    #[error(transparent)]
    Grasp(#[from] GraspError),
    /// A dataset file that is not a sound container: bad magic, unsupported version,
    /// truncated, trailing bytes, impossible lengths or a checksum mismatch.
    #[error("dataset file: {0}")]
    File(#[from] checked_file::FileError),
    /// The payload does not decode or does not match the header's shape.
    #[error("corrupt dataset: {message}")]
    CorruptDataset {
        /// What is wrong.
        message: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error (`source()` is the `std::io::Error` itself; shared so the error stays
        /// `Clone`).
        source: SharedIoError,
    },
    /// Writing CSV to the caller's writer failed ([`Pairs::write_csv`](crate::Pairs::write_csv);
    /// to a file, [`Pairs::to_csv`](crate::Pairs::to_csv) reports [`EnergyError::Io`] instead).
    #[error("writing CSV: {source}")]
    Csv {
        /// The writer's I/O error, or csv's own error inside an `io::Error` of kind `Other`.
        source: SharedIoError,
    },
}

/// How many random grasp draws each check rejected ([`EnergyError::NoGraspFound`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct GraspRejections {
    /// Draws whose fingertips could not be placed (kinematics failed).
    pub kinematics: usize,
    /// Draws whose three contacts make no triangle (collinear or coincident).
    pub triangle: usize,
    /// Draws whose virtual radius is outside the range asked for.
    pub radius: usize,
    /// Draws whose grasp is not valid (no equilibrium, or force closure fails).
    pub validity: usize,
}

impl std::fmt::Display for GraspRejections {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "rejected by: virtual radius out of range {}, grasp validity {}, kinematics {}, degenerate triangle {}",
            self.radius, self.validity, self.kinematics, self.triangle
        )
    }
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, EnergyError>;
