//! Alg. 1 as an executor: the observer sees each iteration whole, paces it and may stop it; the
//! planner seam; typed errors through it all. Test doubles in `common` (a linear plant).

use crate::common;

use common::*;
use grasp_frame::{ContactTriangle, GraspFrame};
use nalgebra::{Matrix3, Point3, Vector3};
use pom_control::{
    ControllerParams, Failure, Flow, Greedy, Iteration, Observe, Outcome, PaceAt, Parts, Plan,
    PlanError, PlanInput, Planner, PomController, Termination, TransitionMap,
};

type Controller = PomController<DoubleHand, DoubleTracker, DoubleMap>;
type DoubleParts<'a> = Parts<'a, DoubleHand, DoubleTracker, DoubleMap>;

/// A controller whose doubles note every call, and a goal 8 mm away.
fn noted(params: ControllerParams, map_gain: f64) -> (Shared, Controller, Point3<f64>) {
    let (shared, c) = setup(wide(), map_gain, params);
    shared.borrow_mut().events = Some(Vec::new());
    let goal = start_pom(&shared) + Vector3::new(0.006, -0.004, 0.003);
    (shared, c, goal)
}

fn events(shared: &Shared) -> Vec<String> {
    shared.borrow().events.clone().unwrap_or_default()
}

/// Everything an iteration showed, copied out.
#[derive(Debug, Clone)]
struct Seen {
    index: usize,
    goal: Point3<f64>,
    pom: Point3<f64>,
    observed_pom: Point3<f64>,
    distance: f64,
    grasp: GraspFrame,
    sides: [f64; 3],
    command: Option<SeenCommand>,
    plan_and_hand_zero: bool,
}

/// An iteration's command, copied out.
#[derive(Debug, Clone, Copy)]
struct SeenCommand {
    positions: [f64; 3],
    requested: [f64; 3],
    sent: [f64; 3],
    goal_frame: GraspFrame,
    reference: grasp_frame::Twist,
}

/// Records every hook; stops where told; notes each hook into the plant's event list.
#[derive(Debug, Default)]
struct Full {
    seen: Vec<Seen>,
    paces: Vec<PaceAt>,
    commands: usize,
    outcomes: Vec<Outcome>,
    stop_at_iteration: Option<usize>,
    stop_at_command: Option<usize>,
    stop_at_pace: Option<PaceAt>,
    /// Drop this many frames at the observation after the command of this iteration.
    drop_after_command: Option<(usize, usize)>,
}

fn arr(v: &[f64]) -> [f64; 3] {
    [v[0], v[1], v[2]]
}

fn bits(v: [f64; 3]) -> [u64; 3] {
    v.map(f64::to_bits)
}

