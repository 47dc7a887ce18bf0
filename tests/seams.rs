//! No panics at the seams (issue #16, item 6): random lengths and values, NaN and infinities
//! included, fed to every public entry point of every crate that takes a slice, bytes, text or a
//! user-built struct. Each must return a value or a typed error; proptest fails on a panic.
//! Where a call succeeds on bad-looking input, the answer is checked to be finite.

use std::cell::{Cell, RefCell};
use std::rc::Rc;
use std::sync::{Arc, OnceLock};

use grasp_frame::{ContactTriangle, GraspFrame, PomTransform, Twist, features};
use nalgebra::{Isometry3, Point3};
use pom_control::{
    ActuatorLimits, ControllerParams, Hand, Observation, PomController, Termination, Tracker,
    TransitionMap,
};
use proptest::prelude::*;
use underactuated_energy::{Grasp, GraspSettings, HandModel, SolveOptions, Solver};

/// Any f64, with the awkward ones over-represented.
fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => -1.0..1.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(0.0f64),
        1 => any::<f64>(),
    ]
}

fn vec_f64(max: usize) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(any_f64(), 0..max)
}

fn point() -> impl Strategy<Value = Point3<f64>> {
    (any_f64(), any_f64(), any_f64()).prop_map(|(x, y, z)| Point3::new(x, y, z))
}

fn model() -> &'static Arc<HandModel> {
    static M: OnceLock<Arc<HandModel>> = OnceLock::new();
    M.get_or_init(|| Arc::new(HandModel::model_o()))
}

