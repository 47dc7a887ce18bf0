//! Validity rules: which checks make a step of the energy model valid.
//!
//! The Model O's kinematics are square (six joints, three tendon and three triangle equations), so
//! the actuators and T fix the joint angles and the energy decides only the forces, which rest on
//! estimated constants. What counts as a valid step therefore decides the hand's workspace; it is a
//! modelling choice, made explicit here (DESIGN.md, "Validity rules"; `docs/fidelity.md`):
//!
//! - [`ValidityRule::paper`] — Eq. 9 as the paper writes it. Force closure (tensions, pressing,
//!   friction cones, conditioning, palm clearance) is checked when a grasp is formed (Sec. III:
//!   "validated for force closure"); per step only that the constrained equilibrium exists (the
//!   solver converges to a minimum; Sec. II-C: the formulation "neglects contact force at the
//!   fingertips"); no joint stops, which the paper does not state.
//! - [`ValidityRule::physical`] — the hand as built: its joint stops, and tension, pressing and
//!   friction at every step.
//!
//! The parts are separately selectable ([`ForceChecks`], joint stops, tension at steps).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::error::{EnergyError, Result};

/// When the contact-force checks (tensions, pressing, friction cones, conditioning, palm
/// clearance) apply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ForceChecks {
    /// When a grasp is formed and after every step.
    EveryStep,
    /// When a grasp is formed only (the paper's "validated for force closure").
    AtFormation,
    /// Never: any converged equilibrium is a grasp.
    Never,
}

impl ForceChecks {
    /// The name used in files and on the command line: `every_step`, `at_formation`, `never`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            ForceChecks::EveryStep => "every_step",
            ForceChecks::AtFormation => "at_formation",
            ForceChecks::Never => "never",
        }
    }
}

/// Which checks make a grasp valid when it is formed and after each step.
///
/// Build one from a preset ([`ValidityRule::paper`], [`ValidityRule::physical`]), by name
/// (`"paper".parse()`), or from its parts with [`ValidityRule::custom`], which refuses a
/// contradictory combination. Files record the name and every part
/// (`{"name": "paper", "force_checks": "at_formation", "joint_stops": false,
/// "tension_at_steps": false}`); reading one whose name disagrees with its parts is an error.
///
/// # Example
/// ```
/// use underactuated_energy::{ForceChecks, ValidityRule};
/// let paper: ValidityRule = "paper".parse()?;
/// assert_eq!(paper.force_checks(), ForceChecks::AtFormation);
/// assert!(!paper.joint_stops());
/// assert!(ValidityRule::physical().joint_stops());
/// assert!("strict".parse::<ValidityRule>().is_err());
/// # Ok::<(), underactuated_energy::EnergyError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "RuleFile", into = "RuleFile")]
pub struct ValidityRule {
    force_checks: ForceChecks,
    joint_stops: bool,
    tension_at_steps: bool,
}

impl Default for ValidityRule {
    /// [`ValidityRule::physical`]: every check, as the library always did, so a caller who names
    /// no rule never gets a laxer simulation than before.
    fn default() -> Self {
        Self::physical()
    }
}

impl ValidityRule {
    /// The names of the presets, for messages and the command line.
    pub const PRESETS: [&'static str; 2] = ["paper", "physical"];

    /// Eq. 9 as the paper writes it: force closure checked when a grasp is formed, per step only
    /// that the constrained equilibrium exists, no joint stops.
    #[must_use]
    pub const fn paper() -> Self {
        Self {
            force_checks: ForceChecks::AtFormation,
            joint_stops: false,
            tension_at_steps: false,
        }
    }

    /// The hand as built: joint stops, and tension, pressing and friction at every step.
    #[must_use]
    pub const fn physical() -> Self {
        Self {
            force_checks: ForceChecks::EveryStep,
            joint_stops: true,
            tension_at_steps: true,
        }
    }

    /// A rule from its parts.
    ///
    /// # Errors
    /// [`EnergyError::ContradictoryRule`] for `force_checks = EveryStep` with
    /// `tension_at_steps = false`: the every-step force checks include the tensions.
    pub fn custom(
        force_checks: ForceChecks,
        joint_stops: bool,
        tension_at_steps: bool,
    ) -> Result<Self> {
        if force_checks == ForceChecks::EveryStep && !tension_at_steps {
            return Err(EnergyError::ContradictoryRule {
                message: "force_checks = every_step checks the tensions at every step, but \
                          tension_at_steps = false turns that off"
                    .into(),
            });
        }
        Ok(Self {
            force_checks,
            joint_stops,
            tension_at_steps,
        })
    }

    /// When the contact-force checks apply.
    #[must_use]
    pub fn force_checks(&self) -> ForceChecks {
        self.force_checks
    }

    /// Whether the joints stop at their limits (an equilibrium that needs a joint beyond its stop
    /// is lost); without stops the solver ignores the joint limits.
    #[must_use]
    pub fn joint_stops(&self) -> bool {
        self.joint_stops
    }

    /// Whether the tendon tensions are checked at every step even when the other force checks
    /// are not. (With `force_checks = Never` the tensions are then checked after each step but
    /// not when the grasp is formed.)
    #[must_use]
    pub fn tension_at_steps(&self) -> bool {
        self.tension_at_steps
    }

    /// The preset's name (`paper`, `physical`), or `custom`.
    #[must_use]
    pub fn name(&self) -> &'static str {
        if *self == Self::paper() {
            "paper"
        } else if *self == Self::physical() {
            "physical"
        } else {
            "custom"
        }
    }

