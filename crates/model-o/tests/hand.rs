//! `ModelOHand` start-up checks, current-based position mode and release, over the in-memory
//! emulator.
#![cfg(feature = "hand")]

use std::time::Duration;

use model_o::control_table as ct;
use model_o::emulator::{Emulator, Load, LoadDirection, MemoryTransport};
use model_o::{Bus, Calibration, Error, ModelOParams, PositionLimits};
use pom_control::Hand;

/// 10 ms of servo time per transaction, so the shafts move while the hand polls.
fn transport(emu: Emulator) -> MemoryTransport {
    MemoryTransport::new(emu).with_cycle_time(0.01)
}

fn amperes(raw: i64) -> f64 {
    ct::units::current_to_ampere(raw)
}

/// Bit patterns, for asserting values that must come out exactly (the same raw units converted
/// by the same expression).
fn bits<const N: usize>(x: [f64; N]) -> [u64; N] {
    x.map(f64::to_bits)
}

#[test]
fn current_based_mode_stalls_a_tendon_on_its_load() {
    // Tendon 3 turns the other way: its load is met towards decreasing ticks.
    let calibration = Calibration::parse("1 2048 1\n2 2048 1\n3 2048 -1\n4 2048 1\n").unwrap();
    let mut emu = Emulator::new(&[1, 2, 3, 4]);
    let spring = |contact, direction| Some(Load::new(contact, 0.002, direction).unwrap());
    emu.servo_mut(1)
        .unwrap()
        .set_load(spring(2100.0, LoadDirection::Increasing));
    emu.servo_mut(3)
        .unwrap()
        .set_load(spring(1996.0, LoadDirection::Decreasing));
    let goal_current = amperes(100); // 0.269 A: stalls 134.5 ticks past the contact
    let mut hand = ModelOParams::new()
        .calibration(calibration)
        .finger_limits(0.0, 1.0, 0.5)
        .current_based(goal_current)
        .connect(Bus::new(transport(emu)))
        .unwrap();
    assert_eq!(hand.goal_current(), Some(goal_current));
    {
        let emu = hand.bus().transport().emulator();
        let modes: Vec<i64> = (1..=4)
            .map(|id| emu.servo(id).unwrap().get(&ct::OPERATING_MODE))
            .collect();
        assert_eq!(modes, [5, 5, 5, 3]);
        assert_eq!(emu.servo(2).unwrap().get(&ct::GOAL_CURRENT), 100);
        assert_eq!(emu.servo(4).unwrap().get(&ct::GOAL_CURRENT), 0);
    }
    let mut a = [0.0; 3];
    // Close every tendon by 0.4 rad (260 ticks) in two steps, each given time to settle.
    for _ in 0..2 {
        hand.read_actuators(&mut a).unwrap();
        hand.execute(&[0.2, 0.2, 0.2]).unwrap();
        hand.bus_mut().transport_mut().emulator_mut().advance(1.0);
    }
    hand.read_actuators(&mut a).unwrap();
    let emu = hand.bus().transport().emulator();
    assert!((emu.servo(1).unwrap().position() - 2234.5).abs() < 1e-9);
    assert!((emu.servo(3).unwrap().position() - 1861.5).abs() < 1e-9);
    // The free tendon lands where the steps' sum says: 0.4 rad = 260.76 ticks, so 2309. (When
    // each goal was present + step it was 2308: 130 ticks read after the first step, + 130.38.)
    assert_eq!(emu.servo(2).unwrap().get(&ct::PRESENT_POSITION), 2309);
    // The stall, in actuator radians: 186.5 ticks past zero.
    assert!((a[0] - 186.5 * ct::units::RAD_PER_TICK).abs() < ct::units::RAD_PER_TICK);
    let currents = hand.present_currents().unwrap();
    // Both loaded tendons pull towards closing (positive); the free one carries none.
    assert_eq!(bits(currents), bits([amperes(100), 0.0, amperes(100)]));

    // A lower goal current: the springs push the shafts back to the new stall.
    hand.set_goal_current(amperes(50)).unwrap();
    hand.bus_mut().transport_mut().emulator_mut().advance(1.0);
    assert_eq!(
        bits(hand.present_currents().unwrap()),
        bits([amperes(50), 0.0, amperes(50)])
    );
    // The checks: above the Current Limit (1193 units), negative, NaN; nothing changes.
    let sent = hand.bus().stats().sent;
    assert_eq!(
        hand.set_goal_current(3.3),
        Err(Error::GoalCurrent {
            id: 1,
            goal: 3.3,
            limit: amperes(1193)
        })
    );
    for bad in [-0.1, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            hand.set_goal_current(bad),
            Err(Error::InvalidConfig {
                name: "goal current",
                ..
            })
        ));
    }
    assert_eq!(hand.bus().stats().sent, sent, "nothing was sent");
    assert_eq!(hand.goal_current(), Some(amperes(50)));
}

