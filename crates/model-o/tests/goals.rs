//! How `ModelOHand` forms its goals, against the emulator's compliant position controller
//! (`emulator::Compliance`) under a tendon load: a zero step holds a loaded shaft (present +
//! step, the old rule, lets it drift), steps land where their sum says, a stalled tendon's goal
//! stays within its bound, the goal is present + step again after every event that makes the
//! last goal stale, and the limits refuse what they refused.
#![cfg(feature = "hand")]

use std::time::Instant;

use model_o::control_table as ct;
use model_o::emulator::{Compliance, Emulator, Load, LoadDirection, MemoryTransport};
use model_o::{Bus, Calibration, Error, ModelOHand, ModelOParams, Transport};
use pom_control::Hand;

const TICK: f64 = ct::units::RAD_PER_TICK;

/// The XM430-W350's controller stiffness at the default P gain 800, A per tick.
fn k_c() -> f64 {
    Compliance::xm430_w350().stiffness(800)
}

/// Four emulated servos, the tendons compliant, tendon 1 (ID 1) under `load`; 10 ms of servo
/// time per transaction.
fn emulator(load: Load) -> Emulator {
    let mut emu = Emulator::new(&[1, 2, 3, 4]);
    for id in 1..=3 {
        emu.servo_mut(id)
            .unwrap()
            .set_compliance(Some(Compliance::xm430_w350()));
    }
    emu.servo_mut(1).unwrap().set_load(Some(load));
    emu
}

/// A spring met at 2100 ticks towards closing, 0.002 A per tick (k_L / (k_c + k_L) = 0.11: a
/// shaft 200 ticks into it sits 22 ticks short of its set point).
fn spring() -> Load {
    Load::new(2100.0, 0.002, LoadDirection::Increasing).unwrap()
}

fn connect<T: Transport>(params: ModelOParams, transport: T) -> ModelOHand<T> {
    params.connect(Bus::new(transport)).unwrap()
}

fn emu<T: Transport + AsEmu>(hand: &ModelOHand<T>) -> &Emulator {
    hand.bus().transport().emu()
}

fn settle<T: Transport + AsEmu>(hand: &mut ModelOHand<T>, seconds: f64) {
    hand.bus_mut().transport_mut().emu_mut().advance(seconds);
}

/// Tendon 1's shaft, ticks (fractional).
fn shaft<T: Transport + AsEmu>(hand: &ModelOHand<T>) -> f64 {
    emu(hand).servo(1).unwrap().position()
}

/// Servo `id`'s Goal Position register, ticks.
fn goal_register<T: Transport + AsEmu>(hand: &ModelOHand<T>, id: u8) -> i64 {
    emu(hand).servo(id).unwrap().get(&ct::GOAL_POSITION)
}

/// Reads, executes `step`, lets the servos settle; returns the positions read before the step.
fn cycle<T: Transport + AsEmu>(hand: &mut ModelOHand<T>, step: [f64; 3]) -> [f64; 3] {
    let mut a = [0.0; 3];
    hand.read_actuators(&mut a).unwrap();
    hand.execute(&step).unwrap();
    settle(hand, 0.5);
    a
}

/// The emulator behind a transport.
trait AsEmu {
    fn emu(&self) -> &Emulator;
    fn emu_mut(&mut self) -> &mut Emulator;
}

impl AsEmu for MemoryTransport {
    fn emu(&self) -> &Emulator {
        self.emulator()
    }
    fn emu_mut(&mut self) -> &mut Emulator {
        self.emulator_mut()
    }
}

fn memory(emu: Emulator) -> MemoryTransport {
    MemoryTransport::new(emu).with_cycle_time(0.01)
}

