//! `dexmanip.control`: Alg. 1 (`PomController`) with a learned or exact map, driving a hand and a
//! tracker written in Python (duck-typed) or the simulated ones; and the paper's experiments,
//! returning the same records as the CLI's JSON.
//!
//! A Python hand has `limits()` (a sequence of `(min, max, max_step)` per actuator, read once when
//! the controller is built), `read_actuators()` (a sequence of positions, rad) and
//! `execute(step)` (a float64 array, rad, already clamped to the limits). A Python tracker has
//! `observe()`, returning `(contacts, pom)`: a 3 × 3 array (p1–p3, one per row, m) and a 4 × 4
//! pose, palm frame. An exception raised inside them ends the run as a typed termination (a hand
//! fault, a tracker failure after the retries, or — for an exception of class
//! `dexmanip.control.GraspLost` — a lost grasp) that carries the exception; a return of the wrong
//! type or shape, or a NaN or infinite value, is a `TypeError`/`ValueError` carried the same way.
//! An exception that is not an `Exception` (`KeyboardInterrupt`, `SystemExit`) is not an
//! outcome: the run ends at once — nothing more reaches the hand, the tracker is not retried —
//! and the exception propagates to the caller of `reach` or `run_waypoints`.

use std::sync::Arc;

use nalgebra::Point3;
use numpy::{PyArray1, PyReadonlyArray1};
use pom_control::experiments::{self, MapKind};
use pom_control::sim::{
    ExactMap as RustExactMap, Plant, SimError, SimHand, SimTracker, Simulation as RustSimulation,
};
use pom_control::{
    ActuatorLimits, ControllerParams, Hand, LearnedMap as RustLearnedMap, LearnedOrExact,
    ModeParams, Observation, Outcome, PomController as RustController, Tracker,
};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{shaped, vector};
use crate::energy::{rule, to_py, triangle};
use crate::errors::{failed, value_error};
use crate::forest::Forest;
use crate::grasp::{contacts, pose};
use crate::interrupt::{interruptible, is_fatal};
use crate::planner::{self, AnyPlanner, MpcArgs};

pyo3::create_exception!(
    _native,
    GraspLost,
    pyo3::exceptions::PyException,
    "Raise it from a Python hand's method when the grasp is lost: Alg. 1 then ends with a lost grasp rather than a hand fault."
);

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("GraspLost", m.py().get_type::<GraspLost>())?;
    m.add_class::<LearnedMap>()?;
    m.add_class::<Simulation>()?;
    m.add_class::<ExactMap>()?;
    m.add_class::<PomController>()?;
    m.add_function(wrap_pyfunction!(table_one, m)?)?;
    m.add_function(wrap_pyfunction!(write_text, m)?)?;
    m.add_function(wrap_pyfunction!(rust_defaults, m)?)?;
    Ok(())
}

/// The learned map (a forest over the grasp-frame features, honouring the requested step).
#[pyclass(module = "dexmanip._native", frozen)]
pub(crate) struct LearnedMap {
    inner: Arc<RustLearnedMap>,
}

#[pymethods]
impl LearnedMap {
    /// Reads a map file (`dexmanip train --out`).
    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<Self> {
        let inner = RustLearnedMap::load(&path).map_err(value_error)?;
        Ok(Self {
            inner: Arc::new(inner),
        })
    }

    /// Trains the paper's map on pairs from `dexmanip.energy.collect` (`features` n × 18,
    /// `targets` n × 3, any array layout): a forest of `n_estimators` trees of depth
    /// `max_depth`, seeded, that honours the requested step (the training pairs' median step is
    /// recorded), with the interpreter released; Ctrl-C stops it and raises `KeyboardInterrupt`.
    /// `None` is the Rust default, the paper's forest (`forest::ForestParams::paper()`: 200
    /// trees of depth 30, seed 0).
    #[staticmethod]
    #[pyo3(signature = (features, targets, *, n_estimators = None, max_depth = None, seed = None, rule = None))]
    fn train(
        py: Python<'_>,
        features: &Bound<'_, PyAny>,
        targets: &Bound<'_, PyAny>,
        n_estimators: Option<usize>,
        max_depth: Option<usize>,
        seed: Option<u64>,
        rule: Option<&str>,
    ) -> PyResult<Self> {
        let rule = rule.map(self::rule).transpose()?;
        let (n, f) = shaped(
            features,
            "features",
            None,
            grasp_frame::FEATURE_COUNT,
            "the grasp-frame features of dexmanip.energy.collect",
        )?;
        let (nt, t) = shaped(targets, "targets", None, 3, "the actuator steps, rad")?;
        if n != nt {
            return Err(value_error(format!(
                "features has {n} rows but targets has {nt}: one actuator step per feature row"
            )));
        }
        let mut params = forest::ForestParams::paper();
        if let Some(n) = n_estimators {
            params = params.n_trees(n);
        }
        if let Some(d) = max_depth {
            params = params.max_depth(Some(d));
        }
        if let Some(s) = seed {
            params = params.seed(s);
        }
        let inner = interruptible(py, move |cancel| {
            RustLearnedMap::train_observed(f, t, &params, cancel)
        })?
        .map_err(learned_error)?
        .with_rule(rule);
        Ok(Self {
            inner: Arc::new(inner),
        })
    }

