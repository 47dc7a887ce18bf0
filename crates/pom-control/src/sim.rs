//! The simulated hand and tracker on the energy model, and the energy model's exact map: a
//! [`Plant`] (the hand model and its settings) holds an object in a [`Simulation`], whose
//! [`SimHand`], [`SimTracker`] and [`ExactMap`] share its state.

use std::cell::RefCell;
use std::rc::Rc;
use std::sync::Arc;

use grasp_frame::{ContactTriangle, GraspFrame, PomTransform, Twist};
use nalgebra::{Isometry3, Point3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use underactuated_energy::{EnergyError, Grasp, GraspSettings, HandModel, Solver, ValidityRule};

use crate::hand::{ActuatorLimits, Hand};
use crate::map::TransitionMap;
use crate::tracker::{Observation, Tracker};

pub use crate::exact_feasibility::ExactFeasibility;
/// The simulated plant and its tracker: the hand model a simulation runs (which may differ from
/// the model a map learned), its solver and validity settings, and the simulated tracker's noise.
#[derive(Debug, Clone)]
pub struct Plant {
    /// The plant's hand model (may differ from the model the map learned).
    pub model: Arc<HandModel>,
    /// Tracker noise, standard deviation per coordinate, m.
    pub noise: f64,
    /// Tracker seed.
    pub seed: u64,
    /// The plant's solver options and validity thresholds (friction coefficient μ among them).
    pub settings: GraspSettings,
}

impl Plant {
    /// The nominal Model O with the energy model's default settings (the `physical` rule), a
    /// perfect tracker.
    #[must_use]
    pub fn nominal() -> Self {
        Self {
            model: Arc::new(HandModel::model_o()),
            noise: 0.0,
            seed: 0,
            settings: GraspSettings::default(),
        }
    }

    /// The nominal Model O under validity rule `rule`, a perfect tracker.
    #[must_use]
    pub fn with_rule(rule: ValidityRule) -> Self {
        Self {
            settings: GraspSettings::with_rule(rule),
            ..Self::nominal()
        }
    }

    /// The plant's validity rule.
    #[must_use]
    pub fn rule(&self) -> ValidityRule {
        self.settings.rule
    }
}

/// The largest POM displacement one iteration may cause at the start grasp, m: the servo speed
/// cap. The paper observed 0.5–1.4 mm per iteration at 30 Hz (Sec. V-B); a cap of 1.5 mm for a
/// single actuator at its full step keeps the simulation in that range, so that Table I's budgets
/// of 100 and 300 iterations mean 3.3 s and 10 s of a real hand.
pub const POM_STEP_CAP: f64 = 1.5e-3;

/// The state shared by a [`SimHand`], its [`SimTracker`] and an [`ExactMap`]: the plant's grasp and
/// the POM's fixed transform from the grasp frame.
#[derive(Debug, Clone)]
pub struct SimState {
    /// The plant's present equilibrium.
    pub grasp: Grasp,
    /// t: the POM in grasp-frame coordinates (rigid on the object).
    pub pom: PomTransform,
}

impl SimState {
    /// The POM pose in the palm frame.
    #[must_use]
    pub fn pom_pose(&self) -> Isometry3<f64> {
        self.pom.pom(&self.grasp.frame())
    }
}

/// A shared handle on a simulation.
pub type SharedSim = Rc<RefCell<SimState>>;

/// Why the simulated hand refused a command.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// The energy model lost the grasp (no equilibrium, or an invalid one): the energy model's
    /// error, as it is (Alg. 1 reports it as [`Termination::GraspLost`](crate::Termination)).
    #[error(transparent)]
    GraspLost(EnergyError),
    /// A step outside the actuator limits (never sent to the plant).
    #[error(
        "actuator {index}: step {step} rad from {position} rad leaves the limits [{min}, {max}] or exceeds {max_step} rad"
    )]
    OutOfLimits {
        /// Actuator index.
        index: usize,
        /// Its position, rad.
        position: f64,
        /// The step asked, rad.
        step: f64,
        /// Lower limit, rad.
        min: f64,
        /// Upper limit, rad.
        max: f64,
        /// Step limit, rad.
        max_step: f64,
    },
    /// The tracker dropped this frame.
    #[error("tracker dropped a frame")]
    Dropout,
    /// The exact map could not be evaluated.
    #[error("model map: {0}")]
    Map(#[source] EnergyError),
    /// A command of the wrong length.
    #[error("expected 3 actuators, got {0}")]
    Length(usize),
}

/// The simulated Model O: commands move the plant's energy-model equilibrium.
#[derive(Debug)]
pub struct SimHand {
    sim: SharedSim,
    limits: [ActuatorLimits; 3],
    solver: Solver,
}

