//! `Mpc` on the linear plant of `common`: it steps around a region where the grasp is lost that
//! greedy walks into, gives up a goal inside that region without losing the grasp (and a sequence
//! goes on), is greedy bit for bit where every step is safe, and is deterministic.

use crate::common;

use common::*;
use grasp_frame::{ContactTriangle, GraspFrame};
use nalgebra::{Point3, Vector3};
use pom_control::{
    ActuatorLimits, ControlError, ControlObserver, ControllerParams, Feasibility, Hand, Mpc,
    MpcError, MpcGiveUp, MpcParams, Observe, Outcome, PomController, Termination,
};

/// A ball of POM space where the grasp is lost.
#[derive(Debug, Clone, Copy)]
struct Ball {
    centre: Point3<f64>,
    radius: f64,
}

impl Ball {
    fn contains(&self, p: &Point3<f64>) -> bool {
        (p - self.centre).norm() < self.radius
    }
}

/// The POM of the linear plant in state `a`.
fn pom_of(shared: &Shared) -> Point3<f64> {
    start_pom_now(&shared.borrow())
}

fn start_pom_now(p: &Plant) -> Point3<f64> {
    let x = grasp_pose(p) * nalgebra::Isometry3::translation(0.0, 0.0, p.pom_offset);
    Point3::from(x.translation.vector)
}

/// `DoubleHand`, losing the grasp when a step takes the POM into the ball.
#[derive(Debug)]
struct WallHand(DoubleHand, Ball, Shared);

impl Hand for WallHand {
    type Error = DoubleError;
    fn limits(&self) -> &[ActuatorLimits] {
        self.0.limits()
    }
    fn read_actuators(&mut self, out: &mut [f64]) -> Result<(), DoubleError> {
        self.0.read_actuators(out)
    }
    fn execute(&mut self, step: &[f64]) -> Result<(), DoubleError> {
        self.0.execute(step)?;
        if self.1.contains(&pom_of(&self.2)) {
            return Err(DoubleError::Lost);
        }
        Ok(())
    }
    fn grasp_lost(e: &DoubleError) -> bool {
        DoubleHand::grasp_lost(e)
    }
}

/// The exact feasibility of the ball: a step survives unless it ends inside.
#[derive(Debug, Clone, Copy)]
struct BallFeasibility {
    ball: Option<Ball>,
    actuators: usize,
    nan: bool,
}

impl Feasibility for BallFeasibility {
    type Error = DoubleError;
    fn actuators(&self) -> usize {
        self.actuators
    }
    fn survival(
        &self,
        grasp: &GraspFrame,
        _t: &ContactTriangle,
        step: &[f64],
    ) -> Result<f64, DoubleError> {
        if self.nan {
            return Ok(f64::NAN);
        }
        let Some(ball) = self.ball else {
            return Ok(1.0);
        };
        let d = jacobian() * Vector3::new(step[0], step[1], step[2]) * GAIN;
        let pom = grasp.to_palm(&Point3::new(0.0, 0.0, 0.05)) + d;
        Ok(if ball.contains(&pom) { 0.0 } else { 1.0 })
    }
}

type WallController<P> = PomController<WallHand, DoubleTracker, DoubleMap, P>;

/// A controller on the linear plant with the ball, a goal 8 mm away and the ball half way.
fn walled(
    radius: f64,
    params: ControllerParams,
) -> (
    Shared,
    WallController<pom_control::Greedy>,
    Point3<f64>,
    Ball,
) {
    let (shared, c) = setup(wide(), 1.0, params);
    let start = start_pom(&shared);
    let goal = start + Vector3::new(0.006, -0.004, 0.003);
    let ball = Ball {
        centre: start + (goal - start) * 0.5,
        radius,
    };
    let (hand, tracker, map) = c.into_parts();
    let c = PomController::new(WallHand(hand, ball, shared.clone()), tracker, map, params)
        .expect("valid");
    (shared, c, goal, ball)
}

/// Every POM a run passed, and its commands.
#[derive(Debug, Default)]
struct Path {
    poms: Vec<Point3<f64>>,
    steps: Vec<[u64; 3]>,
}

impl ControlObserver for Path {
    fn on_pom(&mut self, _i: usize, pom: &Point3<f64>, _e: f64) {
        self.poms.push(*pom);
    }
    fn on_command(&mut self, _i: usize, step: &[f64]) {
        self.steps
            .push([step[0], step[1], step[2]].map(f64::to_bits));
    }
}

fn feas(ball: Option<Ball>) -> BallFeasibility {
    BallFeasibility {
        ball,
        actuators: 3,
        nan: false,
    }
}

#[test]
fn mpc_steps_around_what_greedy_walks_into() {
    let params = ControllerParams::new();
    let (_, mut greedy, goal, _) = walled(0.0015, params);
    let o = greedy.reach(&goal, &mut ()).expect("finite goal");
    assert!(
        matches!(o.termination, Termination::GraspLost(_)),
        "greedy walks straight into the ball: {o:?}"
    );

    let (_, c, goal, ball) = walled(0.0015, params);
    let mut c = c.with_planner(Mpc::new(feas(Some(ball)), MpcParams::new()).expect("valid"));
    let mut path = Path::default();
    let o = c.reach(&goal, &mut path).expect("finite goal");
    assert_eq!(o.termination, Termination::Reached, "{o:?}");
    assert!(o.error < params.tolerance);
    assert!(
        path.poms.iter().all(|p| !ball.contains(p)),
        "the path never enters the ball"
    );
    // The detour costs a few iterations over the straight line's (8 mm at 1 mm an iteration).
    assert!(o.iterations < 40, "{o:?}");
}