#[test]
fn zero_steps_hold_a_loaded_shaft_where_present_plus_step_lets_it_drift() {
    // Current-based position mode well above the load's current, and position mode.
    for mode in [Some(1.0), None] {
        let run = |lead: Option<f64>| {
            let mut params = ModelOParams::new().finger_limits(0.0, 1.5, 0.2);
            if let Some(g) = mode {
                params = params.current_based(g);
            }
            if let Some(l) = lead {
                params = params.max_goal_lead(l);
            }
            let mut hand = connect(params, memory(emulator(spring())));
            // Close 0.4 rad (260 ticks: the set point 208 ticks into the spring).
            cycle(&mut hand, [0.2, 0.0, 0.0]);
            cycle(&mut hand, [0.2, 0.0, 0.0]);
            let before = shaft(&hand);
            let mut after_one = before;
            for k in 0..20 {
                cycle(&mut hand, [0.0; 3]);
                if k == 0 {
                    after_one = shaft(&hand);
                }
            }
            (before, after_one, shaft(&hand), hand)
        };
        // Goals tracked: the shaft does not move at all.
        let (before, _, after, hand) = run(None);
        assert!(before > 2250.0, "{mode:?}: loaded, {before}");
        assert!(
            (after - before).abs() < 1e-9,
            "{mode:?}: held {before} → {after}"
        );
        assert_eq!(hand.stats().bounded, 0, "{mode:?}");
        assert!(hand.last_goals()[0].is_some());
        // The old rule (goal = present + step, a lead bound of 0): each zero step gives the
        // deflection back, k_L·d / (k_c + k_L) ticks, and the tendon unwinds.
        let (before, after_one, after, _) = run(Some(0.0));
        eprintln!(
            "{mode:?}: present + step lost {:.2} ticks in the first zero step, {:.1} in 20",
            before - after_one,
            before - after
        );
        // The new set point is the shaft as read: `before - 2100` ticks into the spring.
        let deflection = 0.002 * (before - 2100.0) / (k_c() + 0.002);
        assert!(
            (before - after_one - deflection).abs() < 1.0,
            "{mode:?}: lost {} ticks in one step, predicted {deflection}",
            before - after_one
        );
        assert!(
            before - after > 100.0,
            "{mode:?}: drifted {} ticks in 20 zero steps",
            before - after
        );
    }
}

#[test]
fn a_sequence_of_steps_lands_where_their_sum_says() {
    // A near-steady load: 0.3 A, changing by 2e-5 A per tick (a shaft 150 ticks further sits
    // 0.18 tick further short: under the tick the goals are rounded to).
    let steady = Load::new(-13000.0, 2e-5, LoadDirection::Increasing).unwrap();
    let steps = [0.1, 0.05, -0.08, 0.12, 0.0, -0.03, 0.07];
    let sum: f64 = steps.iter().sum();
    let run = |params: ModelOParams| {
        let mut hand = connect(
            params.finger_limits(-1.0, 1.5, 0.2).current_based(1.0),
            memory(emulator(steady)),
        );
        // The first goal after start-up is present + step (nothing is known): a zero step
        // gives the deflection back once; from there the goals are tracked.
        cycle(&mut hand, [0.0; 3]);
        let start = shaft(&hand);
        for s in steps {
            cycle(&mut hand, [s, 0.0, 0.0]);
        }
        (start, shaft(&hand), hand)
    };
    let (start, end, mut hand) = run(ModelOParams::new());
    let moved = end - start;
    assert!(
        (moved - sum / TICK).abs() <= 1.0,
        "moved {moved} ticks, the steps sum to {}",
        sum / TICK
    );
    // The hand reads it too (two readings rounded to whole ticks).
    let mut a = [0.0; 3];
    hand.read_actuators(&mut a).unwrap();
    assert!((a[0] - (end.round() - 2048.0) * TICK).abs() < 1e-12);
    // Present + step lands one deflection (0.3 A / k_c = 18.5 ticks) short per step.
    let (start, end, _) = run(ModelOParams::new().max_goal_lead(0.0));
    let short = sum / TICK - (end - start);
    eprintln!(
        "steps summing to {:.2} ticks: tracked goals moved {moved:.2}, present + step {:.2}",
        sum / TICK,
        end - start
    );
    assert!(
        short > 6.0 * 17.0,
        "present + step fell {short} ticks short over 7 steps"
    );
}

