//! Concealment and reset (paper, section 6): first by sequence number and epoch
//! ([`order`]), then on the animation data after MP → AP ([`monitor`]).

pub mod monitor;
pub mod order;

pub use monitor::{ConcealConfig, Concealer, FaceState, MonitorStats, Status};
pub use order::{Delivered, OrderStats, Orderer};
