//! `dexmanip.energy`: the spring energy model of an underactuated hand (Eq. 5, 8, 9): hand models,
//! equilibria and their validity, the exact transition map, and data collection into numpy
//! arrays (the same numbers as `dexmanip collect`).

use std::str::FromStr;
use std::sync::Arc;

use grasp_frame::{ContactTriangle, PomTransform};
use nalgebra::Vector3;
use numpy::{PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::prelude::*;

use crate::arrays::{fixed, to_matrix, to_vector, vector};
use crate::errors::{self, value_error};
use crate::grasp::to_pose;

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<HandModel>()?;
    m.add_class::<Grasp>()?;
    m.add_function(wrap_pyfunction!(collect, m)?)?;
    Ok(())
}

/// A value as Python objects, through its JSON form (the same records as the CLI's `--json`).
pub(crate) fn to_py<'py>(
    py: Python<'py>,
    v: &impl serde::Serialize,
) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(errors::failed)?;
    py.import("json")?.call_method1("loads", (text,))
}

/// A validity rule by name (`paper` or `physical`).
pub(crate) fn rule(name: &str) -> PyResult<underactuated_energy::ValidityRule> {
    underactuated_energy::ValidityRule::from_str(name).map_err(errors::energy)
}

/// A contact triangle from its three sides, m.
pub(crate) fn triangle(sides: [f64; 3]) -> PyResult<ContactTriangle> {
    ContactTriangle::from_sides(sides[0], sides[1], sides[2]).map_err(value_error)
}

/// A validated hand: three planar fingers holding the object (and any idle ones).
#[pyclass(module = "dexmanip._native", frozen)]
pub(crate) struct HandModel {
    pub(crate) inner: Arc<underactuated_energy::HandModel>,
}

#[pymethods]
impl HandModel {
    /// The Yale OpenHand Model O (the GRAB Lab URDF's geometry; `docs/model.md`).
    #[staticmethod]
    fn model_o() -> Self {
        Self {
            inner: Arc::new(underactuated_energy::HandModel::model_o()),
        }
    }

    /// A hand with three joints per finger (the solver's freedom demonstration).
    #[staticmethod]
    fn three_joint_demo() -> Self {
        Self {
            inner: Arc::new(underactuated_energy::HandModel::three_joint_demo()),
        }
    }

    /// A hand from a JSON model file's text (`docs/model.md`); a bad field is a `ValueError`
    /// naming its path.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        Ok(Self {
            inner: Arc::new(
                underactuated_energy::HandModel::from_json(text).map_err(errors::energy)?,
            ),
        })
    }

    /// The model as a JSON model file.
    fn to_json(&self) -> String {
        self.inner.to_json()
    }

    /// The hand's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.spec().name.clone()
    }

    /// The length of a joint-angle vector.
    #[getter]
    fn joint_count(&self) -> usize {
        self.inner.joint_count()
    }

    /// The actuator ranges [(min, max)] × 3 that the joint limits allow, rad.
    fn actuator_limits(&self) -> Vec<(f64, f64)> {
        self.inner.actuator_limits().to_vec()
    }

    /// The nominal grasping pose, rad.
    fn nominal_pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_vector(py, self.inner.nominal_pose())
    }

    /// The elastic energy at joint angles `q` (Eq. 8), J.
    fn energy(&self, q: PyReadonlyArray1<'_, f64>) -> PyResult<f64> {
        self.inner.energy(&vector(&q)).map_err(errors::energy)
    }

    /// The actuation that keeps every tendon taut at joint angles `q`, rad.
    fn actuation_for(&self, q: PyReadonlyArray1<'_, f64>) -> PyResult<[f64; 3]> {
        self.inner
            .actuation_for(&vector(&q))
            .map_err(errors::energy)
    }

    fn __repr__(&self) -> String {
        format!(
            "HandModel({:?}, {} joints)",
            self.inner.spec().name,
            self.inner.joint_count()
        )
    }
}

/// A valid grasp: the hand at equilibrium (Eq. 9) holding an object at three contacts.
#[pyclass(module = "dexmanip._native", frozen)]
pub(crate) struct Grasp {
    pub(crate) inner: underactuated_energy::Grasp,
}

/// Grasp settings under a rule, with friction μ.
fn settings(
    rule_name: &str,
    friction: Option<f64>,
) -> PyResult<underactuated_energy::GraspSettings> {
    let mut s = underactuated_energy::GraspSettings::with_rule(rule(rule_name)?);
    if let Some(mu) = friction {
        s.validity = s.validity.friction(mu);
    }
    Ok(s)
}

#[pymethods]
impl Grasp {
    /// The grasp of an object with contact triangle `sides` (m) near the model's nominal pose.
    #[staticmethod]
    #[pyo3(signature = (model, sides, *, rule = "physical", friction = None))]
    fn for_triangle(
        py: Python<'_>,
        model: &HandModel,
        sides: [f64; 3],
        rule: &str,
        friction: Option<f64>,
    ) -> PyResult<Self> {
        let t = triangle(sides)?;
        let s = settings(rule, friction)?;
        let m = Arc::clone(&model.inner);
        let inner = py
            .detach(move || underactuated_energy::Grasp::for_triangle(m, &t, s))
            .map_err(errors::energy)?;
        Ok(Self { inner })
    }

