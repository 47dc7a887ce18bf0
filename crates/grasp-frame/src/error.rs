//! The crate's one error type.

/// Why a grasp-frame computation refused its input.
///
/// Every variant carries the values involved, so a caller can report them or recover.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GraspError {
    /// A coordinate of a contact point is NaN or infinite.
    #[error("contact p{index} has a non-finite coordinate: ({x}, {y}, {z})")]
    NonFiniteContact {
        /// Which contact (1, 2 or 3, as in the paper).
        index: usize,
        /// Its x coordinate, m.
        x: f64,
        /// Its y coordinate, m.
        y: f64,
        /// Its z coordinate, m.
        z: f64,
    },
    /// Two contacts are closer than [`COINCIDENT_TOLERANCE`](crate::COINCIDENT_TOLERANCE).
    #[error(
        "contacts p{first} and p{second} coincide: {distance:e} m apart (tolerance {tolerance:e} m)"
    )]
    CoincidentContacts {
        /// The first contact (1-based).
        first: usize,
        /// The second contact (1-based).
        second: usize,
        /// Their distance, m.
        distance: f64,
        /// The tolerance they failed, m.
        tolerance: f64,
    },
    /// A coordinate of a contact is so large that the triangle's sides and area overflow.
    #[error(
        "contact p{index} = ({x:e}, {y:e}, {z:e}) m is out of range: coordinates must be within ±{max:e} m"
    )]
    ContactOutOfRange {
        /// Which contact (1, 2 or 3).
        index: usize,
        /// Its x coordinate, m.
        x: f64,
        /// Its y coordinate, m.
        y: f64,
        /// Its z coordinate, m.
        z: f64,
        /// The largest magnitude accepted, m.
        max: f64,
    },
    /// The three contacts lie on one line: the flatness ratio 2·area / (longest side)² is below
    /// [`COLLINEAR_TOLERANCE`](crate::COLLINEAR_TOLERANCE).
    #[error("contacts are collinear: 2·area/longest² = {ratio:e} (tolerance {tolerance:e})")]
    CollinearContacts {
        /// 2·area / (longest side)², dimensionless (√3/2 ≈ 0.866 for an equilateral triangle).
        ratio: f64,
        /// The tolerance it failed.
        tolerance: f64,
    },
    /// A side length of a contact triangle is not finite or not positive.
    #[error("triangle side {name} = {value} m is not a finite positive length")]
    InvalidSide {
        /// `t_12`, `t_23` or `t_31`.
        name: &'static str,
        /// The value given, m.
        value: f64,
    },
    /// The side lengths break the strict triangle inequality: one is at least the sum of the others.
    #[error("sides t_12 = {t_12} m, t_23 = {t_23} m, t_31 = {t_31} m do not form a triangle")]
    TriangleInequality {
        /// |p1 p2|, m.
        t_12: f64,
        /// |p2 p3|, m.
        t_23: f64,
        /// |p3 p1|, m.
        t_31: f64,
    },
    /// A pose, transform or twist has a NaN or infinite component.
    #[error("{what} has a non-finite component")]
    NonFinite {
        /// What was given.
        what: &'static str,
    },
    /// A feature vector of the wrong length was decoded.
    #[error("feature vector has {found} values, expected {expected}")]
    FeatureLength {
        /// [`FEATURE_COUNT`](crate::FEATURE_COUNT).
        expected: usize,
        /// The length given.
        found: usize,
    },
}

/// `Result` with [`GraspError`].
pub type Result<T> = std::result::Result<T, GraspError>;
