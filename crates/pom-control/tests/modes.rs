//! Manipulation modes in the executor: each mode classified from a scripted plant (the linear
//! doubles of `common`, changed mid-goal by an observer), shown to the observer, counted in the
//! outcome, and each reaction — slip restarts the planner, stuck ends the goal as unreachable, a
//! drop ends it as dropped — on with `ModeParams::react` and absent without it.

use crate::common;

use std::convert::Infallible;

use common::*;
use grasp_frame::ContactTriangle;
use nalgebra::{Point3, Vector3};
use pom_control::{
    Command, ControlError, ControllerParams, Flow, Greedy, Iteration, Mode, ModeParams,
    ObjectDropped, ObjectStuck, Observe, PaceAt, Parts, Plan, PlanError, PlanInput, Planner,
    Termination,
};

type P<'a> = Parts<'a, DoubleHand, DoubleTracker, DoubleMap>;

/// What happens to the plant just before the command of iteration `at`.
#[derive(Debug, Clone, Copy)]
enum Script {
    /// The contacts move: T becomes these sides (m).
    Triangle([f64; 3]),
    /// The fingers stop moving (a stalled servo, an object jammed): the plant's actuators stay
    /// where they were before that command.
    Freeze,
}

/// Plays a script and records every iteration's mode.
#[derive(Debug)]
struct Scripted {
    at: usize,
    script: Script,
    frozen: Option<[f64; 3]>,
    modes: Vec<Mode>,
}

impl Scripted {
    fn new(at: usize, script: Script) -> Self {
        Self {
            at,
            script,
            frozen: None,
            modes: Vec::new(),
        }
    }
}

impl Observe<DoubleHand, DoubleTracker, DoubleMap> for Scripted {
    fn command(&mut self, c: &Command<'_>, parts: P<'_>) -> Flow {
        if c.iteration == self.at {
            match self.script {
                Script::Triangle(s) => {
                    parts.tracker.1 = ContactTriangle::from_sides(s[0], s[1], s[2]).expect("valid")
                }
                Script::Freeze => self.frozen = Some(parts.hand.0.borrow().a),
            }
        }
        Flow::Continue
    }
    fn pace(&mut self, _at: PaceAt, parts: P<'_>) -> Flow {
        if let Some(a) = self.frozen {
            parts.hand.0.borrow_mut().a = a;
        }
        Flow::Continue
    }
    fn iteration(&mut self, it: &Iteration<'_>, _parts: P<'_>) -> Flow {
        assert_eq!(it.index, self.modes.len(), "one call per iteration");
        self.modes.push(it.mode);
        Flow::Continue
    }
}

/// Greedy, counting the goals it was told to begin.
#[derive(Debug, Default)]
struct Begins(usize);

impl Planner<DoubleMap> for Begins {
    type Error = Infallible;
    fn begin(&mut self, _goal: &Point3<f64>) {
        self.0 += 1;
    }
    fn plan(
        &mut self,
        map: &DoubleMap,
        input: &PlanInput<'_>,
        step: &mut [f64],
    ) -> Result<Plan, PlanError<DoubleError, Infallible>> {
        Greedy.plan(map, input, step)
    }
}

const T: [f64; 3] = [0.075, 0.080, 0.078];

/// A goal 2 cm from the start: about 25 iterations at the default speed.
fn far(shared: &Shared) -> Point3<f64> {
    start_pom(shared) + Vector3::new(0.012, -0.01, 0.012)
}

fn indices(modes: &[Mode], m: Mode) -> Vec<usize> {
    (0..modes.len()).filter(|&i| modes[i] == m).collect()
}

#[test]
fn an_undisturbed_goal_is_normal_throughout_and_counted() {
    for react in [false, true] {
        let params = ControllerParams::new().modes(ModeParams::new().react(react));
        let (shared, mut c) = setup(wide(), 1.0, params);
        let mut seen = Scripted::new(usize::MAX, Script::Freeze);
        let o = c.reach(&far(&shared), &mut seen).expect("finite goal");
        assert!(o.reached(), "{o:?}");
        assert_eq!(o.modes.normal, o.iterations);
        assert_eq!(o.modes.total(), o.iterations);
        assert_eq!(indices(&seen.modes, Mode::Normal).len(), seen.modes.len());
    }
}

