//! tag-tracker's `VisionTracker` (any frame source) as the runner's tracker (feature
//! `tag-tracker`).

use tag_tracker::{FrameSource, VisionTracker};

use crate::RunTracker;

impl<S: FrameSource> RunTracker for VisionTracker<S> {
    fn quality(&self) -> Option<Vec<f64>> {
        self.last_state().map(|s| s.rms_px.to_vec())
    }
    fn regrasped(&mut self) {
        self.reset();
    }
}