#[test]
fn a_stalled_tendons_goal_does_not_run_away() {
    // Current-based position mode at 0.269 A against the stiff spring: the shaft stalls at
    // 2100 + 0.269 / 0.002 = 2234.5 ticks.
    let goal_current = ct::units::current_to_ampere(100);
    let mut hand = connect(
        ModelOParams::new()
            .finger_limits(0.0, 2.5, 0.1)
            .current_based(goal_current),
        memory(emulator(spring())),
    );
    let lead = hand.goal_leads()[0];
    let expected = (goal_current / k_c() + 1.0) * TICK;
    assert!((lead - expected).abs() < 1e-12, "{lead} vs {expected}");
    assert!(hand.goal_leads().iter().all(|&l| (l - lead).abs() < 1e-15));
    let stall = 2100.0 + goal_current / 0.002;
    // Twenty steps of 0.1 rad (2 rad, 1304 ticks) asked into the object.
    for _ in 0..20 {
        let a = cycle(&mut hand, [0.1, 0.0, 0.0]);
        let present = a[0] / TICK + 2048.0;
        let goal = goal_register(&hand, 1) as f64;
        // |goal − present| ≤ step + bound (+ half a tick: the goal is rounded to ticks).
        assert!(
            goal - present <= (0.1 + lead) / TICK + 0.5,
            "goal {goal} ran {} ticks ahead of the shaft {present}",
            goal - present
        );
    }
    assert!((shaft(&hand) - stall).abs() < 1e-6, "{}", shaft(&hand));
    assert!(hand.stats().bounded >= 10, "{:?}", hand.stats());
    let currents = hand.present_currents().unwrap();
    assert!(
        (currents[0] - goal_current).abs() < 1e-12,
        "pressing: {currents:?}"
    );
    // The goal was last + step cut to the bound: the grip holds at a zero step.
    cycle(&mut hand, [0.0; 3]);
    assert!((shaft(&hand) - stall).abs() < 1e-6);
    let goal = goal_register(&hand, 1);
    // The object goes: the finger closes to the goal — at most the bound past the stall (the
    // last step was 0), not the 2 rad the steps asked for.
    hand.bus_mut()
        .transport_mut()
        .emulator_mut()
        .servo_mut(1)
        .unwrap()
        .set_load(None);
    settle(&mut hand, 1.0);
    assert!((shaft(&hand) - goal as f64).abs() < 1e-9);
    // (+ one tick: the present position is read, and the goal sent, in whole ticks.)
    assert!(
        shaft(&hand) - stall <= lead / TICK + 1.0,
        "jumped {} ticks",
        shaft(&hand) - stall
    );
}

/// A wire whose next `fail` Sync Writes of Goal Position fail to be sent.
struct FailingWrites {
    inner: MemoryTransport,
    fail: usize,
}

impl Transport for FailingWrites {
    fn send(&mut self, packet: &[u8]) -> model_o::Result<()> {
        // FF FF FD 00 | ID | LEN_L LEN_H | INST | address (a sync instruction's first)
        let sync_goal = packet.get(7) == Some(&model_o::instruction::code::SYNC_WRITE)
            && packet.get(8..10) == Some(&ct::GOAL_POSITION.address.to_le_bytes()[..]);
        if sync_goal && self.fail > 0 {
            self.fail -= 1;
            return Err(Error::Timeout {
                id: model_o::BROADCAST_ID,
                timeout_us: 0,
                received: 0,
            });
        }
        self.inner.send(packet)
    }
    fn receive(&mut self, buf: &mut [u8], deadline: Instant) -> model_o::Result<usize> {
        self.inner.receive(buf, deadline)
    }
    fn reply_timeout(&self, reply_bytes: usize) -> std::time::Duration {
        self.inner.reply_timeout(reply_bytes)
    }
}

impl AsEmu for FailingWrites {
    fn emu(&self) -> &Emulator {
        self.inner.emulator()
    }
    fn emu_mut(&mut self) -> &mut Emulator {
        self.inner.emulator_mut()
    }
}

/// Executes a step of 0.05 rad on tendon 1 and says whether its goal was present + step (else
/// it must be last + step); the two differ by the deflection, which must be visible.
fn from_present<T: Transport + AsEmu>(hand: &mut ModelOHand<T>) -> bool {
    let cal = Calibration::default();
    let last = hand.last_goals()[0];
    let a = cycle(hand, [0.05, 0.0, 0.0]);
    let goal = goal_register(hand, 1);
    let present_plus = cal.servos[0].to_ticks(a[0] + 0.05);
    match last {
        None => goal == present_plus,
        Some(g) => {
            let tracked = cal.servos[0].to_ticks(g + 0.05);
            assert!(tracked - present_plus >= 10, "a visible deflection");
            assert_eq!(goal, tracked);
            false
        }
    }
}