#[test]
fn a_slip_is_classified_once_and_restarts_the_planner_only_when_reacting() {
    // Side 0 slides 3 mm at iteration 6: more than the 2 mm drift, less than a drop's 8 mm jump.
    let slid = Script::Triangle([T[0] + 3e-3, T[1], T[2]]);
    for react in [false, true] {
        let params = ControllerParams::new().modes(ModeParams::new().react(react));
        let (shared, c) = setup(wide(), 1.0, params);
        let mut c = c.with_planner(Begins::default());
        let mut seen = Scripted::new(6, slid);
        let o = c.reach(&far(&shared), &mut seen).expect("finite goal");
        assert_eq!(
            indices(&seen.modes, Mode::Slip),
            vec![6],
            "{:?}",
            seen.modes
        );
        assert_eq!((o.modes.slip, o.modes.total()), (1, o.iterations));
        // T and t come from the slid contacts, and the goal is still reached.
        assert!(o.reached(), "{o:?}");
        assert_eq!(c.planner_mut().0, if react { 2 } else { 1 });
    }
}

#[test]
fn an_object_that_stops_moving_is_stuck_and_ends_unreachable_when_reacting() {
    let window = 5;
    let modes = ModeParams::new().stuck(0.2, window);
    // Not reacting: the goal runs its budget, stuck from a window after the freeze on.
    let params = ControllerParams::new().max_iterations(40).modes(modes);
    let (shared, mut c) = setup(wide(), 1.0, params);
    let mut seen = Scripted::new(4, Script::Freeze);
    let o = c.reach(&far(&shared), &mut seen).expect("finite goal");
    assert_eq!(
        (o.termination.clone(), o.iterations),
        (Termination::IterationLimit, 40)
    );
    let stuck = indices(&seen.modes, Mode::Stuck);
    // The window holds the last step that moved until iteration 4 + window − 2; from 4 + window
    // − 1 on it holds frozen steps alone.
    let first = stuck[0];
    assert!((5..=4 + window - 1).contains(&first), "{stuck:?}");
    assert_eq!(stuck, (first..=40).collect::<Vec<_>>());
    assert_eq!(o.modes.stuck, stuck.len());

    // Reacting: the goal ends at the first stuck iteration, typed, and a sequence may go on.
    let params = params.modes(modes.react(true));
    let (shared, mut c) = setup(wide(), 1.0, params);
    let mut seen = Scripted::new(4, Script::Freeze);
    let o = c.reach(&far(&shared), &mut seen).expect("finite goal");
    assert_eq!(o.iterations, first, "{o:?}");
    let Termination::Unreachable { reason } = &o.termination else {
        panic!("{o:?}")
    };
    let s = reason
        .downcast_ref::<ObjectStuck>()
        .expect("the classifier's type");
    assert_eq!(s.iterations, window);
    assert!(s.moved < 0.2 * s.planned, "{s:?}");
    assert!(o.termination.may_continue());
    assert_eq!(o.modes.stuck, 1);

    // No steps (a map that answers zero) is not stuck: nothing was tried.
    let (shared, mut c) = setup(wide(), 0.0, params);
    let o = c.reach(&far(&shared), &mut ()).expect("finite goal");
    assert_eq!(
        (o.termination.clone(), o.modes.stuck),
        (Termination::IterationLimit, 0)
    );
}

