//! The Model O (`model_o::ModelOHand`, over any transport) as the runner's hand, and
//! tag-tracker's `VisionTracker` as its tracker.

use std::time::Duration;

use model_o::{ModelOHand, Transport};
use tag_tracker::{FrameSource, VisionTracker};

use super::{Release, RunHand, RunTracker};

impl<T: Transport> RunHand for ModelOHand<T> {
    fn tendon_currents(&mut self) -> Result<[f64; 3], model_o::Error> {
        self.present_currents()
    }

    fn set_goal_current(&mut self, amperes: f64) -> Result<(), model_o::Error> {
        ModelOHand::set_goal_current(self, amperes)
    }

    fn release(&mut self, pose: [f64; 3], timeout: Duration) -> Release {
        // `ModelOHand::release` switches torque off on every path once it has sent anything;
        // before that (a bad pose, a hand already shut down) it sends nothing, and torque is
        // switched off here.
        match ModelOHand::release(self, pose, timeout) {
            Ok(r) => Release {
                reached: r.reached,
                torque_off: true,
                errors: if r.reached {
                    Vec::new()
                } else {
                    vec![format!(
                        "the release pose was not reached within {:.1} s: tendons at {:?} rad \
                         against {:?} rad (goals sent {} times); torque is off",
                        r.elapsed.as_secs_f64(),
                        r.positions,
                        r.target,
                        r.sends
                    )]
                },
            },
            Err(e) => {
                let mut errors = vec![e.to_string()];
                // `shutdown` retries each servo's torque-off write on a communication failure.
                let off = match self.shutdown() {
                    Ok(()) => true,
                    Err(e) => {
                        errors.push(format!("torque off: {e}"));
                        false
                    }
                };
                Release {
                    reached: false,
                    torque_off: off,
                    errors,
                }
            }
        }
    }
}

impl<S: FrameSource> RunTracker for VisionTracker<S> {
    fn quality(&self) -> Option<Vec<f64>> {
        self.last_state().map(|s| s.rms_px.to_vec())
    }
    fn regrasped(&mut self) {
        self.reset();
    }
}
