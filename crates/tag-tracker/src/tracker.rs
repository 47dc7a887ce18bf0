//! The hand state as a `pom_control::Tracker` (feature `tracker`).

use pom_control::{Observation, Tracker};

use crate::fuse::RigTracker;
use crate::hand::{HandMarkers, HandState, TrackFailure, check_jump, hand_state};
use crate::source::FrameSource;

/// The paper's state detection as Alg. 1's tracker: each `observe` takes one rig frame from the
/// source, fuses the four markers' poses and returns the contacts and the POM; every way it can
/// fail is a [`TrackFailure`], which Alg. 1 retries and then reports as a tracker failure.
#[derive(Debug)]
pub struct VisionTracker<S> {
    source: S,
    tracker: RigTracker,
    markers: HandMarkers,
    max_jump_m: f64,
    last: Option<HandState>,
}

impl<S: FrameSource> VisionTracker<S> {
    /// A tracker of `markers` in `source`'s frames. A state whose contacts or POM moved more than
    /// `max_jump_m` since the last accepted state is refused as an outlier.
    pub fn new(source: S, tracker: RigTracker, markers: HandMarkers, max_jump_m: f64) -> Self {
        Self {
            source,
            tracker,
            markers,
            max_jump_m,
            last: None,
        }
    }

    /// The last accepted state.
    #[must_use]
    pub fn last_state(&self) -> Option<&HandState> {
        self.last.as_ref()
    }

    /// Forgets the last state (after a regrasp: the next state is not checked for a jump).
    pub fn reset(&mut self) {
        self.last = None;
        self.tracker.reset();
    }

    /// The frame source.
    pub fn source_mut(&mut self) -> &mut S {
        &mut self.source
    }

    /// One hand state from the next frame.
    ///
    /// # Errors
    /// Any [`TrackFailure`].
    pub fn state(&mut self) -> Result<HandState, TrackFailure> {
        let frame = self.source.next_frame()?.ok_or(TrackFailure::EndOfFrames)?;
        let report = self.tracker.process(&frame)?;
        let state = hand_state(&self.markers, &report)?;
        if let Some(last) = &self.last {
            check_jump(last, &state, self.max_jump_m)?;
        }
        self.last = Some(state.clone());
        Ok(state)
    }
}

impl<S: FrameSource> Tracker for VisionTracker<S> {
    type Error = TrackFailure;

    fn observe(&mut self) -> Result<Observation, TrackFailure> {
        let s = self.state()?;
        Ok(Observation {
            contacts: s.contacts,
            pom: s.pom,
        })
    }
}