    /// A map adapted to a hand, as `dexmanip train --pairs SIM --real REAL`: trained on the
    /// simulated pairs file `sim` (`dexmanip collect`) and the observed pairs file `real`
    /// (`dexmanip pairs`), each observed pair counted `real_weight` times (`None`: the Rust
    /// default, `pom_control::DEFAULT_REAL_WEIGHT`); the forest as `train`'s. `info()["adapted"]`
    /// says what it was trained on. `ValueError` for unreadable files, pairs that are not
    /// observed or of another rule, a weight outside 1–1000.
    #[staticmethod]
    #[pyo3(signature = (sim, real, *, real_weight = None, n_estimators = None, max_depth = None, seed = None))]
    fn train_adapted(
        py: Python<'_>,
        sim: std::path::PathBuf,
        real: std::path::PathBuf,
        real_weight: Option<usize>,
        n_estimators: Option<usize>,
        max_depth: Option<usize>,
        seed: Option<u64>,
    ) -> PyResult<Self> {
        let (sim, real) = pair_files(&sim, &real)?;
        let weight = real_weight.unwrap_or(pom_control::DEFAULT_REAL_WEIGHT);
        let mut params = forest::ForestParams::paper();
        if let Some(n) = n_estimators {
            params = params.n_trees(n);
        }
        if let Some(d) = max_depth {
            params = params.max_depth(Some(d));
        }
        if let Some(s) = seed {
            params = params.seed(s);
        }
        let inner = interruptible(py, move |cancel| {
            RustLearnedMap::train_adapted_observed(&sim, &real, weight, &params, cancel)
        })?
        .map_err(adapt_error)?;
        Ok(Self {
            inner: Arc::new(inner),
        })
    }

    /// This map refitted to a hand, as `dexmanip refit`: its own forest parameters and
    /// feasibility model, on the simulated pairs file `sim` it was trained on (checked against
    /// its header) and the observed pairs file `real`, each counted `real_weight` times.
    #[pyo3(signature = (sim, real, *, real_weight = None))]
    fn refit(
        &self,
        py: Python<'_>,
        sim: std::path::PathBuf,
        real: std::path::PathBuf,
        real_weight: Option<usize>,
    ) -> PyResult<Self> {
        let (sim, real) = pair_files(&sim, &real)?;
        let weight = real_weight.unwrap_or(pom_control::DEFAULT_REAL_WEIGHT);
        let map = Arc::clone(&self.inner);
        let inner = interruptible(py, move |cancel| map.refit(&sim, &real, weight, cancel))?
            .map_err(adapt_error)?;
        Ok(Self {
            inner: Arc::new(inner),
        })
    }

    /// A map from a fitted forest of 18 features → 3 actuator steps (nothing recorded of its
    /// training data, so the step is not normalised: prefer `train`).
    #[staticmethod]
    fn from_forest(forest: &Forest) -> PyResult<Self> {
        let inner = RustLearnedMap::from_forest(forest.inner.clone()).map_err(learned_error)?;
        Ok(Self {
            inner: Arc::new(inner),
        })
    }

    /// What the file records of the training data (rule, hand, reference step, pairs).
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, self.inner.info())
    }

    /// Writes the map file.
    fn save(&self, path: std::path::PathBuf) -> PyResult<()> {
        self.inner.save(&path).map_err(failed)
    }
}

/// The simulated and the observed pairs files.
fn pair_files(
    sim: &std::path::Path,
    real: &std::path::Path,
) -> PyResult<(underactuated_energy::Pairs, underactuated_energy::Pairs)> {
    let load = |p: &std::path::Path| {
        underactuated_energy::Pairs::load(p)
            .map_err(|e| value_error(format!("cannot read pairs {}: {e}", p.display())))
    };
    Ok((load(sim)?, load(real)?))
}

