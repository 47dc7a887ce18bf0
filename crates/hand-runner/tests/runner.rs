//! The runner on test doubles: a completed letter, a dry run's state, hands of three and four
//! tendons, a hand that faults, a tracker that fails, a stop mid-goal logged as `interrupted`,
//! an operator that fails, grasps that cannot be formed; and no checked setting panics.

use crate::doubles;

use std::time::Duration;

use doubles::*;
use hand_runner::{EndKind, GraspError, Phase, RunError, RunEvent, RunSettings, StopFlag};
use pom_control::TerminationKind;
use proptest::prelude::*;

#[test]
fn a_letter_is_written_and_every_iteration_logged() {
    let w = world(3);
    let (s, log) = run(&w, fast(), &letter_c(), StopFlag::new());
    let end = &s.end;
    assert_eq!(end.kind, EndKind::Completed, "{end:?}");
    assert!(s.error.is_none());
    assert_eq!((end.reached, end.attempted), (4, 4));
    assert!(end.released && end.torque_off);
    assert_eq!(end.phase, None);
    // Every goal ended reached; every iteration after the first of its goal has a command, and
    // the iteration count is the stepped iterations.
    assert!(
        log.waypoint_ends()
            .all(|w| w.termination == TerminationKind::Reached)
    );
    let stepped = log.iterations().filter(|i| i.i > 0).count();
    assert_eq!(end.iterations, stepped);
    for it in log.iterations() {
        assert_eq!(it.a.is_some(), it.i > 0);
        assert_eq!(
            it.a.as_ref().map(Vec::len),
            it.a_dot_sent.as_ref().map(Vec::len)
        );
        assert!(it.distance.is_finite());
        assert_eq!(it.mode, Some(pom_control::Mode::Normal), "{it:?}");
    }
    let what: Vec<&str> = log.events().map(|e| e.event.what()).collect();
    assert_eq!(what, ["homed", "grasp_formed", "goals"]);
    // The release pose (the open hand) was sent.
    assert_eq!(w.borrow().released.as_deref(), Some(&[0.0; 3][..]));
}

#[test]
fn a_dry_run_returns_the_grasp_it_formed_and_runs_no_goal() {
    let w = world(3);
    let settings = RunSettings {
        dry_run: true,
        ..fast()
    };
    let (s, log) = run(&w, settings, &letter_c(), StopFlag::new());
    assert_eq!(s.end.kind, EndKind::Completed);
    assert_eq!(s.end.reason, "dry run");
    let g = s.grasp.expect("the grasp formed");
    for (side, want) in g.triangle.iter().zip(pom_control::letters::WRITING_OBJECT) {
        assert!((side - want).abs() < 1e-9, "{:?}", g.triangle);
    }
    // The same grasp the log's event has; no goals, no iterations.
    let logged = log.events().find_map(|e| match &e.event {
        RunEvent::GraspFormed(g) => Some(g.clone()),
        _ => None,
    });
    assert_eq!(logged.as_ref(), Some(&g));
    assert_eq!(log.iterations().count(), 0);
    assert!(!log.events().any(|e| matches!(e.event, RunEvent::Goals(_))));
}

#[test]
fn a_hand_of_four_tendons_runs_and_poses_of_another_length_are_refused() {
    let w = world(4);
    let (s, log) = run(&w, fast(), &letter_c(), StopFlag::new());
    assert_eq!(s.end.kind, EndKind::Completed, "{:?}", s.end);
    assert!(
        log.iterations()
            .filter_map(|i| i.a.as_ref())
            .all(|a| a.len() == 4)
    );
    assert_eq!(w.borrow().released.as_deref(), Some(&[0.0; 4][..]));

    // A three-angle home pose for four tendons: refused before anything moves.
    let w = world(4);
    let settings = RunSettings {
        home_pose: Some(vec![0.1; 3]),
        ..fast()
    };
    let (s, _) = run(&w, settings, &letter_c(), StopFlag::new());
    assert_eq!(
        (s.end.kind, s.end.phase),
        (EndKind::Settings, Some(Phase::StartUp))
    );
    assert!(matches!(
        s.error,
        Some(RunError::Actuators {
            what: "the home pose",
            got: 3,
            hand: 4
        })
    ));
    assert_eq!(w.borrow().executes, 0, "nothing moved");
    assert!(
        s.end.released && s.end.torque_off,
        "the safe stop still ran"
    );
}

