#![doc = include_str!("../README.md")]

mod bus;
mod calibration;
pub mod control_table;
pub mod crc;
mod decoder;
#[cfg(feature = "emulator")]
pub mod emulator;
mod error;
pub mod fast;
#[cfg(feature = "hand")]
mod hand;
pub mod instruction;
pub mod packet;
mod serial;
mod servo_status;
mod status;
pub mod stuffing;
mod transport;

pub use bus::{Bus, BusStats, PingInfo, Scan};
pub use calibration::{Calibration, ServoCalibration};
pub use checked_file::SharedIoError;
pub use decoder::Decoder;
pub use error::{Error, Result};
#[cfg(feature = "hand")]
pub use hand::{HandStats, ModelOHand, ModelOParams, PositionLimits, Release};
pub use instruction::{
    BackupOp, BulkReadEntry, BulkWriteEntry, Instruction, ResetScope, SyncWriteEntry,
};
pub use packet::{BROADCAST_ID, MAX_ID, Packet};
pub use serial::{SerialConfig, SerialTransport, set_usb_low_latency};
pub use servo_status::ServoStatus;
pub use status::{ErrorNumber, StatusError};
pub use transport::{Transport, byte_time};
