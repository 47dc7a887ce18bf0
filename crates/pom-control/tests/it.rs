//! pom-control's integration tests, one test binary: each file of `tests/` is a module of it
//! (`cargo test -p pom-control --test it -- alg1::` runs one file's tests). One binary links the
//! crate and its dependencies once, where one binary a file did it once a file (CI's build,
//! docs/performance.md "CI").

mod common;

mod alg1;
mod executor;
mod feasibility;
mod fidelity;
mod graph;
mod greedy_bits;
mod latency;
mod modes;
mod mpc;
mod mpc_sim;
mod no_alloc;
mod score;
mod sim;
mod stall;