    /// The checks of a grasp being formed (`formation`) or reached by a step.
    pub(crate) fn checks(&self, formation: bool) -> Checks {
        let forces = match self.force_checks {
            ForceChecks::EveryStep => true,
            ForceChecks::AtFormation => formation,
            ForceChecks::Never => false,
        };
        Checks {
            forces,
            tension: forces || (!formation && self.tension_at_steps),
        }
    }
}

/// Which checks of [`crate::validity`] apply to one grasp.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Checks {
    /// Conditioning, palm clearance, pressing and friction cones.
    pub(crate) forces: bool,
    /// Tendon tensions.
    pub(crate) tension: bool,
}

impl Checks {
    /// Every check (the plain validity check of [`crate::validity::check`]).
    pub(crate) const ALL: Checks = Checks {
        forces: true,
        tension: true,
    };
}

impl fmt::Display for ValidityRule {
    /// `paper (force checks at_formation, joint stops off, tension at steps off)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let on = |b| if b { "on" } else { "off" };
        write!(
            f,
            "{} (force checks {}, joint stops {}, tension at steps {})",
            self.name(),
            self.force_checks.name(),
            on(self.joint_stops),
            on(self.tension_at_steps)
        )
    }
}

impl FromStr for ValidityRule {
    type Err = EnergyError;

    /// A preset by name: `paper` or `physical`.
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "paper" => Ok(Self::paper()),
            "physical" => Ok(Self::physical()),
            other => Err(EnergyError::UnknownRule {
                name: other.to_owned(),
            }),
        }
    }
}

/// The file form of a rule: its name and every part.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RuleFile {
    /// `paper`, `physical` or `custom`.
    name: String,
    force_checks: ForceChecks,
    joint_stops: bool,
    tension_at_steps: bool,
}

impl From<ValidityRule> for RuleFile {
    fn from(r: ValidityRule) -> Self {
        Self {
            name: r.name().to_owned(),
            force_checks: r.force_checks,
            joint_stops: r.joint_stops,
            tension_at_steps: r.tension_at_steps,
        }
    }
}

impl TryFrom<RuleFile> for ValidityRule {
    type Error = EnergyError;

    fn try_from(f: RuleFile) -> Result<Self> {
        let rule = Self::custom(f.force_checks, f.joint_stops, f.tension_at_steps)?;
        match f.name.as_str() {
            "custom" => Ok(rule),
            name => {
                let preset: ValidityRule = name.parse()?;
                if preset == rule {
                    Ok(rule)
                } else {
                    Err(EnergyError::ContradictoryRule {
                        message: format!(
                            "the rule is named {name:?} but its parts are those of {rule}; \
                             {name} is {preset} (name a rule \"custom\" to set its parts freely)"
                        ),
                    })
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_parse_and_name_themselves() {
        for name in ValidityRule::PRESETS {
            let r: ValidityRule = name.parse().unwrap();
            assert_eq!(r.name(), name);
        }
        assert_eq!(
            "Paper".parse::<ValidityRule>(),
            Err(EnergyError::UnknownRule {
                name: "Paper".into()
            })
        );
    }

    #[test]
    fn contradictory_parts_are_refused() {
        assert!(matches!(
            ValidityRule::custom(ForceChecks::EveryStep, true, false),
            Err(EnergyError::ContradictoryRule { .. })
        ));
        let r = ValidityRule::custom(ForceChecks::AtFormation, true, true).unwrap();
        assert_eq!(r.name(), "custom");
    }

    #[test]
    fn files_round_trip_and_refuse_a_name_that_lies() {
        for r in [
            ValidityRule::paper(),
            ValidityRule::physical(),
            ValidityRule::custom(ForceChecks::Never, false, true).unwrap(),
        ] {
            let text = serde_json::to_string(&r).unwrap();
            assert_eq!(serde_json::from_str::<ValidityRule>(&text).unwrap(), r);
        }
        let liar = r#"{"name":"paper","force_checks":"every_step","joint_stops":true,"tension_at_steps":true}"#;
        let err = serde_json::from_str::<ValidityRule>(liar).unwrap_err();
        assert!(err.to_string().contains("named \"paper\""), "{err}");
        let bad = r#"{"name":"custom","force_checks":"every_step","joint_stops":true,"tension_at_steps":false}"#;
        assert!(serde_json::from_str::<ValidityRule>(bad).is_err());
        let unknown = r#"{"name":"lenient","force_checks":"never","joint_stops":false,"tension_at_steps":false}"#;
        let err = serde_json::from_str::<ValidityRule>(unknown).unwrap_err();
        assert!(err.to_string().contains("lenient"), "{err}");
    }

    #[test]
    fn checks_follow_the_rule() {
        let p = ValidityRule::paper();
        assert_eq!(p.checks(true), Checks::ALL);
        assert_eq!(
            p.checks(false),
            Checks {
                forces: false,
                tension: false
            }
        );
        let q = ValidityRule::custom(ForceChecks::AtFormation, true, true).unwrap();
        assert_eq!(
            q.checks(false),
            Checks {
                forces: false,
                tension: true
            }
        );
        assert_eq!(ValidityRule::physical().checks(false), Checks::ALL);
        let never = ValidityRule::custom(ForceChecks::Never, false, false).unwrap();
        assert_eq!(
            never.checks(true),
            Checks {
                forces: false,
                tension: false
            }
        );
    }
}
