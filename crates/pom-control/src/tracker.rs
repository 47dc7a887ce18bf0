//! The `Tracker` seam: what Alg. 1 observes (`Camera.calcT()`, `Camera.readPOM()`).

use nalgebra::{Isometry3, Point3};

/// One observation of the hand-object system, palm frame, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// The three fingertip contacts p1, p2, p3 (from finger markers or the simulation).
    pub contacts: [Point3<f64>; 3],
    /// The pose of the point of manipulation M (an AprilTag on the object, or the simulation).
    pub pom: Isometry3<f64>,
}

/// Something that sees the contacts and the POM: the paper's four-camera AprilTag rig, the
/// simulated tracker, or your own.
pub trait Tracker {
    /// Why an observation failed (a dropped frame, a lost marker).
    type Error: std::error::Error + Send + Sync + 'static;

    /// The contacts and the POM now.
    ///
    /// # Errors
    /// The tracker's error when nothing could be observed this time.
    fn observe(&mut self) -> Result<Observation, Self::Error>;
}

/// A tracker borrowed mutably is a tracker.
impl<T: Tracker + ?Sized> Tracker for &mut T {
    type Error = T::Error;
    fn observe(&mut self) -> Result<Observation, Self::Error> {
        (**self).observe()
    }
}

/// A boxed tracker is a tracker.
impl<T: Tracker + ?Sized> Tracker for Box<T> {
    type Error = T::Error;
    fn observe(&mut self) -> Result<Observation, Self::Error> {
        (**self).observe()
    }
}
