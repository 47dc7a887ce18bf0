//! Tag poses from corners: IPPE for squares (Collins & Bartoli, 2014), then Levenberg–Marquardt on
//! the reprojection error over every camera that sees the tag.
//!
//! [`RigTracker`](crate::RigTracker) runs these for every tag of a rig frame; they are public for
//! a caller with corners of its own: one camera's pose ([`single_camera_pose`], or
//! [`ippe_square`]'s two solutions then [`refine`]), a pose over several views
//! ([`refine_weighted`], weighted by [`corner_sigma_px`]), a camera's pose from known points
//! ([`refine_camera`]), and the measures the tracker's rules use ([`reprojection_rms`],
//! [`view_angle`]). Frames: a tag's corners are [`tag_corners`] in the tag frame; poses are
//! tag → camera for one camera, tag → palm over a rig.

use nalgebra::{
    Isometry3, Matrix2, Matrix3, Matrix6, Point2, Point3, SMatrix, SVector, Translation3,
    UnitQuaternion, Vector2, Vector3, Vector6,
};

use crate::camera::CameraModel;
use crate::error::{Result, TagError};

/// The corners of a tag of edge `size` (m) in the tag frame (origin at the centre, x right, y up
/// on the upright tag, z out of its face), in the AprilTag library's order: bottom-left,
/// bottom-right, top-right, top-left. (OpenCV's `SOLVEPNP_IPPE_SQUARE` takes the same points
/// starting at the top-left.)
#[must_use]
pub fn tag_corners(size: f64) -> [Point3<f64>; 4] {
    let h = size / 2.0;
    [
        Point3::new(-h, -h, 0.0),
        Point3::new(h, -h, 0.0),
        Point3::new(h, h, 0.0),
        Point3::new(-h, h, 0.0),
    ]
}

/// One camera's view of one tag: the camera, where it is, and the tag's four corners in its image.
#[derive(Debug, Clone, Copy)]
pub struct View<'a> {
    /// The camera.
    pub camera: &'a CameraModel,
    /// Palm (world) frame → camera frame.
    pub palm_to_camera: Isometry3<f64>,
    /// The tag's corners in pixels (OpenCV convention), in [`tag_corners`]' order.
    pub corners: [Point2<f64>; 4],
}

