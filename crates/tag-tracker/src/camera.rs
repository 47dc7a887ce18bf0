//! The pinhole camera with OpenCV's distortion model (k1, k2, p1, p2, k3).

use nalgebra::{Matrix2, Point2, Point3, Vector2};
use serde::{Deserialize, Serialize};

use crate::error::{Result, TagError};

/// A calibrated camera: image size, focal lengths and principal point in pixels, and OpenCV's
/// "plumb bob" distortion (radial k1, k2, k3; tangential p1, p2).
///
/// A point (X, Y, Z) in the camera frame (x right, y down, z along the optical axis, m) projects to
/// x′ = X/Z, y′ = Y/Z, r² = x′² + y′², x″ = x′(1 + k1 r² + k2 r⁴ + k3 r⁶) + 2 p1 x′y′ + p2(r² + 2x′²),
/// y″ = y′(1 + k1 r² + k2 r⁴ + k3 r⁶) + p1(r² + 2y′²) + 2 p2 x′y′, u = fx x″ + cx, v = fy y″ + cy:
/// `cv2.projectPoints` exactly, with pixel centres at integer coordinates (OpenCV's convention).
///
/// Built only through [`CameraModel::new`], which checks every parameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CameraModel {
    width: u32,
    height: u32,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    distortion: [f64; 5],
}

#[derive(Deserialize)]
struct RawCamera {
    width: u32,
    height: u32,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    distortion: [f64; 5],
}

impl<'de> Deserialize<'de> for CameraModel {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let r = RawCamera::deserialize(d)?;
        CameraModel::new(r.width, r.height, [r.fx, r.fy], [r.cx, r.cy], r.distortion)
            .map_err(serde::de::Error::custom)
    }
}

fn check(parameter: &'static str, value: f64, positive: bool) -> Result<()> {
    if !value.is_finite() {
        return Err(TagError::Intrinsics {
            parameter,
            value,
            reason: "not finite",
        });
    }
    if positive && value <= 0.0 {
        return Err(TagError::Intrinsics {
            parameter,
            value,
            reason: "must be positive",
        });
    }
    Ok(())
}

impl CameraModel {
    /// A camera of `width × height` px with focal lengths `[fx, fy]` and principal point
    /// `[cx, cy]` (px) and distortion `[k1, k2, p1, p2, k3]` (OpenCV's order).
    ///
    /// # Errors
    /// [`TagError::Intrinsics`] for a non-positive or non-finite focal length, a non-finite
    /// principal point or coefficient, or a zero image size.
    pub fn new(
        width: u32,
        height: u32,
        focal: [f64; 2],
        principal: [f64; 2],
        distortion: [f64; 5],
    ) -> Result<Self> {
        check("width", f64::from(width), true)?;
        check("height", f64::from(height), true)?;
        check("fx", focal[0], true)?;
        check("fy", focal[1], true)?;
        check("cx", principal[0], false)?;
        check("cy", principal[1], false)?;
        for (name, v) in ["k1", "k2", "p1", "p2", "k3"].into_iter().zip(distortion) {
            check(name, v, false)?;
        }
        Ok(Self {
            width,
            height,
            fx: focal[0],
            fy: focal[1],
            cx: principal[0],
            cy: principal[1],
            distortion,
        })
    }

    /// Image width, px.
    #[must_use]
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Image height, px.
    #[must_use]
    pub fn height(&self) -> u32 {
        self.height
    }
    /// Focal lengths [fx, fy], px.
    #[must_use]
    pub fn focal(&self) -> [f64; 2] {
        [self.fx, self.fy]
    }
    /// Principal point [cx, cy], px.
    #[must_use]
    pub fn principal(&self) -> [f64; 2] {
        [self.cx, self.cy]
    }
    /// Distortion [k1, k2, p1, p2, k3].
    #[must_use]
    pub fn distortion(&self) -> [f64; 5] {
        self.distortion
    }