/// An adaptation's error: the forest's in Python's words, the rest a `ValueError`.
fn adapt_error(e: pom_control::AdaptError) -> PyErr {
    match e {
        pom_control::AdaptError::Learned(e) => learned_error(e),
        other => value_error(other),
    }
}

/// A learned map's error: the forest's in Python's words, the rest as their message.
fn learned_error(e: pom_control::LearnedMapError) -> PyErr {
    match e {
        pom_control::LearnedMapError::Forest(e) => crate::errors::forest(e),
        other => value_error(other),
    }
}

/// The simulated Model O holding an object: the plant of Alg. 1 in simulation. Pass it as the
/// hand and as the tracker of a `PomController` (the native simulated hand and tracker), or
/// drive it from Python through `read_actuators`, `execute` and `observe`.
#[pyclass(module = "dexmanip._native", unsendable)]
pub(crate) struct Simulation {
    setup: RustSimulation,
    pom_height: f64,
    start: underactuated_energy::Grasp,
    hand: SimHand,
    tracker: SimTracker,
}

#[pymethods]
impl Simulation {
    /// The plant holding an object of triangle `sides` (m) at its start grasp (the valid grasp
    /// with the widest friction margin near the nominal pose), the POM `pom_height` m above the
    /// grasp frame (`None`: Table I's 5 cm, the Rust default `TableOneParams::pom_height`),
    /// under validity rule `rule`.
    #[new]
    #[pyo3(signature = (sides, pom_height = None, *, rule = "paper"))]
    fn new(py: Python<'_>, sides: [f64; 3], pom_height: Option<f64>, rule: &str) -> PyResult<Self> {
        let pom_height = pom_height.unwrap_or(experiments::TableOneParams::default().pom_height);
        let plant = Plant::with_rule(self::rule(rule)?);
        let t = triangle(sides)?;
        let start = py
            .detach(|| experiments::start_grasp(&plant, &t))
            .map_err(failed)?;
        let setup = RustSimulation::new(start.clone(), pom_height).map_err(failed)?;
        let hand = SimHand::new(setup.sim.clone(), setup.max_step).map_err(failed)?;
        let tracker = SimTracker::new(setup.sim.clone(), 0.0, 0.0, 0).map_err(failed)?;
        Ok(Self {
            setup,
            pom_height,
            start,
            hand,
            tracker,
        })
    }

    /// The POM's height above the grasp frame, m.
    #[getter]
    fn pom_height(&self) -> f64 {
        self.pom_height
    }

    /// The start POM position, palm frame, m.
    #[getter]
    fn start_pom(&self) -> [f64; 3] {
        let p = self.setup.start;
        [p.x, p.y, p.z]
    }

    /// The energy model's exact map of this plant (an oracle: it knows the plant), to drive a
    /// Python hand over the simulation.
    fn exact_map(&self) -> ExactMap {
        ExactMap {
            sim: self.setup.sim.clone(),
        }
    }

    /// Puts the plant back at its start grasp.
    fn reset(&self) {
        self.setup.reset(self.start.clone());
    }

    /// The actuator limits `(min, max, max_step)` per actuator, rad.
    fn limits(&self) -> Vec<(f64, f64, f64)> {
        self.hand
            .limits()
            .iter()
            .map(|l| (l.min(), l.max(), l.max_step()))
            .collect()
    }

    /// The actuator positions, rad.
    fn read_actuators(&mut self) -> PyResult<[f64; 3]> {
        let mut p = [0.0; 3];
        self.hand.read_actuators(&mut p).map_err(sim_error)?;
        Ok(p)
    }

    /// Executes an actuator step (rad, within the limits); a lost grasp raises `GraspLost`.
    fn execute(&mut self, step: PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        self.hand.execute(&vector(&step)).map_err(sim_error)
    }

    /// The contacts (3 × 3) and the POM pose (4 × 4), palm frame.
    fn observe<'py>(&mut self, py: Python<'py>) -> PyResult<Pair<'py>> {
        let o = self.tracker.observe().map_err(sim_error)?;
        let c = crate::arrays::to_matrix(
            py,
            o.contacts.iter().flat_map(|p| [p.x, p.y, p.z]).collect(),
            3,
            3,
        )?;
        Ok((c, crate::grasp::to_pose(py, &o.pom)?))
    }
}

/// Two 2-D arrays.
type Pair<'py> = (
    Bound<'py, numpy::PyArray2<f64>>,
    Bound<'py, numpy::PyArray2<f64>>,
);

