//! facecast's wire contract, shared by every other crate.
//!
//! It holds the 22 feature points ([`points`]), one frame of tracking output
//! ([`FrameParams`]), the single pose convention ([`pose::rotation`]), the subject's
//! neutral layout ([`Calibration`]), the JSON Lines frame records ([`record`]), the
//! 64-byte frame packet ([`codec`]) and the datagrams that carry it ([`datagram`]), the control messages ([`control`]) and the Y4M
//! video format ([`y4m`]) the simulated camera writes and the file source reads.
//!
//! It is not a network library: nothing here opens a socket, reads the clock or
//! starts a task (the session crate and the daemons do). Every function is a plain
//! function of its inputs, which is what lets the codec be fuzzed and the stages be
//! tested without a network.
#![warn(missing_docs)]

pub mod calibration;
pub mod calibration_file;
pub mod camera;
pub mod codec;
pub mod control;
pub mod datagram;
pub mod frame;
pub mod params;
pub mod points;
pub mod pose;
pub mod record;
pub mod y4m;

pub use calibration::{Calibration, Epoch};
pub use camera::Pinhole;
pub use codec::{PACKET_LEN, decode, encode};
pub use datagram::{FrameDatagram, REDUNDANT_LEN};
pub use frame::GrayFrame;
pub use params::FrameParams;
pub use points::{FEATURE_POINTS, NUM_POINTS, PointId};
pub use pose::{Pose, rotation};