fn grasp() -> &'static Grasp {
    static G: OnceLock<Grasp> = OnceLock::new();
    G.get_or_init(|| {
        let t = ContactTriangle::from_sides(0.073, 0.052, 0.073).expect("Table I object 4");
        Grasp::for_triangle(Arc::clone(model()), &t, GraspSettings::default()).expect("graspable")
    })
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn grasp_frame_takes_any_points_and_features(
        p in [point(), point(), point()],
        pom in point(),
        f in vec_f64(24),
        sides in [any_f64(), any_f64(), any_f64()],
    ) {
        if let Ok(g) = GraspFrame::from_contacts(p[0], p[1], p[2]) {
            prop_assert!(g.origin().coords.iter().all(|c| c.is_finite()));
            let _ = PomTransform::calc_trans(&g, &Isometry3::translation(pom.x, pom.y, pom.z));
        }
        if let Ok(t) = ContactTriangle::from_contacts(p[0], p[1], p[2]) {
            prop_assert!(t.virtual_radius().is_finite());
        }
        if let Ok(t) = ContactTriangle::from_sides(sides[0], sides[1], sides[2]) {
            prop_assert!(t.virtual_radius().is_finite());
        }
        if let Ok((g, twist, t)) = features::decode(&f) {
            prop_assert!(g.origin().coords.iter().all(|c| c.is_finite()));
            prop_assert!(twist.translation.iter().all(|c| c.is_finite()));
            prop_assert!(t.virtual_radius().is_finite());
        }
    }

    #[test]
    fn the_energy_model_takes_joint_vectors_of_any_length(
        q in vec_f64(10),
        a in [any_f64(), any_f64(), any_f64()],
        start in vec_f64(10),
    ) {
        let m = model();
        // Wrong lengths are typed errors, not index panics or wrong energies.
        match m.energy(&q) {
            Ok(e) => prop_assert!(q.len() == m.joint_count() && finite(&q) && !e.is_nan()),
            Err(_) => prop_assert!(q.len() != m.joint_count() || !finite(&q)),
        }
        match m.actuation_for(&q) {
            Ok(a) => prop_assert!(q.len() == m.joint_count() && finite(&q) && !a.iter().any(|v| v.is_nan())),
            Err(_) => prop_assert!(q.len() != m.joint_count() || !finite(&q)),
        }
        match m.energy_at(&q, &a) {
            Ok(_) => prop_assert_eq!(q.len(), m.joint_count()),
            Err(_) => prop_assert!(q.len() != m.joint_count() || !finite(&q)),
        }
        let f = &m.fingers()[0];
        match f.energy(&q) {
            Ok(e) => prop_assert!(q.len() == f.joint_count() && finite(&q) && !e.is_nan()),
            Err(_) => prop_assert!(q.len() != f.joint_count() || !finite(&q)),
        }
        prop_assert_eq!(f.actuation_for(&q).is_ok(), q.len() == f.joint_count() && finite(&q));
        prop_assert_eq!(f.elastic_tension(&q, a[0]).is_ok(), q.len() == f.joint_count() && finite(&q));
        let _ = Grasp::from_joint_angles(Arc::clone(m), &q, GraspSettings::default());
        if let Ok(eq) = underactuated_energy::solve(
            m,
            &grasp().triangle(),
            &a,
            &start,
            &SolveOptions::new(),
        ) {
            prop_assert!(finite(&eq.joint_angles) && eq.energy.is_finite());
        }
    }

    #[test]
    fn a_grasp_takes_any_step(d in [any_f64(), any_f64(), any_f64()], scale in -3.0..3.0f64) {
        let g = grasp();
        let before = g.actuation();
        let step = d.map(|v| v * 10f64.powf(scale));
        if let Ok((next, twist)) = g.step(&step, &mut Solver::new()) {
            prop_assert!(finite(&next.actuation()) && twist.translation.iter().all(|c| c.is_finite()));
        }
        prop_assert_eq!(g.actuation().map(f64::to_bits), before.map(f64::to_bits));
    }

    #[test]
    fn decoders_take_any_bytes(bytes in prop::collection::vec(any::<u8>(), 0..256), text in ".{0,200}") {
        let _ = underactuated_energy::Pairs::from_bytes(&bytes);
        let _ = forest::Forest::from_bytes(&bytes);
        let _ = pom_control::LearnedMap::from_bytes(&bytes);
        let _ = HandModel::from_json(&text);
        let _ = HandModel::from_json(&String::from_utf8_lossy(&bytes));
        let _ = model_o::Calibration::parse(&text);
        let mut decoder = model_o::Decoder::new();
        decoder.push(&bytes);
        while let Some(p) = decoder.next_packet() {
            if let Ok(p) = p {
                let _ = model_o::Instruction::parse(&p);
            }
        }
    }

    #[test]
    fn actuator_limits_take_any_numbers(min in any_f64(), max in any_f64(), step in any_f64(), p in any_f64(), s in any_f64()) {
        match ActuatorLimits::new(min, max, step) {
            Ok(l) => {
                let c = l.clamp_step(p, s);
                prop_assert!(c.is_finite());
                if p.is_finite() && l.contains(p) {
                    prop_assert!(l.contains(p + c) && c.abs() <= l.max_step() * (1.0 + 1e-12));
                }
            }
            Err(_) => prop_assert!(!(min.is_finite() && max.is_finite() && step.is_finite() && min < max && step > 0.0)),
        }
    }

    #[test]
    fn alg1_survives_a_users_hand_tracker_and_map_that_misbehave(
        positions in vec_f64(5),
        limits_len in 0usize..5,
        step in vec_f64(5),
        contacts in [point(), point(), point()],
        goal in point(),
    ) {
        let log = Rc::new(RefCell::new(Vec::new()));
        let hand = Wild {
            positions,
            limits: vec![ActuatorLimits::new(-1.0, 1.0, 0.1).expect("valid"); 3],
            shrink_to: limits_len,
            calls: Cell::new(0),
            sent: Rc::clone(&log),
        };
        let map = WildMap(step);
        let tracker = WildTracker(contacts);
        let Ok(mut c) = PomController::new(hand, tracker, map, ControllerParams::new().max_iterations(3)) else {
            return Ok(());
        };
        match c.reach(&goal, &mut ()) {
            Ok(o) => {
                prop_assert!(!o.error.is_nan());
                if let Termination::Reached = o.termination {
                    prop_assert!(o.error.is_finite());
                }
            }
            Err(_) => prop_assert!(!goal.coords.iter().all(|v| v.is_finite())),
        }
        // Whatever the hand, tracker and map said, every step sent was inside the limits.
        for s in log.borrow().iter() {
            prop_assert_eq!(s.len(), 3);
            prop_assert!(s.iter().all(|v| v.is_finite() && v.abs() <= 0.1 + 1e-12), "{s:?}");
        }
    }
}