/// The exact map of a `Simulation`'s plant (`Simulation.exact_map()`).
#[pyclass(module = "dexmanip._native", unsendable)]
pub(crate) struct ExactMap {
    sim: pom_control::sim::SharedSim,
}

fn sim_error(e: SimError) -> PyErr {
    match e {
        SimError::GraspLost(_) => GraspLost::new_err(e.to_string()),
        SimError::OutOfLimits { .. } | SimError::Length(_) => value_error(e),
        _ => failed(e),
    }
}

/// A hand written in Python.
#[derive(Debug)]
struct PyHand {
    obj: Py<PyAny>,
    limits: Vec<ActuatorLimits>,
    /// A `KeyboardInterrupt` or `SystemExit` it raised: the run ends, then it is re-raised.
    fatal: Option<PyErr>,
}

impl PyHand {
    fn new(obj: &Bound<'_, PyAny>) -> PyResult<Self> {
        let raw: Vec<(f64, f64, f64)> = obj.call_method0("limits")?.extract()?;
        let limits = raw
            .into_iter()
            .map(|(min, max, step)| ActuatorLimits::new(min, max, step).map_err(value_error))
            .collect::<PyResult<_>>()?;
        Ok(Self {
            obj: obj.clone().unbind(),
            limits,
            fatal: None,
        })
    }
}

/// Keeps a fatal exception (see [`is_fatal`]) in `slot` as it passes through.
fn keep_fatal<T>(py: Python<'_>, slot: &mut Option<PyErr>, r: PyResult<T>) -> PyResult<T> {
    if let Err(e) = &r {
        if slot.is_none() && is_fatal(py, e) {
            *slot = Some(e.clone_ref(py));
        }
    }
    r
}

impl Hand for PyHand {
    type Error = PyErr;
    fn limits(&self) -> &[ActuatorLimits] {
        &self.limits
    }
    fn read_actuators(&mut self, positions: &mut [f64]) -> Result<(), PyErr> {
        Python::attach(|py| {
            let read = (|| {
                let v: Vec<f64> = self
                    .obj
                    .bind(py)
                    .call_method0("read_actuators")?
                    .extract()?;
                if v.len() != positions.len() {
                    return Err(value_error(format!(
                        "read_actuators returned {} positions for {} actuators",
                        v.len(),
                        positions.len()
                    )));
                }
                // A servo that reports NaN has faulted: Alg. 1 must not step from it.
                if let Some((i, p)) = v.iter().enumerate().find(|(_, p)| !p.is_finite()) {
                    return Err(value_error(format!(
                        "read_actuators returned a non-finite position {p} for actuator {i}"
                    )));
                }
                positions.copy_from_slice(&v);
                Ok(())
            })();
            keep_fatal(py, &mut self.fatal, read)
        })
    }
    fn execute(&mut self, step: &[f64]) -> Result<(), PyErr> {
        Python::attach(|py| {
            let a = PyArray1::from_slice(py, step);
            let r = self.obj.bind(py).call_method1("execute", (a,)).map(drop);
            keep_fatal(py, &mut self.fatal, r)
        })
    }
    fn grasp_lost(error: &PyErr) -> bool {
        Python::attach(|py| error.is_instance_of::<GraspLost>(py))
    }
}

/// A tracker written in Python.
#[derive(Debug)]
struct PyTracker {
    obj: Py<PyAny>,
    /// A `KeyboardInterrupt` or `SystemExit` it raised: every retry gets it back without calling
    /// the tracker again, the run ends, then it is re-raised.
    fatal: Option<PyErr>,
}

impl Tracker for PyTracker {
    type Error = PyErr;
    fn observe(&mut self) -> Result<Observation, PyErr> {
        Python::attach(|py| {
            if let Some(e) = &self.fatal {
                return Err(e.clone_ref(py));
            }
            let seen = (|| {
                let seen = self.obj.bind(py).call_method0("observe")?;
                let (c, m): (Bound<'_, PyAny>, Bound<'_, PyAny>) =
                    seen.extract().map_err(|_| {
                        PyTypeError::new_err("observe() must return (contacts 3 × 3, pom 4 × 4)")
                    })?;
                let contacts = contacts(&crate::arrays::matrix_of(&c, "observe() contacts")?)?;
                let pom = pose(&crate::arrays::matrix_of(&m, "observe() pom")?, "pom")?;
                Ok(Observation { contacts, pom })
            })();
            keep_fatal(py, &mut self.fatal, seen)
        })
    }
}

