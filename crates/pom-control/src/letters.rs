//! Capital letters as POM waypoints for the handwriting task (Sec. V-B, Fig. 5).

use nalgebra::{Point3, Vector3};

/// The paper's letters A–E: (letter, waypoints, point-to-point length in m) from the table under
/// Fig. 5.
pub const PAPER_LETTERS: [(char, usize, f64); 5] = [
    ('A', 7, 0.0392),
    ('B', 7, 0.0442),
    ('C', 4, 0.0191),
    ('D', 5, 0.0368),
    ('E', 7, 0.0285),
];

/// The cap height of every letter, m: one font for all 26 capitals. The paper gives A–E only by
/// their waypoint counts and point-to-point lengths (the table under Fig. 5); drawn at a common
/// height with each of A–E as wide as its paper length needs, their mean width equals the height
/// at 9.3 mm (A 16.4, B 8.6, C 4.9, D 11.2, E 5.6 mm wide), so the other letters are drawn in
/// square boxes of that height (a unit stroke box 1 wide and 1 tall).
pub const LETTER_HEIGHT: f64 = 0.0093;

/// The handwriting object (Sec. V-B): T = {7.5, 8.0, 7.8} cm, m.
pub const WRITING_OBJECT: [f64; 3] = [0.075, 0.080, 0.078];
/// POM height for the handwriting task, m.
pub const WRITING_POM_HEIGHT: f64 = 0.075;

/// One part of the letter C of Sec. V-C: the object's triangle and the POM's height above the
/// grasp frame while that part is written.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactChange {
    /// T, m.
    pub sides: [f64; 3],
    /// The POM's height above the grasp frame, m.
    pub pom_height: f64,
}

/// The contact changes of Sec. V-C, one per part of the letter C.
pub const CONTACT_CHANGES: [ContactChange; 3] = [
    ContactChange {
        sides: [0.075, 0.080, 0.078],
        pom_height: 0.075,
    },
    ContactChange {
        sides: [0.069, 0.067, 0.074],
        pom_height: 0.063,
    },
    ContactChange {
        sides: [0.059, 0.059, 0.063],
        pom_height: 0.052,
    },
];

