//! Zero offsets and directions of the Model O's servos.

use crate::control_table::units;
use crate::{Error, Result};

/// How one servo's ticks map to actuator radians: `ticks = zero + direction · rad / (2π/4096)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServoCalibration {
    /// The servo.
    pub id: u8,
    /// The tick reading at actuator angle 0 (the open hand, tendon just taut).
    pub zero: i64,
    /// +1 when a positive actuator angle (closing) is increasing ticks, −1 otherwise.
    pub direction: i8,
}

impl ServoCalibration {
    /// Actuator radians → ticks (rounded).
    #[must_use]
    pub fn to_ticks(&self, rad: f64) -> i64 {
        self.zero
            .saturating_add(i64::from(self.direction).saturating_mul(units::rad_to_ticks(rad)))
    }

    /// Ticks → actuator radians.
    #[must_use]
    pub fn to_rad(&self, ticks: i64) -> f64 {
        f64::from(self.direction) * units::ticks_to_rad(ticks - self.zero)
    }
}

/// The calibration of the four servos: three finger tendons, then ab/adduction.
///
/// The file format is one line per servo, `id zero_ticks direction`, `#` starting a comment:
///
/// ```text
/// # id zero direction   (fingers 1, 2, 3, then ab/adduction)
/// 1 1024 1
/// 2 1010 1
/// 3 3000 -1
/// 4 2048 1
/// ```
///
/// # Example
/// ```
/// use model_o::Calibration;
/// let c = Calibration::parse("1 1024 1\n2 1010 1\n3 1033 -1\n4 2048 1\n")?;
/// assert_eq!(c.servos[2].to_ticks(0.0), 1033);
/// # Ok::<(), model_o::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Calibration {
    /// Fingers 1–3, then the ab/adduction servo.
    pub servos: [ServoCalibration; 4],
}

impl Default for Calibration {
    /// IDs 1–4, zero at 2048 ticks (mid-range), positive direction.
    fn default() -> Self {
        let s = |id| ServoCalibration {
            id,
            zero: 2048,
            direction: 1,
        };
        Self {
            servos: [s(1), s(2), s(3), s(4)],
        }
    }
}

impl Calibration {
    /// Parses the text format above.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a malformed line, an ID above 252, a duplicate ID, a zero
    /// outside 0..=4095, a direction other than ±1, or a count of servos other than four.
    pub fn parse(text: &str) -> Result<Self> {
        let bad = |value: &str, reason| Error::InvalidConfig {
            name: "calibration",
            value: value.to_owned(),
            reason,
        };
        let mut servos = Vec::new();
        for line in text.lines() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let fields: Vec<&str> = line.split_whitespace().collect();
            if fields.len() != 3 {
                return Err(bad(line, "expected `id zero direction`"));
            }
            let id: u8 = fields[0].parse().map_err(|_| bad(line, "bad id"))?;
            let zero: i64 = fields[1].parse().map_err(|_| bad(line, "bad zero"))?;
            let direction: i8 = fields[2].parse().map_err(|_| bad(line, "bad direction"))?;
            if id > crate::MAX_ID {
                return Err(bad(line, "id above 252"));
            }
            if !(0..=4095).contains(&zero) {
                return Err(bad(line, "zero outside 0..=4095"));
            }
            if direction != 1 && direction != -1 {
                return Err(bad(line, "direction must be 1 or -1"));
            }
            if servos.iter().any(|s: &ServoCalibration| s.id == id) {
                return Err(bad(line, "duplicate id"));
            }
            servos.push(ServoCalibration {
                id,
                zero,
                direction,
            });
        }
        let servos: [ServoCalibration; 4] =
            servos.try_into().map_err(|v: Vec<ServoCalibration>| {
                bad(&format!("{} servos", v.len()), "expected four servos")
            })?;
        Ok(Self { servos })
    }

    /// Reads and parses a calibration file.
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be read, and the errors of [`parse`](Self::parse).
    pub fn from_file(path: &std::path::Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source: source.into(),
        })?;
        Self::parse(&text)
    }

    /// The calibration in the text format.
    #[must_use]
    pub fn to_text(&self) -> String {
        let mut s = String::from("# id zero direction   (fingers 1, 2, 3, then ab/adduction)\n");
        for c in &self.servos {
            s.push_str(&format!("{} {} {}\n", c.id, c.zero, c.direction));
        }
        s
    }

    /// The four IDs.
    #[must_use]
    pub fn ids(&self) -> [u8; 4] {
        self.servos.map(|s| s.id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_errors() {
        let c =
            Calibration::parse("1 1024 1\n2 1010 1 # comment\n\n3 1033 -1\n4 2048 1\n").unwrap();
        assert_eq!(Calibration::parse(&c.to_text()).unwrap(), c);
        assert!((c.servos[2].to_rad(c.servos[2].to_ticks(0.5)) - 0.5).abs() < 1e-3);
        assert_eq!(c.servos[2].to_ticks(1e300), -i64::MAX + 1033);
        assert_eq!(
            Calibration::parse("1 1024 1\n"),
            Err(Error::InvalidConfig {
                name: "calibration",
                value: "1 servos".into(),
                reason: "expected four servos"
            })
        );
        assert_eq!(
            Calibration::parse("1 1024 2"),
            Err(Error::InvalidConfig {
                name: "calibration",
                value: "1 1024 2".into(),
                reason: "direction must be 1 or -1"
            })
        );
        assert_eq!(
            Calibration::parse("1 5000 1"),
            Err(Error::InvalidConfig {
                name: "calibration",
                value: "1 5000 1".into(),
                reason: "zero outside 0..=4095"
            })
        );
        assert_eq!(
            Calibration::parse("1 1 1\n1 2 1"),
            Err(Error::InvalidConfig {
                name: "calibration",
                value: "1 2 1".into(),
                reason: "duplicate id"
            })
        );
        assert_eq!(
            Calibration::parse("x"),
            Err(Error::InvalidConfig {
                name: "calibration",
                value: "x".into(),
                reason: "expected `id zero direction`"
            })
        );
    }

    #[test]
    fn a_missing_file_is_an_io_error_naming_the_path_with_the_io_error_as_source() {
        use std::error::Error as _;
        let path = std::env::temp_dir()
            .join(format!("model-o-no-such-dir-{}", std::process::id()))
            .join("calibration.txt");
        let err = Calibration::from_file(&path).expect_err("there is no file");
        assert!(matches!(&err, Error::Io { path: p, .. } if *p == path));
        assert!(
            err.to_string()
                .starts_with(&format!("{}: ", path.display())),
            "{err}"
        );
        let io = err
            .source()
            .and_then(|s| s.downcast_ref::<std::io::Error>())
            .expect("the source is the std::io::Error");
        assert_eq!(io.kind(), std::io::ErrorKind::NotFound);
        // Still Clone and PartialEq: equal by kind and message.
        assert_eq!(err.clone(), err);
    }
}
