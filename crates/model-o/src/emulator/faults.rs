//! Fault injection for the emulator.

use crate::{Error, Result};

/// The kinds of fault the emulator can inject into a transaction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FaultKind {
    /// The reply is not sent (or a no-reply instruction is lost on the wire).
    Drop,
    /// One bit of the reply's CRC is flipped.
    Crc,
    /// Random bytes (never a header) come before the reply.
    Garbage,
    /// The reply is cut short.
    Partial,
    /// The reply comes after the client's deadline.
    Delay,
    /// The instruction is echoed before the reply, as a half-duplex adapter without echo
    /// suppression does.
    Echo,
    /// A servo trips its overload protection: Hardware Error Status bit 5, torque off, and the
    /// alert bit in every reply until it is rebooted.
    Overload,
}

impl FaultKind {
    /// Every kind, in the order of [`Faults`]' fields.
    pub const ALL: [FaultKind; 7] = [
        FaultKind::Drop,
        FaultKind::Crc,
        FaultKind::Garbage,
        FaultKind::Partial,
        FaultKind::Delay,
        FaultKind::Echo,
        FaultKind::Overload,
    ];

    /// The kind's name in a fault spec.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Drop => "drop",
            Self::Crc => "crc",
            Self::Garbage => "garbage",
            Self::Partial => "partial",
            Self::Delay => "delay",
            Self::Echo => "echo",
            Self::Overload => "overload",
        }
    }
}

/// Per-transaction probabilities of each fault (at most one fault per transaction).
///
/// # Example
/// ```
/// use model_o::emulator::Faults;
/// let f = Faults::parse("drop=0.01,crc=0.02,delay_ms=5")?;
/// assert!((f.total() - 0.03).abs() < 1e-12);
/// assert_eq!(Faults::parse("none")?, Faults::default());
/// # Ok::<(), model_o::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Faults {
    /// Probability of each kind, in the order of [`FaultKind::ALL`].
    pub probability: [f64; 7],
    /// How late a delayed reply comes over a pseudo-terminal, s (default 50 ms).
    pub delay_s: f64,
}

impl Faults {
    /// No faults.
    #[must_use]
    pub fn none() -> Self {
        Self::default()
    }

    /// A total fault probability `p` spread evenly over every kind.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] unless 0 ≤ p ≤ 1.
    pub fn uniform(p: f64) -> Result<Self> {
        if !(0.0..=1.0).contains(&p) {
            return Err(Error::InvalidConfig {
                name: "fault probability",
                value: p.to_string(),
                reason: "must be in 0..=1",
            });
        }
        Ok(Self {
            probability: [p / 7.0; 7],
            delay_s: 0.05,
        })
    }

    /// The probability of one kind.
    #[must_use]
    pub fn of(&self, kind: FaultKind) -> f64 {
        self.probability[FaultKind::ALL.iter().position(|k| *k == kind).unwrap_or(0)]
    }

    /// The probability that a transaction is faulted.
    #[must_use]
    pub fn total(&self) -> f64 {
        self.probability.iter().sum()
    }

    /// Parses `kind=p,…` (kinds: drop, crc, garbage, partial, delay, echo, overload; `all=p`
    /// spreads p over every kind; `delay_ms=t` sets the delay) or `none`.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for an unknown kind, a bad number, or probabilities summing past 1.
    pub fn parse(spec: &str) -> Result<Self> {
        let spec = spec.trim();
        let mut f = Faults {
            delay_s: 0.05,
            ..Faults::default()
        };
        if spec.is_empty() || spec == "none" {
            return Ok(Faults::default());
        }
        let bad = |value: &str, reason| Error::InvalidConfig {
            name: "faults",
            value: value.to_owned(),
            reason,
        };
        for part in spec.split(',') {
            let (key, value) = part
                .split_once('=')
                .ok_or_else(|| bad(part, "expected kind=probability"))?;
            let v: f64 = value
                .trim()
                .parse()
                .map_err(|_| bad(part, "not a number"))?;
            if !v.is_finite() || v < 0.0 {
                return Err(bad(part, "must be finite and non-negative"));
            }
            match key.trim() {
                "delay_ms" => f.delay_s = v / 1e3,
                "all" => {
                    let u = Faults::uniform(v)?;
                    f.probability = u.probability;
                }
                k => {
                    let i = FaultKind::ALL
                        .iter()
                        .position(|kind| kind.name() == k)
                        .ok_or_else(|| bad(part, "unknown fault kind"))?;
                    f.probability[i] = v;
                }
            }
        }
        if f.total() > 1.0 + 1e-12 {
            return Err(bad(spec, "probabilities sum past 1"));
        }
        Ok(f)
    }

    /// Picks the fault for a transaction from a uniform draw `u` in [0, 1).
    #[must_use]
    pub fn pick(&self, u: f64) -> Option<FaultKind> {
        let mut acc = 0.0;
        for (kind, p) in FaultKind::ALL.iter().zip(self.probability) {
            acc += p;
            if u < acc {
                return Some(*kind);
            }
        }
        None
    }
}

/// How many faults of each kind were injected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FaultCounts {
    /// Count per kind, in the order of [`FaultKind::ALL`].
    pub count: [u64; 7],
    /// Transactions processed.
    pub transactions: u64,
}

impl FaultCounts {
    /// The count of one kind.
    #[must_use]
    pub fn of(&self, kind: FaultKind) -> u64 {
        self.count[FaultKind::ALL.iter().position(|k| *k == kind).unwrap_or(0)]
    }

    /// All faults injected.
    #[must_use]
    pub fn total(&self) -> u64 {
        self.count.iter().sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_errors_are_typed() {
        assert_eq!(
            Faults::parse("boom=0.1"),
            Err(Error::InvalidConfig {
                name: "faults",
                value: "boom=0.1".into(),
                reason: "unknown fault kind"
            })
        );
        assert_eq!(
            Faults::parse("drop"),
            Err(Error::InvalidConfig {
                name: "faults",
                value: "drop".into(),
                reason: "expected kind=probability"
            })
        );
        assert_eq!(
            Faults::parse("drop=x"),
            Err(Error::InvalidConfig {
                name: "faults",
                value: "drop=x".into(),
                reason: "not a number"
            })
        );
        assert_eq!(
            Faults::parse("drop=0.6,crc=0.6"),
            Err(Error::InvalidConfig {
                name: "faults",
                value: "drop=0.6,crc=0.6".into(),
                reason: "probabilities sum past 1"
            })
        );
        let f = Faults::parse("all=0.07").unwrap();
        assert!((f.of(FaultKind::Echo) - 0.01).abs() < 1e-12);
        assert_eq!(f.pick(0.0), Some(FaultKind::Drop));
        assert_eq!(f.pick(0.0695), Some(FaultKind::Overload));
        assert_eq!(f.pick(0.5), None);
    }
}