/// Strokes in a unit box (u right, v up), in writing order; the POM visits each point in turn.
fn unit_strokes(c: char) -> Option<&'static [(f64, f64)]> {
    Some(match c {
        'A' => &[
            (0.0, 0.0),
            (0.25, 0.5),
            (0.5, 1.0),
            (0.75, 0.5),
            (1.0, 0.0),
            (0.75, 0.5),
            (0.25, 0.5),
        ],
        'B' => &[
            (0.0, 0.0),
            (0.0, 1.0),
            (0.6, 0.85),
            (0.55, 0.55),
            (0.0, 0.5),
            (0.7, 0.25),
            (0.0, 0.0),
        ],
        'C' => &[(1.0, 1.0), (0.0, 1.0), (0.0, 0.0), (1.0, 0.0)],
        'D' => &[(0.0, 0.0), (0.0, 1.0), (0.7, 0.75), (0.7, 0.25), (0.0, 0.0)],
        'E' => &[
            (1.0, 1.0),
            (0.0, 1.0),
            (0.0, 0.5),
            (0.7, 0.5),
            (0.0, 0.5),
            (0.0, 0.0),
            (1.0, 0.0),
        ],
        'F' => &[
            (1.0, 1.0),
            (0.0, 1.0),
            (0.0, 0.5),
            (0.7, 0.5),
            (0.0, 0.5),
            (0.0, 0.0),
        ],
        'G' => &[
            (1.0, 1.0),
            (0.0, 1.0),
            (0.0, 0.0),
            (1.0, 0.0),
            (1.0, 0.5),
            (0.5, 0.5),
        ],
        'H' => &[
            (0.0, 1.0),
            (0.0, 0.0),
            (0.0, 0.5),
            (1.0, 0.5),
            (1.0, 1.0),
            (1.0, 0.0),
        ],
        'I' => &[(0.5, 1.0), (0.5, 0.5), (0.5, 0.0)],
        'J' => &[(1.0, 1.0), (1.0, 0.0), (0.0, 0.0), (0.0, 0.3)],
        'K' => &[
            (0.0, 1.0),
            (0.0, 0.0),
            (0.0, 0.5),
            (1.0, 1.0),
            (0.0, 0.5),
            (1.0, 0.0),
        ],
        'L' => &[(0.0, 1.0), (0.0, 0.0), (1.0, 0.0)],
        'M' => &[(0.0, 0.0), (0.0, 1.0), (0.5, 0.5), (1.0, 1.0), (1.0, 0.0)],
        'N' => &[(0.0, 0.0), (0.0, 1.0), (1.0, 0.0), (1.0, 1.0)],
        'O' => &[(0.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, 0.0), (0.0, 0.0)],
        'P' => &[(0.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, 0.5), (0.0, 0.5)],
        'Q' => &[
            (1.0, 0.0),
            (1.0, 1.0),
            (0.0, 1.0),
            (0.0, 0.0),
            (1.0, 0.0),
            (0.6, 0.4),
        ],
        'R' => &[
            (0.0, 0.0),
            (0.0, 1.0),
            (1.0, 1.0),
            (1.0, 0.5),
            (0.0, 0.5),
            (1.0, 0.0),
        ],
        'S' => &[
            (1.0, 1.0),
            (0.0, 1.0),
            (0.0, 0.5),
            (1.0, 0.5),
            (1.0, 0.0),
            (0.0, 0.0),
        ],
        'T' => &[
            (0.0, 1.0),
            (0.5, 1.0),
            (1.0, 1.0),
            (0.5, 1.0),
            (0.5, 0.5),
            (0.5, 0.0),
        ],
        'U' => &[(0.0, 1.0), (0.0, 0.0), (1.0, 0.0), (1.0, 1.0)],
        'V' => &[(0.0, 1.0), (0.25, 0.5), (0.5, 0.0), (0.75, 0.5), (1.0, 1.0)],
        'W' => &[(0.0, 1.0), (0.25, 0.0), (0.5, 0.6), (0.75, 0.0), (1.0, 1.0)],
        'X' => &[
            (0.0, 1.0),
            (0.5, 0.5),
            (1.0, 0.0),
            (0.5, 0.5),
            (1.0, 1.0),
            (0.5, 0.5),
            (0.0, 0.0),
        ],
        'Y' => &[(0.0, 1.0), (0.5, 0.5), (1.0, 1.0), (0.5, 0.5), (0.5, 0.0)],
        'Z' => &[(0.0, 1.0), (1.0, 1.0), (0.0, 0.0), (1.0, 0.0)],
        _ => return None,
    })
}

/// A capital letter as a polyline of waypoints in the writing plane, m, with its bounding box
/// centred on the origin.
#[derive(Debug, Clone, PartialEq)]
pub struct Letter {
    /// The character.
    pub letter: char,
    /// Waypoints (u, v) in the writing plane, m.
    pub waypoints: Vec<[f64; 2]>,
}

impl Letter {
    /// The letter `c` (case-insensitive), or `None` for anything but A–Z. Every letter is
    /// [`LETTER_HEIGHT`] tall; A–E are as wide as makes their point-to-point length the paper's,
    /// the others as wide as tall.
    #[must_use]
    pub fn new(c: char) -> Option<Self> {
        let c = c.to_ascii_uppercase();
        let unit = unit_strokes(c)?;
        let (umax, vmax) = unit
            .iter()
            .fold((0.0f64, 0.0f64), |(a, b), &(u, v)| (a.max(u), b.max(v)));
        let height = LETTER_HEIGHT / vmax;
        let width = PAPER_LETTERS
            .iter()
            .find(|(l, _, _)| *l == c)
            .map_or(height, |(_, _, length)| width_for(unit, height, *length));
        let waypoints = unit
            .iter()
            .map(|&(u, v)| [(u - umax / 2.0) * width, (v - vmax / 2.0) * height])
            .collect();
        Some(Self {
            letter: c,
            waypoints,
        })
    }

