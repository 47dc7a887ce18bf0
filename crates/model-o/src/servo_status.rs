//! A servo's health at start-up: what it is, how hot, how powered, what it allows.

use crate::control_table::{self as ct, Item};
use crate::transport::Transport;
use crate::{Bus, Error, Result};

/// One servo's identity, health and limits as read from its control table, in SI units.
///
/// [`read`](Self::read) fills it in four transactions (ping; Temperature Limit … Min Position
/// Limit in one read; Hardware Error Status; Present Input Voltage and Temperature);
/// [`check`](Self::check) turns it into the first problem found, as a typed error.
///
/// # Example
/// ```
/// use model_o::control_table as ct;
/// use model_o::emulator::{Emulator, MemoryTransport};
/// use model_o::{Bus, Error, ServoStatus};
///
/// let mut emu = Emulator::new(&[1]);
/// emu.servo_mut(1).unwrap().set_item(&ct::PRESENT_TEMPERATURE, 76);
/// let mut bus = Bus::new(MemoryTransport::new(emu));
/// let status = ServoStatus::read(&mut bus, 1)?;
/// assert_eq!((status.model, status.temperature, status.voltage), (1020, 76.0, 12.0));
/// assert!(status.check(0.0).is_ok());
/// assert!(matches!(status.check(5.0), Err(Error::Overheated { id: 1, .. })));
/// # Ok::<(), Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoStatus {
    /// The servo's ID.
    pub id: u8,
    /// Model Number (1020 for the XM430-W350).
    pub model: u16,
    /// Firmware Version.
    pub firmware: u8,
    /// Present Temperature, °C.
    pub temperature: f64,
    /// Temperature Limit, °C.
    pub temperature_limit: f64,
    /// Present Input Voltage, V.
    pub voltage: f64,
    /// Min Voltage Limit, V.
    pub min_voltage: f64,
    /// Max Voltage Limit, V.
    pub max_voltage: f64,
    /// Min Position Limit, ticks.
    pub min_position: i64,
    /// Max Position Limit, ticks.
    pub max_position: i64,
    /// Current Limit, A.
    pub current_limit: f64,
    /// Hardware Error Status bits (0 when no error is latched; see
    /// [`control_table::hardware_error`](crate::control_table::hardware_error)).
    pub hardware_error: u8,
}

/// Decodes `item` out of a block read from `start`.
fn field(block: &[u8], start: u16, item: &Item) -> Result<i64> {
    let a = usize::from(item.address - start);
    let bytes = block
        .get(a..a + usize::from(item.size))
        .ok_or(Error::SizeMismatch {
            what: item.name,
            expected: usize::from(item.size),
            found: block.len().saturating_sub(a),
        })?;
    item.decode(bytes)
}

impl ServoStatus {
    /// Reads servo `id`'s status over `bus`.
    ///
    /// # Errors
    /// [`Error::Timeout`] when the servo does not answer, and the other errors of the bus's
    /// transactions.
    pub fn read<T: Transport>(bus: &mut Bus<T>, id: u8) -> Result<Self> {
        let info = bus.ping(id)?;
        let start = ct::TEMPERATURE_LIMIT.address;
        let end = ct::MIN_POSITION_LIMIT.range().end;
        let limits = bus.read(id, start, end - start)?;
        let hardware_error = bus.read_item(id, &ct::HARDWARE_ERROR_STATUS)?;
        let p = ct::PRESENT_INPUT_VOLTAGE.address;
        let present = bus.read(id, p, ct::PRESENT_TEMPERATURE.range().end - p)?;
        let volts = |raw: i64| raw as f64 * 0.1;
        Ok(Self {
            id,
            model: info.model,
            firmware: info.firmware,
            temperature: field(&present, p, &ct::PRESENT_TEMPERATURE)? as f64,
            temperature_limit: field(&limits, start, &ct::TEMPERATURE_LIMIT)? as f64,
            voltage: volts(field(&present, p, &ct::PRESENT_INPUT_VOLTAGE)?),
            min_voltage: volts(field(&limits, start, &ct::MIN_VOLTAGE_LIMIT)?),
            max_voltage: volts(field(&limits, start, &ct::MAX_VOLTAGE_LIMIT)?),
            min_position: field(&limits, start, &ct::MIN_POSITION_LIMIT)?,
            max_position: field(&limits, start, &ct::MAX_POSITION_LIMIT)?,
            current_limit: ct::units::current_to_ampere(field(&limits, start, &ct::CURRENT_LIMIT)?),
            hardware_error: hardware_error as u8,
        })
    }