/// Greedy, except that it gives up its `skip`-th goal (counting from 1) at once.
struct SkipOne {
    skip: usize,
    goals: usize,
}

#[derive(Debug, thiserror::Error)]
#[error("no way on to goal {0}")]
struct NoWay(usize);

impl<M: pom_control::TransitionMap> pom_control::Planner<M> for SkipOne {
    type Error = std::convert::Infallible;
    fn begin(&mut self, _goal: &nalgebra::Point3<f64>) {
        self.goals += 1;
    }
    fn plan(
        &mut self,
        map: &M,
        input: &pom_control::PlanInput<'_>,
        step: &mut [f64],
    ) -> Result<pom_control::Plan, pom_control::PlanError<M::Error, Self::Error>> {
        if self.goals == self.skip {
            return Ok(pom_control::Plan::Unreachable {
                reason: pom_control::Failure::new(NoWay(self.goals)),
            });
        }
        pom_control::Greedy.plan(map, input, step)
    }
}

#[test]
fn contacts_that_come_apart_are_a_logged_drop_and_a_safe_stop_when_reacting() {
    use pom_control::{Mode, ModeParams};
    for react in [false, true] {
        let w = world(3);
        w.borrow_mut().apart_after = Some(20);
        let mut settings = fast();
        settings.control = settings.control.modes(ModeParams::new().react(react));
        let (s, log) = run(&w, settings, &letter_c(), StopFlag::new());
        let drops: Vec<_> = log
            .iterations()
            .filter(|i| i.mode == Some(Mode::Drop))
            .collect();
        assert_eq!(drops.len(), 1, "{:?}", log.iterations().collect::<Vec<_>>());
        let report = hand_runner::report::RunReport::of(&log);
        assert_eq!(report.loop_figures.modes.drop, 1);
        assert_eq!(report.loop_figures.unclassified, 0);
        if !react {
            continue;
        }
        let end = &s.end;
        assert_eq!(end.kind, EndKind::GraspLost, "{end:?}");
        assert!(end.released && end.torque_off, "the safe stop: {end:?}");
        assert!(
            matches!(s.error, Some(RunError::GraspLost(_))),
            "{:?}",
            s.error
        );
        let last = log.iterations().last().expect("iterations");
        assert_eq!(last.mode, Some(Mode::Drop), "nothing after the drop");
        let kinds: Vec<TerminationKind> = log.waypoint_ends().map(|w| w.termination).collect();
        assert_eq!(kinds.last(), Some(&TerminationKind::Dropped), "{kinds:?}");
    }
}

#[test]
fn a_goal_the_planner_gives_up_keeps_the_grasp_and_the_run_goes_on() {
    let w = world(3);
    let mut planner = SkipOne { skip: 2, goals: 0 };
    let (s, log) = run_planned(&w, fast(), &letter_c(), StopFlag::new(), &mut planner);
    let end = &s.end;
    assert_eq!(end.kind, EndKind::Completed, "{end:?}");
    assert_eq!((end.reached, end.attempted), (3, 4));
    let kinds: Vec<TerminationKind> = log.waypoint_ends().map(|w| w.termination).collect();
    assert_eq!(kinds[1], TerminationKind::Unreachable, "{kinds:?}");
    assert!(
        kinds
            .iter()
            .enumerate()
            .all(|(i, k)| i == 1 || *k == TerminationKind::Reached)
    );
    assert!(planner.goals >= 4, "every goal was tried");
}

#[test]
fn a_hand_that_faults_mid_goal_ends_the_run_keeping_its_error() {
    let w = world(3);
    // Forming takes 15 steps (0.3 rad at 0.02 rad) plus the hold; fault well into the loop.
    w.borrow_mut().fail_execute_from = Some(25);
    let (s, log) = run(&w, fast(), &letter_c(), StopFlag::new());
    assert_eq!(
        (s.end.kind, s.end.phase),
        (EndKind::Hand, Some(Phase::Loop)),
        "{:?}",
        s.end
    );
    let Some(RunError::Hand { phase, source, .. }) = &s.error else {
        panic!("{:?}", s.error)
    };
    assert_eq!(*phase, Phase::Loop);
    assert_eq!(
        source.downcast_ref::<DoubleError>(),
        Some(&DoubleError::Bus(25))
    );
    let last = log.waypoint_ends().last().unwrap();
    assert_eq!(last.termination, TerminationKind::HandFault);
    assert!(s.end.released && s.end.torque_off);
}

