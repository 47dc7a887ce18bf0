//! The tests of `twin.rs` (a file of their own to keep `twin.rs` short).

use super::*;
use crate::run::Task;
use crate::run::reality::RealitySpec;
use underactuated_energy::ValidityRule;

fn twin(spec: RealitySpec) -> Twin {
    twin_on(&Plant::with_rule(ValidityRule::paper()), spec)
}

fn twin_on(plant: &Plant, spec: RealitySpec) -> Twin {
    let task = Task::Write {
        text: "C".into(),
        scale: 1.0,
        origin: [0.0; 3],
    };
    let (sides, h) = task.object();
    let settings = TwinSettings {
        reality: TwinReality::new(spec).unwrap(),
        ..TwinSettings::default()
    };
    Twin::new(plant, sides, h, Calibration::default(), &settings).unwrap()
}

/// Puts the tendon servos' shafts at `a` rad (torque stays off: they stay there).
fn put(twin: &Twin, a: [f64; 3]) {
    let w = twin.world.borrow();
    let cal = w.calibration;
    w.pty.with(|e| {
        for (i, s) in cal.servos.iter().take(3).enumerate() {
            let ticks =
                s.zero as f64 + f64::from(s.direction) * a[i] * 4096.0 / std::f64::consts::TAU;
            e.servo_mut(s.id).unwrap().set_position(ticks);
        }
    });
}

fn touch(twin: &Twin) -> [f64; 3] {
    twin.world.borrow().touch
}

fn plant(twin: &Twin) -> [f64; 3] {
    twin.world.borrow().sim.borrow().grasp.actuation()
}

fn pom(twin: &Twin) -> nalgebra::Vector3<f64> {
    twin.world
        .borrow()
        .sim
        .borrow()
        .pom_pose()
        .translation
        .vector
}

fn plus(a: [f64; 3], d: f64) -> [f64; 3] {
    a.map(|v| v + d)
}

#[test]
fn backlash_moves_the_plant_only_after_the_band_on_reversal() {
    let b = 0.006;
    let t = twin(RealitySpec {
        backlash: b,
        ..RealitySpec::default()
    });
    let mut cam = t.tracker(TwinCamera::Ideal).unwrap();
    let t0 = touch(&t);
    put(&t, t0);
    cam.observe().unwrap();
    let close = |p: [f64; 3], q: [f64; 3]| p.iter().zip(&q).all(|(x, y)| (x - y).abs() < 1e-9);
    assert!(close(plant(&t), t0), "formed at the touch");
    // Pulling on: engaged, the plant follows at once.
    put(&t, plus(t0, 0.01));
    cam.observe().unwrap();
    assert!(close(plant(&t), plus(t0, 0.01)));
    // Reversing: nothing moves inside the band.
    for back in [0.002, 0.004, 0.0059] {
        put(&t, plus(t0, 0.01 - back));
        cam.observe().unwrap();
        assert!(close(plant(&t), plus(t0, 0.01)), "moved {back} rad back");
    }
    // Past it, the plant follows a band behind.
    put(&t, plus(t0, 0.01 - b - 0.003));
    cam.observe().unwrap();
    assert!(close(plant(&t), plus(t0, 0.007)), "{:?}", plant(&t));
}

