//! `dexmanip run`'s library side: the runner is the `hand-runner` crate (re-exported here), and
//! the digital twin ([`twin`], with its [`reality`]) is the root package's, since it needs the
//! simulation, the servo emulator and the renderer.

pub use hand_runner::*;

pub mod reality;
pub mod twin;