#[test]
fn a_hand_that_faults_while_forming_names_the_phase() {
    let w = world(3);
    w.borrow_mut().fail_execute_from = Some(3);
    let (s, _) = run(&w, fast(), &letter_c(), StopFlag::new());
    assert_eq!(
        (s.end.kind, s.end.phase),
        (EndKind::Hand, Some(Phase::Forming))
    );
    assert!(
        s.end.reason.contains("closing the tendons"),
        "{}",
        s.end.reason
    );
}

#[test]
fn a_tracker_that_fails_ends_the_goal_as_a_tracker_failure() {
    let w = world(3);
    w.borrow_mut().camera_fails_after = Some(8);
    let (s, log) = run(&w, fast(), &letter_c(), StopFlag::new());
    assert_eq!(
        (s.end.kind, s.end.phase),
        (EndKind::Tracker, Some(Phase::Loop)),
        "{:?}",
        s.end
    );
    let Some(RunError::Tracker { source, .. }) = &s.error else {
        panic!("{:?}", s.error)
    };
    assert_eq!(
        source.downcast_ref::<DoubleError>(),
        Some(&DoubleError::Camera)
    );
    assert_eq!(
        log.waypoint_ends().last().unwrap().termination,
        TerminationKind::TrackerFailure
    );
}

#[test]
fn a_stop_mid_goal_is_logged_as_interrupted_and_nothing_more_is_sent() {
    let w = world(3);
    let stop = StopFlag::new();
    w.borrow_mut().stop_at_execute = Some((22, stop.clone()));
    let (s, log) = run(&w, fast(), &letter_c(), stop);
    assert_eq!(
        (s.end.kind, s.end.phase),
        (EndKind::Interrupted, Some(Phase::Loop)),
        "{:?}",
        s.end
    );
    assert!(matches!(
        s.error,
        Some(RunError::Interrupted { phase: Phase::Loop })
    ));
    let last = log.waypoint_ends().last().unwrap();
    assert_eq!(last.termination, TerminationKind::Interrupted, "{last:?}");
    assert_eq!(last.message, "interrupted");
    assert_eq!(w.borrow().executes, 22, "no step after the stop");
    assert!(s.end.released && s.end.torque_off);
}

#[test]
fn contact_changes_move_the_goals_and_an_operator_failure_is_typed() {
    let w = world(3);
    let (s, log) = run(
        &w,
        fast(),
        &hand_runner::Task::ContactChange,
        StopFlag::new(),
    );
    assert_eq!(s.end.kind, EndKind::Completed, "{:?}", s.end);
    assert_eq!(w.borrow().regrasps, 2);
    let moved: Vec<f64> = log
        .events()
        .filter_map(|e| match &e.event {
            RunEvent::ContactChanged { pom_z, .. } => Some(*pom_z),
            _ => None,
        })
        .collect();
    assert_eq!(moved.len(), 2);
    assert!(
        moved[1] < moved[0],
        "each push moves the POM down: {moved:?}"
    );

    let w = world(3);
    w.borrow_mut().operator_fails = true;
    let (s, _) = run(
        &w,
        fast(),
        &hand_runner::Task::ContactChange,
        StopFlag::new(),
    );
    assert_eq!(
        (s.end.kind, s.end.phase),
        (EndKind::Operator, Some(Phase::ContactChange))
    );
    let Some(RunError::Operator { k: 0, source }) = &s.error else {
        panic!("{:?}", s.error)
    };
    assert_eq!(
        source.downcast_ref::<DoubleError>(),
        Some(&DoubleError::Stuck)
    );
}

