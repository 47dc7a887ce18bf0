//! The digital twin: a Model O whose every byte on the bus is real and whose physics and photons
//! are simulated.
//!
//! - **The bus:** `model_o`'s emulator of four XM430-W350-R servos served on a pseudo-terminal
//!   ([`PtyEmulator`]), with its motion profile, current-based position mode and fault
//!   injection; the runner opens the pseudo-terminal as a serial port and talks Protocol 2.0 to
//!   it through `ModelOHand`, as to a real bus.
//! - **The physics:** the energy model (`underactuated-energy`) holding the task's object. Before
//!   every observation the twin reads the tendon servos' shaft positions from the emulator,
//!   turns them into actuator angles through the calibration (a = direction · (ticks − zero) ·
//!   2π/4096; the tendon pulls r_a · a) and moves the plant's equilibrium there, in sub-steps of at
//!   most 0.01 rad. Closing the open hand is not simulated finger by finger: the plant exists from
//!   the moment every tendon reaches the actuation of the start grasp (the fingers touch the
//!   object), and until then the cameras see no grasp. Each tendon servo meets a spring load at
//!   that actuation ([`TWIN_STIFFNESS`]), so that in current-based position mode it stalls on the
//!   object at its goal current as a real finger does, and its Present Current tells the runner
//!   it is in contact. Once the grasp is formed the spring moves with the plant, the held tendon
//!   reading [`TWIN_HOLD_CURRENT`].
//! - **The photons:** `--camera rendered` draws the plant's finger and object tags into the
//!   four-camera rig of `tag_tracker::synthetic::model_o_rig` and tracks them with `tag-tracker`
//!   (as `dexmanip write --tracker vision` does); `--camera ideal` reads the plant's state
//!   exactly (`SimTracker`). The time spent simulating (plant and rendering) is reported to the
//!   runner, which does not count it against the loop's deadline.
//! - **Contact changes** are scripted: at change k the object is moved down in the grasp to the
//!   paper's next triangle (`CONTACT_CHANGES`), settling near where it was, as
//!   `experiments::contact_change_c` does; the tendons are re-based there.
//! - **Faults:** bus faults (`drop`, `crc`, `garbage`, …, the emulator's) switch on once the grasp
//!   is formed, so that start-up checks run on a clean bus; the port can vanish mid-run.
//! - **Reality** ([`TwinReality`], `docs/twin.md`): the tendon servos' compliance (in the
//!   emulator: the load holds the shaft off its goal), backlash and tendon friction (two play
//!   operators between the shaft angle and the tendon the plant is moved to, engaged in the
//!   closing direction when the grasp forms), camera latency and dropped frames (a
//!   [`CameraLag`] over the cameras' results: a dropped frame is [`TwinError::FrameDropped`],
//!   which the runner retries as any tracker failure, `tracker_retries` times in a row at most),
//!   soft rolling fingertips and bounded slip (after, and instead of a cone exit of, each plant
//!   sub-step: [`super::reality::roll`], [`super::reality::slip`]).
//!   [`TwinReality::nominal`] switches every effect off.

use std::cell::{Cell, RefCell};
use std::rc::Rc;
use std::time::{Duration, Instant};

use grasp_frame::PomTransform;
use model_o::Calibration;
use model_o::emulator::{Emulator, Faults, Load, LoadDirection, PtyEmulator};
use nalgebra::Point3;
use pom_control::experiments::{
    CONTACT_CHANGES, ExperimentError, Plant, grasp_near, start_grasp, triangle,
};
use pom_control::sim::{SharedSim, SimError, SimState, SimTracker, Simulation};
use pom_control::{ActuatorLimits, Observation, Tracker};
use tag_tracker::render::RenderSettings;
use tag_tracker::synthetic::model_o_rig;
use tag_tracker::{
    FrameSource, HandMarkers, Rig, RigFrame, RigTracker, SyntheticSource, TrackConfig,
    TrackFailure, VisionTracker,
};
use underactuated_energy::{EnergyError, Solver};