/// The hand of a controller: Python's or the simulation's.
#[derive(Debug)]
enum AnyHand {
    Py(PyHand),
    Sim(Box<SimHand>),
}

/// A hand's or tracker's error: the Python exception or the simulation's error.
#[derive(Debug, thiserror::Error)]
enum AnyError {
    #[error("{0}")]
    Py(PyErr),
    #[error(transparent)]
    Sim(#[from] SimError),
}

impl Hand for AnyHand {
    type Error = AnyError;
    fn limits(&self) -> &[ActuatorLimits] {
        match self {
            Self::Py(h) => h.limits(),
            Self::Sim(h) => h.limits(),
        }
    }
    fn read_actuators(&mut self, positions: &mut [f64]) -> Result<(), AnyError> {
        match self {
            Self::Py(h) => h.read_actuators(positions).map_err(AnyError::Py),
            Self::Sim(h) => Ok(h.read_actuators(positions)?),
        }
    }
    fn execute(&mut self, step: &[f64]) -> Result<(), AnyError> {
        match self {
            Self::Py(h) => h.execute(step).map_err(AnyError::Py),
            Self::Sim(h) => Ok(h.execute(step)?),
        }
    }
    fn grasp_lost(error: &AnyError) -> bool {
        match error {
            AnyError::Py(e) => PyHand::grasp_lost(e),
            AnyError::Sim(e) => SimHand::grasp_lost(e),
        }
    }
}

/// The tracker of a controller: Python's or the simulation's.
#[derive(Debug)]
enum AnyTracker {
    Py(PyTracker),
    Sim(Box<SimTracker>),
}

impl Tracker for AnyTracker {
    type Error = AnyError;
    fn observe(&mut self) -> Result<Observation, AnyError> {
        match self {
            Self::Py(t) => t.observe().map_err(AnyError::Py),
            Self::Sim(t) => Ok(t.observe()?),
        }
    }
}

/// The map of a controller: learned, or the simulation's exact map.
type AnyMap = LearnedOrExact<Arc<RustLearnedMap>>;

/// Alg. 1: drives the POM to goals through a map, commanding a hand and observing a tracker.
#[pyclass(module = "dexmanip._native", unsendable)]
pub(crate) struct PomController {
    inner: RustController<AnyHand, AnyTracker, AnyMap, AnyPlanner>,
}

/// A termination as a record: `{"termination": label, "failure": message or None,
/// "exception": the Python exception or None}`.
fn outcome<'py>(py: Python<'py>, o: &Outcome) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("error", o.error)?;
    d.set_item("iterations", o.iterations)?;
    d.set_item("traveled", o.traveled)?;
    d.set_item("reached", o.reached())?;
    d.set_item("termination", o.termination.label())?;
    let failure = o.termination.failure();
    d.set_item("failure", failure.map(ToString::to_string))?;
    let exception = failure
        .and_then(|f| f.downcast_ref::<AnyError>())
        .and_then(|e| match e {
            AnyError::Py(e) => Some(e.clone_ref(py).into_value(py)),
            _ => None,
        });
    d.set_item("exception", exception)?;
    d.set_item("modes", to_py(py, &o.modes)?)?;
    Ok(d)
}

