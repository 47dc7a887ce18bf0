//! Finger and hand models, their file format and the presets.
//!
//! The `*Spec` types are the serde file format (plain data, every field public); `build()`
//! validates a spec into the model types, whose invariants the solver relies on.

mod finger;
mod hand;
pub mod presets;
mod spec;

pub use finger::FingerModel;
pub use hand::{HandModel, Scale};
pub use spec::{FingerSpec, HandSpec, JointSpec};

#[cfg(test)]
mod tests;