use super::reality::{CameraLag, Delivered, Play, TwinReality, cone_exit, roll, slip};
use super::{Operator, OperatorError, RunTracker, StopFlag};

/// The spring each tendon servo meets once its finger touches the object, A per tick: a 0.15 A
/// forming current stalls the servo 5 ticks (0.008 rad) past the touch.
pub const TWIN_STIFFNESS: f64 = 0.03;

/// What a tendon servo holding the object reads once the grasp is formed, A: the tendon's
/// tension, as the spring is moved with the plant (`0.8 ×` the default 0.15 A forming current,
/// so that a held tendon reads as in contact).
pub const TWIN_HOLD_CURRENT: f64 = 0.12;

/// The time the twin allows for homing and for forming the grasp, each (a real hand's default is
/// 10 s). The twin shares the machine with everything else: each forming period is three bus
/// transactions with the emulator's thread, and on a 2-core machine under two busy loops forming
/// was measured to run past 10 s (2026-12-20: two of three tendons in contact at 10.5 s), where
/// it takes about 2 s on a quiet one.
pub const TWIN_FORM_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(60);

/// The twin's largest plant sub-step, rad.
const SUB_STEP: f64 = 0.01;

/// Within how far of the touch (rad) a tendon counts as touching.
const TOUCH: f64 = 2e-3;

/// What the twin's cameras are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TwinCamera {
    /// The plant's state, exactly (`SimTracker`).
    Ideal,
    /// Four rendered 720p cameras read by `tag-tracker`, noise seeded.
    Rendered {
        /// The rendering noise's seed.
        seed: u64,
    },
}

/// The twin's settings.
#[derive(Debug, Clone)]
pub struct TwinSettings {
    /// The cameras.
    pub camera: TwinCamera,
    /// Bus faults injected once the grasp is formed, with their seed.
    pub faults: Option<(Faults, u64)>,
    /// The port vanishes (the emulator stops) this long after the grasp is formed, s.
    pub vanish_after: Option<f64>,
    /// The emulator's servo IDs (fingers 1–3, then ab/adduction); leave one out to test a
    /// missing servo.
    pub ids: Vec<u8>,
    /// A model number for every servo other than the XM430-W350's 1020 (a wrong model).
    pub model_number: Option<i64>,
    /// The servos' Max Position Limit, ticks (a calibration that disagrees with the servos).
    pub max_position_limit: Option<i64>,
    /// The rig the rendered cameras are; `None`: `tag_tracker::synthetic::model_o_rig`.
    pub rig: Option<Rig>,
    /// The hand's markers.
    pub markers: HandMarkers,
    /// What a real hand adds (servo, tendon and camera effects); nominal: none.
    pub reality: TwinReality,
}

impl Default for TwinSettings {
    fn default() -> Self {
        Self {
            camera: TwinCamera::Ideal,
            faults: None,
            vanish_after: None,
            ids: vec![1, 2, 3, 4],
            model_number: None,
            max_position_limit: None,
            rig: None,
            markers: HandMarkers::model_o(),
            reality: TwinReality::nominal(),
        }
    }
}

