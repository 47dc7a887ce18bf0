//! The tests of `reality.rs` (a file of their own to keep `reality.rs` short).

use super::*;
use underactuated_energy::ValidityRule;

#[test]
fn presets_are_valid_and_nominal_is_every_effect_off() {
    let n = TwinReality::nominal();
    assert!(n.is_nominal());
    assert_eq!(TwinReality::new(n.spec().clone()).unwrap().spec(), n.spec());
    let r = TwinReality::realistic();
    assert!(!r.is_nominal());
    assert_eq!(TwinReality::new(r.spec().clone()).unwrap().spec(), r.spec());
    assert!(r.compliance().is_some() && n.compliance().is_none());
    assert_eq!(TwinReality::preset("realistic"), Some(r));
    assert_eq!(TwinReality::preset("ideal"), None);
}

#[test]
fn bad_values_are_refused_by_name() {
    let cases: [(RealitySpec, &str); 9] = [
        (
            RealitySpec {
                backlash: -0.001,
                ..RealitySpec::default()
            },
            "backlash",
        ),
        (
            RealitySpec {
                backlash: f64::NAN,
                ..RealitySpec::default()
            },
            "backlash",
        ),
        (
            RealitySpec {
                friction_band: 0.2,
                ..RealitySpec::default()
            },
            "friction_band",
        ),
        (
            RealitySpec {
                friction_per_newton: 0.01,
                ..RealitySpec::default()
            },
            "friction_per_newton",
        ),
        (
            RealitySpec {
                latency_frames: 31,
                ..RealitySpec::default()
            },
            "latency_frames",
        ),
        (
            RealitySpec {
                drop_rate: 0.6,
                ..RealitySpec::default()
            },
            "drop_rate",
        ),
        (
            RealitySpec {
                stall_current: 0.0,
                ..RealitySpec::default()
            },
            "stall_current",
        ),
        (
            RealitySpec {
                tip_radius: 0.0,
                ..RealitySpec::default()
            },
            "tip_radius",
        ),
        (
            RealitySpec {
                slip_bound: 0.05,
                ..RealitySpec::default()
            },
            "slip_bound",
        ),
    ];
    for (spec, field) in cases {
        match TwinReality::new(spec) {
            Err(RealityError::OutOfRange { name, .. }) => assert_eq!(name, field),
            other => panic!("{field}: {other:?}"),
        }
    }
}

