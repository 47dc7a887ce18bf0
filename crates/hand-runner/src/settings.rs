//! The runner's settings, checked once ([`RunSettings::check`], as linfa's `ParamGuard`) into
//! [`CheckedSettings`], the only form the runner takes, so that no checked value can panic later
//! (a rate that becomes a period, a timeout added to an `Instant`).

use std::time::Duration;

use pom_control::{ControlError, ControllerParams};
use serde::{Serialize, Serializer};

/// The loosest [`RunSettings::triangle_tolerance`], m.
pub const MAX_TRIANGLE_TOLERANCE: f64 = 0.02;

/// The longest forming or release timeout (an hour).
pub const MAX_TIMEOUT: Duration = Duration::from_secs(3600);

/// The fastest loop rate, Hz.
pub const MAX_RATE_HZ: f64 = 1000.0;

/// The runner's settings, as a caller writes them; [`RunSettings::check`] makes them usable.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSettings {
    /// Loop rate, Hz (30, the paper's cameras).
    pub rate_hz: f64,
    /// Alg. 1's parameters (tolerance d, iterations per goal, speed).
    pub control: ControllerParams,
    /// Goal current while the grasp is formed, A.
    pub form_current: f64,
    /// Goal current during the run, A.
    pub run_current: f64,
    /// A tendon is in contact with the object when its present current reaches this fraction
    /// of the forming current (the servo has stalled on the object).
    pub contact_fraction: f64,
    /// Tendon step per period while closing, rad.
    pub form_step: f64,
    /// Time allowed for homing and for forming the grasp, each.
    #[serde(rename = "form_timeout_s", serialize_with = "seconds")]
    pub form_timeout: Duration,
    /// Largest difference of a side of T from the task's object, m.
    pub triangle_tolerance: f64,
    /// The home pose, rad, one per actuator (clamped into the limits); `None`: 0 rad on every
    /// actuator (the open hand), clamped.
    pub home_pose: Option<Vec<f64>>,
    /// The release pose, rad, as [`RunSettings::home_pose`].
    pub release_pose: Option<Vec<f64>>,
    /// Time allowed to reach the release pose.
    #[serde(rename = "release_timeout_s", serialize_with = "seconds")]
    pub release_timeout: Duration,
    /// Start up, form the grasp, report the state and stop, without running the task.
    pub dry_run: bool,
    /// The object's contact triangle the grasp is checked against, m (`None`: the task's).
    pub object: Option<[f64; 3]>,
}

fn seconds<S: Serializer>(d: &Duration, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(d.as_secs_f64())
}

impl Default for RunSettings {
    /// 30 Hz; Alg. 1 as the handwriting task (d = 2 mm, 300 iterations); forming at 0.15 A and
    /// 0.02 rad per period within 10 s, contact at half the forming current; the run at 1.0 A;
    /// T within 5 mm; home and release at 0 rad (the open hand), release within 3 s.
    fn default() -> Self {
        Self {
            rate_hz: 30.0,
            control: ControllerParams::new().tolerance(2e-3).max_iterations(300),
            form_current: 0.15,
            run_current: 1.0,
            contact_fraction: 0.5,
            form_step: 0.02,
            form_timeout: Duration::from_secs(10),
            triangle_tolerance: 5e-3,
            home_pose: None,
            release_pose: None,
            release_timeout: Duration::from_secs(3),
            dry_run: false,
            object: None,
        }
    }
}

/// A bad setting: which one, its value, and what it needs.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SettingsError {
    /// A number outside its range.
    #[error("{name} = {value}: {need}")]
    Range {
        /// The setting.
        name: &'static str,
        /// Its value, as given.
        value: String,
        /// What it needs.
        need: &'static str,
    },
    /// A contact triangle that is no triangle.
    #[error("object {0:?} m: not the sides of a triangle")]
    Object([f64; 3]),
    /// Alg. 1's parameters.
    #[error(transparent)]
    Control(#[from] ControlError),
}

fn range(name: &'static str, value: impl std::fmt::Debug, need: &'static str) -> SettingsError {
    SettingsError::Range {
        name,
        value: format!("{value:?}"),
        need,
    }
}