#[test]
fn tendon_friction_lags_by_its_tension_dependent_band() {
    let (band, per_n) = (0.003, 2e-4);
    let t = twin(RealitySpec {
        friction_band: band,
        friction_per_newton: per_n,
        ..RealitySpec::default()
    });
    let mut cam = t.tracker(TwinCamera::Ideal).unwrap();
    let t0 = touch(&t);
    put(&t, t0);
    cam.observe().unwrap();
    put(&t, plus(t0, 0.01));
    cam.observe().unwrap();
    let top = plant(&t);
    // Reverse by a little more than the loop is wide at the present tensions: the plant
    // comes back by the excess only.
    let tension = t.world.borrow().sim.borrow().grasp.equilibrium().tensions;
    let width = tension.map(|f| band + per_n * f.max(0.0));
    assert!(
        width.iter().all(|w| *w > band),
        "tensions {tension:?} N widen the band"
    );
    let excess = 0.002;
    let widest = width.iter().fold(0.0f64, |m, w| m.max(*w));
    put(&t, plus(t0, 0.01 - widest - excess));
    cam.observe().unwrap();
    let now = plant(&t);
    for i in 0..3 {
        let moved = top[i] - now[i];
        // The width is re-read at each sub-step's tension; within 10 % of the first one.
        let expected = widest + excess - width[i];
        assert!(
            (moved - expected).abs() < 0.1 * width[i] + 1e-9,
            "tendon {i}: moved {moved}, expected {expected} (band {})",
            width[i]
        );
    }
}

#[test]
fn servos_turn_compliant_when_the_grasp_forms() {
    let t = twin(RealitySpec {
        servo_compliance: true,
        ..RealitySpec::default()
    });
    let mut cam = t.tracker(TwinCamera::Ideal).unwrap();
    let compliant = |t: &Twin| {
        t.world.borrow().pty.with(|e| {
            e.servos()
                .iter()
                .map(|s| s.compliance().is_some())
                .collect::<Vec<_>>()
        })
    };
    assert_eq!(compliant(&t), [false; 4]);
    put(&t, touch(&t));
    cam.observe().unwrap();
    assert_eq!(compliant(&t), [true, true, true, false], "the tendons only");
}

#[test]
fn a_late_camera_shows_the_plant_as_it_was_k_frames_ago() {
    let t = twin(RealitySpec {
        latency_frames: 2,
        ..RealitySpec::default()
    });
    let mut cam = t.tracker(TwinCamera::Ideal).unwrap();
    let t0 = touch(&t);
    let mut history = Vec::new();
    for k in 0..8 {
        put(&t, plus(t0, 0.002 * f64::from(k)));
        let seen = cam.observe();
        history.push(pom(&t));
        if k < 2 {
            assert!(
                matches!(seen, Err(TwinError::NoFrameYet { latency: 2 })),
                "{seen:?}"
            );
        } else {
            let seen = seen.unwrap().pom.translation.vector;
            assert!((seen - history[k as usize - 2]).norm() < 1e-12, "frame {k}");
            assert!(
                (seen - history[k as usize]).norm() > 1e-6,
                "not the present"
            );
        }
    }
}

#[test]
fn a_dropped_frame_is_no_observation_never_an_old_one() {
    let t = twin(RealitySpec {
        drop_rate: 0.3,
        drop_seed: 1,
        ..RealitySpec::default()
    });
    let mut cam = t.tracker(TwinCamera::Ideal).unwrap();
    let t0 = touch(&t);
    let mut dropped = 0;
    for k in 0..100u32 {
        put(&t, plus(t0, 0.0005 * f64::from(k % 20)));
        match cam.observe() {
            Ok(o) => assert!((o.pom.translation.vector - pom(&t)).norm() < 1e-12),
            Err(TwinError::FrameDropped { frame }) => {
                assert_eq!(frame, u64::from(k));
                dropped += 1;
            }
            Err(e) => panic!("frame {k}: {e}"),
        }
    }
    assert_eq!(cam.frames(), (100, dropped));
    // 100 draws at 30 %: 30 expected, σ ≈ 4.6.
    assert!((15..=45).contains(&dropped), "{dropped}");
}
/// Each contact's angle ψ in the plant and each finger's distal link angle, rad, and the
/// object's (the POM's) orientation.
fn tips(twin: &Twin) -> ([f64; 3], [f64; 3], nalgebra::UnitQuaternion<f64>) {
    let w = twin.world.borrow();
    let g = &w.sim.borrow().grasp;
    let m = g.model();
    let psi = std::array::from_fn(|i| m.spec().fingers[i].contact_normal_angle);
    let link = std::array::from_fn(|i| g.joint_angles()[m.finger_joints(i)].iter().sum());
    (psi, link, w.sim.borrow().pom_pose().rotation)
}