#[test]
fn after_each_fall_back_event_the_goal_is_present_plus_step() {
    let goal_current = 1.0;
    let params = || {
        ModelOParams::new()
            .finger_limits(0.0, 1.5, 0.2)
            .current_based(goal_current)
    };
    let transport = FailingWrites {
        inner: memory(emulator(spring())),
        fail: 0,
    };
    let mut hand = connect(params(), transport);
    // Start-up: nothing known.
    assert_eq!(hand.last_goals(), [None; 3]);
    assert!(from_present(&mut hand), "after start-up");
    // Into the spring, goals tracked.
    cycle(&mut hand, [0.2, 0.0, 0.0]);
    cycle(&mut hand, [0.2, 0.0, 0.0]);
    assert!(!from_present(&mut hand), "tracked");

    // A failed write: the goals may or may not have arrived.
    hand.bus_mut().transport_mut().fail = 1;
    let mut a = [0.0; 3];
    hand.read_actuators(&mut a).unwrap();
    assert!(hand.execute(&[0.0; 3]).unwrap_err().is_communication());
    assert_eq!(hand.last_goals(), [None; 3]);
    assert!(from_present(&mut hand), "after a failed write");
    assert!(!from_present(&mut hand), "tracked again");

    // A recovery (overload: reboot, goal = present, torque on), for that servo only.
    hand.bus_mut()
        .transport_mut()
        .emu_mut()
        .servo_mut(1)
        .unwrap()
        .trip(ct::hardware_error::OVERLOAD);
    hand.read_actuators(&mut a).unwrap();
    assert_eq!(hand.stats().recoveries, 1);
    let last = hand.last_goals();
    assert!(
        last[0].is_none() && last[1].is_some() && last[2].is_some(),
        "{last:?}"
    );
    assert!(from_present(&mut hand), "after a recovery");
    assert!(!from_present(&mut hand), "tracked again");

    // A contact change or regrasp re-bases the tendons: the runner says so.
    hand.forget_goals();
    assert!(from_present(&mut hand), "after forget_goals");

    // Torque off: shut down, nothing more is sent.
    hand.shutdown().unwrap();
    assert_eq!(hand.last_goals(), [None; 3]);
    assert_eq!(hand.execute(&[0.0; 3]), Err(Error::ShutDown));
}

#[test]
fn an_alert_reported_unrecovered_forgets_the_goals() {
    let mut hand = connect(
        ModelOParams::new()
            .finger_limits(0.0, 1.5, 0.2)
            .current_based(1.0)
            .max_recoveries(1),
        memory(emulator(spring())),
    );
    let trip = |hand: &mut ModelOHand<MemoryTransport>| {
        hand.bus_mut()
            .transport_mut()
            .emulator_mut()
            .servo_mut(1)
            .unwrap()
            .trip(ct::hardware_error::OVERLOAD);
    };
    cycle(&mut hand, [0.2, 0.0, 0.0]);
    // One recovery allowed; a second alert with no clean read between is reported.
    trip(&mut hand);
    cycle(&mut hand, [0.1, 0.0, 0.0]);
    assert_eq!(hand.stats().recoveries, 1);
    assert!(hand.last_goals().iter().all(Option::is_some));
    trip(&mut hand);
    let mut a = [0.0; 3];
    assert!(matches!(
        hand.read_actuators(&mut a),
        Err(Error::HardwareAlert { id: 1, .. })
    ));
    assert_eq!(hand.last_goals(), [None; 3]);
    // The user deals with it; the next read recovers the servo, and steps start from present.
    hand.clear_faults();
    assert!(from_present(&mut hand), "after the alert");
}

