//! The contact triangle T = {|p1p2|, |p2p3|, |p3p1|} and its virtual object radius (Sec. II-B, IV-B).

use nalgebra::Point3;

use crate::error::{GraspError, Result};
use crate::frame::validate_contacts;

/// The contact triangle T = {|p1 p2|, |p2 p3|, |p3 p1|} of a grasp (paper Sec. II-B), in metres and
/// in the paper's order. Under the triangle constraint `const(T)` these distances stay fixed while
/// the object moves, so T describes the object's local geometry as the hand sees it.
///
/// A value of this type always satisfies the strict triangle inequality with finite positive sides.
///
/// # Example
/// ```
/// use grasp_frame::ContactTriangle;
///
/// // Table I, object 2: {6.7, 4.2, 6.7} cm — the paper gives its virtual radius as 3.53 cm.
/// let t = ContactTriangle::from_sides(0.067, 0.042, 0.067)?;
/// assert!((t.virtual_radius() - 0.0353).abs() < 5e-5);
/// # Ok::<(), grasp_frame::GraspError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "[f64; 3]", into = "[f64; 3]"))]
pub struct ContactTriangle {
    sides: [f64; 3],
}

/// The names of the sides, as used in features and CSV columns.
pub const SIDE_NAMES: [&str; 3] = ["t_12", "t_23", "t_31"];

impl ContactTriangle {
    /// T from three side lengths in the paper's order: `t_12` = |p1 p2|, `t_23` = |p2 p3|,
    /// `t_31` = |p3 p1|, m.
    ///
    /// # Errors
    /// [`GraspError::InvalidSide`] for a side that is NaN, infinite, zero or negative;
    /// [`GraspError::TriangleInequality`] when one side is at least the sum of the other two.
    pub fn from_sides(t_12: f64, t_23: f64, t_31: f64) -> Result<Self> {
        for (name, value) in SIDE_NAMES.into_iter().zip([t_12, t_23, t_31]) {
            if !(value.is_finite() && value > 0.0) {
                return Err(GraspError::InvalidSide { name, value });
            }
        }
        if t_12 >= t_23 + t_31 || t_23 >= t_31 + t_12 || t_31 >= t_12 + t_23 {
            return Err(GraspError::TriangleInequality { t_12, t_23, t_31 });
        }
        Ok(Self {
            sides: [t_12, t_23, t_31],
        })
    }

    /// T of three contacts in any common frame.
    ///
    /// # Errors
    /// As [`GraspFrame::from_contacts`](crate::GraspFrame::from_contacts): non-finite, coincident
    /// or collinear contacts.
    pub fn from_contacts(p1: Point3<f64>, p2: Point3<f64>, p3: Point3<f64>) -> Result<Self> {
        validate_contacts([&p1, &p2, &p3])?;
        Self::from_sides((p2 - p1).norm(), (p3 - p2).norm(), (p1 - p3).norm())
    }

    /// The sides `[t_12, t_23, t_31]`, m.
    #[must_use]
    pub fn sides(&self) -> [f64; 3] {
        self.sides
    }

    /// |p1 p2|, m.
    #[must_use]
    pub fn t_12(&self) -> f64 {
        self.sides[0]
    }

    /// |p2 p3|, m.
    #[must_use]
    pub fn t_23(&self) -> f64 {
        self.sides[1]
    }

    /// |p3 p1|, m.
    #[must_use]
    pub fn t_31(&self) -> f64 {
        self.sides[2]
    }

    /// The area of the triangle, m², by Kahan's numerically stable form of Heron's formula.
    #[must_use]
    pub fn area(&self) -> f64 {
        let mut s = self.sides;
        s.sort_by(|a, b| b.total_cmp(a)); // a ≥ b ≥ c
        let [a, b, c] = s;
        let product = (a + (b + c)) * (c - (a - b)) * (c + (a - b)) * (a + (b - c));
        0.25 * product.max(0.0).sqrt()
    }

    /// The virtual object radius (Sec. IV-B): the radius of the circle through the three contacts,
    /// R = t_12·t_23·t_31 / (4·area), m.
    #[must_use]
    pub fn virtual_radius(&self) -> f64 {
        let [a, b, c] = self.sides;
        a * b * c / (4.0 * self.area())
    }