#[test]
fn goal_current_is_checked_against_each_servos_current_limit() {
    let mut emu = Emulator::new(&[1, 2, 3, 4]);
    emu.servo_mut(2).unwrap().set_item(&ct::CURRENT_LIMIT, 100);
    // The ab/adduction servo stays in mode 3: its Current Limit does not matter.
    emu.servo_mut(4).unwrap().set_item(&ct::CURRENT_LIMIT, 10);
    let params = ModelOParams::new().current_based(0.5);
    assert_eq!(
        params
            .clone()
            .connect(Bus::new(transport(emu.clone())))
            .unwrap_err(),
        Error::GoalCurrent {
            id: 2,
            goal: 0.5,
            limit: amperes(100)
        }
    );
    let mut hand = ModelOParams::new()
        .current_based(0.2)
        .connect(Bus::new(transport(emu.clone())))
        .unwrap();
    assert!(matches!(
        hand.set_goal_current(0.3),
        Err(Error::GoalCurrent { id: 2, .. })
    ));
    hand.set_goal_current(0.269).unwrap();
    for bad in [-1.0, f64::NAN] {
        assert!(matches!(
            ModelOParams::new()
                .current_based(bad)
                .connect(Bus::new(transport(emu.clone()))),
            Err(Error::InvalidConfig {
                name: "goal current",
                ..
            })
        ));
    }
    // A position-mode hand has no goal current to set.
    let mut hand = ModelOParams::new()
        .connect(Bus::new(transport(emu)))
        .unwrap();
    assert_eq!(hand.goal_current(), None);
    assert!(matches!(
        hand.set_goal_current(0.1),
        Err(Error::InvalidConfig {
            name: "goal current",
            ..
        })
    ));
}

#[test]
fn position_limits_are_written_or_checked() {
    // Finger limits 0..=1 rad at zero 2048: the tendons need 2048..=2700 ticks.
    let params = ModelOParams::new().finger_limits(0.0, 1.0, 0.1);
    let limits_of = |emu: &Emulator, id| {
        let s = emu.servo(id).unwrap();
        (
            s.get(&ct::MIN_POSITION_LIMIT),
            s.get(&ct::MAX_POSITION_LIMIT),
        )
    };
    let hand = params
        .clone()
        .connect(Bus::new(transport(Emulator::new(&[1, 2, 3, 4]))))
        .unwrap();
    assert_eq!(
        limits_of(hand.bus().transport().emulator(), 1),
        (2048, 2700)
    );
    assert_eq!(
        limits_of(hand.bus().transport().emulator(), 4),
        (2048, 2048)
    );

    let checked = params.clone().position_limits(PositionLimits::Check);
    let hand = checked
        .clone()
        .connect(Bus::new(transport(Emulator::new(&[1, 2, 3, 4]))))
        .unwrap();
    assert_eq!(
        limits_of(hand.bus().transport().emulator(), 1),
        (0, 4095),
        "left alone"
    );
    assert_eq!(hand.startup_status()[0].max_position, 4095);

    let mut emu = Emulator::new(&[1, 2, 3, 4]);
    emu.servo_mut(2)
        .unwrap()
        .set_item(&ct::MAX_POSITION_LIMIT, 2500);
    assert_eq!(
        checked.connect(Bus::new(transport(emu))).unwrap_err(),
        Error::PositionLimits {
            id: 2,
            needed_min: 2048,
            needed_max: 2700,
            allowed_min: 0,
            allowed_max: 2500
        }
    );
}