impl Observe<DoubleHand, DoubleTracker, DoubleMap> for Full {
    fn pace(&mut self, at: PaceAt, parts: DoubleParts<'_>) -> Flow {
        parts
            .tracker
            .0
            .borrow_mut()
            .note(&format!("pace {} {}", at.iteration, at.attempt));
        self.paces.push(at);
        if self.stop_at_pace == Some(at) {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
    fn command(&mut self, c: &pom_control::Command<'_>, parts: DoubleParts<'_>) -> Flow {
        let mut p = parts.tracker.0.borrow_mut();
        p.note(&format!("command {}", c.iteration));
        if let Some((i, n)) = self.drop_after_command
            && i == c.iteration
        {
            p.drop_frames = n;
        }
        self.commands += 1;
        if self.stop_at_command == Some(c.iteration) {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
    fn iteration(&mut self, it: &Iteration<'_>, parts: DoubleParts<'_>) -> Flow {
        parts
            .tracker
            .0
            .borrow_mut()
            .note(&format!("iteration {}", it.index));
        self.seen.push(Seen {
            index: it.index,
            goal: *it.goal,
            pom: it.pom,
            observed_pom: Point3::from(it.observation.pom.translation.vector),
            distance: it.distance,
            grasp: *it.grasp,
            sides: it.triangle.sides(),
            command: it.command.map(|c| SeenCommand {
                positions: arr(c.positions),
                requested: arr(c.requested),
                sent: arr(c.sent),
                goal_frame: c.goal_frame,
                reference: c.reference,
            }),
            plan_and_hand_zero: it.timings.plan.is_zero() && it.timings.hand.is_zero(),
        });
        if self.stop_at_iteration == Some(it.index) {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
    fn outcome(&mut self, _goal: &Point3<f64>, o: &Outcome) {
        self.outcomes.push(o.clone());
    }
}

#[test]
fn an_observer_sees_every_iteration_with_its_data() {
    // An amplified map so that the clamp bites: requested and sent differ.
    let params = ControllerParams::new();
    let (shared, mut c, goal) = noted(params, 3.0);
    let mut full = Full::default();
    let o = c.reach(&goal, &mut full).expect("finite goal");
    assert!(matches!(
        o.termination,
        Termination::Reached | Termination::IterationLimit
    ));
    // One record per iteration, 0 (the first observation) to the last, then one outcome.
    let indices: Vec<usize> = full.seen.iter().map(|s| s.index).collect();
    assert_eq!(indices, (0..=o.iterations).collect::<Vec<_>>());
    assert_eq!(full.outcomes, vec![o.clone()]);
    let p = shared.borrow();
    assert_eq!(p.executed.len(), o.iterations);
    let t = ContactTriangle::from_sides(0.075, 0.080, 0.078).expect("valid");
    let mut clamped = 0;
    for (k, s) in full.seen.iter().enumerate() {
        assert_eq!(s.goal, goal);
        assert_eq!(s.pom, s.observed_pom);
        assert_eq!(s.distance.to_bits(), (s.pom - goal).norm().to_bits());
        for (a, b) in s.sides.iter().zip(t.sides()) {
            assert!((a - b).abs() < 1e-12, "{:?}", s.sides);
        }
        // X is the observed contacts' grasp frame: the POM 5 cm along its z.
        let lever = s.grasp.pose() * Point3::new(0.0, 0.0, 0.05);
        assert!((lever - s.pom).norm() < 1e-12);
        let Some(SeenCommand {
            positions,
            requested,
            sent,
            goal_frame,
            reference,
        }) = s.command
        else {
            assert_eq!(k, 0, "only iteration 0 has no command");
            assert!(s.plan_and_hand_zero);
            continue;
        };
        // The positions are what the hand read, the sent step what it executed.
        assert_eq!(bits(positions), bits(p.read[k - 1]));
        assert_eq!(bits(sent), bits(p.executed[k - 1]));
        // Sent is requested clamped to the hand's limits.
        let l = wide();
        for i in 0..3 {
            assert_eq!(
                sent[i].to_bits(),
                l.clamp_step(positions[i], requested[i]).to_bits()
            );
        }
        clamped += usize::from(bits(sent) != bits(requested));
        // Greedy's reference is carVel from the last X towards X_g, for the last ε.
        // (Greedy's X is line 6's invTrans(M, t), the observed frame up to rounding.)
        let last = &full.seen[k - 1];
        let want = params.car_vel(&last.grasp, &goal_frame, last.distance);
        assert!((want.translation - reference.translation).norm() < 1e-12);
        assert!((want.rotation - reference.rotation).norm() < 1e-12);
    }
    assert!(clamped > 0, "the amplified map is clamped at least once");
}

#[test]
fn the_pacing_hook_comes_before_every_observation_and_after_the_command() {
    let (shared, mut c, goal) = noted(ControllerParams::new().tracker_retries(2), 1.0);
    // The observation after the command of iteration 2 drops two frames (within the retries).
    let mut full = Full {
        drop_after_command: Some((2, 2)),
        ..Full::default()
    };
    let o = c.reach(&goal, &mut full).expect("finite goal");
    assert_eq!(o.termination, Termination::Reached);
    let e = events(&shared);
    let want_start = [
        "pace 0 0",
        "observe",
        "iteration 0",
        "read",
        "command 1",
        "execute",
        "pace 1 0",
        "observe",
        "iteration 1",
        "read",
        "command 2",
        "execute",
        "pace 2 0",
        "dropout",
        "pace 2 1",
        "dropout",
        "pace 2 2",
        "observe",
        "iteration 2",
        "read",
        "command 3",
        "execute",
        "pace 3 0",
    ];
    assert_eq!(&e[..want_start.len()], want_start);
    // Once per observation attempt: one per iteration, plus the first, plus the two retries.
    assert_eq!(full.paces.len(), o.iterations + 1 + 2);
    let observe = e
        .iter()
        .filter(|s| *s == "observe" || *s == "dropout")
        .count();
    assert_eq!(full.paces.len(), observe);
}

#[test]
fn a_stop_mid_goal_is_interrupted_and_sends_nothing_more() {
    // From the iteration hook, after the third command: three commands, three iterations.
    let (shared, mut c, goal) = noted(ControllerParams::new(), 1.0);
    let mut full = Full {
        stop_at_iteration: Some(3),
        ..Full::default()
    };
    let o = c.reach(&goal, &mut full).expect("finite goal");
    assert_eq!(o.termination, Termination::Interrupted);
    assert_eq!(o.iterations, 3);
    assert_eq!(shared.borrow().commands, 3);
    assert_eq!(o.error.to_bits(), full.seen[3].distance.to_bits());
    assert_eq!(
        events(&shared).last().map(String::as_str),
        Some("iteration 3")
    );
    assert_eq!(full.outcomes, vec![o]);

    // From the command hook of iteration 2: the command is not sent.
    let (shared, mut c, goal) = noted(ControllerParams::new(), 1.0);
    let mut full = Full {
        stop_at_command: Some(2),
        ..Full::default()
    };
    let o = c.reach(&goal, &mut full).expect("finite goal");
    assert_eq!(
        (o.termination.clone(), o.iterations),
        (Termination::Interrupted, 2)
    );
    assert_eq!(shared.borrow().commands, 1);
    assert_eq!(
        events(&shared).last().map(String::as_str),
        Some("command 2")
    );

    // From the pacing hook before the observation of iteration 2: two commands, the tracker not
    // asked again, ε the last one seen.
    let (shared, mut c, goal) = noted(ControllerParams::new(), 1.0);
    let mut full = Full {
        stop_at_pace: Some(PaceAt {
            iteration: 2,
            attempt: 0,
        }),
        ..Full::default()
    };
    let o = c.reach(&goal, &mut full).expect("finite goal");
    assert_eq!(
        (o.termination.clone(), o.iterations),
        (Termination::Interrupted, 2)
    );
    assert_eq!(shared.borrow().commands, 2);
    assert_eq!(events(&shared).last().map(String::as_str), Some("pace 2 0"));
    assert_eq!(o.error.to_bits(), full.seen[1].distance.to_bits());

    // Before anything is seen: nothing observed, nothing sent, ε unknown.
    let (shared, mut c, goal) = noted(ControllerParams::new(), 1.0);
    let mut full = Full {
        stop_at_pace: Some(PaceAt {
            iteration: 0,
            attempt: 0,
        }),
        ..Full::default()
    };
    let o = c.reach(&goal, &mut full).expect("finite goal");
    assert_eq!(
        (o.termination.clone(), o.iterations),
        (Termination::Interrupted, 0)
    );
    assert!(o.error.is_infinite());
    assert_eq!(events(&shared), ["pace 0 0"]);

    // An interruption ends a waypoint sequence.
    let (shared, mut c, goal) = noted(ControllerParams::new(), 1.0);
    let mut full = Full {
        stop_at_iteration: Some(2),
        ..Full::default()
    };
    let out = c
        .run_waypoints(&[goal, start_pom(&shared)], &mut full)
        .expect("finite");
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].termination, Termination::Interrupted);
    assert_eq!(shared.borrow().commands, 2);
}

#[test]
fn a_goal_reached_in_the_iteration_that_says_stop_is_reached() {
    let (_, mut c, goal) = noted(ControllerParams::new(), 1.0);
    let mut full = Full::default();
    let o = c.reach(&goal, &mut full).expect("finite goal");
    assert_eq!(o.termination, Termination::Reached);
    let (_, mut c, goal) = noted(ControllerParams::new(), 1.0);
    let mut full = Full {
        stop_at_iteration: Some(o.iterations),
        ..Full::default()
    };
    let again = c.reach(&goal, &mut full).expect("finite goal");
    assert_eq!(again, o);
}

#[test]
fn hand_faults_and_tracker_failures_keep_their_typed_errors_through_the_executor() {
    let (shared, mut c, goal) = noted(ControllerParams::new(), 1.0);
    shared.borrow_mut().fail_hand_at = Some((2, false));
    let mut full = Full::default();
    let o = c.reach(&goal, &mut full).expect("finite goal");
    let Termination::HandFault(f) = &o.termination else {
        panic!("{o:?}")
    };
    assert_eq!(f.downcast_ref::<DoubleError>(), Some(&DoubleError::Fault));
    assert_eq!(o.iterations, 2);
    // The failed iteration is not observed: iterations 0 and 1 only.
    assert_eq!(full.seen.len(), 2);
    assert_eq!(full.outcomes, vec![o.clone()]);

    let (shared, mut c, goal) = noted(ControllerParams::new(), 1.0);
    shared.borrow_mut().fail_hand_at = Some((1, true));
    let o = c.reach(&goal, &mut Full::default()).expect("finite goal");
    let Termination::GraspLost(f) = &o.termination else {
        panic!("{o:?}")
    };
    assert_eq!(f.downcast_ref::<DoubleError>(), Some(&DoubleError::Lost));

    // Three dropped frames after the command of iteration 3, with two retries allowed.
    let (shared, mut c, goal) = noted(ControllerParams::new().tracker_retries(2), 1.0);
    let mut full = Full {
        drop_after_command: Some((3, 3)),
        ..Full::default()
    };
    let o = c.reach(&goal, &mut full).expect("finite goal");
    let Termination::TrackerFailure(f) = &o.termination else {
        panic!("{o:?}")
    };
    assert_eq!(f.downcast_ref::<DoubleError>(), Some(&DoubleError::Dropout));
    assert_eq!(o.iterations, 3);
    assert_eq!(shared.borrow().commands, 3);
    assert_eq!(o.error.to_bits(), full.seen[2].distance.to_bits());
}

/// Why the test planner gives up.
#[derive(Debug, PartialEq, thiserror::Error)]
#[error("goal {distance} m away is outside the reachable set")]
struct Outside {
    distance: f64,
}

/// The test planner's own failure.
#[derive(Debug, PartialEq, thiserror::Error)]
#[error("solver diverged")]
struct Diverged;

/// Greedy until `give_up_at`, then unreachable (or failed); counts its goals.
#[derive(Debug, Default)]
struct Quitter {
    give_up_at: usize,
    fail: bool,
    goals: usize,
    plans: usize,
}

impl<M: TransitionMap> Planner<M> for Quitter {
    type Error = Diverged;
    fn begin(&mut self, _goal: &Point3<f64>) {
        self.goals += 1;
    }
    fn plan(
        &mut self,
        map: &M,
        input: &PlanInput<'_>,
        step: &mut [f64],
    ) -> Result<Plan, PlanError<M::Error, Diverged>> {
        self.plans += 1;
        if input.iteration == self.give_up_at {
            if self.fail {
                return Err(PlanError::Planner(Diverged));
            }
            return Ok(Plan::Unreachable {
                reason: Failure::new(Outside {
                    distance: input.distance,
                }),
            });
        }
        Greedy.plan(map, input, step).map_err(|e| match e {
            PlanError::Map(e) => PlanError::Map(e),
            PlanError::Planner(never) => match never {},
        })
    }
}

#[test]
fn a_planner_says_unreachable_or_fails_and_keeps_its_reason() {
    let (shared, c, goal) = noted(ControllerParams::new(), 1.0);
    let mut quitter = Quitter {
        give_up_at: 3,
        ..Quitter::default()
    };
    let mut c = c.with_planner(&mut quitter);
    let o = c.reach(&goal, &mut Full::default()).expect("finite goal");
    let Termination::Unreachable { reason } = &o.termination else {
        panic!("{o:?}")
    };
    let outside = reason
        .downcast_ref::<Outside>()
        .expect("the planner's type");
    assert_eq!(outside.distance.to_bits(), o.error.to_bits());
    assert_eq!(o.iterations, 3);
    assert_eq!(shared.borrow().commands, 2, "nothing sent when unreachable");
    // An unreachable goal lets a sequence go on: both goals are tried.
    let out = c
        .run_waypoints(&[goal, start_pom(&shared)], &mut ())
        .expect("finite");
    assert_eq!(out.len(), 2);
    drop(c);
    assert_eq!(quitter.goals, 3);

    let (_, c, goal) = noted(ControllerParams::new(), 1.0);
    let mut c = c.with_planner(Quitter {
        give_up_at: 2,
        fail: true,
        ..Quitter::default()
    });
    let o = c.reach(&goal, &mut ()).expect("finite goal");
    let Termination::PlannerFailure(f) = &o.termination else {
        panic!("{o:?}")
    };
    assert_eq!(f.downcast_ref::<Diverged>(), Some(&Diverged));
    assert_eq!(c.planner_mut().plans, 2);

    // The map's own error through a planner is still the map's.
    let shared = plant(jacobian());
    let t = ContactTriangle::from_sides(0.075, 0.080, 0.078).expect("valid");
    let mut c = PomController::new(
        DoubleHand(shared.clone(), vec![wide(); 3]),
        DoubleTracker(shared, t),
        DoubleMap {
            j_inv: Matrix3::identity(),
            gain: 1.0,
            fail: true,
        },
        ControllerParams::new(),
    )
    .expect("valid")
    .with_planner(Quitter::default());
    let o = c.reach(&goal, &mut ()).expect("finite goal");
    let Termination::MapFailure(f) = &o.termination else {
        panic!("{o:?}")
    };
    assert_eq!(f.downcast_ref::<DoubleError>(), Some(&DoubleError::Map));
}

#[test]
fn a_control_observer_is_an_observer_and_sees_what_it_saw_before() {
    // `on_command` before each hand command, `on_pom` after each observation, as before.
    #[derive(Debug, Default)]
    struct Old(Vec<String>);
    impl pom_control::ControlObserver for Old {
        fn on_pom(&mut self, i: usize, _pom: &Point3<f64>, _e: f64) {
            self.0.push(format!("pom {i}"));
        }
        fn on_command(&mut self, i: usize, _step: &[f64]) {
            self.0.push(format!("command {i}"));
        }
        fn on_outcome(&mut self, _goal: &Point3<f64>, _o: &Outcome) {
            self.0.push("outcome".into());
        }
    }
    let (shared, mut c, goal) = noted(ControllerParams::new(), 1.0);
    shared.borrow_mut().fail_hand_at = Some((2, false));
    let mut old = Old::default();
    let o = c.reach(&goal, &mut old).expect("finite goal");
    assert_eq!(o.iterations, 2);
    assert_eq!(
        old.0,
        ["pom 0", "command 1", "pom 1", "command 2", "outcome"]
    );
}
