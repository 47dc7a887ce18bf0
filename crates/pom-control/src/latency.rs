//! Observations that are late: a Smith predictor over the grasp frame
//! ([`ControllerParams::latency`](crate::ControllerParams::latency)).
//!
//! Cameras deliver a frame some time after they captured it (exposure, transfer, detection): with
//! a latency of L frames, the observation the executor reads at an iteration shows the object as
//! it was L frames before, and the motions of the last L steps are not in it yet. Alg. 1 as
//! written plans each step from that old pose, so near a goal it asks again for motion already
//! on its way and overshoots (`docs/twin.md`: 2 frames cost the twin's A–E about 1.2 mm of
//! waypoint error and half again the iterations).
//!
//! The predictor adds back what is in flight: the executor remembers the grasp-frame motion it
//! planned for each frame (the reference Ẋ of a step, scaled by how much of the requested step was
//! sent; zero for a frame with no step — a goal's first observation, a retried observation), and
//! plans from the observed X moved by the last L of them. The prediction is only as good as the
//! steps' effect matches their reference — what the map's accuracy decides anyway — and its error
//! is seen, and corrected, L frames later. What is *measured* stays the observation's: ε, the
//! reached test, the modes and the stall detection all use the observed POM.

use std::collections::VecDeque;

use grasp_frame::{GraspFrame, Twist};

/// The largest latency the predictor takes, in frames: 30 (a second at the paper's 30 Hz).
pub const MAX_LATENCY: usize = 30;

/// The grasp-frame motions of the last frames that the latest observation does not show yet.
#[derive(Debug, Clone)]
pub(crate) struct InFlight {
    motions: VecDeque<Twist>,
    latency: usize,
}

impl InFlight {
    /// Room for [`MAX_LATENCY`] motions, allocated once: nothing on the control path allocates.
    pub(crate) fn new(latency: usize) -> Self {
        Self {
            motions: VecDeque::with_capacity(MAX_LATENCY + 1),
            latency,
        }
    }

    /// Changes the latency; the motions remembered are kept (the newest `latency` of them).
    pub(crate) fn set_latency(&mut self, latency: usize) {
        self.latency = latency;
        while self.motions.len() > latency {
            self.motions.pop_front();
        }
    }

    /// Whether observations are predicted at all (a latency above 0).
    pub(crate) fn active(&self) -> bool {
        self.latency > 0
    }

    /// One frame passed, with `motion` planned for it (zero when nothing was sent).
    pub(crate) fn frame(&mut self, motion: Twist) {
        if self.latency == 0 {
            return;
        }
        if self.motions.len() == self.latency {
            self.motions.pop_front();
        }
        self.motions.push_back(motion);
    }

    /// Forgets every motion (the grasp was formed again: nothing in flight belongs to it).
    pub(crate) fn clear(&mut self) {
        self.motions.clear();
    }

    /// The grasp frame `observed` moved by the motions in flight, oldest first; `observed`
    /// itself when none are (or when a motion would make it non-finite).
    pub(crate) fn predict(&self, observed: &GraspFrame) -> GraspFrame {
        if self.motions.is_empty() {
            return *observed;
        }
        let mut pose = *observed.pose();
        for m in &self.motions {
            pose = m.apply(&pose);
        }
        GraspFrame::from_pose(pose).unwrap_or(*observed)
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Isometry3, Vector3};

    use super::*;

    fn frame(x: f64) -> GraspFrame {
        GraspFrame::from_pose(Isometry3::translation(x, 0.0, 0.1)).expect("frame")
    }

    fn dx(x: f64) -> Twist {
        Twist::new(Vector3::new(x, 0.0, 0.0), Vector3::zeros())
    }

    #[test]
    fn the_last_latency_motions_are_added_to_the_observation() {
        let mut f = InFlight::new(2);
        assert!(f.active());
        f.frame(dx(1e-3));
        f.frame(dx(2e-3));
        f.frame(dx(4e-3)); // the first one is now in the observation
        let p = f.predict(&frame(0.01));
        assert!((p.origin().x - 0.016).abs() < 1e-12, "{}", p.origin().x);
        // A frame with nothing sent pushes the oldest out.
        f.frame(Twist::zero());
        let p = f.predict(&frame(0.01));
        assert!((p.origin().x - 0.014).abs() < 1e-12, "{}", p.origin().x);
    }

    #[test]
    fn rotations_in_flight_turn_the_predicted_frame() {
        let mut f = InFlight::new(1);
        f.frame(Twist::new(Vector3::zeros(), Vector3::new(0.0, 0.0, 0.1)));
        let p = f.predict(&frame(0.0));
        let angle = p.rotation().angle();
        assert!((angle - 0.1).abs() < 1e-12, "{angle}");
    }

    #[test]
    fn no_latency_predicts_nothing_and_shrinking_it_keeps_the_newest() {
        let mut f = InFlight::new(0);
        assert!(!f.active());
        f.frame(dx(1e-3));
        assert_eq!(f.predict(&frame(0.01)).origin(), frame(0.01).origin());
        let mut f = InFlight::new(3);
        for k in 1..=3 {
            f.frame(dx(f64::from(k) * 1e-3));
        }
        f.set_latency(1);
        let p = f.predict(&frame(0.0));
        assert!((p.origin().x - 0.003).abs() < 1e-12, "{}", p.origin().x);
        f.clear();
        assert_eq!(f.predict(&frame(0.0)).origin(), frame(0.0).origin());
    }

    #[test]
    fn a_non_finite_motion_leaves_the_observation() {
        let mut f = InFlight::new(1);
        f.frame(dx(f64::NAN));
        assert_eq!(f.predict(&frame(0.02)).origin(), frame(0.02).origin());
    }
}
