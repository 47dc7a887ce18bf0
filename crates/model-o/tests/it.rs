//! model-o's integration tests, one test binary: each file of `tests/` is a module of it (`cargo
//! test -p model-o --test it -- pty::` runs one file's tests). One binary links the crate and its
//! dependencies once, where one binary a file did it once a file (CI's build, docs/performance.md
//! "CI").

mod attribution;
mod bus;
mod faults;
mod goals;
mod hand;
mod no_alloc;
mod pty;