#[test]
fn grasps_that_cannot_be_formed_say_why() {
    // The fingers never touch (past the tendons' range): not closed within the timeout.
    let w = world(3);
    w.borrow_mut().touch = 5.0;
    let settings = RunSettings {
        form_timeout: Duration::from_millis(200),
        ..fast()
    };
    let (s, _) = run(&w, settings, &letter_c(), StopFlag::new());
    assert_eq!(
        (s.end.kind, s.end.phase),
        (EndKind::Grasp, Some(Phase::Forming))
    );
    assert!(matches!(
        s.error,
        Some(RunError::Grasp(GraspError::NotClosed { .. }))
    ));

    // Touching, but the camera sees nothing.
    let w = world(3);
    w.borrow_mut().camera_fails_after = Some(0);
    let (s, _) = run(&w, fast(), &letter_c(), StopFlag::new());
    let Some(RunError::Grasp(GraspError::NotSeen { source, .. })) = &s.error else {
        panic!("{:?}", s.error)
    };
    assert_eq!(
        source.downcast_ref::<DoubleError>(),
        Some(&DoubleError::Camera)
    );

    // Another object: T is checked against the settings' object.
    let w = world(3);
    let settings = RunSettings {
        object: Some([0.06, 0.06, 0.06]),
        ..fast()
    };
    let (s, _) = run(&w, settings, &letter_c(), StopFlag::new());
    assert!(matches!(
        s.error,
        Some(RunError::Grasp(GraspError::WrongObject { .. }))
    ));
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-0.0),
        Just(1e20),
        Just(f64::MIN_POSITIVE),
        -10.0..10.0f64,
        0.0..2000.0f64,
    ]
}