/// The corners' root-mean-square reprojection error, px (per corner, the distance between the
/// projected and the observed corner): `None` when a corner falls behind a camera.
#[must_use]
pub fn reprojection_rms(
    views: &[View<'_>],
    size: f64,
    tag_to_palm: &Isometry3<f64>,
) -> Option<f64> {
    let obj = tag_corners(size);
    let mut sum = 0.0;
    let mut n = 0usize;
    for v in views {
        let m = v.palm_to_camera * tag_to_palm;
        for (c, o) in v.corners.iter().zip(&obj) {
            let p = v.camera.project(&(m * o))?;
            sum += (p - c).norm_squared();
            n += 1;
        }
    }
    (n > 0).then(|| (sum / n as f64).sqrt())
}

/// Both IPPE solutions (tag frame → camera frame) for a square tag of edge `size` seen at
/// `corners` (pixels, [`tag_corners`]' order), the one with the smaller reprojection error first.
///
/// # Errors
/// [`TagError::Degenerate`] for corners that do not undistort, give no homography (collinear,
/// coincident) or put the tag behind the camera; [`TagError::TagSize`] for a bad size.
pub fn ippe_square(
    camera: &CameraModel,
    corners: &[Point2<f64>; 4],
    size: f64,
) -> Result<[Isometry3<f64>; 2]> {
    if !(size.is_finite() && size > 0.0) {
        return Err(TagError::TagSize { id: u32::MAX, size });
    }
    if !convex(corners) {
        return Err(TagError::Degenerate {
            reason: "the corners are not a convex quadrilateral",
        });
    }
    let mut u = [Vector2::zeros(); 4];
    for (ui, c) in u.iter_mut().zip(corners) {
        *ui = camera.undistort(c).ok_or(TagError::Degenerate {
            reason: "a corner does not undistort",
        })?;
    }
    let obj = tag_corners(size);
    // The homography from the tag plane (x, y) to normalised image coordinates, h33 = 1.
    let mut a = SMatrix::<f64, 8, 8>::zeros();
    let mut b = SVector::<f64, 8>::zeros();
    for i in 0..4 {
        let (x, y) = (obj[i].x, obj[i].y);
        let (p, q) = (u[i].x, u[i].y);
        let r = 2 * i;
        a.row_mut(r)
            .copy_from_slice(&[x, y, 1.0, 0.0, 0.0, 0.0, -p * x, -p * y]);
        a.row_mut(r + 1)
            .copy_from_slice(&[0.0, 0.0, 0.0, x, y, 1.0, -q * x, -q * y]);
        b[r] = p;
        b[r + 1] = q;
    }
    let h = a.lu().solve(&b).ok_or(TagError::Degenerate {
        reason: "the corners give no homography",
    })?;
    let hm = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1.0);
    if !hm.iter().all(|x| x.is_finite()) || hm.determinant().abs() < 1e-300 {
        return Err(TagError::Degenerate {
            reason: "the corners give no homography",
        });
    }
    // The Jacobian of the homography at the tag's centre, and the centre's image.
    let j = Matrix2::new(
        hm[(0, 0)] - hm[(2, 0)] * hm[(0, 2)],
        hm[(0, 1)] - hm[(2, 1)] * hm[(0, 2)],
        hm[(1, 0)] - hm[(2, 0)] * hm[(1, 2)],
        hm[(1, 1)] - hm[(2, 1)] * hm[(1, 2)],
    );
    let v = Vector2::new(hm[(0, 2)], hm[(1, 2)]);
    let [r1, r2] = ippe_rotations(&v, &j)?;
    let mut sols = Vec::with_capacity(2);
    for r in [r1, r2] {
        let t = translation_for(&r, &u, &obj)?;
        let rot = UnitQuaternion::from_matrix(&r);
        let iso = Isometry3::from_parts(Translation3::from(t), rot);
        let view = View {
            camera,
            palm_to_camera: Isometry3::identity(),
            corners: *corners,
        };
        let err = reprojection_rms(&[view], size, &iso).unwrap_or(f64::INFINITY);
        sols.push((err, iso));
    }
    if sols[1].0 < sols[0].0 {
        sols.swap(0, 1);
    }
    if sols[0].1.translation.z.is_nan() || sols[0].1.translation.z <= 0.0 {
        return Err(TagError::Degenerate {
            reason: "the tag would be behind the camera",
        });
    }
    Ok([sols[0].1, sols[1].1])
}

/// Whether four points are a convex quadrilateral of at least 1 px² (either orientation).
fn convex(c: &[Point2<f64>; 4]) -> bool {
    if !c.iter().all(|p| p.x.is_finite() && p.y.is_finite()) {
        return false;
    }
    let cross = |i: usize| {
        let a = c[i];
        let b = c[(i + 1) % 4];
        let d = c[(i + 2) % 4];
        (b - a).perp(&(d - b))
    };
    let s: Vec<f64> = (0..4).map(cross).collect();
    let area = 0.5
        * (0..4)
            .map(|i| c[i].coords.perp(&c[(i + 1) % 4].coords))
            .sum::<f64>();
    (s.iter().all(|&x| x > 0.0) || s.iter().all(|&x| x < 0.0)) && area.abs() >= 1.0
}