#[derive(Debug, thiserror::Error)]
#[error("wild")]
struct WildError;

/// A hand that reports positions of any length and values, and whose limits shrink to
/// `shrink_to` after the controller was built (the first call of `limits`).
#[derive(Debug)]
struct Wild {
    positions: Vec<f64>,
    limits: Vec<ActuatorLimits>,
    shrink_to: usize,
    calls: Cell<usize>,
    sent: Rc<RefCell<Vec<Vec<f64>>>>,
}

impl Hand for Wild {
    type Error = WildError;
    fn limits(&self) -> &[ActuatorLimits] {
        self.calls.set(self.calls.get() + 1);
        if self.calls.get() == 1 {
            &self.limits
        } else {
            &self.limits[..self.shrink_to.min(3)]
        }
    }
    fn read_actuators(&mut self, out: &mut [f64]) -> Result<(), WildError> {
        for (o, p) in out
            .iter_mut()
            .zip(self.positions.iter().chain(std::iter::repeat(&0.0)))
        {
            *o = *p;
        }
        Ok(())
    }
    fn execute(&mut self, step: &[f64]) -> Result<(), WildError> {
        self.sent.borrow_mut().push(step.to_vec());
        Ok(())
    }
}

/// A map that answers with any values, of any length.
#[derive(Debug)]
struct WildMap(Vec<f64>);

impl TransitionMap for WildMap {
    type Error = WildError;
    fn actuators(&self) -> usize {
        3
    }
    fn actuation(
        &self,
        _: &GraspFrame,
        _: &Twist,
        _: &ContactTriangle,
        out: &mut [f64],
    ) -> Result<(), WildError> {
        if self.0.len() < out.len() {
            return Err(WildError);
        }
        out.copy_from_slice(&self.0[..out.len()]);
        Ok(())
    }
}

/// A tracker that sees any contacts, and the POM 5 cm above their centroid.
#[derive(Debug)]
struct WildTracker([Point3<f64>; 3]);

impl Tracker for WildTracker {
    type Error = WildError;
    fn observe(&mut self) -> Result<Observation, WildError> {
        let c = (self.0[0].coords + self.0[1].coords + self.0[2].coords) / 3.0;
        Ok(Observation {
            contacts: self.0,
            pom: Isometry3::translation(c.x, c.y, c.z) * Isometry3::translation(0.0, 0.0, 0.05),
        })
    }
}

#[test]
fn a_hand_whose_limits_shrink_is_stopped_before_a_step_goes_unclamped() {
    let sent = Rc::new(RefCell::new(Vec::new()));
    let hand = Wild {
        positions: vec![0.0; 3],
        limits: vec![ActuatorLimits::new(-1.0, 1.0, 0.1).expect("valid"); 3],
        shrink_to: 1,
        calls: Cell::new(0),
        sent: Rc::clone(&sent),
    };
    let p = [
        Point3::new(0.03, 0.0, 0.1),
        Point3::new(-0.02, 0.03, 0.1),
        Point3::new(-0.02, -0.03, 0.1),
    ];
    let mut c = PomController::new(
        hand,
        WildTracker(p),
        WildMap(vec![5.0; 3]),
        ControllerParams::new(),
    )
    .expect("three actuators at construction");
    let o = c
        .reach(&Point3::new(0.0, 0.0, 0.2), &mut ())
        .expect("finite goal");
    let Termination::HandFault(f) = &o.termination else {
        panic!("{o:?}")
    };
    assert!(matches!(
        f.downcast_ref::<pom_control::ControlError>(),
        Some(pom_control::ControlError::ActuatorCount {
            expected: 3,
            found: 1
        })
    ));
    assert!(sent.borrow().is_empty(), "nothing was sent");
}
