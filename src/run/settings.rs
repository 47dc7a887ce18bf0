//! The runner's settings, checked once by [`RunSettings::validate`] so that no checked value can
//! panic later (a rate, a current, a timeout that becomes a `Duration`).

use std::time::Duration;

use pom_control::ControllerParams;
use serde::Serialize;

use super::RunError;

/// The loosest [`RunSettings::triangle_tolerance`], m.
pub const MAX_TRIANGLE_TOLERANCE: f64 = 0.02;

/// The longest forming or release timeout, s (an hour).
pub const MAX_TIMEOUT_S: f64 = 3600.0;

/// The runner's settings.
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
    /// Time allowed for homing and for forming the grasp, each, s.
    pub form_timeout: f64,
    /// Largest difference of a side of T from the task's object, m.
    pub triangle_tolerance: f64,
    /// The home pose, rad (clamped into the limits).
    pub home_pose: [f64; 3],
    /// The release pose, rad (clamped into the limits).
    pub release_pose: [f64; 3],
    /// Time allowed to reach the release pose, s.
    pub release_timeout: f64,
    /// Start up, form the grasp, report the state and stop, without running the task.
    pub dry_run: bool,
    /// The object's contact triangle the grasp is checked against, m (`None`: the task's).
    pub object: Option<[f64; 3]>,
}

impl Default for RunSettings {
    /// 30 Hz; Alg. 1 as the handwriting task (d = 2 mm, 300 iterations); forming at 0.15 A and
    /// 0.02 rad per period within 10 s, contact at half the forming current; the run at 1.0 A; T within 5 mm; home and release at 0 rad
    /// (the open hand) within 3 s.
    fn default() -> Self {
        Self {
            rate_hz: 30.0,
            control: ControllerParams::new().tolerance(2e-3).max_iterations(300),
            form_current: 0.15,
            run_current: 1.0,
            contact_fraction: 0.5,
            form_step: 0.02,
            form_timeout: 10.0,
            triangle_tolerance: 5e-3,
            home_pose: [0.0; 3],
            release_pose: [0.0; 3],
            release_timeout: 3.0,
            dry_run: false,
            object: None,
        }
    }
}

impl RunSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`RunError::Settings`] naming the bad one.
    pub fn validate(&self) -> Result<(), RunError> {
        let positive = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(RunError::Settings(format!(
                    "{name} = {v}: need a finite positive value"
                )))
            }
        };
        positive("rate", self.rate_hz)?;
        positive("form current", self.form_current)?;
        positive("run current", self.run_current)?;
        if !(self.contact_fraction > 0.0 && self.contact_fraction < 1.0) {
            return Err(RunError::Settings(format!(
                "contact fraction = {}: need a fraction in (0, 1)",
                self.contact_fraction
            )));
        }
        positive("form step", self.form_step)?;
        positive("form timeout", self.form_timeout)?;
        positive("triangle tolerance", self.triangle_tolerance)?;
        positive("release timeout", self.release_timeout)?;
        // A side tolerance near a side's own length would accept any object: the collection's
        // triangles (virtual radius 3.5–5.5 cm) have sides of about 60–95 mm, so 20 mm, a quarter
        // of one, is as loose as a check that still tells objects apart can be.
        if self.triangle_tolerance > MAX_TRIANGLE_TOLERANCE {
            return Err(RunError::Settings(format!(
                "triangle tolerance = {} m: at most {MAX_TRIANGLE_TOLERANCE} m (20 mm); a looser \
                 check would accept any object (the value is in metres)",
                self.triangle_tolerance
            )));
        }
        // Timeouts become `Duration`s: bounded so that no checked value can panic there.
        for (name, v) in [
            ("form timeout", self.form_timeout),
            ("release timeout", self.release_timeout),
        ] {
            if v > MAX_TIMEOUT_S {
                return Err(RunError::Settings(format!(
                    "{name} = {v} s: at most {MAX_TIMEOUT_S} s"
                )));
            }
        }
        if self.rate_hz > 1000.0 {
            return Err(RunError::Settings(format!(
                "rate = {} Hz: at most 1000 Hz",
                self.rate_hz
            )));
        }
        if let Some(o) = self.object
            && grasp_frame::ContactTriangle::from_sides(o[0], o[1], o[2]).is_err()
        {
            return Err(RunError::Settings(format!(
                "object {o:?} m: not the sides of a triangle"
            )));
        }
        if !self
            .home_pose
            .iter()
            .chain(&self.release_pose)
            .all(|v| v.is_finite())
        {
            return Err(RunError::Settings(
                "home and release poses must be finite".into(),
            ));
        }
        self.control
            .validate()
            .map_err(|e| RunError::Settings(e.to_string()))
    }

    pub(super) fn period(&self) -> Duration {
        Duration::from_secs_f64(1.0 / self.rate_hz)
    }
}
