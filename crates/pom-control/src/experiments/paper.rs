//! The paper's objects and figures, in SI units: Table I's five objects (Sec. V-A), the
//! handwriting object and the letter table under Fig. 5 (Sec. V-B), the contact changes of
//! Sec. V-C.

use grasp_frame::{ContactTriangle, GraspError};
use serde::{Deserialize, Serialize};

// The writing task's object and contact changes are Alg. 1's core (a runner on a real hand uses
// them without the simulation); the experiments name them here as before.
pub use crate::letters::{CONTACT_CHANGES, ContactChange, WRITING_OBJECT, WRITING_POM_HEIGHT};

/// A contact triangle from its sides (T = {|p1p2|, |p2p3|, |p3p1|}), m.
///
/// # Errors
/// [`GraspError`] for sides that are no triangle.
pub fn triangle(sides: [f64; 3]) -> Result<ContactTriangle, GraspError> {
    ContactTriangle::from_sides(sides[0], sides[1], sides[2])
}

/// One of Table I's objects with the paper's figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PaperObject {
    /// Object number (1–5).
    pub object: usize,
    /// T, m.
    pub sides: [f64; 3],
    /// Waypoints completed in 100 iterations (of 500).
    pub completed_100: usize,
    /// Mean distance travelled per completed waypoint at 100 iterations, m.
    pub traveled_100: f64,
    /// Waypoints completed in 300 iterations.
    pub completed_300: usize,
    /// Mean distance travelled at 300 iterations, m.
    pub traveled_300: f64,
}

impl PaperObject {
    /// The object's contact triangle.
    ///
    /// # Errors
    /// Never for the paper's objects; [`GraspError`] for a user's object that is no triangle.
    pub fn triangle(&self) -> Result<ContactTriangle, GraspError> {
        triangle(self.sides)
    }
}

/// Table I of the paper.
pub const TABLE_ONE: [PaperObject; 5] = [
    PaperObject {
        object: 1,
        sides: [0.091, 0.061, 0.091],
        completed_100: 211,
        traveled_100: 0.017,
        completed_300: 334,
        traveled_300: 0.020,
    },
    PaperObject {
        object: 2,
        sides: [0.067, 0.042, 0.067],
        completed_100: 318,
        traveled_100: 0.018,
        completed_300: 441,
        traveled_300: 0.020,
    },
    PaperObject {
        object: 3,
        sides: [0.074, 0.048, 0.078],
        completed_100: 243,
        traveled_100: 0.018,
        completed_300: 397,
        traveled_300: 0.021,
    },
    PaperObject {
        object: 4,
        sides: [0.073, 0.052, 0.073],
        completed_100: 358,
        traveled_100: 0.019,
        completed_300: 499,
        traveled_300: 0.024,
    },
    PaperObject {
        object: 5,
        sides: [0.077, 0.047, 0.067],
        completed_100: 297,
        traveled_100: 0.019,
        completed_300: 417,
        traveled_300: 0.022,
    },
];

/// One row of the paper's letter table under Fig. 5 (the physical hand).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PaperLetter {
    /// The letter.
    pub letter: char,
    /// Its waypoints.
    pub waypoints: usize,
    /// Time, s.
    pub time: f64,
    /// Point-to-point length, m.
    pub ptp: f64,
    /// Distance travelled, m.
    pub traveled: f64,
    /// Waypoint error, mean, m.
    pub error_mean: f64,
    /// Waypoint error, standard deviation, m.
    pub error_sd: f64,
}

const fn paper_letter(
    letter: char,
    waypoints: usize,
    time: f64,
    ptp_cm: f64,
    traveled_cm: f64,
    mean_mm: f64,
    sd_mm: f64,
) -> PaperLetter {
    PaperLetter {
        letter,
        waypoints,
        time,
        ptp: ptp_cm / 100.0,
        traveled: traveled_cm / 100.0,
        error_mean: mean_mm / 1000.0,
        error_sd: sd_mm / 1000.0,
    }
}

/// The paper's letter table under Fig. 5, as printed there (s, cm, mm) and kept in SI.
pub const PAPER_LETTERS: [PaperLetter; 5] = [
    paper_letter('A', 7, 24.2, 3.92, 4.60, 1.01, 0.33),
    paper_letter('B', 7, 21.5, 4.42, 5.31, 0.85, 0.24),
    paper_letter('C', 4, 9.3, 1.91, 2.13, 0.85, 0.32),
    paper_letter('D', 5, 28.9, 3.68, 4.72, 1.6, 0.38),
    paper_letter('E', 7, 20.6, 2.85, 3.10, 1.5, 0.2),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_figures_are_every_objects_a_triangle() {
        for o in &TABLE_ONE {
            assert!(o.triangle().is_ok(), "object {}", o.object);
        }
        for c in &CONTACT_CHANGES {
            assert!(triangle(c.sides).is_ok());
        }
        assert!(triangle(WRITING_OBJECT).is_ok());
        // The letter table's units: C is 1.91 cm point to point, its error 0.85 mm.
        let c = PAPER_LETTERS[2];
        assert!((c.ptp - 0.0191).abs() < 1e-12 && (c.error_mean - 0.85e-3).abs() < 1e-12);
    }
}