#[test]
fn hot_underpowered_or_faulted_servos_are_refused() {
    let with = |f: &dyn Fn(&mut Emulator)| {
        let mut emu = Emulator::new(&[1, 2, 3, 4]);
        f(&mut emu);
        Bus::new(transport(emu))
    };
    let hot = |e: &mut Emulator| {
        e.servo_mut(4)
            .unwrap()
            .set_item(&ct::PRESENT_TEMPERATURE, 76)
    };
    assert!(ModelOParams::new().connect(with(&hot)).is_ok());
    assert_eq!(
        ModelOParams::new()
            .temperature_margin(5.0)
            .connect(with(&hot))
            .unwrap_err(),
        Error::Overheated {
            id: 4,
            temperature: 76.0,
            limit: 80.0,
            margin: 5.0
        }
    );
    let low = |e: &mut Emulator| {
        e.servo_mut(3)
            .unwrap()
            .set_item(&ct::PRESENT_INPUT_VOLTAGE, 90)
    };
    assert!(matches!(
        ModelOParams::new().connect(with(&low)),
        Err(Error::Voltage { id: 3, .. })
    ));
    let faulted = |e: &mut Emulator| {
        e.servo_mut(1)
            .unwrap()
            .trip(ct::hardware_error::ELECTRICAL_SHOCK)
    };
    assert_eq!(
        ModelOParams::new().connect(with(&faulted)).unwrap_err(),
        Error::HardwareAlert {
            id: 1,
            hardware_error: ct::hardware_error::ELECTRICAL_SHOCK
        }
    );
    assert!(matches!(
        ModelOParams::new()
            .temperature_margin(-1.0)
            .connect(with(&|_| {})),
        Err(Error::InvalidConfig {
            name: "temperature margin",
            ..
        })
    ));
    // The checks alone, without touching the servos.
    let mut bus = with(&hot);
    let report = ModelOParams::new().preflight(&mut bus).unwrap();
    assert_eq!(
        bits(report.map(|s| s.temperature)),
        bits([30.0, 30.0, 30.0, 76.0])
    );
    let emu = bus.transport().emulator();
    assert_eq!(emu.servo(1).unwrap().get(&ct::RETURN_DELAY_TIME), 250);
}

#[test]
fn release_opens_within_the_limits_then_switches_torque_off() {
    let mut wire = transport(Emulator::new(&[1, 2, 3, 4]));
    {
        let mut hand = ModelOParams::new()
            .finger_limits(0.2, 1.0, 0.3)
            .connect(Bus::new(&mut wire))
            .unwrap();
        let mut a = [0.0; 3];
        for _ in 0..3 {
            hand.read_actuators(&mut a).unwrap();
            let step = a.map(|x| (0.8 - x).clamp(-0.3, 0.3));
            hand.execute(&step).unwrap();
        }
        // A NaN angle is refused before anything is sent; the hand keeps holding.
        let sent = hand.bus().stats().sent;
        assert!(matches!(
            hand.release([0.0, f64::NAN, 0.0], Duration::from_secs(1)),
            Err(Error::ActuatorLimit { actuator: 1, .. })
        ));
        assert_eq!(hand.bus().stats().sent, sent);

        // Asked to open past the limits: clamped to them.
        let r = hand
            .release([0.0, 0.5, 9.0], Duration::from_secs(5))
            .unwrap();
        assert!(r.reached, "{r:?}");
        assert_eq!(bits(r.target), bits([0.2, 0.5, 1.0]));
        for i in 0..3 {
            assert!((r.positions[i] - r.target[i]).abs() <= 0.05, "{r:?}");
        }
        let emu = hand.bus().transport().emulator();
        assert!(emu.servos().iter().all(|s| s.get(&ct::TORQUE_ENABLE) == 0));
        let (lo, hi) = emu.servo(3).unwrap().goal_range().unwrap();
        assert!(lo >= 2048 + 130 && hi <= 2048 + 652, "{lo}..{hi}");
        assert_eq!(hand.execute(&[0.0; 3]), Err(Error::ShutDown));
        assert_eq!(hand.release([0.2; 3], Duration::ZERO), Err(Error::ShutDown));
        assert_eq!(hand.set_goal_current(0.1), Err(Error::ShutDown));
        // Someone switches torque back on by hand: dropping the hand must not write again.
        hand.bus_mut()
            .transport_mut()
            .emulator_mut()
            .servo_mut(1)
            .unwrap()
            .set_item(&ct::TORQUE_ENABLE, 1);
    }
    assert_eq!(
        wire.emulator().servo(1).unwrap().get(&ct::TORQUE_ENABLE),
        1,
        "drop wrote after release"
    );
}