/// IPPE's Algorithm 1: the two rotations whose plane projects with Jacobian `j` at `v`.
fn ippe_rotations(v: &Vector2<f64>, j: &Matrix2<f64>) -> Result<[Matrix3<f64>; 2]> {
    let t = v.norm();
    let rv = if t <= f64::EPSILON {
        Matrix3::identity()
    } else {
        let s = (v.norm_squared() + 1.0).sqrt();
        let costh = 1.0 / s;
        let sinth = (1.0 - 1.0 / (s * s)).max(0.0).sqrt();
        let k = Matrix3::new(0.0, 0.0, v.x, 0.0, 0.0, v.y, -v.x, -v.y, 0.0) / t;
        Matrix3::identity() + k * sinth + k * k * (1.0 - costh)
    };
    let b = Matrix2::new(
        rv[(0, 0)] - v.x * rv[(2, 0)],
        rv[(0, 1)] - v.x * rv[(2, 1)],
        rv[(1, 0)] - v.y * rv[(2, 0)],
        rv[(1, 1)] - v.y * rv[(2, 1)],
    );
    let binv = b.try_inverse().ok_or(TagError::Degenerate {
        reason: "IPPE: singular B",
    })?;
    let a = binv * j;
    let aat = a * a.transpose();
    let gamma = (0.5
        * (aat[(0, 0)]
            + aat[(1, 1)]
            + ((aat[(0, 0)] - aat[(1, 1)]).powi(2) + 4.0 * aat[(0, 1)].powi(2)).sqrt()))
    .sqrt();
    if !(gamma.is_finite() && gamma > 0.0) {
        return Err(TagError::Degenerate {
            reason: "IPPE: no scale",
        });
    }
    let r22 = a / gamma;
    let h = Matrix2::identity() - r22.transpose() * r22;
    let mut b0 = h[(0, 0)].max(0.0).sqrt();
    let mut b1 = h[(1, 1)].max(0.0).sqrt();
    if h[(0, 1)] < 0.0 {
        b1 = -b1;
    }
    let c1 = Vector3::new(r22[(0, 0)], r22[(1, 0)], b0);
    let c2 = Vector3::new(r22[(0, 1)], r22[(1, 1)], b1);
    let d = c1.cross(&c2);
    let m1 = Matrix3::new(
        r22[(0, 0)],
        r22[(0, 1)],
        d.x,
        r22[(1, 0)],
        r22[(1, 1)],
        d.y,
        b0,
        b1,
        d.z,
    );
    b0 = -b0;
    b1 = -b1;
    let m2 = Matrix3::new(
        r22[(0, 0)],
        r22[(0, 1)],
        -d.x,
        r22[(1, 0)],
        r22[(1, 1)],
        -d.y,
        b0,
        b1,
        d.z,
    );
    Ok([rv * m1, rv * m2])
}

/// The least-squares translation for rotation `r` given normalised image points `u` of `obj`.
fn translation_for(
    r: &Matrix3<f64>,
    u: &[Vector2<f64>; 4],
    obj: &[Point3<f64>; 4],
) -> Result<Vector3<f64>> {
    let mut ata = Matrix3::zeros();
    let mut atb = Vector3::zeros();
    for (ui, o) in u.iter().zip(obj) {
        let p = r * o.coords;
        let rows = [
            (Vector3::new(1.0, 0.0, -ui.x), ui.x * p.z - p.x),
            (Vector3::new(0.0, 1.0, -ui.y), ui.y * p.z - p.y),
        ];
        for (row, rhs) in rows {
            ata += row * row.transpose();
            atb += row * rhs;
        }
    }
    let t = ata.try_inverse().ok_or(TagError::Degenerate {
        reason: "no translation",
    })? * atb;
    if t.iter().all(|x| x.is_finite()) {
        Ok(t)
    } else {
        Err(TagError::Degenerate {
            reason: "no translation",
        })
    }
}

fn perturb(pose: &Isometry3<f64>, d: &Vector6<f64>) -> Isometry3<f64> {
    let delta = Isometry3::from_parts(
        Translation3::new(d[3], d[4], d[5]),
        UnitQuaternion::from_scaled_axis(Vector3::new(d[0], d[1], d[2])),
    );
    pose * delta
}

