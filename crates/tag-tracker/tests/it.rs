//! tag-tracker's integration tests, one test binary: each file of `tests/` is a module of it
//! (`cargo test -p tag-tracker --test it -- sequences::` runs one file's tests). One binary links
//! the crate and its dependencies once, where one binary a file did it once a file (CI's build,
//! docs/performance.md "CI").

// Each file needs the features its module's `cfg` names (they were its `required-features`).
#[cfg(feature = "tracker")]
mod bad_input;
#[cfg(all(feature = "render", feature = "tracker"))]
mod calibrate;
#[cfg(feature = "render")]
mod render_detect;
#[cfg(all(feature = "render", feature = "tracker"))]
mod sequences;
#[cfg(all(feature = "render", feature = "tracker"))]
mod tracker;