/// The servo step cap for a grasp: the actuator step at which the most effective actuator alone
/// moves the POM by [`POM_STEP_CAP`] (from the exact transition map at that grasp), rad.
///
/// # Errors
/// The energy model's error if its transition map cannot be evaluated.
pub fn servo_step_cap(grasp: &Grasp, pom: &PomTransform) -> Result<f64, EnergyError> {
    let j = grasp.pom_transition_map(pom, &mut Solver::new())?;
    let strongest = (0..3).map(|i| j.column(i).norm()).fold(0.0, f64::max);
    Ok(if strongest > 0.0 {
        POM_STEP_CAP / strongest
    } else {
        0.05
    })
}

impl SimHand {
    /// A simulated hand over `sim`, with the plant's actuator ranges and the servo cap `max_step`
    /// (rad per iteration, e.g. from [`servo_step_cap`]).
    ///
    /// # Errors
    /// [`crate::ControlError::InvalidLimits`] if the plant's ranges or the cap are unusable.
    pub fn new(sim: SharedSim, max_step: f64) -> crate::Result<Self> {
        let ranges = sim.borrow().grasp.actuator_limits();
        let mut limits = [ActuatorLimits::new(0.0, 1.0, 1.0)?; 3];
        for (l, (min, max)) in limits.iter_mut().zip(ranges) {
            *l = ActuatorLimits::new(min, max, max_step)?;
        }
        Ok(Self {
            sim,
            limits,
            solver: Solver::new(),
        })
    }
}

impl Hand for SimHand {
    type Error = SimError;

    fn limits(&self) -> &[ActuatorLimits] {
        &self.limits
    }

    fn read_actuators(&mut self, positions: &mut [f64]) -> Result<(), SimError> {
        if positions.len() != 3 {
            return Err(SimError::Length(positions.len()));
        }
        positions.copy_from_slice(&self.sim.borrow().grasp.actuation());
        Ok(())
    }

    fn execute(&mut self, step: &[f64]) -> Result<(), SimError> {
        if step.len() != 3 {
            return Err(SimError::Length(step.len()));
        }
        let mut sim = self.sim.borrow_mut();
        let a = sim.grasp.actuation();
        for (index, ((&s, &p), l)) in step.iter().zip(&a).zip(&self.limits).enumerate() {
            // A hair of tolerance for the controller's own clamping arithmetic.
            if !(s.abs() <= l.max_step() * (1.0 + 1e-12) && l.contains(p + s)) {
                return Err(SimError::OutOfLimits {
                    index,
                    position: p,
                    step: s,
                    min: l.min(),
                    max: l.max(),
                    max_step: l.max_step(),
                });
            }
        }
        let step = [step[0], step[1], step[2]];
        let (next, _) = sim
            .grasp
            .step(&step, &mut self.solver)
            .map_err(SimError::GraspLost)?;
        sim.grasp = next;
        Ok(())
    }

    fn grasp_lost(error: &SimError) -> bool {
        matches!(error, SimError::GraspLost(_))
    }
}

/// The simulated camera rig: sees the plant's contacts and POM, with Gaussian noise of standard
/// deviation `noise` (m, on every coordinate) and frames dropped with probability `drop_rate`.
#[derive(Debug)]
pub struct SimTracker {
    sim: SharedSim,
    noise: Option<Normal<f64>>,
    drop_rate: f64,
    rng: ChaCha8Rng,
}

impl SimTracker {
    /// A tracker over `sim`; `noise` in m (0 for none), `drop_rate` in [0, 1), seeded.
    ///
    /// # Errors
    /// [`crate::ControlError::InvalidParameter`] for a negative or non-finite noise or a drop
    /// rate outside [0, 1).
    pub fn new(sim: SharedSim, noise: f64, drop_rate: f64, seed: u64) -> crate::Result<Self> {
        if !(noise.is_finite() && noise >= 0.0) {
            return Err(crate::ControlError::InvalidParameter {
                name: "noise",
                value: noise,
                reason: "must be finite and ≥ 0",
            });
        }
        if !(0.0..1.0).contains(&drop_rate) {
            return Err(crate::ControlError::InvalidParameter {
                name: "drop_rate",
                value: drop_rate,
                reason: "must lie in [0, 1)",
            });
        }
        let noise = if noise > 0.0 {
            Normal::new(0.0, noise).ok()
        } else {
            None
        };
        Ok(Self {
            sim,
            noise,
            drop_rate,
            rng: ChaCha8Rng::seed_from_u64(seed),
        })
    }
}

impl Tracker for SimTracker {
    type Error = SimError;