    /// The point-to-point length: the sum of the distances between consecutive waypoints, m.
    #[must_use]
    pub fn ptp_length(&self) -> f64 {
        ptp(self.waypoints.iter().copied())
    }

    /// The waypoints in space: the writing plane is parallel to the palm (palm x → u, palm y → v)
    /// through `centre`.
    #[must_use]
    pub fn waypoints_at(&self, centre: &Point3<f64>) -> Vec<Point3<f64>> {
        self.waypoints
            .iter()
            .map(|w| centre + Vector3::new(w[0], w[1], 0.0))
            .collect()
    }
}

/// The horizontal scale at which the unit strokes, `height` tall, have point-to-point length
/// `length` (bisection: the length grows with the width). A length the height alone exceeds
/// gives the narrowest letter, width 0.
fn width_for(unit: &[(f64, f64)], height: f64, length: f64) -> f64 {
    let at = |w: f64| ptp(unit.iter().map(|&(u, v)| [u * w, v * height]));
    let (mut lo, mut hi) = (0.0, 1.0);
    if at(lo) >= length {
        return lo;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if at(mid) < length {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

fn ptp(points: impl Iterator<Item = [f64; 2]>) -> f64 {
    let mut length = 0.0;
    let mut last: Option<[f64; 2]> = None;
    for p in points {
        if let Some(q) = last {
            length += ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
        }
        last = Some(p);
    }
    length
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_letters_have_the_papers_waypoints_and_lengths() {
        for (c, n, length) in PAPER_LETTERS {
            let l = Letter::new(c).expect("defined");
            assert_eq!(l.waypoints.len(), n, "{c}");
            assert!(
                (l.ptp_length() - length).abs() <= 1e-9,
                "{c}: {}",
                l.ptp_length()
            );
        }
    }

    fn extent(l: &Letter) -> (f64, f64) {
        let (mut u0, mut u1, mut v0, mut v1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for w in &l.waypoints {
            u0 = u0.min(w[0]);
            u1 = u1.max(w[0]);
            v0 = v0.min(w[1]);
            v1 = v1.max(w[1]);
        }
        (u1 - u0, v1 - v0)
    }

    #[test]
    fn every_capital_has_the_one_cap_height_and_a_e_average_square() {
        for c in 'A'..='Z' {
            let l = Letter::new(c).expect("defined");
            let (_, h) = extent(&l);
            assert!((h - LETTER_HEIGHT).abs() < 1e-12, "{c}: {h} m tall");
        }
        // The documented reason for the height: A–E's mean width is the height (within 5 %).
        let mean_width = PAPER_LETTERS
            .iter()
            .map(|(c, _, _)| extent(&Letter::new(*c).expect("defined")).0)
            .sum::<f64>()
            / 5.0;
        assert!(
            (mean_width - LETTER_HEIGHT).abs() <= 0.05 * LETTER_HEIGHT,
            "{mean_width}"
        );
    }

    #[test]
    fn every_capital_is_defined_with_distinct_consecutive_waypoints() {
        for c in 'A'..='Z' {
            let l = Letter::new(c).unwrap_or_else(|| panic!("{c} is missing"));
            assert!(l.waypoints.len() >= 3, "{c}");
            for w in l.waypoints.windows(2) {
                let d = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
                assert!(d > 2e-3, "{c}: waypoints {d} m apart");
            }
            // Every letter fits in the paper's 2.5 cm-radius workspace around its centre.
            assert!(l.waypoints.iter().all(|w| w[0].hypot(w[1]) < 0.025), "{c}");
        }
        assert_eq!(Letter::new('a').map(|l| l.letter), Some('A'));
        assert!(Letter::new('1').is_none());
    }
}