#[pymethods]
impl PomController {
    /// A controller. `hand`: a Python hand or a `Simulation`; `tracker`: a Python tracker or a
    /// `Simulation`; `map`: a `LearnedMap`, an `ExactMap` or `"model"` (the simulation's exact
    /// map, which needs a `Simulation` as hand or tracker). The keyword arguments are Alg. 1's
    /// parameters (`pom_control::ControllerParams`); `None` is the Rust default
    /// (`rust_defaults()["PomController"]`); `stall=(window, min_progress)` ends a goal whose
    /// distance has not come down by `min_progress` (m) in `window` iterations as unreachable
    /// (off by default); `modes` is a dict of `pom_control::ModeParams` fields (`slip_drift`,
    /// `drop_jump`, m; `stuck_fraction`, `stuck_window`, `stuck_min_step`, rad; `react`): every
    /// iteration's manipulation mode is classified and counted in the outcome's `modes`, and
    /// with `react=True` a slip restarts the planner, stuck ends the goal unreachable and a drop
    /// ends it (docs/executor.md). `latency` is how many frames old each observation is (the
    /// cameras' latency): above 0 each step is planned from the observation moved by the
    /// motions planned for the last `latency` frames (a Smith predictor; docs/executor.md).
    /// `planner` chooses each step: `"greedy"` (Alg. 1),
    /// `"mpc"` (over the learned map's feasibility model, or the simulation's exact one with
    /// `map="model"`; its parameters `horizon`, `min_survival`, `risk_weight` (m), `patience`,
    /// `min_progress` and `planner_seed`, `pom_control::MpcParams`) or `"graph"` (a path through
    /// the reachable set of a `Simulation` given as the hand: the oracle bound).
    #[new]
    #[pyo3(signature = (hand, tracker, map, *, tolerance = None, max_iterations = None, speed = None, slow_radius = None, min_fraction = None, land = None, tracker_retries = None, stall = None, modes = None, latency = None, planner = "greedy", horizon = None, min_survival = None, risk_weight = None, patience = None, min_progress = None, planner_seed = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        hand: &Bound<'_, PyAny>,
        tracker: &Bound<'_, PyAny>,
        map: &Bound<'_, PyAny>,
        tolerance: Option<f64>,
        max_iterations: Option<usize>,
        speed: Option<f64>,
        slow_radius: Option<f64>,
        min_fraction: Option<f64>,
        land: Option<bool>,
        tracker_retries: Option<usize>,
        stall: Option<(usize, f64)>,
        modes: Option<&Bound<'_, PyAny>>,
        latency: Option<usize>,
        planner: &str,
        horizon: Option<usize>,
        min_survival: Option<f64>,
        risk_weight: Option<f64>,
        patience: Option<usize>,
        min_progress: Option<f64>,
        planner_seed: Option<u64>,
    ) -> PyResult<Self> {
        let kind = planner::kind(
            planner,
            &MpcArgs {
                horizon,
                min_survival,
                risk_weight,
                patience,
                min_progress,
                seed: planner_seed,
            },
        )?;
        let mut shared = None;
        let mut sim_hand = None;
        let hand = match hand.cast::<Simulation>() {
            Ok(sim) => {
                let s = sim.borrow();
                shared = Some(s.setup.sim.clone());
                sim_hand = Some((s.setup.sim.clone(), s.setup.max_step));
                AnyHand::Sim(Box::new(
                    SimHand::new(s.setup.sim.clone(), s.setup.max_step).map_err(failed)?,
                ))
            }
            Err(_) => AnyHand::Py(PyHand::new(hand)?),
        };
        let tracker = match tracker.cast::<Simulation>() {
            Ok(sim) => {
                let s = sim.borrow();
                shared.get_or_insert_with(|| s.setup.sim.clone());
                AnyTracker::Sim(Box::new(
                    SimTracker::new(s.setup.sim.clone(), 0.0, 0.0, 0).map_err(failed)?,
                ))
            }
            Err(_) => AnyTracker::Py(PyTracker {
                obj: tracker.clone().unbind(),
                fatal: None,
            }),
        };
        let learned = map
            .cast::<LearnedMap>()
            .ok()
            .map(|m| Arc::clone(&m.get().inner));
        let planner = AnyPlanner::new(
            &kind,
            learned.as_ref(),
            match &kind {
                experiments::PlannerKind::Graph(_) => sim_hand,
                _ => shared.clone().map(|s| (s, 0.0)),
            },
        )?;
        let map: AnyMap = if let Ok(m) = map.cast::<LearnedMap>() {
            LearnedOrExact::Learned(Arc::clone(&m.get().inner))
        } else if let Ok(m) = map.cast::<ExactMap>() {
            LearnedOrExact::Exact(Box::new(RustExactMap::new(m.borrow().sim.clone())))
        } else if map.extract::<String>().is_ok_and(|s| s == "model") {
            let sim = shared.ok_or_else(|| {
                value_error("map \"model\" is the simulation's exact map: pass a Simulation as the hand or the tracker")
            })?;
            LearnedOrExact::Exact(Box::new(RustExactMap::new(sim)))
        } else {
            return Err(PyTypeError::new_err(
                "map: expected a LearnedMap, an ExactMap or \"model\"",
            ));
        };
        let d = ControllerParams::default();
        let params = d
            .tolerance(tolerance.unwrap_or(d.tolerance))
            .max_iterations(max_iterations.unwrap_or(d.max_iterations))
            .speed(speed.unwrap_or(d.speed))
            .slow_radius(slow_radius.unwrap_or(d.slow_radius))
            .min_fraction(min_fraction.unwrap_or(d.min_fraction))
            .land(land.unwrap_or(d.land))
            .tracker_retries(tracker_retries.unwrap_or(d.tracker_retries))
            .latency(latency.unwrap_or(d.latency));
        let params = match stall {
            Some((window, min_progress)) => params.stall(window, min_progress),
            None => params,
        };
        let params = match modes {
            Some(m) => params.modes(mode_params(m)?),
            None => params,
        };
        let inner = RustController::new(hand, tracker, map, params)
            .map_err(value_error)?
            .with_planner(planner);
        Ok(Self { inner })
    }

    /// Alg. 1's parameters as the controller uses them (`pom_control::ControllerParams`, SI).
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, self.inner.params())
    }

    /// Alg. 1 for one goal position (palm frame, m): a record with the final distance `error`
    /// (m), `iterations`, `traveled` (m), `reached`, `termination`, `failure`, `exception` and
    /// `modes` (the iterations of each manipulation mode).
    /// A `KeyboardInterrupt` or `SystemExit` from the hand or tracker ends the run and is
    /// raised.
    fn reach<'py>(&mut self, py: Python<'py>, goal: [f64; 3]) -> PyResult<Bound<'py, PyDict>> {
        let o = self.inner.reach(&Point3::from(goal), &mut ());
        self.raise_fatal()?;
        outcome(py, &o.map_err(value_error)?)
    }

    /// Runs a waypoint sequence (n × 3, any array layout) as the paper does; one record per
    /// waypoint run. A `KeyboardInterrupt` or `SystemExit` from the hand or tracker ends it and
    /// is raised.
    fn run_waypoints<'py>(
        &mut self,
        py: Python<'py>,
        waypoints: &Bound<'py, PyAny>,
    ) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let (_, w) = shaped(
            waypoints,
            "waypoints",
            None,
            3,
            "one POM position per row, palm frame, m",
        )?;
        let goals: Vec<Point3<f64>> = w.chunks(3).map(|c| Point3::new(c[0], c[1], c[2])).collect();
        let outs = self.inner.run_waypoints(&goals, &mut ());
        self.raise_fatal()?;
        outs.map_err(value_error)?
            .iter()
            .map(|o| outcome(py, o))
            .collect()
    }
}