    fn observe(&mut self) -> Result<Observation, SimError> {
        use rand::Rng;
        if self.drop_rate > 0.0 && self.rng.random::<f64>() < self.drop_rate {
            return Err(SimError::Dropout);
        }
        let sim = self.sim.borrow();
        let mut contacts = sim.grasp.contacts();
        let mut pom = sim.pom_pose();
        if let Some(n) = self.noise {
            let rng = &mut self.rng;
            let mut jitter = || Vector3::new(n.sample(rng), n.sample(rng), n.sample(rng));
            for c in &mut contacts {
                *c += jitter();
            }
            pom.translation.vector += jitter();
        }
        Ok(Observation { contacts, pom })
    }
}

/// The energy model's exact map, an oracle: ȧ = J⁺·Δp with J = ∂p_POM/∂a of the plant's present
/// equilibrium (implicit function theorem) and Δp the POM displacement the requested grasp-frame
/// step causes. It knows the plant exactly, so it bounds what any learned map can do.
#[derive(Debug)]
pub struct ExactMap {
    sim: SharedSim,
    solver: RefCell<Solver>,
}

impl ExactMap {
    /// The exact map of the plant in `sim`.
    #[must_use]
    pub fn new(sim: SharedSim) -> Self {
        Self {
            sim,
            solver: RefCell::new(Solver::new()),
        }
    }
}

impl TransitionMap for ExactMap {
    type Error = SimError;

    fn actuators(&self) -> usize {
        3
    }

    fn actuation(
        &self,
        grasp: &GraspFrame,
        step: &Twist,
        _t: &ContactTriangle,
        out: &mut [f64],
    ) -> Result<(), SimError> {
        if out.len() != 3 {
            return Err(SimError::Length(out.len()));
        }
        let sim = self.sim.borrow();
        let j = sim
            .grasp
            .pom_transition_map(&sim.pom, &mut self.solver.borrow_mut())
            .map_err(SimError::Map)?;
        // The POM displacement of the requested rigid step: Δp + Δφ × (R·t).
        let lever = grasp.rotation() * sim.pom.isometry().translation.vector;
        let dp = step.translation + step.rotation.cross(&lever);
        let a = j.svd(true, true).solve(&dp, 1e-12).map_err(|_| {
            SimError::Map(EnergyError::NonFinite {
                what: "POM transition map",
            })
        })?;
        out.copy_from_slice(a.as_slice());
        Ok(())
    }
}

/// A simulation: the plant holding the object with contact triangle `triangle` near the nominal
/// pose, the POM `pom_height` above the grasp frame along the palm's z with the grasp frame's
/// rotation (Sec. V-A), and the hand, tracker and exact map over it.
#[derive(Debug, Clone)]
pub struct Simulation {
    /// The shared state.
    pub sim: SharedSim,
    /// The start POM position, palm frame.
    pub start: Point3<f64>,
    /// The servo step cap, rad.
    pub max_step: f64,
}

impl Simulation {
    /// Builds the simulation of `grasp` with the POM `pom_height` above its grasp frame.
    ///
    /// # Errors
    /// The energy model's error if the servo cap cannot be computed, a grasp-frame error for a
    /// non-finite height.
    pub fn new(grasp: Grasp, pom_height: f64) -> Result<Self, SimError> {
        let pom = Self::pom_above(&grasp, pom_height)?;
        let max_step = servo_step_cap(&grasp, &pom).map_err(SimError::Map)?;
        let state = SimState { grasp, pom };
        let start = Point3::from(state.pom_pose().translation.vector);
        Ok(Self {
            sim: Rc::new(RefCell::new(state)),
            start,
            max_step,
        })
    }

    /// The POM `height` above the grasp frame of `grasp` along the palm's z, with the grasp
    /// frame's rotation (Sec. V-A).
    ///
    /// # Errors
    /// [`SimError::Map`] for a non-finite height.
    pub fn pom_above(grasp: &Grasp, height: f64) -> Result<PomTransform, SimError> {
        let offset = grasp.frame().rotation().inverse() * Vector3::new(0.0, 0.0, height);
        PomTransform::from_translation(offset).map_err(|e| SimError::Map(EnergyError::from(e)))
    }

    /// Resets the plant to `grasp` (the Table I rule after a missed waypoint).
    pub fn reset(&self, grasp: Grasp) {
        self.sim.borrow_mut().grasp = grasp;
    }
}

/// The old name of [`ExactMap`].
#[deprecated(note = "renamed `ExactMap`, the name the Python package uses")]
pub type ModelMap = ExactMap;

/// The old name of [`Simulation`].
#[deprecated(note = "renamed `Simulation`, the name the Python package uses")]
pub type SimSetup = Simulation;