/// Why the twin could not be built, or what its cameras report. Every variant keeps the error
/// of the part that failed as its own type.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TwinError {
    /// The plant could not grasp the task's object.
    #[error("the twin's plant: {0}")]
    Plant(#[from] ExperimentError),
    /// The object's sides are no triangle.
    #[error("the twin's object: {0}")]
    Object(#[from] grasp_frame::GraspError),
    /// The simulation refused its grasp or POM.
    #[error("the twin's simulation: {0}")]
    Sim(#[from] SimError),
    /// The plant's actuator ranges are no limits.
    #[error("the twin's limits: {0}")]
    Limits(#[from] pom_control::ControlError),
    /// A contact change the paper's letter C does not have.
    #[error("no contact change {0}: the letter C has {changes}", changes = CONTACT_CHANGES.len() - 1)]
    NoContactChange(usize),
    /// The pseudo-terminal could not be opened.
    #[error("the twin's bus: {0}")]
    Bus(#[from] model_o::Error),
    /// The rig could not be built.
    #[error("the twin's cameras: {0}")]
    Rig(#[from] tag_tracker::TagError),
    /// The fingers are not on the object yet.
    #[error(
        "no grasp in view: the fingers are not on the object (tendons at {a:?} rad, touch at {touch:?} rad)"
    )]
    NotGrasped {
        /// The tendons' angles, rad.
        a: [f64; 3],
        /// The angles at which the fingers touch the object, rad.
        touch: [f64; 3],
    },
    /// The plant lost the object: the cameras see it fall (the energy model's reason, every
    /// observation after).
    #[error("the object fell: {0}")]
    Dropped(EnergyError),
    /// The rendered cameras failed.
    #[error(transparent)]
    Camera(#[from] TrackFailure),
    /// The camera dropped this frame (the reality's `drop_rate`): no observation.
    #[error("camera frame {frame} dropped")]
    FrameDropped {
        /// The frame's number since the cameras started.
        frame: u64,
    },
    /// The cameras are `latency` frames late and have not delivered their first frame yet.
    #[error("no camera frame yet: the cameras are {latency} frames late")]
    NoFrameYet {
        /// The latency, frames.
        latency: u32,
    },
}

/// The twin's plant and bus.
struct World {
    pty: PtyEmulator,
    sim: SharedSim,
    plant: Plant,
    calibration: Calibration,
    touch: [f64; 3],
    formed: bool,
    /// Plant actuation − servo angle, rad (changes at a contact change).
    offset: [f64; 3],
    solver: Solver,
    lost: Option<EnergyError>,
    faults: Option<(Faults, u64)>,
    vanish_after: Option<f64>,
    vanish_at: Option<Instant>,
    reality: TwinReality,
    /// The backlash between each tendon servo's shaft and its tendon.
    backlash: [Play; 3],
    /// The tendon friction between the backlash and the tendon the plant sees.
    friction: [Play; 3],
    /// Every slip so far (the reality's bounded slip), m.
    slips: Vec<f64>,
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("formed", &self.formed)
            .field("touch", &self.touch)
            .field("offset", &self.offset)
            .finish_non_exhaustive()
    }
}

impl World {
    /// The tendon servos' angles, rad (fractional ticks, through the calibration).
    fn servo_angles(&self) -> Result<[f64; 3], TwinError> {
        let cal = self.calibration;
        Ok(self.pty.with(|e| {
            let mut a = [0.0; 3];
            for (i, s) in cal.servos.iter().take(3).enumerate() {
                let ticks = e.servo(s.id).map_or(s.zero as f64, |v| v.position());
                a[i] = f64::from(s.direction) * (ticks - s.zero as f64) * std::f64::consts::TAU
                    / 4096.0;
            }
            a
        }))
    }

    /// Puts each tendon's spring so that a servo at `at` (rad) reads `baseline` amperes.
    fn set_loads(&self, at: [f64; 3], baseline: f64) {
        let cal = self.calibration;
        self.pty.with(|e| {
            for (i, s) in cal.servos.iter().take(3).enumerate() {
                let contact = s.zero as f64
                    + f64::from(s.direction)
                        * (at[i] * 4096.0 / std::f64::consts::TAU - baseline / TWIN_STIFFNESS);
                let direction = if s.direction > 0 {
                    LoadDirection::Increasing
                } else {
                    LoadDirection::Decreasing
                };
                if let (Some(v), Ok(load)) = (
                    e.servo_mut(s.id),
                    Load::new(contact, TWIN_STIFFNESS, direction),
                ) {
                    v.set_load(Some(load));
                }
            }
        });
    }

    /// The tendons' angles (in the servos' frame, rad) that servo angles `a` deliver through
    /// the backlash and the tendon friction (the identity with both off).
    fn tendon(&mut self, a: [f64; 3]) -> [f64; 3] {
        let tensions = self.sim.borrow().grasp.equilibrium().tensions;
        let backlash = self.reality.spec().backlash;
        std::array::from_fn(|i| {
            let b = self.backlash[i].update(a[i], backlash);
            self.friction[i].update(b, self.reality.friction_width(tensions[i]))
        })
    }

    /// Engages the backlash and friction bands in the closing direction at servo angles `a`
    /// (the tendons were just pulled onto the object), and returns the tendons' angles.
    fn engage(&mut self, a: [f64; 3]) -> [f64; 3] {
        let tensions = self.sim.borrow().grasp.equilibrium().tensions;
        let half = 0.5 * self.reality.spec().backlash;
        for i in 0..3 {
            let b = a[i] - half;
            self.backlash[i] = Play::new(b);
            self.friction[i] = Play::new(b - 0.5 * self.reality.friction_width(tensions[i]));
        }
        self.tendon(a)
    }

    /// Moves the plant to the servos' present angles.
    fn sync(&mut self) -> Result<(), TwinError> {
        // The port vanishes; the servos (in the emulator's memory) hold where they are, and the
        // cameras go on seeing the plant.
        if let Some(at) = self.vanish_at
            && Instant::now() >= at
        {
            self.pty.vanish();
            self.vanish_at = None;
        }
        if let Some(e) = &self.lost {
            return Err(TwinError::Dropped(e.clone()));
        }
        let mut a = self.servo_angles()?;
        if !self.formed {
            if a.iter().zip(&self.touch).all(|(a, t)| *a >= t - TOUCH) {
                self.formed = true;
                // The servos turn compliant with the grasp (as the bus faults switch on): the
                // twin's closing is its contact spring, not the plant, and a held tendon's
                // relaxation would undo the contact the runner waits for.
                if let Some(c) = self.reality.compliance() {
                    let cal = self.calibration;
                    self.pty.with(|e| {
                        for s in cal.servos.iter().take(3) {
                            if let Some(v) = e.servo_mut(s.id) {
                                v.set_compliance(Some(c));
                            }
                        }
                    });
                    // The shafts give way to their loads at once.
                    a = self.servo_angles()?;
                }
                let y = self.engage(a);
                self.offset = std::array::from_fn(|i| self.touch[i] - y[i]);
                if let Some((faults, seed)) = self.faults.take() {
                    self.pty.with(|e| e.set_faults(faults, seed));
                }
                self.vanish_at = self
                    .vanish_after
                    .map(|s| Instant::now() + Duration::from_secs_f64(s));
            } else {
                return Err(TwinError::NotGrasped {
                    a,
                    touch: self.touch,
                });
            }
        }
        let y = self.tendon(a);
        let target: [f64; 3] = std::array::from_fn(|i| y[i] + self.offset[i]);
        let mut sim = self.sim.borrow_mut();
        let now = sim.grasp.actuation();
        let delta: [f64; 3] = std::array::from_fn(|i| target[i] - now[i]);
        let largest = delta.iter().fold(0.0f64, |m, d| m.max(d.abs()));
        let n = (largest / SUB_STEP).ceil().max(1.0) as usize;
        let step = delta.map(|d| d / n as f64);
        for _ in 0..n {
            let slips = &mut self.slips;
            if let Err(e) = Self::sub_step(&mut sim, &step, &self.reality, &mut self.solver, slips)
            {
                self.lost = Some(e.clone());
                return Err(TwinError::Dropped(e));
            }
        }
        // The servo angle at which the plant's tendon is held (the shaft's own angle past the
        // tendon's, through the bands).
        let held: [f64; 3] =
            std::array::from_fn(|i| sim.grasp.actuation()[i] - self.offset[i] + (a[i] - y[i]));
        drop(sim);
        self.set_loads(held, TWIN_HOLD_CURRENT);
        Ok(())
    }

    /// One plant sub-step of `step` (rad per tendon): the energy model's step, with the
    /// reality's bounded slip where the step leaves a friction cone (where the plant's rule
    /// checks the cones at a step: `physical`, not `paper`) and its rolling fingertips after
    /// it. The POM stays where it is on the object.
    fn sub_step(
        sim: &mut SimState,
        step: &[f64; 3],
        reality: &TwinReality,
        solver: &mut Solver,
        slips: &mut Vec<f64>,
    ) -> Result<(), EnergyError> {
        let stepped = sim.grasp.step(step, solver).map(|(g, _)| g);
        let next = match stepped {
            Ok(next) => next,
            Err(e) => match (cone_exit(&e), reality.slip_bound()) {
                (Some(contact), Some(bound)) => {
                    // Past the bound: the object falls, for the energy model's reason.
                    let Some(s) = slip(&sim.grasp, step, contact, bound, solver)? else {
                        return Err(e);
                    };
                    // The object has not moved; its contact has: the POM from the new triangle.
                    let object = sim.pom_pose();
                    sim.pom = PomTransform::calc_trans(&s.object_frame, &object)?;
                    slips.push(s.distance);
                    s.grasp
                }
                _ => return Err(e),
            },
        };
        let before = std::mem::replace(&mut sim.grasp, next);
        if let Some(radius) = reality.rolling_radius()
            && let Some(rolled) = roll(&before, &sim.grasp, radius, solver)?
        {
            let object = sim.pom_pose();
            sim.pom = PomTransform::calc_trans(&rolled.grasp.frame(), &object)?;
            sim.grasp = rolled.grasp;
        }
        Ok(())
    }

    /// Contact change `k`: the object pushed down to the paper's next triangle.
    fn change(&mut self, k: usize) -> Result<(), TwinError> {
        let change = CONTACT_CHANGES
            .get(k + 1)
            .ok_or(TwinError::NoContactChange(k))?;
        let here = Point3::from(self.sim.borrow().pom_pose().translation.vector);
        let grasp = grasp_near(
            &self.plant,
            &triangle(change.sides)?,
            change.pom_height,
            &here,
        )?;
        let pom = Simulation::pom_above(&grasp, change.pom_height)?;
        let a = self.servo_angles()?;
        let y = self.tendon(a);
        let new = grasp.actuation();
        let mut sim = self.sim.borrow_mut();
        sim.grasp = grasp;
        sim.pom = pom;
        drop(sim);
        self.offset = std::array::from_fn(|i| new[i] - y[i]);
        Ok(())
    }
}

/// The digital twin: its bus on a pseudo-terminal, its plant, and its cameras.
#[derive(Debug)]
pub struct Twin {
    world: Rc<RefCell<World>>,
    path: String,
    limits: [ActuatorLimits; 3],
    rig: Option<Rig>,
    markers: HandMarkers,
}

impl Twin {
    /// A twin holding the object of contact triangle `sides` (m) with the POM `pom_height` (m)
    /// above its grasp frame, on `plant`'s energy model; its servos at the open pose of
    /// `calibration`.
    ///
    /// # Errors
    /// [`TwinError`] when the plant cannot grasp the object or no pseudo-terminal opens.
    pub fn new(
        plant: &Plant,
        sides: [f64; 3],
        pom_height: f64,
        calibration: Calibration,
        settings: &TwinSettings,
    ) -> Result<Self, TwinError> {
        let object = triangle(sides)?;
        let grasp = start_grasp(plant, &object)?;
        let setup = Simulation::new(grasp, pom_height)?;
        let touch = setup.sim.borrow().grasp.actuation();
        let ranges = setup.sim.borrow().grasp.actuator_limits();
        let mut limits = [ActuatorLimits::new(0.0, 1.0, 1.0)?; 3];
        for (l, (min, max)) in limits.iter_mut().zip(ranges) {
            // The open hand (actuator 0) must be inside the range: the tendons start there.
            *l = ActuatorLimits::new(min.min(0.0), max, setup.max_step)?;
        }
        let mut emulator = Emulator::new(&settings.ids);
        for s in calibration.servos {
            if let Some(v) = emulator.servo_mut(s.id) {
                v.set_position(s.zero as f64);
                v.set_item(&model_o::control_table::GOAL_POSITION, s.zero);
                if let Some(m) = settings.model_number {
                    v.set_item(&model_o::control_table::MODEL_NUMBER, m);
                }
                if let Some(m) = settings.max_position_limit {
                    v.set_item(&model_o::control_table::MAX_POSITION_LIMIT, m);
                }
            }
        }
        let pty = PtyEmulator::spawn(emulator)?;
        let path = pty.path().to_owned();
        let world = World {
            pty,
            sim: setup.sim,
            plant: plant.clone(),
            calibration,
            touch,
            formed: false,
            offset: [0.0; 3],
            solver: Solver::new(),
            lost: None,
            faults: settings.faults,
            vanish_after: settings.vanish_after,
            vanish_at: None,
            reality: settings.reality.clone(),
            backlash: [Play::new(0.0); 3],
            friction: [Play::new(0.0); 3],
            slips: Vec::new(),
        };
        world.set_loads(touch, 0.0);
        Ok(Self {
            world: Rc::new(RefCell::new(world)),
            path,
            limits,
            rig: settings.rig.clone(),
            markers: settings.markers,
        })
    }

    /// The twin's bus as a transport: its pseudo-terminal, with replies awaited on the emulator's
    /// time ([`model_o::emulator::PtyTransport`]), so that a loaded machine does not turn a reply
    /// into a timeout while injected faults still time out at the deadline `config` gives.
    ///
    /// # Errors
    /// Those of [`PtyEmulator::transport`].
    pub fn transport(
        &self,
        config: model_o::SerialConfig,
    ) -> model_o::Result<model_o::emulator::PtyTransport> {
        self.world.borrow().pty.transport(config)
    }

    /// The pseudo-terminal's path: open it as the hand's serial port.
    #[must_use]
    pub fn port(&self) -> &str {
        &self.path
    }

    /// The tendons' limits of the twin's plant, rad (the energy model's ranges, opened down to 0,
    /// with the servo cap of `Simulation` as the step).
    #[must_use]
    pub fn limits(&self) -> [ActuatorLimits; 3] {
        self.limits
    }

    /// The twin's cameras as the run's tracker.
    ///
    /// # Errors
    /// [`TwinError::Rig`] when the rendered rig cannot be built.
    pub fn tracker(&self, camera: TwinCamera) -> Result<TwinTracker, TwinError> {
        let sim = self.world.borrow().sim.clone();
        let render_time = Rc::new(Cell::new(Duration::ZERO));
        let camera = match camera {
            TwinCamera::Ideal => Camera::Ideal(Box::new(SimTracker::new(sim, 0.0, 0.0, 0)?)),
            TwinCamera::Rendered { seed } => {
                let markers = self.markers;
                let rig = match &self.rig {
                    Some(r) => r.clone(),
                    None => model_o_rig()?,
                };
                let scene_sim = sim.clone();
                let source = SyntheticSource::new(
                    rig.clone(),
                    RenderSettings::realistic(),
                    seed,
                    30.0,
                    move |_| Some(crate::vision::scene(&scene_sim, &markers)),
                );
                let timed: Box<dyn FrameSource> = Box::new(Timed {
                    inner: source,
                    spent: render_time.clone(),
                });
                Camera::Rendered(Box::new(VisionTracker::new(
                    timed,
                    RigTracker::new(rig, TrackConfig::default())?,
                    markers,
                    0.01,
                )))
            }
        };
        let reality = self.world.borrow().reality.clone();
        Ok(TwinTracker {
            world: self.world.clone(),
            camera,
            render_time,
            sim: Duration::ZERO,
            lag: CameraLag::new(&reality),
            latency: reality.spec().latency_frames,
        })
    }

    /// The twin as the operator of contact changes (scripted).
    #[must_use]
    pub fn operator(&self) -> TwinOperator {
        TwinOperator {
            world: self.world.clone(),
        }
    }

    /// Faults the emulator injected so far.
    #[must_use]
    pub fn fault_counts(&self) -> model_o::emulator::FaultCounts {
        self.world.borrow().pty.with(|e| e.fault_counts())
    }

    /// Whether every servo of the twin has torque off (its state in the emulator's memory, also
    /// after the port has vanished).
    #[must_use]
    pub fn torque_off(&self) -> bool {
        self.world.borrow().pty.with(|e| {
            e.servos()
                .iter()
                .all(|s| s.get(&model_o::control_table::TORQUE_ENABLE) == 0)
        })
    }

    /// Every goal position each servo accepted, lowest and highest, ticks.
    #[must_use]
    pub fn goal_ranges(&self) -> Vec<(u8, Option<(i64, i64)>)> {
        self.world.borrow().pty.with(|e| {
            e.servos()
                .iter()
                .map(|s| (s.id(), s.goal_range()))
                .collect()
        })
    }
}

enum Camera {
    Ideal(Box<SimTracker>),
    Rendered(Box<VisionTracker<Box<dyn FrameSource>>>),
}

impl std::fmt::Debug for Camera {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Ideal(_) => "Ideal",
            Self::Rendered(_) => "Rendered",
        })
    }
}

