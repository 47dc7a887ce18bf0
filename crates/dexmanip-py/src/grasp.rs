//! `dexmanip.grasp`: the grasp frame of three contacts (Eq. 7), the contact triangle and its
//! virtual radius, and the POM transforms of Alg. 1 (`calcTrans`, `invTrans`). Poses are 4 × 4
//! homogeneous matrices in the palm frame, points 3-vectors, lengths in metres.

use grasp_frame::{ContactTriangle, GraspFrame, PomTransform};
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion};
use numpy::{PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;

use crate::arrays::{matrix, to_matrix};
use crate::errors::value_error;

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(frame_of, m)?)?;
    m.add_function(wrap_pyfunction!(contact_triangle, m)?)?;
    m.add_function(wrap_pyfunction!(triangle_from_sides, m)?)?;
    m.add_function(wrap_pyfunction!(calc_trans, m)?)?;
    m.add_function(wrap_pyfunction!(inv_trans, m)?)?;
    Ok(())
}

/// Three contacts from a 3 × 3 array (one contact per row).
pub(crate) fn contacts(a: &PyReadonlyArray2<'_, f64>) -> PyResult<[Point3<f64>; 3]> {
    let (rows, cols, data) = matrix(a);
    if (rows, cols) != (3, 3) {
        return Err(value_error(format!(
            "contacts: expected a 3 × 3 array (one contact per row), got {rows} × {cols}"
        )));
    }
    Ok([0, 1, 2].map(|i| Point3::new(data[3 * i], data[3 * i + 1], data[3 * i + 2])))
}

/// A pose from a 4 × 4 homogeneous matrix whose rotation is orthonormal (to 1e-9) and proper.
pub(crate) fn pose(a: &PyReadonlyArray2<'_, f64>, what: &str) -> PyResult<Isometry3<f64>> {
    let (rows, cols, m) = matrix(a);
    if (rows, cols) != (4, 4) {
        return Err(value_error(format!(
            "{what}: expected a 4 × 4 homogeneous matrix, got {rows} × {cols}"
        )));
    }
    if !m.iter().all(|v| v.is_finite()) {
        return Err(value_error(format!("{what}: not finite")));
    }
    let r = Matrix3::new(m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]);
    let orthonormal = (r.transpose() * r - Matrix3::identity()).abs().max() < 1e-9;
    let bottom = (m[12].abs() + m[13].abs() + m[14].abs() + (m[15] - 1.0).abs()) < 1e-12;
    if !orthonormal || r.determinant() <= 0.0 || !bottom {
        return Err(value_error(format!(
            "{what}: not a rigid transform (the rotation must be orthonormal with determinant +1, the last row 0 0 0 1)"
        )));
    }
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Ok(Isometry3::from_parts(
        Translation3::new(m[3], m[7], m[11]),
        q,
    ))
}

/// A pose as a 4 × 4 homogeneous matrix.
pub(crate) fn to_pose<'py>(
    py: Python<'py>,
    p: &Isometry3<f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let h = p.to_homogeneous();
    let mut out = Vec::with_capacity(16);
    for i in 0..4 {
        for j in 0..4 {
            out.push(h[(i, j)]);
        }
    }
    to_matrix(py, out, 4, 4)
}

/// The grasp frame X of three contacts (Eq. 7) as a 4 × 4 pose.
#[pyfunction]
#[pyo3(name = "grasp_frame")]
fn frame_of<'py>(
    py: Python<'py>,
    contacts: PyReadonlyArray2<'_, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let [p1, p2, p3] = self::contacts(&contacts)?;
    let g = GraspFrame::from_contacts(p1, p2, p3).map_err(value_error)?;
    to_pose(py, g.pose())
}

/// The contact triangle of three contacts: (sides [|p1p2|, |p2p3|, |p3p1|], virtual radius), m.
#[pyfunction]
fn contact_triangle(contacts: PyReadonlyArray2<'_, f64>) -> PyResult<([f64; 3], f64)> {
    let [p1, p2, p3] = self::contacts(&contacts)?;
    let t = ContactTriangle::from_contacts(p1, p2, p3).map_err(value_error)?;
    Ok((t.sides(), t.virtual_radius()))
}

/// The virtual radius of the triangle with sides (t12, t23, t31), m.
#[pyfunction]
fn triangle_from_sides(t12: f64, t23: f64, t31: f64) -> PyResult<f64> {
    let t = ContactTriangle::from_sides(t12, t23, t31).map_err(value_error)?;
    Ok(t.virtual_radius())
}

/// Alg. 1 `calcTrans`: t, the POM in grasp-frame coordinates, from the grasp frame X and the POM
/// pose M (both 4 × 4, palm frame): M = X·t.
#[pyfunction]
fn calc_trans<'py>(
    py: Python<'py>,
    frame: PyReadonlyArray2<'_, f64>,
    pom: PyReadonlyArray2<'_, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let g = GraspFrame::from_pose(pose(&frame, "frame")?).map_err(value_error)?;
    let t = PomTransform::calc_trans(&g, &pose(&pom, "pom")?).map_err(value_error)?;
    to_pose(py, t.isometry())
}

/// Alg. 1 `invTrans`: the grasp frame X = M·t⁻¹ that puts the POM at pose M (4 × 4).
#[pyfunction]
fn inv_trans<'py>(
    py: Python<'py>,
    transform: PyReadonlyArray2<'_, f64>,
    pom: PyReadonlyArray2<'_, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let t = PomTransform::new(pose(&transform, "transform")?).map_err(value_error)?;
    let g = t.inv_trans(&pose(&pom, "pom")?).map_err(value_error)?;
    to_pose(py, g.pose())
}