#[test]
fn a_goal_inside_the_lost_region_is_given_up_with_the_grasp_kept_and_the_sequence_goes_on() {
    let params = ControllerParams::new();
    let (shared, c, _, ball) = walled(0.003, params);
    let mpc = Mpc::new(feas(Some(ball)), MpcParams::new().patience(10)).expect("valid");
    let mut c = c.with_planner(mpc);
    let start = start_pom(&shared);
    let back = start + Vector3::new(-0.002, 0.001, 0.0);
    let out = c
        .run_waypoints(&[ball.centre, back], &mut ())
        .expect("finite goals");
    assert_eq!(out.len(), 2, "the sequence goes on: {out:?}");
    let Termination::Unreachable { reason } = &out[0].termination else {
        panic!("{:?}", out[0])
    };
    let why = reason
        .downcast_ref::<MpcGiveUp>()
        .expect("the planner's reason");
    assert!(
        matches!(
            why,
            MpcGiveUp::NoSafeStep { .. } | MpcGiveUp::NoProgress { .. }
        ),
        "{why}"
    );
    assert!(out[0].iterations <= 30, "given up early: {:?}", out[0]);
    assert_eq!(out[1].termination, Termination::Reached, "{:?}", out[1]);
}

/// Runs `goals` with `c`, returning the outcomes and every command's bits.
fn run<P: pom_control::Planner<DoubleMap>>(
    c: &mut WallController<P>,
    goals: &[Point3<f64>],
) -> (Vec<Outcome>, Path)
where
    Path: Observe<WallHand, DoubleTracker, DoubleMap>,
{
    let mut path = Path::default();
    let out = c.run_waypoints(goals, &mut path).expect("finite");
    (out, path)
}

#[test]
fn where_every_step_is_safe_mpc_is_greedy_bit_for_bit() {
    let params = ControllerParams::new();
    let (shared, mut greedy, goal, _) = walled(1e-9, params);
    let start = start_pom(&shared);
    let goals = [goal, start, start + Vector3::new(0.0, 0.005, -0.002)];
    let (a, pa) = run(&mut greedy, &goals);
    let (_, c, _, _) = walled(1e-9, params);
    let mut mpc = c.with_planner(Mpc::new(feas(None), MpcParams::new()).expect("valid"));
    let (b, pb) = run(&mut mpc, &goals);
    assert_eq!(a, b);
    assert_eq!(pa.steps, pb.steps);
    assert!(a.iter().all(|o| o.termination == Termination::Reached));
}

#[test]
fn the_same_seed_gives_the_same_steps() {
    let params = ControllerParams::new();
    let go = |seed| {
        let (_, c, goal, ball) = walled(0.0015, params);
        let p = MpcParams::new().samples(16).seed(seed);
        let mut c = c.with_planner(Mpc::new(feas(Some(ball)), p).expect("valid"));
        run(&mut c, &[goal]).1.steps
    };
    assert_eq!(go(7), go(7));
}

#[test]
fn bad_parameters_and_models_are_typed_errors() {
    for (p, name) in [
        (MpcParams::new().horizon(0), "horizon"),
        (MpcParams::new().horizon(51), "horizon"),
        (MpcParams::new().samples(5000), "samples"),
        (MpcParams::new().min_survival(f64::NAN), "min_survival"),
        (MpcParams::new().min_survival(1.0), "min_survival"),
        (MpcParams::new().risk_weight(f64::INFINITY), "risk_weight"),
        (MpcParams::new().risk_weight(-1.0), "risk_weight"),
        (MpcParams::new().patience(0), "patience"),
        (MpcParams::new().min_progress(f64::NAN), "min_progress"),
    ] {
        let e = Mpc::new(feas(None), p).expect_err("refused");
        assert!(
            matches!(e, ControlError::InvalidParameter { name: n, .. } if n == name),
            "{e}"
        );
    }

    // A model of two actuators for a map of three: a planner failure, nothing sent.
    let (shared, c, goal, _) = walled(1e-9, ControllerParams::new());
    let two = BallFeasibility {
        ball: None,
        actuators: 2,
        nan: false,
    };
    let mut c = c.with_planner(Mpc::new(two, MpcParams::new()).expect("valid"));
    let o = c.reach(&goal, &mut ()).expect("finite");
    let Termination::PlannerFailure(f) = &o.termination else {
        panic!("{o:?}")
    };
    assert!(matches!(
        f.downcast_ref::<MpcError>(),
        Some(MpcError::Actuators {
            map: 3,
            feasibility: 2
        })
    ));
    assert_eq!(shared.borrow().commands, 0);

    // A model answering NaN is no survival: nothing is safe, nothing is sent.
    let (shared, c, goal, _) = walled(1e-9, ControllerParams::new());
    let nan = BallFeasibility {
        ball: None,
        actuators: 3,
        nan: true,
    };
    let mut c = c.with_planner(Mpc::new(nan, MpcParams::new()).expect("valid"));
    let o = c.reach(&goal, &mut ()).expect("finite");
    let Termination::Unreachable { reason } = &o.termination else {
        panic!("{o:?}")
    };
    assert!(matches!(
        reason.downcast_ref::<MpcGiveUp>(),
        Some(MpcGiveUp::NoSafeStep { best_survival, .. }) if *best_survival == 0.0
    ));
    assert_eq!(shared.borrow().commands, 0);
}
