//! The Model O (`model_o::ModelOHand`, over any transport) as the runner's hand (feature
//! `model-o`).

use std::time::Duration;

use model_o::{ModelOHand, Transport};

use crate::{Release, RunHand};

impl<T: Transport> RunHand for ModelOHand<T> {
    fn tendon_currents(&mut self, amperes: &mut [f64]) -> Result<(), model_o::Error> {
        let currents = self.present_currents()?;
        if amperes.len() != currents.len() {
            return Err(model_o::Error::InvalidConfig {
                name: "tendon currents asked",
                value: amperes.len().to_string(),
                reason: "the Model O has 3 tendons",
            });
        }
        amperes.copy_from_slice(&currents);
        Ok(())
    }

    fn set_goal_current(&mut self, amperes: f64) -> Result<(), model_o::Error> {
        ModelOHand::set_goal_current(self, amperes)
    }

    fn release(&mut self, pose: &[f64], timeout: Duration) -> Release {
        let Ok(pose) = <[f64; 3]>::try_from(pose) else {
            let mut errors = vec![format!(
                "a release pose of {} angles for the Model O's 3 tendons: holding where they are",
                pose.len()
            )];
            let off = self
                .shutdown()
                .map_err(|e| errors.push(format!("torque off: {e}")));
            return Release {
                reached: false,
                torque_off: off.is_ok(),
                errors,
            };
        };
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