/// A frame source that notes how long it took (the twin's rendering).
struct Timed<S> {
    inner: S,
    spent: Rc<Cell<Duration>>,
}

impl<S: FrameSource> FrameSource for Timed<S> {
    fn next_frame(&mut self) -> tag_tracker::Result<Option<RigFrame>> {
        let t0 = Instant::now();
        let f = self.inner.next_frame();
        self.spent.set(self.spent.get() + t0.elapsed());
        f
    }
}

/// The twin's cameras as the run's tracker.
#[derive(Debug)]
pub struct TwinTracker {
    world: Rc<RefCell<World>>,
    camera: Camera,
    render_time: Rc<Cell<Duration>>,
    sim: Duration,
    lag: CameraLag<Result<Observation, TwinError>>,
    latency: u32,
}

impl TwinTracker {
    /// Frames the cameras captured and dropped so far.
    #[must_use]
    pub fn frames(&self) -> (u64, u64) {
        (self.lag.captured(), self.lag.dropped())
    }
}

impl Tracker for TwinTracker {
    type Error = TwinError;

    fn observe(&mut self) -> Result<Observation, TwinError> {
        let t0 = Instant::now();
        let synced = self.world.borrow_mut().sync();
        let plant_time = t0.elapsed();
        self.render_time.set(Duration::ZERO);
        let seen = synced.and_then(|()| match &mut self.camera {
            Camera::Ideal(t) => t.observe().map_err(TwinError::Sim),
            Camera::Rendered(t) => t.observe().map_err(TwinError::Camera),
        });
        self.sim = match self.camera {
            // The ideal camera is part of the simulation; the rendered one's tracking is real
            // work and only its rendering is not.
            Camera::Ideal(_) => t0.elapsed(),
            Camera::Rendered(_) => plant_time + self.render_time.get(),
        };
        // What the cameras saw goes through the pipeline: late by the latency, or lost.
        match self.lag.capture(seen) {
            Delivered::Frame(seen) => seen,
            Delivered::Dropped { frame } => Err(TwinError::FrameDropped { frame }),
            Delivered::NotYet => Err(TwinError::NoFrameYet {
                latency: self.latency,
            }),
        }
    }
}

impl RunTracker for TwinTracker {
    fn quality(&self) -> Option<Vec<f64>> {
        match &self.camera {
            Camera::Ideal(_) => None,
            Camera::Rendered(t) => t.last_state().map(|s| s.rms_px.to_vec()),
        }
    }
    fn take_sim_time(&mut self) -> Duration {
        std::mem::take(&mut self.sim)
    }
    fn regrasped(&mut self) {
        if let Camera::Rendered(t) = &mut self.camera {
            t.reset();
        }
    }
}

/// The twin moving its object at contact changes.
#[derive(Debug)]
pub struct TwinOperator {
    world: Rc<RefCell<World>>,
}

impl Operator for TwinOperator {
    fn contact_change(&mut self, k: usize, stop: &StopFlag) -> Result<(), OperatorError> {
        if stop.requested() {
            return Err(OperatorError::Interrupted);
        }
        self.world
            .borrow_mut()
            .change(k)
            .map_err(OperatorError::failed)
    }
}

#[cfg(test)]
#[path = "twin_tests.rs"]
mod tests;
