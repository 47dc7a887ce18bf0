#![doc = include_str!("../README.md")]

pub mod control_table;
pub mod crc;
mod decoder;
mod error;
pub mod fast;
pub mod instruction;
pub mod packet;
mod status;
pub mod stuffing;

pub use decoder::Decoder;
pub use error::{Error, Result};
pub use instruction::{BackupOp, BulkReadEntry, BulkWriteEntry, Instruction, ResetScope, SyncWriteEntry};
pub use packet::{BROADCAST_ID, MAX_ID, Packet};
pub use status::{ErrorNumber, StatusError};