impl RunSettings {
    /// Checks every setting once; the result is what the runner takes.
    ///
    /// # Errors
    /// [`SettingsError`] naming the first bad one.
    pub fn check(self) -> Result<CheckedSettings, SettingsError> {
        let positive = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(range(name, v, "need a finite positive value"))
            }
        };
        positive("rate_hz", self.rate_hz)?;
        if self.rate_hz > MAX_RATE_HZ {
            return Err(range("rate_hz", self.rate_hz, "at most 1000 Hz"));
        }
        positive("form_current", self.form_current)?;
        positive("run_current", self.run_current)?;
        if !(self.contact_fraction > 0.0 && self.contact_fraction < 1.0) {
            return Err(range(
                "contact_fraction",
                self.contact_fraction,
                "need a fraction in (0, 1)",
            ));
        }
        positive("form_step", self.form_step)?;
        positive("triangle_tolerance", self.triangle_tolerance)?;
        // A side tolerance near a side's own length would accept any object: the collection's
        // triangles (virtual radius 3.5–5.5 cm) have sides of about 60–95 mm, so 20 mm, a quarter
        // of one, is as loose as a check that still tells objects apart can be.
        if self.triangle_tolerance > MAX_TRIANGLE_TOLERANCE {
            return Err(range(
                "triangle_tolerance",
                self.triangle_tolerance,
                "at most 0.02 m (20 mm); a looser check would accept any object (the value is \
                 in metres)",
            ));
        }
        // Timeouts are added to `Instant`s: bounded so that no checked value can overflow there.
        for (name, d) in [
            ("form_timeout", self.form_timeout),
            ("release_timeout", self.release_timeout),
        ] {
            if d.is_zero() || d > MAX_TIMEOUT {
                return Err(range(name, d, "need more than 0 s and at most 3600 s"));
            }
        }
        if let Some(o) = self.object
            && grasp_frame::ContactTriangle::from_sides(o[0], o[1], o[2]).is_err()
        {
            return Err(SettingsError::Object(o));
        }
        for (name, pose) in [
            ("home_pose", &self.home_pose),
            ("release_pose", &self.release_pose),
        ] {
            if let Some(p) = pose
                && (p.is_empty() || !p.iter().all(|v| v.is_finite()))
            {
                return Err(range(name, p, "need one finite angle per actuator, rad"));
            }
        }
        self.control.validate()?;
        let period = Duration::from_secs_f64(1.0 / self.rate_hz);
        Ok(CheckedSettings {
            settings: self,
            period,
        })
    }
}

/// Settings that passed [`RunSettings::check`]: read them through `Deref`; they cannot be
/// changed without being checked again.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(transparent)]
pub struct CheckedSettings {
    settings: RunSettings,
    #[serde(skip)]
    period: Duration,
}

impl CheckedSettings {
    /// The loop's period, 1 / rate.
    #[must_use]
    pub fn period(&self) -> Duration {
        self.period
    }

    /// The settings, to change and check again.
    #[must_use]
    pub fn into_inner(self) -> RunSettings {
        self.settings
    }

    /// A pose for a hand of `n` actuators (`None`: 0 rad on each).
    ///
    /// # Errors
    /// [`crate::RunError::Actuators`] when the pose has another length.
    pub(crate) fn pose(
        &self,
        what: &'static str,
        pose: Option<&Vec<f64>>,
        n: usize,
    ) -> Result<Vec<f64>, crate::RunError> {
        match pose {
            None => Ok(vec![0.0; n]),
            Some(p) if p.len() == n => Ok(p.clone()),
            Some(p) => Err(crate::RunError::Actuators {
                what,
                got: p.len(),
                hand: n,
            }),
        }
    }
}

impl std::ops::Deref for CheckedSettings {
    type Target = RunSettings;
    fn deref(&self) -> &RunSettings {
        &self.settings
    }
}

impl TryFrom<RunSettings> for CheckedSettings {
    type Error = SettingsError;
    fn try_from(s: RunSettings) -> Result<Self, SettingsError> {
        s.check()
    }
}