impl PomController {
    /// The `KeyboardInterrupt` or `SystemExit` a Python hand or tracker raised during the run
    /// that just ended, as the error to raise (the parts are ready for the next run).
    fn raise_fatal(&mut self) -> PyResult<()> {
        let hand = match self.inner.hand_mut() {
            AnyHand::Py(h) => h.fatal.take(),
            AnyHand::Sim(_) => None,
        };
        let tracker = match self.inner.tracker_mut() {
            AnyTracker::Py(t) => t.fatal.take(),
            AnyTracker::Sim(_) => None,
        };
        match hand.or(tracker) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

/// The map of an experiment: a `LearnedMap` (`Some`) or `"model"` (`None`, the plant's exact
/// map).
fn learned_or_model(map: &Bound<'_, PyAny>) -> PyResult<Option<Arc<RustLearnedMap>>> {
    if let Ok(m) = map.cast::<LearnedMap>() {
        Ok(Some(Arc::clone(&m.get().inner)))
    } else if map.extract::<String>().is_ok_and(|s| s == "model") {
        Ok(None)
    } else {
        Err(PyTypeError::new_err(
            "map: expected a LearnedMap or \"model\"",
        ))
    }
}

/// An experiment's `planner=` (MPC with its defaults), refused for a map without the model
/// MPC needs.
fn experiment_planner(
    name: &str,
    learned: Option<&Arc<RustLearnedMap>>,
) -> PyResult<experiments::PlannerKind> {
    let kind = planner::kind(name, &MpcArgs::default())?;
    if matches!(kind, experiments::PlannerKind::Mpc(_))
        && learned.is_some_and(|m| m.feasibility().is_none())
    {
        return Err(value_error(
            "planner=\"mpc\": the map has no feasibility model: collect the pairs again and train \
             the map on them",
        ));
    }
    Ok(kind)
}

/// The choice of map of an experiment.
fn map_kind(learned: Option<&Arc<RustLearnedMap>>) -> MapKind<'_> {
    learned.map_or(MapKind::Exact, |m| MapKind::Learned(m))
}

/// Table I (Sec. V-A) with `map` under `rule`: one record per object, as `dexmanip eval table1
/// --json` writes them (SI units), with the interpreter released. `None` is the Rust default
/// (`pom_control::experiments::TableOneParams::default()`: 500 waypoints, seed 1, the reachable
/// bound computed).
#[pyfunction]
#[pyo3(signature = (map, *, rule = "paper", waypoints = None, seed = None, reachable = None, planner = "greedy"))]
fn table_one<'py>(
    py: Python<'py>,
    map: &Bound<'py, PyAny>,
    rule: &str,
    waypoints: Option<usize>,
    seed: Option<u64>,
    reachable: Option<bool>,
    planner: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let learned = learned_or_model(map)?;
    let planner = experiment_planner(planner, learned.as_ref())?;
    let plant = Plant::with_rule(self::rule(rule)?);
    let d = experiments::TableOneParams::default();
    let params = experiments::TableOneParams {
        waypoints: waypoints.unwrap_or(d.waypoints),
        seed: seed.unwrap_or(d.seed),
        reachable: match reachable {
            None => d.reachable,
            Some(r) => r.then(pom_control::workspace::WorkspaceParams::default),
        },
        planner,
        ..d
    };
    let rows = py
        .detach(|| experiments::table_one(&plant, map_kind(learned.as_ref()), &params))
        .map_err(failed)?;
    to_py(py, &rows)
}