#[test]
fn files_are_read_strictly() {
    let dir = std::env::temp_dir().join(format!("dexmanip-reality-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("good.json");
    std::fs::write(&good, r#"{"backlash": 0.003, "latency_frames": 1}"#).unwrap();
    let r = TwinReality::parse(good.to_str().unwrap()).unwrap();
    assert_eq!(r.spec().latency_frames, 1);
    assert!(!r.spec().servo_compliance, "missing fields are off");
    assert_eq!(r.name(), good.display().to_string());
    let typo = dir.join("typo.json");
    std::fs::write(&typo, r#"{"backlassh": 0.003}"#).unwrap();
    assert!(matches!(
        TwinReality::parse(typo.to_str().unwrap()),
        Err(RealityError::Parse { .. })
    ));
    let range = dir.join("range.json");
    std::fs::write(&range, r#"{"drop_rate": 2}"#).unwrap();
    assert!(matches!(
        TwinReality::parse(range.to_str().unwrap()),
        Err(RealityError::OutOfRange {
            name: "drop_rate",
            ..
        })
    ));
    assert!(matches!(
        TwinReality::parse(dir.join("missing.json").to_str().unwrap()),
        Err(RealityError::Read { .. })
    ));
    // What the run log's header records reads back as the same effects.
    let json = serde_json::to_value(TwinReality::realistic()).unwrap();
    assert_eq!(json["name"], "realistic");
    let mut spec = json.clone();
    spec.as_object_mut().unwrap().remove("name");
    let back: RealitySpec = serde_json::from_value(spec).unwrap();
    assert_eq!(&back, TwinReality::realistic().spec());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn backlash_reversing_moves_the_output_only_after_the_band() {
    let w = 0.01;
    // Inside the band, nothing moves.
    let mut p = Play::new(0.0);
    assert!((p.update(0.004, w)).abs() < 1e-15);
    // Engaged (pulled onto the band's edge): the output trails the input by half the band.
    let mut p = Play::new(-w / 2.0);
    for i in 1..=10 {
        let u = 0.002 * f64::from(i);
        assert!((p.update(u, w) - (u - w / 2.0)).abs() < 1e-15);
    }
    let top = p.output();
    // Reversing: nothing moves for a full band's travel.
    let mut u = 0.02;
    while u > 0.02 - w + 1e-9 {
        u -= 0.001;
        assert!((p.update(u, w) - top).abs() < 1e-15, "moved at {u}");
    }
    // Past the band, the output follows, now leading by half the band.
    let y = p.update(0.02 - w - 0.003, w);
    assert!((y - (0.02 - w - 0.003 + w / 2.0)).abs() < 1e-15);
    // Width 0 is the identity.
    let mut id = Play::new(0.3);
    assert!((id.update(0.123, 0.0) - 0.123).abs() < 1e-15);
}

#[test]
fn friction_hysteresis_loop_is_as_wide_as_the_tension_says() {
    let r = TwinReality::new(RealitySpec {
        friction_band: 0.002,
        friction_per_newton: 3e-4,
        ..RealitySpec::default()
    })
    .unwrap();
    for tension in [0.0, 10.0, 40.0] {
        let w = r.friction_width(tension);
        // A triangle wave of amplitude 0.05 rad, sampled finely: the loop's width at the
        // wave's centre is the output difference between going up and going down.
        let mut p = Play::new(0.0);
        let (mut up, mut down) = (None, None);
        for k in 0..4000 {
            let phase = (f64::from(k) / 1000.0) % 2.0;
            let u = if phase < 1.0 { phase } else { 2.0 - phase } * 0.1 - 0.05;
            let y = p.update(u, w);
            if k > 2000 && u.abs() < 5e-5 {
                if phase < 1.0 {
                    up = Some(y)
                } else {
                    down = Some(y)
                }
            }
        }
        let loop_width = down.unwrap() - up.unwrap();
        assert!(
            (loop_width - w).abs() < 2e-4,
            "tension {tension} N: loop {loop_width} rad, band {w} rad"
        );
    }
    assert!((r.friction_width(-5.0) - 0.002).abs() < 1e-15);
}

#[test]
fn latency_delivers_the_frame_k_frames_old() {
    let r = TwinReality::new(RealitySpec {
        latency_frames: 3,
        ..RealitySpec::default()
    })
    .unwrap();
    let mut lag = CameraLag::new(&r);
    for i in 0..3u32 {
        assert_eq!(lag.capture(i), Delivered::NotYet);
    }
    for i in 3..50u32 {
        assert_eq!(lag.capture(i), Delivered::Frame(i - 3));
    }
    let mut none = CameraLag::new(&TwinReality::nominal());
    assert!(none.is_identity());
    assert_eq!(none.capture(7), Delivered::Frame(7));
}

#[test]
fn drops_are_the_seeded_fraction_and_never_an_older_frame() {
    let r = TwinReality::new(RealitySpec {
        latency_frames: 2,
        drop_rate: 0.015,
        drop_seed: 4,
        ..RealitySpec::default()
    })
    .unwrap();
    let run = || {
        let mut lag = CameraLag::new(&r);
        (0..20_000u32).map(|i| lag.capture(i)).collect::<Vec<_>>()
    };
    let a = run();
    assert_eq!(a, run(), "the same seed drops the same frames");
    let mut dropped = 0;
    for (i, d) in a.iter().enumerate().skip(2) {
        match d {
            // Every delivered frame is exactly the one captured two frames before.
            Delivered::Frame(f) => assert_eq!(*f as usize, i - 2),
            Delivered::Dropped { frame } => {
                assert_eq!(*frame as usize, i - 2);
                dropped += 1;
            }
            Delivered::NotYet => panic!("frame {i}: not yet"),
        }
    }
    // 20,000 draws at 1.5 %: 300 expected, σ ≈ 17.
    assert!((240..=360).contains(&dropped), "{dropped} dropped");
}
#[test]
fn a_rolled_tip_moves_along_its_arc_by_the_turn() {
    let mut tip = underactuated_energy::HandModel::model_o().spec().fingers[0].clone();
    let (psi, r) = (tip.contact_normal_angle, 0.0105);
    let before = tip.tip_offset;
    let centre = [before[0] - r * psi.cos(), before[1] - r * psi.sin()];
    assert!(
        centre.iter().all(|c| c.abs() < 1e-6),
        "the Model O's arc is centred on the link's end"
    );
    assert!((roll_tip(&mut tip, -0.1, r) + 0.1).abs() < 1e-15);
    let after = tip.tip_offset;
    // On the same circle, a chord of 2R·sin(0.05) away: an arc of R·0.1.
    let on = ((after[0] - centre[0]).hypot(after[1] - centre[1]) - r).abs();
    let chord = (after[0] - before[0]).hypot(after[1] - before[1]);
    assert!(
        on < 1e-12 && (chord - 2.0 * r * 0.05f64.sin()).abs() < 1e-12,
        "{on} {chord}"
    );
    assert!((tip.contact_normal_angle - (psi - 0.1)).abs() < 1e-15);
    // The arc ends at the tip's end: a larger turn stops there.
    let turned = roll_tip(&mut tip, -2.0, r);
    assert!(tip.contact_normal_angle.abs() < 1e-15 && (turned + psi - 0.1).abs() < 1e-12);
}

fn paper_grasp(mu: Option<f64>) -> Grasp {
    use pom_control::experiments::{Plant, start_grasp, triangle};
    let mut plant = Plant::with_rule(ValidityRule::physical());
    if let Some(mu) = mu {
        plant.settings.validity = plant.settings.validity.friction(mu);
    }
    start_grasp(&plant, &triangle([0.075, 0.080, 0.078]).unwrap()).unwrap()
}

#[test]
fn rolling_keeps_each_fingertip_normal_on_the_object() {
    let g0 = paper_grasp(None);
    let mut solver = Solver::new();
    let (g1, twist) = g0.step(&[0.01, -0.004, 0.002], &mut solver).unwrap();
    let r = 0.0105;
    let rolled = roll(&g0, &g1, r, &mut solver)
        .unwrap()
        .expect("the links turned");
    let (m0, m) = (g0.model(), rolled.grasp.model());
    assert_eq!(rolled.grasp.joint_angles(), g1.joint_angles());
    let same = |x: [f64; 3], y: [f64; 3]| x.iter().zip(&y).all(|(a, b)| (a - b).abs() < 1e-15);
    assert!(same(rolled.grasp.actuation(), g1.actuation()));
    let moved = rolled.grasp.contacts();
    #[allow(clippy::needless_range_loop)] // i is the finger and the contact
    for i in 0..3 {
        let j = m.finger_joints(i);
        let sum = |q: &[f64]| q[j.clone()].iter().sum::<f64>();
        let psi = |h: &underactuated_energy::HandModel| h.spec().fingers[i].contact_normal_angle;
        // The fingertip normal's angle in its plane turned with the object, not the link.
        let normal_turn = sum(g1.joint_angles()) + psi(m) - sum(g0.joint_angles()) - psi(m0);
        let object_turn = twist.rotation.dot(&m.fingers()[i].joint_axis());
        assert!((normal_turn - object_turn).abs() < 1e-12, "finger {i}");
        assert!((psi(m) - psi(m0) - rolled.turned[i]).abs() < 1e-15);
        // The contact moved along the arc: a chord of 2R·sin(Δψ/2).
        let chord = (moved[i] - g1.contacts()[i]).norm();
        let expected = 2.0 * r * (0.5 * rolled.turned[i].abs()).sin();
        assert!(
            (chord - expected).abs() < 1e-9,
            "finger {i}: {chord} vs {expected}"
        );
        assert!(rolled.turned[i].abs() > 1e-4, "finger {i} rolled");
    }
    // The object's normals are carried, not re-set from the fingertips.
    assert_eq!(
        rolled.grasp.contact_normals_in_frame(),
        g1.contact_normals_in_frame()
    );
    assert!(
        roll(&g1, &g1, r, &mut solver).unwrap().is_none(),
        "no turn, no roll"
    );
}

/// A grasp whose μ its start grasp just meets, and the first step of `step` that leaves a
/// cone from it.
fn at_the_cone(step: [f64; 3]) -> (Grasp, usize) {
    let loose = paper_grasp(None);
    let worst = loose
        .validity()
        .cone_angles
        .iter()
        .fold(0.0f64, |m, a| m.max(*a));
    let mut g = paper_grasp(Some((worst + 0.01).tan()));
    let mut solver = Solver::new();
    for _ in 0..200 {
        match g.step(&step, &mut solver) {
            Ok((next, _)) => g = next,
            Err(e) => return (g, cone_exit(&e).unwrap_or_else(|| panic!("{e}"))),
        }
    }
    panic!("never left the cone")
}

#[test]
fn a_step_past_the_cone_slips_at_most_the_bound_and_sticks() {
    let step = [0.002, -0.002, 0.0];
    let (g, contact) = at_the_cone(step);
    let mut solver = Solver::new();
    let bound = 0.002;
    let s = slip(&g, &step, contact, bound, &mut solver)
        .unwrap()
        .expect("slips and sticks");
    assert_eq!(s.contact, contact);
    assert!(s.distance > 0.0 && s.distance <= bound);
    assert_eq!(outside_cone(&s.grasp), None, "stuck inside the cones");
    let (t0, t1) = (g.triangle().sides(), s.grasp.triangle().sides());
    for k in 0..3 {
        assert!((t1[k] - t0[k]).abs() <= s.distance + 1e-12, "side {k}");
    }
    let a: [f64; 3] = std::array::from_fn(|i| g.actuation()[i] + step[i]);
    let got = s.grasp.actuation();
    assert!(
        (0..3).all(|i| (got[i] - a[i]).abs() < 1e-15),
        "at the step's actuation"
    );
    // A bound too small to reach back into the cone: no grasp, the object falls.
    assert!(
        slip(&g, &step, contact, 1e-7, &mut solver)
            .unwrap()
            .is_none()
    );
    assert!(slip(&g, &step, 3, bound, &mut solver).unwrap().is_none());
}