    /// The three contacts placed canonically in the grasp frame, from the side lengths alone: their
    /// centroid is the origin, p1 → p2 runs along +x, and p3 lies on the −y side so that Eq. 7's
    /// g_z = (p3 − p2) × g_x is +z. The grasp frame of these points is therefore the identity, and
    /// `grasp.to_palm(&p)` for each realises T at any grasp-frame pose.
    ///
    /// # Example
    /// ```
    /// use grasp_frame::{ContactTriangle, GraspFrame};
    /// use nalgebra::Isometry3;
    ///
    /// let t = ContactTriangle::from_sides(0.075, 0.080, 0.078)?;
    /// let [p1, p2, p3] = t.canonical_contacts();
    /// let x = GraspFrame::from_contacts(p1, p2, p3)?;
    /// assert!(x.pose().to_homogeneous().relative_eq(&Isometry3::identity().to_homogeneous(), 1e-12, 1e-12));
    /// # Ok::<(), grasp_frame::GraspError>(())
    /// ```
    #[must_use]
    pub fn canonical_contacts(&self) -> [Point3<f64>; 3] {
        let [a, b, c] = self.sides; // a = |p1p2|, b = |p2p3|, c = |p3p1|
        // Angle at p1 between p1→p2 and p1→p3, by the law of cosines; height from the area, which
        // is stable for thin triangles.
        let u = (a * a + c * c - b * b) / (2.0 * a);
        let h = 2.0 * self.area() / a;
        let q1 = [0.0, 0.0];
        let q2 = [a, 0.0];
        let q3 = [u, -h];
        let cx = (q1[0] + q2[0] + q3[0]) / 3.0;
        let cy = (q1[1] + q2[1] + q3[1]) / 3.0;
        [q1, q2, q3].map(|q| Point3::new(q[0] - cx, q[1] - cy, 0.0))
    }
}

impl TryFrom<[f64; 3]> for ContactTriangle {
    type Error = GraspError;

    fn try_from(sides: [f64; 3]) -> Result<Self> {
        Self::from_sides(sides[0], sides[1], sides[2])
    }
}

impl From<ContactTriangle> for [f64; 3] {
    fn from(t: ContactTriangle) -> Self {
        t.sides
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sides_are_validated_in_order() {
        assert_eq!(
            ContactTriangle::from_sides(0.0, 1.0, 1.0).unwrap_err(),
            GraspError::InvalidSide {
                name: "t_12",
                value: 0.0
            }
        );
        assert_eq!(
            ContactTriangle::from_sides(1.0, -1.0, 1.0).unwrap_err(),
            GraspError::InvalidSide {
                name: "t_23",
                value: -1.0
            }
        );
        assert_eq!(
            ContactTriangle::from_sides(1.0, 1.0, f64::INFINITY).unwrap_err(),
            GraspError::InvalidSide {
                name: "t_31",
                value: f64::INFINITY
            }
        );
        assert!(matches!(
            ContactTriangle::from_sides(f64::NAN, 1.0, 1.0).unwrap_err(),
            GraspError::InvalidSide { name: "t_12", value } if value.is_nan()
        ));
    }

    #[test]
    fn triangle_inequality_is_strict() {
        assert_eq!(
            ContactTriangle::from_sides(2.0, 1.0, 1.0).unwrap_err(),
            GraspError::TriangleInequality {
                t_12: 2.0,
                t_23: 1.0,
                t_31: 1.0
            }
        );
        assert_eq!(
            ContactTriangle::from_sides(1.0, 3.0, 1.0).unwrap_err(),
            GraspError::TriangleInequality {
                t_12: 1.0,
                t_23: 3.0,
                t_31: 1.0
            }
        );
        assert!(ContactTriangle::from_sides(1.0, 1.0, 1.999).is_ok());
    }

    #[test]
    fn table_one_radii_match_the_paper() {
        // (sides in cm, the paper's radius in cm). The paper prints sides rounded to 1 mm and radii
        // computed from the unrounded sides: moving each side by up to ±0.5 mm moves R by up to
        // about 0.05 cm for these shapes, and the largest difference seen is 0.041 cm (object 1).
        let objects = [
            ([9.1, 6.1, 9.1], 4.87),
            ([6.7, 4.2, 6.7], 3.53),
            ([7.4, 4.8, 7.8], 4.03),
            ([7.3, 5.2, 7.3], 3.93),
            ([7.7, 4.7, 6.7], 3.90),
        ];
        for (sides, radius) in objects {
            let t =
                ContactTriangle::from_sides(sides[0] / 100.0, sides[1] / 100.0, sides[2] / 100.0)
                    .expect("Table I triangles are valid");
            let ours = t.virtual_radius() * 100.0;
            assert!(
                (ours - radius).abs() < 0.05,
                "{sides:?}: {ours} cm vs the paper's {radius} cm"
            );
        }
    }

    #[test]
    fn serde_rejects_an_impossible_triangle() {
        let err = serde_json::from_str::<ContactTriangle>("[1.0, 1.0, 3.0]").unwrap_err();
        assert!(err.to_string().contains("do not form a triangle"), "{err}");
        let t: ContactTriangle = serde_json::from_str("[0.07, 0.08, 0.075]").expect("valid");
        assert_eq!(
            t.sides().map(f64::to_bits),
            [0.07, 0.08, 0.075].map(f64::to_bits)
        );
    }
}