    /// The first problem of the report, in this order: a model other than the XM430-W350
    /// (1020), a latched hardware error, a temperature at or above `Temperature Limit −
    /// temperature_margin` (°C), an input voltage outside the voltage limits.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a margin that is negative or not finite;
    /// [`Error::WrongModel`], [`Error::HardwareAlert`], [`Error::Overheated`] and
    /// [`Error::Voltage`] for the problems.
    pub fn check(&self, temperature_margin: f64) -> Result<()> {
        if !(temperature_margin.is_finite() && temperature_margin >= 0.0) {
            return Err(Error::InvalidConfig {
                name: "temperature margin",
                value: temperature_margin.to_string(),
                reason: "must be finite and non-negative (°C)",
            });
        }
        let id = self.id;
        if self.model != ct::XM430_W350_MODEL {
            return Err(Error::WrongModel {
                id,
                expected: ct::XM430_W350_MODEL,
                found: self.model,
            });
        }
        if self.hardware_error != 0 {
            return Err(Error::HardwareAlert {
                id,
                hardware_error: self.hardware_error,
            });
        }
        if self.temperature >= self.temperature_limit - temperature_margin {
            return Err(Error::Overheated {
                id,
                temperature: self.temperature,
                limit: self.temperature_limit,
                margin: temperature_margin,
            });
        }
        // Tenths of a volt are exact integers ×0.1; compare with a tolerance well below one.
        if self.voltage < self.min_voltage - 1e-6 || self.voltage > self.max_voltage + 1e-6 {
            return Err(Error::Voltage {
                id,
                voltage: self.voltage,
                min: self.min_voltage,
                max: self.max_voltage,
            });
        }
        Ok(())
    }
}

#[cfg(all(test, feature = "emulator"))]
mod tests {
    use super::*;
    use crate::emulator::{Emulator, MemoryTransport};

    fn status(f: impl FnOnce(&mut crate::emulator::VirtualServo)) -> ServoStatus {
        let mut emu = Emulator::new(&[7]);
        f(emu.servo_mut(7).unwrap());
        ServoStatus::read(&mut Bus::new(MemoryTransport::new(emu)), 7).unwrap()
    }

    #[test]
    fn reads_the_factory_values_in_si() {
        let s = status(|_| {});
        assert_eq!(
            s,
            ServoStatus {
                id: 7,
                model: 1020,
                firmware: 45,
                temperature: 30.0,
                temperature_limit: 80.0,
                voltage: 12.0,
                min_voltage: 9.5,
                max_voltage: 16.0,
                min_position: 0,
                max_position: 4095,
                current_limit: 1193.0 * 2.69e-3,
                hardware_error: 0,
            }
        );
        assert_eq!(s.check(10.0), Ok(()));
    }

    #[test]
    fn each_problem_is_its_own_error() {
        let s = status(|s| s.set_item(&ct::MODEL_NUMBER, 1060));
        assert_eq!(
            s.check(0.0),
            Err(Error::WrongModel {
                id: 7,
                expected: 1020,
                found: 1060
            })
        );
        let s = status(|s| s.trip(ct::hardware_error::OVERHEATING));
        assert_eq!(
            s.check(0.0),
            Err(Error::HardwareAlert {
                id: 7,
                hardware_error: ct::hardware_error::OVERHEATING
            })
        );
        let s = status(|s| s.set_item(&ct::PRESENT_TEMPERATURE, 80));
        assert_eq!(
            s.check(0.0),
            Err(Error::Overheated {
                id: 7,
                temperature: 80.0,
                limit: 80.0,
                margin: 0.0
            })
        );
        assert!(s.check(-1.0).is_err() && s.check(f64::NAN).is_err());
        let s = status(|s| s.set_item(&ct::PRESENT_INPUT_VOLTAGE, 94));
        assert!(matches!(
            s.check(0.0),
            Err(Error::Voltage { id: 7, min, max, .. }) if (min - 9.5).abs() < 1e-9 && (max - 16.0).abs() < 1e-9
        ));
        let s = status(|s| s.set_item(&ct::PRESENT_INPUT_VOLTAGE, 161));
        assert!(matches!(s.check(0.0), Err(Error::Voltage { id: 7, .. })));
        let s = status(|s| s.set_item(&ct::PRESENT_INPUT_VOLTAGE, 160));
        assert_eq!(s.check(0.0), Ok(()));
    }
}