    /// The grasp at actuation `actuation` (rad) holding triangle `sides` (m), solved from the
    /// joint angles `start` and checked.
    #[staticmethod]
    #[pyo3(signature = (model, sides, actuation, start, *, rule = "physical", friction = None))]
    fn form(
        model: &HandModel,
        sides: [f64; 3],
        actuation: [f64; 3],
        start: PyReadonlyArray1<'_, f64>,
        rule: &str,
        friction: Option<f64>,
    ) -> PyResult<Self> {
        let inner = underactuated_energy::Grasp::form(
            Arc::clone(&model.inner),
            triangle(sides)?,
            actuation,
            &vector(&start),
            settings(rule, friction)?,
            &mut underactuated_energy::Solver::new(),
        )
        .map_err(errors::energy)?;
        Ok(Self { inner })
    }

    /// Applies the actuation step `delta` (rad): the new grasp and the grasp frame's twist
    /// (Δp, Δφ), a 6-vector in the palm frame. A lost grasp raises `DexmanipError` with the
    /// reason (`check_step` says it without raising).
    fn step<'py>(
        &self,
        py: Python<'py>,
        delta: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<(Self, Bound<'py, PyArray1<f64>>)> {
        let d = fixed::<3>("delta", &vector(&delta))?;
        let (next, twist) = self
            .inner
            .step(&d, &mut underactuated_energy::Solver::new())
            .map_err(errors::energy)?;
        let t = twist.translation;
        let r = twist.rotation;
        Ok((
            Self { inner: next },
            to_vector(py, vec![t.x, t.y, t.z, r.x, r.y, r.z]),
        ))
    }

    /// Whether the step `delta` keeps the grasp valid, and if not why: `(True, None)` or
    /// `(False, "reason")`.
    fn check_step(&self, delta: PyReadonlyArray1<'_, f64>) -> PyResult<(bool, Option<String>)> {
        let d = fixed::<3>("delta", &vector(&delta))?;
        Ok(
            match self
                .inner
                .step(&d, &mut underactuated_energy::Solver::new())
            {
                Ok(_) => (true, None),
                Err(
                    e @ (underactuated_energy::EnergyError::NonFinite { .. }
                    | underactuated_energy::EnergyError::DimensionMismatch { .. }),
                ) => {
                    return Err(errors::energy(e));
                }
                Err(e) => (false, Some(e.to_string())),
            },
        )
    }

    /// The actuation, rad.
    #[getter]
    fn actuation(&self) -> [f64; 3] {
        self.inner.actuation()
    }

    /// The equilibrium's joint angles, rad.
    #[getter]
    fn joint_angles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_vector(py, self.inner.joint_angles().to_vec())
    }

    /// The contacts p1–p3 (3 × 3, one per row), palm frame, m.
    #[getter]
    fn contacts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let c = self.inner.contacts();
        to_matrix(py, c.iter().flat_map(|p| [p.x, p.y, p.z]).collect(), 3, 3)
    }

    /// The grasp frame X (4 × 4).
    #[getter]
    fn frame<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_pose(py, self.inner.frame().pose())
    }

    /// The contact triangle's sides, m.
    #[getter]
    fn sides(&self) -> [f64; 3] {
        self.inner.triangle().sides()
    }

    /// The validity report: tensions, forces, cone angles, heights, condition and `failure`
    /// (`None` for a valid grasp).
    fn validity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, self.inner.validity())
    }

    /// The exact transition map ∂X/∂a (6 × 3; rows Δp, Δφ in the palm frame).
    fn transition_map<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let j = self
            .inner
            .transition_map(&mut underactuated_energy::Solver::new())
            .map_err(errors::energy)?;
        to_matrix(
            py,
            (0..6)
                .flat_map(|r| (0..3).map(move |c| j[(r, c)]))
                .collect(),
            6,
            3,
        )
    }

    /// ∂p_POM/∂a (3 × 3) for a POM `pom_height` m above the grasp frame along its z axis.
    fn pom_transition_map<'py>(
        &self,
        py: Python<'py>,
        pom_height: f64,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let t = PomTransform::from_translation(Vector3::new(0.0, 0.0, pom_height))
            .map_err(value_error)?;
        let j = self
            .inner
            .pom_transition_map(&t, &mut underactuated_energy::Solver::new())
            .map_err(errors::energy)?;
        to_matrix(
            py,
            (0..3)
                .flat_map(|r| (0..3).map(move |c| j[(r, c)]))
                .collect(),
            3,
            3,
        )
    }
}

/// What `collect` returns.
type Collected<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<u32>>,
    Bound<'py, PyAny>,
);

/// Collects action–reaction pairs from the energy model (as `dexmanip collect`): returns
/// `(features (n × 18), targets (n × 3), triangle ids (n,), report)`, with the interpreter
/// released while it runs.
#[pyfunction]
#[pyo3(signature = (pairs, triangles, seed, *, rule = "paper", model = None))]
fn collect<'py>(
    py: Python<'py>,
    pairs: usize,
    triangles: usize,
    seed: u64,
    rule: &str,
    model: Option<&HandModel>,
) -> PyResult<Collected<'py>> {
    let params = underactuated_energy::CollectParams::new()
        .pairs(pairs)
        .triangles(triangles)
        .seed(seed)
        .settings(underactuated_energy::GraspSettings::with_rule(self::rule(
            rule,
        )?));
    let m = model.map_or_else(
        || Arc::new(underactuated_energy::HandModel::model_o()),
        |m| Arc::clone(&m.inner),
    );
    let (data, report) = py
        .detach(move || underactuated_energy::collect(&m, &params, &mut ()))
        .map_err(errors::energy)?;
    let n = data.len();
    let f = data.feature_matrix().len() / n.max(1);
    Ok((
        to_matrix(py, data.feature_matrix().to_vec(), n, f)?,
        to_matrix(py, data.target_matrix().to_vec(), n, 3)?,
        numpy::PyArray1::from_vec(py, data.triangle_indices().to_vec()),
        to_py(py, &report)?,
    ))
}