/// Writes `text` (letters A–Z) with the handwriting object (Sec. V-B) under `rule`: one record
/// per letter, as `dexmanip write --json` writes them (SI units).
#[pyfunction]
#[pyo3(signature = (text, map, *, rule = "paper", planner = "greedy"))]
fn write_text<'py>(
    py: Python<'py>,
    text: &str,
    map: &Bound<'py, PyAny>,
    rule: &str,
    planner: &str,
) -> PyResult<Bound<'py, PyAny>> {
    if let Some(c) = text
        .chars()
        .find(|c| !c.is_ascii_uppercase() && !c.is_whitespace())
    {
        return Err(value_error(format!("cannot write {c:?}: letters are A–Z")));
    }
    let learned = learned_or_model(map)?;
    let planner = experiment_planner(planner, learned.as_ref())?;
    let plant = Plant::with_rule(self::rule(rule)?);
    let text = text.to_owned();
    let letters = py
        .detach(|| {
            experiments::write_text(
                &text,
                &plant,
                map_kind(learned.as_ref()),
                &experiments::WritingParams {
                    planner,
                    ..experiments::WritingParams::default()
                },
                &mut (),
            )
        })
        .map_err(failed)?;
    to_py(py, &letters)
}

/// The Rust defaults behind every `None` keyword argument of `dexmanip.control`, by the callable
/// that takes them: `PomController` (`pom_control::ControllerParams::default()`), `Simulation`
/// (`pom_height`), `LearnedMap.train` (`forest::ForestParams::paper()`) and `table_one`
/// (`pom_control::experiments::TableOneParams::default()`).
#[pyfunction]
fn rust_defaults<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
    let forest = forest::ForestParams::paper()
        .check()
        .map_err(crate::errors::forest)?;
    let table = experiments::TableOneParams::default();
    to_py(
        py,
        &serde_json::json!({
            "PomController": ControllerParams::default(),
            "Simulation": { "pom_height": table.pom_height },
            "LearnedMap.train": {
                "n_estimators": forest.n_trees(),
                "max_depth": forest.max_depth(),
                "seed": forest.seed(),
            },
            "table_one": {
                "waypoints": table.waypoints,
                "seed": table.seed,
                "reachable": table.reachable.is_some(),
            },
        }),
    )
}

/// The manipulation modes' parameters from a dict of `pom_control::ModeParams`'s fields (a field
/// left out keeps its default; an unknown one is a `ValueError`, as a value out of range is when
/// the controller checks its parameters).
fn mode_params(m: &Bound<'_, PyAny>) -> PyResult<ModeParams> {
    let text: String = m
        .py()
        .import("json")?
        .call_method1("dumps", (m,))?
        .extract()?;
    let given: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(&text).map_err(|e| value_error(format!("modes: {e}")))?;
    let known = serde_json::to_value(ModeParams::default()).map_err(failed)?;
    if let Some(key) = given.keys().find(|k| known.get(k.as_str()).is_none()) {
        return Err(value_error(format!(
            "modes: no parameter {key:?} (pom_control::ModeParams has {:?})",
            known.as_object().map(|o| o.keys().collect::<Vec<_>>())
        )));
    }
    // Field by field first, so that a value of the wrong type is named by its field.
    for (key, value) in &given {
        let one = serde_json::Map::from_iter([(key.clone(), value.clone())]);
        serde_json::from_value::<ModeParams>(serde_json::Value::Object(one))
            .map_err(|e| value_error(format!("modes: {key}: {e}")))?;
    }
    serde_json::from_value(serde_json::Value::Object(given))
        .map_err(|e| value_error(format!("modes: {e}")))
}