#[test]
fn fingertips_roll_with_the_distal_links_relative_to_the_object() {
    let motion = [0.02, -0.01, 0.005];
    for rolling in [false, true] {
        let t = twin(RealitySpec {
            rolling,
            ..RealitySpec::default()
        });
        let mut cam = t.tracker(TwinCamera::Ideal).unwrap();
        let t0 = touch(&t);
        put(&t, t0);
        cam.observe().unwrap();
        let (psi0, link0, rot0) = tips(&t);
        let pom0 = pom(&t);
        let target: [f64; 3] = std::array::from_fn(|i| t0[i] + motion[i]);
        put(&t, target);
        let seen = cam.observe().unwrap();
        let (psi, link, rot) = tips(&t);
        assert!((seen.pom.translation.vector - pom(&t)).norm() < 1e-12);
        let object = (rot * rot0.inverse()).scaled_axis();
        for i in 0..3 {
            if !rolling {
                assert!(
                    (psi[i] - psi0[i]).abs() < 1e-15,
                    "nominal: the contacts stay put"
                );
                continue;
            }
            let axis = t.world.borrow().sim.borrow().grasp.model().fingers()[i].joint_axis();
            // ψ turned against the link's turn relative to the object (three sub-steps).
            let predicted = -(link[i] - link0[i] - object.dot(&axis));
            assert!(
                (psi[i] - psi0[i] - predicted).abs() < 1e-4 && (psi[i] - psi0[i]).abs() > 1e-3,
                "finger {i}: ψ turned {} rad, predicted {predicted}",
                psi[i] - psi0[i]
            );
        }
        // The object moved as smoothly as without rolling (no jump in the POM).
        assert!((pom(&t) - pom0).norm() < 0.02);
    }
}

#[test]
fn a_twin_step_past_the_cone_slips_within_the_bound_or_drops() {
    // A μ the start grasp just meets, so that a few steps leave a cone.
    let mut plant = Plant::with_rule(ValidityRule::physical());
    let loose = twin_on(&plant, RealitySpec::default());
    let worst = loose
        .world
        .borrow()
        .sim
        .borrow()
        .grasp
        .validity()
        .cone_angles;
    let worst = worst.iter().fold(0.0f64, |m, a| m.max(*a));
    plant.settings.validity = plant.settings.validity.friction((worst + 0.01).tan());
    let walk = |bound: f64| {
        let t = twin_on(
            &plant,
            RealitySpec {
                slip_bound: bound,
                ..RealitySpec::default()
            },
        );
        let mut cam = t.tracker(TwinCamera::Ideal).unwrap();
        let t0 = touch(&t);
        let mut result = Ok(0);
        for k in 0..60 {
            let d = 0.002 * f64::from(k);
            put(&t, [t0[0] + d, t0[1] - d, t0[2]]);
            if let Err(e) = cam.observe() {
                result = Err(e);
                break;
            }
            if !t.world.borrow().slips.is_empty() {
                result = Ok(k);
                break;
            }
        }
        (result, t.world.borrow().slips.clone())
    };
    let (slipped, slips) = walk(0.002);
    let at = slipped.unwrap();
    assert!(
        at > 0 && !slips.is_empty() && slips.iter().all(|s| *s > 0.0 && *s <= 0.002),
        "{slips:?}"
    );
    // With a bound too small to stick again, the same step drops the object.
    let (dropped, none) = walk(1e-7);
    assert!(none.is_empty());
    match dropped {
        Err(TwinError::Dropped(e)) => {
            assert!(cone_exit(&e).is_some(), "{e}")
        }
        other => panic!("{other:?}"),
    }
}