#[test]
fn limits_refuse_what_they_refused_and_no_goal_leaves_them() {
    let max = 0.4;
    let mut hand = connect(
        ModelOParams::new()
            .finger_limits(0.0, max, 0.2)
            .current_based(1.0),
        memory(emulator(spring())),
    );
    cycle(&mut hand, [0.2, 0.0, 0.0]);
    cycle(&mut hand, [0.2, 0.0, 0.0]);
    let cal = Calibration::default();
    let mut a = [0.0; 3];
    hand.read_actuators(&mut a).unwrap();
    let last = hand.last_goals()[0].unwrap();
    assert!(
        last - a[0] > 10.0 * TICK,
        "deflected: goal {last}, shaft {}",
        a[0]
    );
    let sent = hand.bus().stats().sent;
    // A step beyond max_step, a NaN, a target beyond max (checked from the present position, as
    // before), a target below min: refused, nothing sent, nothing forgotten.
    assert_eq!(
        hand.execute(&[0.25, 0.0, 0.0]),
        Err(Error::ActuatorLimit {
            actuator: 0,
            what: "step",
            value: 0.25,
            min: -0.2,
            max: 0.2
        })
    );
    assert!(matches!(
        hand.execute(&[f64::NAN, 0.0, 0.0]),
        Err(Error::ActuatorLimit {
            actuator: 0,
            what: "step",
            ..
        })
    ));
    let over = (max - a[0]) + 0.01;
    assert_eq!(
        hand.execute(&[over, 0.0, 0.0]),
        Err(Error::ActuatorLimit {
            actuator: 0,
            what: "position",
            value: a[0] + over,
            min: 0.0,
            max
        })
    );
    assert_eq!(
        hand.execute(&[0.0, -0.05, 0.0]),
        Err(Error::ActuatorLimit {
            actuator: 1,
            what: "position",
            value: a[1] - 0.05,
            min: 0.0,
            max
        })
    );
    assert_eq!(hand.bus().stats().sent, sent, "nothing was sent");
    assert_eq!(hand.last_goals()[0], Some(last));
    // The step the controller allows up to max (present + step = max): last + step would be
    // beyond max, and the goal is max itself.
    let up = hand.limits()[0].clamp_step(a[0], 0.2);
    hand.execute(&[up, 0.0, 0.0]).unwrap();
    assert_eq!(goal_register(&hand, 1), cal.servos[0].to_ticks(max));
    assert_eq!(hand.last_goals()[0], Some(max));
    settle(&mut hand, 0.5);
    // Zero steps at max keep the goal at max.
    for _ in 0..5 {
        cycle(&mut hand, [0.0; 3]);
        assert_eq!(goal_register(&hand, 1), cal.servos[0].to_ticks(max));
    }
    let (lo, hi) = emu(&hand).servo(1).unwrap().goal_range().unwrap();
    assert!(
        lo >= cal.servos[0].to_ticks(0.0) && hi <= cal.servos[0].to_ticks(max),
        "{lo}..{hi}"
    );
    // The cap is checked at start-up.
    for bad in [-0.1, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            ModelOParams::new()
                .max_goal_lead(bad)
                .connect(Bus::new(memory(Emulator::new(&[1, 2, 3, 4])))),
            Err(Error::InvalidConfig {
                name: "max goal lead",
                ..
            })
        ));
    }
}

#[test]
fn the_lead_bounds_are_the_documented_ones() {
    let lead = |params: ModelOParams| {
        connect(params, memory(Emulator::new(&[1, 2, 3, 4]))).goal_leads()[0]
    };
    // README: 0.030 rad at 0.3 A, 0.096 rad at 1 A, 0.219 rad in position mode (P gain 800).
    for (params, rad) in [
        (ModelOParams::new().current_based(0.3), 0.030),
        (ModelOParams::new().current_based(1.0), 0.096),
        (ModelOParams::new(), 0.219),
    ] {
        let l = lead(params);
        assert!((l - rad).abs() < 5e-4, "{l} vs {rad}");
    }
    assert_eq!(
        lead(ModelOParams::new().max_goal_lead(0.01)).to_bits(),
        0.01f64.to_bits()
    );
    // A stiffer controller deflects less; a P gain of 0 holds nothing: present + step.
    let mut emu = Emulator::new(&[1, 2, 3, 4]);
    emu.servo_mut(1)
        .unwrap()
        .set_item(&ct::POSITION_P_GAIN, 1600);
    emu.servo_mut(2).unwrap().set_item(&ct::POSITION_P_GAIN, 0);
    let leads = connect(ModelOParams::new(), memory(emu)).goal_leads();
    assert!(
        (leads[0] - (leads[2] - TICK) / 2.0 - TICK).abs() < 1e-12,
        "{leads:?}"
    );
    assert_eq!(leads[1].to_bits(), 0.0f64.to_bits());
}