    /// Distorts normalised coordinates (x′, y′) to (x″, y″).
    #[must_use]
    pub fn distort(&self, n: Vector2<f64>) -> Vector2<f64> {
        let [k1, k2, p1, p2, k3] = self.distortion;
        let (x, y) = (n.x, n.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        Vector2::new(
            x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
        )
    }

    fn distort_jacobian(&self, n: Vector2<f64>) -> Matrix2<f64> {
        let [k1, k2, p1, p2, k3] = self.distortion;
        let (x, y) = (n.x, n.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        let dradial = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2); // d radial / d r2
        Matrix2::new(
            radial + 2.0 * x * x * dradial + 2.0 * p1 * y + 6.0 * p2 * x,
            2.0 * x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y,
            2.0 * x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y,
            radial + 2.0 * y * y * dradial + 6.0 * p1 * y + 2.0 * p2 * x,
        )
    }

    /// Pixel of normalised (undistorted) coordinates (x′, y′).
    #[must_use]
    pub fn pixel_of_normalized(&self, n: Vector2<f64>) -> Point2<f64> {
        let d = self.distort(n);
        Point2::new(self.fx * d.x + self.cx, self.fy * d.y + self.cy)
    }

    /// Projects a point of the camera frame (m) to pixels; `None` at or behind the camera
    /// (z ≤ 1 µm) or for a non-finite result.
    #[must_use]
    pub fn project(&self, p: &Point3<f64>) -> Option<Point2<f64>> {
        if p.z.is_nan() || p.z <= 1e-6 {
            return None;
        }
        let px = self.pixel_of_normalized(Vector2::new(p.x / p.z, p.y / p.z));
        (px.x.is_finite() && px.y.is_finite()).then_some(px)
    }

    /// The normalised (undistorted) coordinates (x′, y′) that project to `pixel`, by Newton's
    /// method on the distortion; `None` where it does not converge (far outside the calibrated
    /// field, where the polynomial folds over).
    #[must_use]
    pub fn undistort(&self, pixel: &Point2<f64>) -> Option<Vector2<f64>> {
        let target = Vector2::new((pixel.x - self.cx) / self.fx, (pixel.y - self.cy) / self.fy);
        if !(target.x.is_finite() && target.y.is_finite()) {
            return None;
        }
        let mut n = target;
        for _ in 0..30 {
            let r = self.distort(n) - target;
            if r.norm() < 1e-15 {
                return Some(n);
            }
            let step = self.distort_jacobian(n).try_inverse()? * r;
            n -= step;
            if !(n.x.is_finite() && n.y.is_finite()) || n.norm() > 1e3 {
                return None;
            }
        }
        ((self.distort(n) - target).norm() < 1e-10).then_some(n)
    }

    /// Whether a pixel lies on the image (within half a pixel of the outermost centres).
    #[must_use]
    pub fn contains(&self, p: &Point2<f64>) -> bool {
        p.x >= -0.5
            && p.y >= -0.5
            && p.x <= f64::from(self.width) - 0.5
            && p.y <= f64::from(self.height) - 0.5
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> CameraModel {
        CameraModel::new(
            1280,
            720,
            [900.0, 905.0],
            [640.5, 359.0],
            [-0.12, 0.05, 0.001, -0.0015, -0.01],
        )
        .unwrap()
    }

    #[test]
    fn undistort_inverts_projection() {
        let c = cam();
        for &(x, y) in &[(0.0, 0.0), (0.3, -0.2), (-0.6, 0.35), (0.7, 0.39)] {
            let n = Vector2::new(x, y);
            let back = c.undistort(&c.pixel_of_normalized(n)).unwrap();
            assert!((back - n).norm() < 1e-12, "{back} vs {n}");
        }
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let c = cam();
        let n = Vector2::new(0.31, -0.22);
        let j = c.distort_jacobian(n);
        let h = 1e-7;
        for k in 0..2 {
            let mut e = Vector2::zeros();
            e[k] = h;
            let fd = (c.distort(n + e) - c.distort(n - e)) / (2.0 * h);
            assert!((fd - j.column(k)).norm() < 1e-7);
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        let e = CameraModel::new(640, 480, [0.0, 500.0], [320.0, 240.0], [0.0; 5]).unwrap_err();
        assert!(matches!(
            e,
            TagError::Intrinsics {
                parameter: "fx",
                ..
            }
        ));
        let e = CameraModel::new(640, 480, [500.0, -1.0], [320.0, 240.0], [0.0; 5]).unwrap_err();
        assert!(matches!(
            e,
            TagError::Intrinsics {
                parameter: "fy",
                ..
            }
        ));
        let e =
            CameraModel::new(640, 480, [500.0, 500.0], [f64::NAN, 240.0], [0.0; 5]).unwrap_err();
        assert!(matches!(
            e,
            TagError::Intrinsics {
                parameter: "cx",
                ..
            }
        ));
        let e = CameraModel::new(0, 480, [500.0, 500.0], [1.0, 240.0], [0.0; 5]).unwrap_err();
        assert!(matches!(
            e,
            TagError::Intrinsics {
                parameter: "width",
                ..
            }
        ));
    }

    #[test]
    fn behind_the_camera_is_none() {
        assert!(cam().project(&Point3::new(0.0, 0.0, -1.0)).is_none());
        assert!(cam().project(&Point3::new(0.0, 0.0, 0.0)).is_none());
    }
}