fn residuals(
    views: &[View<'_>],
    weights: &[f64],
    obj: &[Point3<f64>; 4],
    pose: &Isometry3<f64>,
    out: &mut Vec<f64>,
) -> bool {
    out.clear();
    for (i, v) in views.iter().enumerate() {
        let w = weights.get(i).copied().unwrap_or(1.0);
        let m = v.palm_to_camera * pose;
        for (c, o) in v.corners.iter().zip(obj) {
            let Some(p) = v.camera.project(&(m * o)) else {
                return false;
            };
            out.push(w * (p.x - c.x));
            out.push(w * (p.y - c.y));
        }
    }
    true
}

/// Refines a tag's pose (tag frame → palm frame) from `init` by Levenberg–Marquardt on the
/// reprojection error of its corners in every view; returns the pose and its RMS (px, as
/// [`reprojection_rms`]). For one camera, pass its view with `palm_to_camera` the identity and
/// the result is tag frame → camera frame.
///
/// # Errors
/// [`TagError::Degenerate`] when no view is given or the start puts a corner behind a camera.
pub fn refine(
    views: &[View<'_>],
    size: f64,
    init: &Isometry3<f64>,
) -> Result<(Isometry3<f64>, f64)> {
    refine_weighted(views, &[], size, init)
}

/// [`refine`] with view `i`'s residuals multiplied by `weights[i]` (1 where `weights` is
/// shorter): weighted least squares, the maximum-likelihood pose when view `i`'s corners have
/// independent errors of standard deviation proportional to `1 / weights[i]`. Returns the pose
/// and the weighted RMS (equal to the RMS in px for unit weights).
///
/// # Errors
/// As [`refine`]; [`TagError::Degenerate`] for a weight that is not positive and finite.
pub fn refine_weighted(
    views: &[View<'_>],
    weights: &[f64],
    size: f64,
    init: &Isometry3<f64>,
) -> Result<(Isometry3<f64>, f64)> {
    if views.is_empty() {
        return Err(TagError::Degenerate {
            reason: "no view of the tag",
        });
    }
    if !weights.iter().all(|w| w.is_finite() && *w > 0.0) {
        return Err(TagError::Degenerate {
            reason: "a view's weight is not positive and finite",
        });
    }
    let obj = tag_corners(size);
    levenberg_marquardt(init, views.len() * 8, |pose, out| {
        residuals(views, weights, &obj, pose, out)
    })
}

/// Refines a camera's pose (palm frame → camera frame) from `init` on known points of the palm
/// frame and their pixels, by Levenberg–Marquardt on the reprojection error; returns the pose
/// and the RMS (px).
///
/// # Errors
/// [`TagError::Degenerate`] for fewer than 4 points or a start that puts one behind the camera.
pub fn refine_camera(
    camera: &CameraModel,
    points_palm: &[Point3<f64>],
    pixels: &[Point2<f64>],
    init: &Isometry3<f64>,
) -> Result<(Isometry3<f64>, f64)> {
    if points_palm.len() < 4 || points_palm.len() != pixels.len() {
        return Err(TagError::Degenerate {
            reason: "a camera pose needs at least 4 points with pixels",
        });
    }
    // Perturb the camera's pose in the palm frame (so the step is in metres at the camera).
    let start = init.inverse();
    let (cam_to_palm, rms) = levenberg_marquardt(&start, points_palm.len() * 2, |c2p, out| {
        out.clear();
        let p2c = c2p.inverse();
        for (x, u) in points_palm.iter().zip(pixels) {
            let Some(p) = camera.project(&(p2c * x)) else {
                return false;
            };
            out.push(p.x - u.x);
            out.push(p.y - u.y);
        }
        true
    })?;
    Ok((cam_to_palm.inverse(), rms))
}

/// Levenberg–Marquardt over a pose, right-perturbed (pose · exp(δ)), with a central-difference
/// Jacobian; `resid` fills the residuals (px, in pairs) and returns false when a point falls
/// behind a camera. Returns the pose and the RMS per residual pair.
fn levenberg_marquardt(
    init: &Isometry3<f64>,
    n_hint: usize,
    resid: impl Fn(&Isometry3<f64>, &mut Vec<f64>) -> bool,
) -> Result<(Isometry3<f64>, f64)> {
    let mut pose = *init;
    let mut r = Vec::with_capacity(n_hint);
    if !resid(&pose, &mut r) || r.is_empty() {
        return Err(TagError::Degenerate {
            reason: "a corner behind a camera at the start",
        });
    }
    let cost = |r: &[f64]| r.iter().map(|x| x * x).sum::<f64>();
    let mut c0 = cost(&r);
    let mut lambda = 1e-3;
    let mut rp = Vec::with_capacity(r.len());
    let mut rm = Vec::with_capacity(r.len());
    let mut jac = vec![Vector6::<f64>::zeros(); r.len()];
    // Steps in rad and m: 1e-7 keeps central differences accurate to ~1e-12 px.
    let h = 1e-7;
    for _ in 0..100 {
        for k in 0..6 {
            let mut d = Vector6::zeros();
            d[k] = h;
            let okp = resid(&perturb(&pose, &d), &mut rp);
            d[k] = -h;
            let okm = resid(&perturb(&pose, &d), &mut rm);
            if !(okp && okm) {
                return Err(TagError::Degenerate {
                    reason: "a corner crosses behind a camera",
                });
            }
            for i in 0..r.len() {
                jac[i][k] = (rp[i] - rm[i]) / (2.0 * h);
            }
        }
        let mut jtj = Matrix6::zeros();
        let mut jtr = Vector6::zeros();
        for (ji, ri) in jac.iter().zip(&r) {
            jtj += ji * ji.transpose();
            jtr += ji * *ri;
        }
        let mut improved = false;
        for _ in 0..12 {
            let mut a = jtj;
            for k in 0..6 {
                a[(k, k)] += lambda * jtj[(k, k)].max(1e-9);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&(-jtr))) else {
                lambda *= 10.0;
                continue;
            };
            let cand = perturb(&pose, &step);
            if resid(&cand, &mut rp) {
                let c1 = cost(&rp);
                if c1 <= c0 {
                    let small = step.norm() < 1e-13 || c0 - c1 <= 1e-18 * c0.max(1e-30);
                    pose = cand;
                    std::mem::swap(&mut r, &mut rp);
                    c0 = c1;
                    lambda = (lambda / 10.0).max(1e-12);
                    improved = !small;
                    break;
                }
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    if !pose.translation.vector.iter().all(|x| x.is_finite()) {
        return Err(TagError::Degenerate {
            reason: "the refinement diverged",
        });
    }
    let rms = (c0 / (r.len() / 2) as f64).sqrt();
    Ok((pose, rms))
}

/// A tag's pose from one camera: IPPE then Levenberg–Marquardt (tag frame → camera frame), with
/// its RMS (px).
///
/// # Errors
/// As [`ippe_square`] and [`refine`].
pub fn single_camera_pose(
    camera: &CameraModel,
    corners: &[Point2<f64>; 4],
    size: f64,
) -> Result<(Isometry3<f64>, f64)> {
    let [best, _] = ippe_square(camera, corners, size)?;
    let view = View {
        camera,
        palm_to_camera: Isometry3::identity(),
        corners: *corners,
    };
    refine(&[view], size, &best)
}

/// The angle between a tag's normal (its +z) and the line of sight from the camera to its
/// centre, rad: 0 face-on, π/2 edge-on, more than π/2 seen from behind.
#[must_use]
pub fn view_angle(tag_to_camera: &Isometry3<f64>) -> f64 {
    let n = tag_to_camera.rotation * Vector3::z();
    let to_tag = tag_to_camera.translation.vector;
    let norm = to_tag.norm();
    if norm == 0.0 {
        return std::f64::consts::FRAC_PI_2;
    }
    (-n.dot(&to_tag) / norm).clamp(-1.0, 1.0).acos()
}

/// The expected error of a detected corner, px, from the size of the tag's cells in the image:
/// `q` = its shortest edge / 8 (a cell of the black square along the most foreshortened edge).
///
/// Measured on rendered frames (`examples/view_errors.rs`, 300 poses, seed 11: blur 0.6 px,
/// noise 2 grey levels): the median corner error is 0.02 px for cells of 4 px or more
/// (0.019 px at 4–6 px, 0.025 px for the 30 mm tag's 6–20 px), 0.058 px at 3–4 px and 0.22 px
/// at 2–3 px; this interpolates those medians (log-linearly, at the bins' centres) and holds
/// the ends. Steep views of small tags are the small cells: 0.019 px below 45°, 0.16 px at
/// 60–75° for the 15 mm finger tags.
#[must_use]
pub fn corner_sigma_px(corners: &[Point2<f64>; 4]) -> f64 {
    const TABLE: [(f64, f64); 4] = [(2.0, 0.25), (2.5, 0.22), (3.5, 0.058), (5.0, 0.02)];
    let q = (0..4)
        .map(|i| (corners[(i + 1) % 4] - corners[i]).norm())
        .fold(f64::INFINITY, f64::min)
        / 8.0;
    if !q.is_finite() || q <= TABLE[0].0 {
        return TABLE[0].1;
    }
    for w in TABLE.windows(2) {
        let ((q0, s0), (q1, s1)) = (w[0], w[1]);
        if q <= q1 {
            let t = (q - q0) / (q1 - q0);
            return (s0.ln() * (1.0 - t) + s1.ln() * t).exp();
        }
    }
    TABLE[TABLE.len() - 1].1
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> CameraModel {
        CameraModel::new(
            1280,
            720,
            [900.0, 900.0],
            [639.5, 359.5],
            [-0.08, 0.03, 0.0005, -0.0004, -0.005],
        )
        .unwrap()
    }

    fn project_all(c: &CameraModel, pose: &Isometry3<f64>, size: f64) -> [Point2<f64>; 4] {
        tag_corners(size).map(|o| c.project(&(pose * o)).unwrap())
    }

    #[test]
    fn ippe_and_lm_recover_exact_poses() {
        let c = cam();
        let poses = [
            Isometry3::new(Vector3::new(0.02, -0.01, 0.4), Vector3::new(3.0, 0.2, 0.1)),
            Isometry3::new(Vector3::new(-0.1, 0.05, 0.35), Vector3::new(2.6, -0.5, 0.7)),
            Isometry3::new(
                Vector3::new(0.0, 0.0, 0.5),
                Vector3::new(std::f64::consts::PI, 0.0, 0.0),
            ),
        ];
        for pose in poses {
            let corners = project_all(&c, &pose, 0.03);
            let [ippe, _] = ippe_square(&c, &corners, 0.03).unwrap();
            assert!(
                (ippe.translation.vector - pose.translation.vector).norm() < 1e-9,
                "{ippe} vs {pose}"
            );
            assert!(ippe.rotation.angle_to(&pose.rotation) < 1e-6);
            let (lm, rms) = single_camera_pose(&c, &corners, 0.03).unwrap();
            assert!(rms < 1e-8, "{rms}");
            assert!((lm.translation.vector - pose.translation.vector).norm() < 1e-10);
        }
    }

    #[test]
    fn collinear_corners_are_degenerate() {
        let c = cam();
        let p = [
            Point2::new(100.0, 100.0),
            Point2::new(200.0, 100.0),
            Point2::new(300.0, 100.0),
            Point2::new(400.0, 100.0),
        ];
        assert!(matches!(
            ippe_square(&c, &p, 0.03),
            Err(TagError::Degenerate { .. })
        ));
    }

    #[test]
    fn two_views_refine_jointly() {
        let c = cam();
        let truth = Isometry3::new(Vector3::new(0.01, 0.02, 0.03), Vector3::new(0.1, -0.2, 0.3));
        let cams = [
            Isometry3::new(
                Vector3::new(0.0, 0.0, 0.4),
                Vector3::new(std::f64::consts::PI, 0.0, 0.0),
            ),
            Isometry3::new(Vector3::new(0.15, 0.0, 0.38), Vector3::new(2.9, 0.0, 0.4)),
        ];
        let views: Vec<View<'_>> = cams
            .iter()
            .map(|ctp| {
                let palm_to_camera = ctp.inverse();
                View {
                    camera: &c,
                    palm_to_camera,
                    corners: project_all(&c, &(palm_to_camera * truth), 0.015),
                }
            })
            .collect();
        let init = perturb(
            &truth,
            &Vector6::new(0.02, -0.01, 0.01, 0.001, -0.002, 0.001),
        );
        let (pose, rms) = refine(&views, 0.015, &init).unwrap();
        assert!(rms < 1e-8);
        assert!((pose.translation.vector - truth.translation.vector).norm() < 1e-10);
    }
}