#[test]
fn release_that_times_out_still_switches_torque_off() {
    // Profile Velocity 1 (0.229 rpm, 15.6 ticks/s): 0.8 rad (521 ticks) takes half a minute.
    let mut hand = ModelOParams::new()
        .finger_limits(0.0, 1.0, 0.3)
        .profile_velocity(1)
        .connect(Bus::new(transport(Emulator::new(&[1, 2, 3, 4]))))
        .unwrap();
    let emu = hand.bus_mut().transport_mut().emulator_mut();
    for id in 1..=4 {
        emu.servo_mut(id).unwrap().set_position(2048.0 + 521.0);
    }
    let r = hand.release([0.0; 3], Duration::from_millis(50)).unwrap();
    assert!(!r.reached, "{r:?}");
    assert!(r.elapsed >= Duration::from_millis(50));
    assert!(r.positions.iter().all(|&p| p > 0.5), "{r:?}");
    let emu = hand.bus().transport().emulator();
    assert!(emu.servos().iter().all(|s| s.get(&ct::TORQUE_ENABLE) == 0));
}

/// A wire that loses the next `count` instruction packets with instruction `code` (and, when
/// given, starting address): the servos never see them, so a read gets no reply and a Sync
/// Write is silently not applied — what a noisy bus does to one transaction.
struct Losing<T> {
    inner: T,
    code: u8,
    address: Option<u16>,
    count: usize,
    lost: usize,
}

impl<T> Losing<T> {
    fn new(inner: T, code: u8, address: Option<u16>, count: usize) -> Self {
        Self {
            inner,
            code,
            address,
            count,
            lost: 0,
        }
    }
}

impl<T: model_o::Transport> model_o::Transport for Losing<T> {
    fn send(&mut self, packet: &[u8]) -> model_o::Result<()> {
        // FF FF FD 00 | ID | LEN_L LEN_H | INST | parameters (a sync instruction's address first)
        let address = packet.get(8..10).map(|a| u16::from_le_bytes([a[0], a[1]]));
        if self.count > 0
            && packet.get(7) == Some(&self.code)
            && (self.address.is_none() || self.address == address)
        {
            self.count -= 1;
            self.lost += 1;
            return self.inner.send(&[]);
        }
        self.inner.send(packet)
    }
    fn receive(&mut self, buf: &mut [u8], deadline: std::time::Instant) -> model_o::Result<usize> {
        self.inner.receive(buf, deadline)
    }
    fn reply_timeout(&self, reply_bytes: usize) -> Duration {
        self.inner.reply_timeout(reply_bytes)
    }
}

use model_o::instruction::code;

