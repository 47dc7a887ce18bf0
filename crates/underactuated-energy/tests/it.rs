//! underactuated-energy's integration tests, one test binary: each file of `tests/` is a module of
//! it (`cargo test -p underactuated-energy --test it -- energy::` runs one file's tests). One
//! binary links the crate and its dependencies once, where one binary a file did it once a file
//! (CI's build, docs/performance.md "CI").

mod common;

mod collect;
mod collect_bounds;
mod energy;
mod model_options;
mod rules;
