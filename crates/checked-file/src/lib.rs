#![doc = include_str!("../README.md")]

mod atomic;
mod container;
mod io;

pub use atomic::{save_atomically, write_atomically};
pub use container::{
    Contents, FileError, MAX_HEADER, PREFIX_LEN, check_length, decode, encode, u32_at, u64_at,
};
pub use io::SharedIoError;