#[test]
fn release_sends_its_goals_again_until_the_hand_is_open() {
    // The first three Sync Writes of Goal Position after the set-up are lost on the wire.
    let mut hand = ModelOParams::new()
        .finger_limits(0.0, 1.0, 0.3)
        .connect(Bus::new(Losing::new(
            transport(Emulator::new(&[1, 2, 3, 4])),
            code::SYNC_WRITE,
            Some(ct::GOAL_POSITION.address),
            0,
        )))
        .unwrap();
    let mut a = [0.0; 3];
    for _ in 0..100 {
        hand.read_actuators(&mut a).unwrap();
        if a.iter().all(|&x| x > 0.5) {
            break;
        }
        hand.execute(&a.map(|x| (0.6 - x).clamp(-0.3, 0.3)))
            .unwrap();
    }
    assert!(a.iter().all(|&x| x > 0.5), "closed first: {a:?}");
    hand.bus_mut().transport_mut().count = 3;
    let r = hand.release([0.0; 3], Duration::from_secs(5)).unwrap();
    assert_eq!(hand.bus().transport().lost, 3);
    assert!(r.reached, "{r:?}");
    assert!(r.sends >= 4, "the goals were sent again: {r:?}");
    assert!(r.positions.iter().all(|&p| p.abs() <= 0.05), "{r:?}");
    let emu = hand.bus().transport().inner.emulator();
    assert!(emu.servos().iter().all(|s| s.get(&ct::TORQUE_ENABLE) == 0));
}

#[test]
fn tendon_currents_are_retried_as_positions_are() {
    let mut hand = ModelOParams::new()
        .finger_limits(0.0, 1.0, 0.3)
        .current_based(0.5)
        .connect(Bus::new(Losing::new(
            transport(Emulator::new(&[1, 2, 3, 4])),
            code::FAST_SYNC_READ,
            Some(ct::PRESENT_CURRENT.address),
            2,
        )))
        .unwrap();
    let retries = hand.stats().retries;
    // Two lost reads, two retries (the default): the third read answers.
    let currents = hand.present_currents().unwrap();
    assert!(currents.iter().all(|c| c.is_finite()), "{currents:?}");
    assert_eq!(hand.bus().transport().lost, 2);
    assert_eq!(hand.stats().retries - retries, 2);
    // One more lost read than there are retries: the error is reported, no value.
    hand.bus_mut().transport_mut().count = 3;
    assert!(matches!(
        hand.present_currents(),
        Err(Error::Timeout { id: 1, .. })
    ));
}

#[test]
fn a_lost_goal_current_is_read_back_and_sent_again() {
    let mut hand = ModelOParams::new()
        .finger_limits(0.0, 1.0, 0.3)
        .current_based(0.15)
        .connect(Bus::new(Losing::new(
            transport(Emulator::new(&[1, 2, 3, 4])),
            code::SYNC_WRITE,
            Some(ct::GOAL_CURRENT.address),
            1,
        )))
        .unwrap();
    hand.set_goal_current(1.0).unwrap();
    assert_eq!(hand.bus().transport().lost, 1);
    let raw = (1.0 / ct::units::AMPERE_PER_UNIT).round() as i64;
    let emu = hand.bus().transport().inner.emulator();
    for id in 1..=3 {
        assert_eq!(
            emu.servo(id).unwrap().get(&ct::GOAL_CURRENT),
            raw,
            "servo {id}"
        );
    }
    // Every write lost: a typed error naming the servo and both values.
    hand.bus_mut().transport_mut().count = usize::MAX;
    assert_eq!(
        hand.set_goal_current(0.5),
        Err(Error::GoalNotTaken {
            id: 1,
            what: "Goal Current",
            sent: (0.5 / ct::units::AMPERE_PER_UNIT).round() as i64,
            held: raw,
        })
    );
}

#[test]
fn start_up_reads_are_retried() {
    // The first two Read instructions (the start-up status reads) get no reply.
    let hand = ModelOParams::new()
        .finger_limits(0.0, 1.0, 0.3)
        .connect(Bus::new(Losing::new(
            transport(Emulator::new(&[1, 2, 3, 4])),
            code::READ,
            None,
            2,
        )))
        .unwrap();
    assert_eq!(hand.bus().transport().lost, 2);
    assert_eq!(hand.startup_status().len(), 4);
}