fn any_duration() -> impl Strategy<Value = Duration> {
    prop_oneof![
        Just(Duration::ZERO),
        Just(Duration::MAX),
        Just(Duration::from_secs(u64::MAX / 2)),
        (0u64..4000, 0u32..1_000_000_000).prop_map(|(s, n)| Duration::new(s, n)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Whatever a caller writes, `check` either refuses it or gives settings that cannot panic
    /// where the runner uses them: the period, deadlines added to `Instant`s, the poses.
    #[test]
    fn no_checked_setting_panics(
        rate in any_f64(), form in any_f64(), run_current in any_f64(), fraction in any_f64(),
        step in any_f64(), tolerance in any_f64(), form_timeout in any_duration(),
        release_timeout in any_duration(), pose in proptest::option::of(
            proptest::collection::vec(any_f64(), 0..5)),
        object in proptest::option::of([any_f64(), any_f64(), any_f64()]),
        d in any_f64(), iterations in 0usize..1000,
    ) {
        let settings = RunSettings {
            rate_hz: rate,
            control: pom_control::ControllerParams::new().tolerance(d).max_iterations(iterations),
            form_current: form,
            run_current,
            contact_fraction: fraction,
            form_step: step,
            form_timeout,
            triangle_tolerance: tolerance,
            home_pose: pose.clone(),
            release_pose: pose,
            release_timeout,
            dry_run: true,
            object,
        };
        if let Ok(checked) = settings.check() {
            let period = checked.period();
            prop_assert!(period > Duration::ZERO && period <= Duration::from_secs(1));
            let now = std::time::Instant::now();
            prop_assert!(now.checked_add(checked.form_timeout).is_some());
            prop_assert!(now.checked_add(checked.release_timeout).is_some());
            prop_assert!(serde_json::to_value(&checked).is_ok());
            // And a run with them ends with a record, whatever they are (a hand that faults at
            // once keeps it short).
            let w = world(3);
            w.borrow_mut().fail_execute_from = Some(1);
            let (s, _) = run(&w, checked.into_inner(), &letter_c(), StopFlag::new());
            prop_assert!(s.end.kind != EndKind::Completed || s.end.reason == "dry run");
        }
    }
}

fn explore(steps: usize, seed: u64) -> hand_runner::Task {
    hand_runner::Task::Explore {
        steps,
        seed,
        step_rad: 0.02,
    }
}

fn steps_of(log: &hand_runner::RunLog) -> Vec<Vec<f64>> {
    log.iterations()
        .filter_map(|i| i.a_dot_sent.clone())
        .collect()
}

#[test]
fn explore_walks_seeded_steps_around_the_start_within_the_limits() {
    let w = world(3);
    let (s, log) = run(&w, fast(), &explore(700, 1), StopFlag::new());
    assert_eq!(s.end.kind, EndKind::Completed, "{:?}", s.end);
    assert!(s.end.released && s.end.torque_off);
    // 300 + 300 + 100 steps, each goal ending at its own step count, none reached.
    assert_eq!(s.end.iterations, 700);
    let per_goal: Vec<usize> = log.waypoint_ends().map(|w| w.iterations).collect();
    assert_eq!(per_goal, [300, 300, 100]);
    assert!(
        log.waypoint_ends()
            .all(|w| w.termination == TerminationKind::IterationLimit)
    );
    let start = log.iterations().find_map(|i| i.a.clone()).unwrap();
    let mut sizes = Vec::new();
    for it in log.iterations() {
        let (Some(a), Some(d)) = (&it.a, &it.a_dot_sent) else {
            continue;
        };
        let size = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        sizes.push(size);
        for k in 0..3 {
            let next = a[k] + d[k];
            assert!((0.0..=3.0).contains(&next) && d[k].abs() <= 0.05);
            // Re-centred before it wanders further than the excursion (plus one step).
            assert!((next - start[k]).abs() <= hand_runner::explore::EXCURSION + 0.03);
        }
    }
    // Sizes in [½, 3⁄2] × 0.02 rad, as the collection's 0.01–0.03.
    assert!(
        sizes
            .iter()
            .all(|s| (0.01 - 1e-12..=0.03 + 1e-12).contains(s))
    );
    // The same seed takes the same steps; another seed others.
    let (_, again) = run(&world(3), fast(), &explore(700, 1), StopFlag::new());
    assert_eq!(steps_of(&again), steps_of(&log));
    let (_, other) = run(&world(3), fast(), &explore(700, 2), StopFlag::new());
    assert_ne!(steps_of(&other), steps_of(&log));

    // Its log makes pairs: every step, each Ẋ the double's plant's motion GAIN·ȧ, no rotation.
    let pairs = hand_runner::log::pairs::pairs(&log).unwrap();
    assert_eq!((pairs.kept(), pairs.skipped.total()), (700, 0));
    for (f, t) in pairs.features.iter().zip(&pairs.targets) {
        for k in 0..3 {
            assert!(
                (f[9 + k] - GAIN * t[k]).abs() < 1e-12,
                "{:?} vs {t:?}",
                &f[9..12]
            );
            assert!(f[12 + k].abs() < 1e-12);
        }
    }
}

#[test]
fn explore_at_a_limit_stops_safely() {
    // The fingers touch the object at 0 rad: the grasp is formed at the lower limit.
    let w = world(3);
    w.borrow_mut().touch = 0.0;
    let (s, log) = run(&w, fast(), &explore(50, 0), StopFlag::new());
    assert_eq!(s.end.kind, EndKind::Planner, "{:?}", s.end);
    assert!(
        s.end.reason.contains("inside its limits"),
        "{}",
        s.end.reason
    );
    assert!(s.end.released && s.end.torque_off);
    assert_eq!(s.end.iterations, 0);
    assert!(steps_of(&log).is_empty(), "nothing was sent");
    assert!(matches!(s.error, Some(RunError::Planner(_))));
}

#[test]
fn explore_tasks_are_checked() {
    use hand_runner::{Task, TaskError};
    assert!(matches!(explore(0, 0).validate(), Err(TaskError::Empty)));
    let big = hand_runner::task::MAX_EXPLORE_STEPS + 1;
    assert!(matches!(
        explore(big, 0).validate(),
        Err(TaskError::TooManyGoals { goals, .. }) if goals == hand_runner::task::MAX_GOALS + 1
    ));
    for step_rad in [0.0, -0.01, f64::NAN, 0.21] {
        let t = Task::Explore {
            steps: 10,
            seed: 0,
            step_rad,
        };
        assert!(
            matches!(
                t.validate(),
                Err(TaskError::Bad {
                    name: "--step-rad",
                    ..
                })
            ),
            "{step_rad}"
        );
    }
    assert_eq!(explore(601, 0).goal_iterations(2), Some(1));
    assert_eq!(explore(601, 0).goal_iterations(1), Some(300));
    assert_eq!(explore(601, 0).goal_count(), 3);
    assert_eq!(
        hand_runner::task::Task::ContactChange.goal_iterations(0),
        None
    );
}
