//! Talking to the servo emulator (`model-o`): four virtual XM430-W350-R servos in memory, driven
//! over Dynamixel Protocol 2.0 exactly as a real bus on `/dev/ttyUSB0` would be — first raw
//! control-table items, then the Model O as a `pom_control::Hand`.
//!
//! ```sh
//! cargo run --release --example servo_emulator
//! ```
//!
//! For a real hand, build the bus on `model_o::SerialTransport` instead (see docs/model-o.md);
//! `dexmanip servo emulate` puts the same emulator on a pseudo-terminal for other programs.

use model_o::control_table::{self as ct, units};
use model_o::emulator::{Emulator, MemoryTransport};
use model_o::{Bus, ModelOParams};
use pom_control::Hand;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // IDs 1–3: the finger tendons; 4: ab/adduction. Each transaction advances virtual time by
    // one 30 Hz control period, so the servos move towards their goals as a real one would.
    let transport = MemoryTransport::new(Emulator::new(&[1, 2, 3, 4])).with_cycle_time(1.0 / 30.0);
    let mut bus = Bus::new(transport);

    for servo in bus.broadcast_ping()? {
        println!(
            "servo {}: model {} firmware {}",
            servo.id, servo.model, servo.firmware
        );
    }

    // Raw items: position mode, torque on, a goal, and the present position as it moves.
    bus.write_item(1, &ct::OPERATING_MODE, 3)?;
    bus.write_item(1, &ct::TORQUE_ENABLE, 1)?;
    let start = bus.read_item(1, &ct::PRESENT_POSITION)?;
    bus.write_item(1, &ct::GOAL_POSITION, start + 400)?;
    for _ in 0..5 {
        let p = bus.read_item(1, &ct::PRESENT_POSITION)?;
        println!(
            "servo 1 at {p} ticks ({:.3} rad), moving {}",
            units::ticks_to_rad(p),
            bus.read_item(1, &ct::MOVING)?
        );
    }
    bus.write_item(1, &ct::TORQUE_ENABLE, 0)?;

    // The Model O on the same bus: start-up (ping, position mode, limits, torque on), then the
    // steps Alg. 1 would command, each checked against the limits before anything is sent.
    let mut hand = ModelOParams::new()
        .finger_limits(0.0, 2.5, 0.05)
        .connect(bus)?;
    let mut a = [0.0; 3];
    hand.read_actuators(&mut a)?;
    println!("actuators at {a:.3?} rad");
    for _ in 0..10 {
        hand.execute(&[0.04, 0.02, 0.03])?;
        hand.read_actuators(&mut a)?;
    }
    println!("after 10 steps: {a:.3?} rad");
    let refused = hand.execute(&[0.5, 0.0, 0.0]);
    println!("a 0.5 rad step is refused: {}", refused.is_err());
    let stats = hand.stats();
    println!(
        "{} cycles, {} retries, {} recoveries",
        stats.cycles, stats.retries, stats.recoveries
    );
    hand.shutdown()?;
    Ok(())
}
