//! hand-runner's integration tests, one test binary: each file of `tests/` is a module of it
//! (`cargo test -p hand-runner --test it -- runner::` runs one file's tests). One binary links the
//! crate and its dependencies once, where one binary a file did it once a file (CI's build,
//! docs/performance.md "CI").

mod doubles;

mod log;
mod runner;