#[test]
fn contacts_apart_are_a_drop_that_stops_the_sequence_when_reacting() {
    // Side 2 opens 12 mm in one frame.
    let apart = Script::Triangle([T[0], T[1], T[2] + 0.012]);
    let params = ControllerParams::new().modes(ModeParams::new());
    let (shared, mut c) = setup(wide(), 1.0, params);
    let mut seen = Scripted::new(3, apart);
    let o = c.reach(&far(&shared), &mut seen).expect("finite goal");
    assert_eq!(
        indices(&seen.modes, Mode::Drop),
        vec![3],
        "{:?}",
        seen.modes
    );
    // Only observed: T is watched from the new triangle on, and the goal goes on.
    assert_eq!((o.modes.drop, o.modes.slip), (1, 0));
    assert!(o.reached(), "{o:?}");

    let params = params.modes(ModeParams::new().react(true));
    let (shared, mut c) = setup(wide(), 1.0, params);
    let goal = far(&shared);
    let mut seen = Scripted::new(3, apart);
    let outcomes = c
        .run_waypoints(&[goal, start_pom(&shared)], &mut seen)
        .expect("finite");
    assert_eq!(outcomes.len(), 1, "the sequence stops after a drop");
    let o = &outcomes[0];
    assert_eq!(o.iterations, 3);
    assert_eq!(o.termination.label(), "dropped");
    assert!(!o.termination.may_continue());
    let Termination::Dropped { reason } = &o.termination else {
        panic!("{o:?}")
    };
    let d = reason
        .downcast_ref::<ObjectDropped>()
        .expect("the classifier's type");
    assert_eq!(d.side, 2);
    assert!((d.jump - 0.012).abs() < 1e-9, "{d:?}");
    assert_eq!(shared.borrow().commands, 3, "nothing sent after the drop");
}

#[test]
fn bad_mode_parameters_are_typed_errors_and_old_parameters_read() {
    let bad = ControllerParams::new().modes(ModeParams::new().drop_jump(1e-3));
    let (shared, mut c) = setup(wide(), 1.0, ControllerParams::new());
    assert!(matches!(
        c.set_params(bad),
        Err(ControlError::InvalidParameter {
            name: "modes.drop_jump",
            ..
        })
    ));
    let _ = shared;
    let json = serde_json::to_value(ControllerParams::new()).expect("serialises");
    assert_eq!(json["modes"]["react"], false);
    let mut old = json.clone();
    old.as_object_mut().expect("an object").remove("modes");
    let read: ControllerParams = serde_json::from_value(old).expect("older JSON reads");
    assert_eq!(read.modes, ModeParams::new());
}

/// The thresholds against the simulated tracker's noise: the seeded simulation of
/// `greedy_bits.rs` (the Model O's energy model, 0.2 mm noise per coordinate, 10 % dropped
/// frames, six waypoints) raises no slip, stuck or drop, reacting or not.
#[cfg(feature = "sim")]
#[test]
fn the_noisy_simulation_raises_no_false_modes() {
    use pom_control::sim::{ExactMap, SimHand, SimTracker, Simulation};
    use pom_control::{PomController, random_waypoints};
    use std::sync::Arc;
    use underactuated_energy::{Grasp, GraspSettings, HandModel, ValidityRule};

    for react in [false, true] {
        let t = ContactTriangle::from_sides(0.073, 0.052, 0.073).expect("valid");
        let settings = GraspSettings::with_rule(ValidityRule::paper());
        let g =
            Grasp::for_triangle(Arc::new(HandModel::model_o()), &t, settings).expect("graspable");
        let s = Simulation::new(g, 0.05).expect("sim");
        let hand = SimHand::new(s.sim.clone(), s.max_step).expect("limits");
        let tracker = SimTracker::new(s.sim.clone(), 2e-4, 0.1, 11).expect("tracker");
        let params = ControllerParams::new()
            .max_iterations(120)
            .modes(ModeParams::new().react(react));
        let mut c = PomController::new(hand, tracker, ExactMap::new(s.sim.clone()), params)
            .expect("valid controller");
        let waypoints = random_waypoints(&s.start, 0.015, 6, 11);
        let outcomes = c.run_waypoints(&waypoints, &mut ()).expect("finite");
        let mut all = pom_control::ModeCounts::default();
        for o in &outcomes {
            all.merge(&o.modes);
        }
        assert!(all.total() > 100, "{all:?}");
        assert_eq!(
            all.normal,
            all.total(),
            "react {react}: {all:?} {outcomes:?}"
        );
    }
}
