//! Start-up of the Model O for `dexmanip run`: the bus opened, the servos checked against the
//! calibration and the currents, and what the log's header says of them.

use model_o::{Bus, Calibration, ModelOParams, PositionLimits, Transport};
use pom_control::{ActuatorLimits, Failure};
use serde_json::json;

use crate::run::{Phase, RunError, StopFlag};

/// Opens the bus, checks the servos and starts the hand; the statuses as the log's start-up
/// event.
pub(super) fn start_hand<T: Transport>(
    port: &str,
    open: impl FnOnce() -> model_o::Result<T>,
    calibration: Calibration,
    limits: [ActuatorLimits; 3],
    currents: [f64; 2],
    abduction: f64,
    stop: &StopFlag,
) -> Result<(model_o::ModelOHand<T>, serde_json::Value), RunError> {
    let [form_current, run_current] = currents;
    let interrupted = || RunError::Interrupted {
        phase: Phase::StartUp,
    };
    let transport = open().map_err(|e| {
        if stop.requested() {
            interrupted()
        } else {
            RunError::hand(Phase::StartUp, "opening the port", OnPort::new(port, e))
        }
    })?;
    if stop.requested() {
        return Err(interrupted());
    }
    let bus = Bus::new(transport);
    let hand = ModelOParams::new()
        .calibration(calibration)
        .limits(limits)
        .position_limits(PositionLimits::Check)
        .current_based(form_current)
        .abduction(abduction)
        .connect(bus)
        .map_err(|e| {
            use model_o::Error as E;
            if stop.requested() {
                return interrupted();
            }
            match e {
                E::NoServos { .. }
                | E::MissingServos { .. }
                | E::WrongModel { .. }
                | E::PositionLimits { .. }
                | E::GoalCurrent { .. }
                | E::InvalidConfig { .. } => RunError::Refused(Failure::new(OnPort::new(port, e))),
                _ => RunError::hand(Phase::StartUp, "starting the servos", OnPort::new(port, e)),
            }
        })?;
    let detail = json!(
        hand.startup_status()
            .iter()
            .map(
                |s| json!({"id": s.id, "model": s.model, "firmware": s.firmware,
            "temperature_c": s.temperature, "temperature_limit_c": s.temperature_limit,
            "voltage_v": s.voltage, "voltage_range_v": [s.min_voltage, s.max_voltage],
            "position_limits_ticks": [s.min_position, s.max_position],
            "current_limit_a": s.current_limit, "hardware_error": s.hardware_error})
            )
            .collect::<Vec<_>>()
    );
    if stop.requested() {
        let mut hand = hand;
        let _ = hand.shutdown();
        return Err(interrupted());
    }
    // The run current is set after the grasp is formed: check it against the servos' Current
    // Limit now, before anything moves.
    let over = hand.startup_status()[..3]
        .iter()
        .find(|s| run_current > s.current_limit)
        .map(|s| (s.id, s.current_limit));
    if let Some((id, limit)) = over {
        let mut hand = hand;
        let _ = hand.shutdown();
        return Err(RunError::Refused(Failure::new(RunCurrentTooHigh {
            port: port.to_owned(),
            run_current,
            id,
            limit,
        })));
    }
    Ok((hand, detail))
}

/// A hand's error on a port: the port named, the error kept as the source.
#[derive(Debug, thiserror::Error)]
#[error("{port}: {source}")]
struct OnPort {
    port: String,
    source: model_o::Error,
}

impl OnPort {
    fn new(port: &str, source: model_o::Error) -> Self {
        Self {
            port: port.to_owned(),
            source,
        }
    }
}

/// `--run-current` above a servo's Current Limit.
#[derive(Debug, thiserror::Error)]
#[error("{port}: --run-current {run_current} A is above servo {id}'s Current Limit {limit:.3} A")]
struct RunCurrentTooHigh {
    port: String,
    run_current: f64,
    id: u8,
    limit: f64,
}

pub(super) fn calibration_json(c: &Calibration) -> serde_json::Value {
    json!(
        c.servos
            .iter()
            .map(|s| json!({"id": s.id, "zero": s.zero, "direction": s.direction}))
            .collect::<Vec<_>>()
    )
}

pub(super) fn limits_json(l: &[ActuatorLimits]) -> serde_json::Value {
    json!(
        l.iter()
            .map(|l| json!({"min": l.min(), "max": l.max(), "max_step": l.max_step()}))
            .collect::<Vec<_>>()
    )
}
