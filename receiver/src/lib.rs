//! facecast's receiver: from decoded frame parameters to a moving avatar.
//!
//! The stages follow the paper's figure 4 and section 6, each a plain type over plain
//! data, none reading the clock or a socket (the caller passes every instant):
//!
//! 1. [`conceal::order`]: datagrams and calibrations in, frames out in sequence order;
//!    loss, reordering, duplicates and early datagrams of a new epoch handled.
//! 2. [`animate::mp_to_ap`]: the 2D motion parameters taken back to the front view as
//!    3D animation parameters (section 3.1).
//! 3. [`conceal::monitor`]: outliers and invalid points held, lost frames held then
//!    eased, a long loss eased to neutral (section 6).
//! 4. [`avatar`]: the APs adapted to the avatar ([`animate::adapt`], section 3.2), the
//!    lids and eyeballs moved ([`animate::eyelid`], section 4.1), every other vertex
//!    inferred from a precomputed table ([`animate::inference`], section 4.2), then the
//!    head turned to the current view.
//!
//! [`Pipeline`] joins them; [`builtin`] makes the avatars "male", "female" and any
//! OBJ with its landmark file; [`eval`] scores the APs against 3D ground truth.
//!
//! The renderer ([`render`], wgpu) and the daemon (the `facecast-receiver` binary)
//! sit on top of these stages.
//!
//! # Example
//! ```
//! use std::time::{Duration, Instant};
//! use facecast_protocol::{Calibration, FrameParams, NUM_POINTS, Pose, encode};
//! use facecast_receiver::{Pipeline, builtin::builtin, conceal::ConcealConfig};
//!
//! let calib = Calibration { epoch: 1, ..Calibration::generic() };
//! let mut frame = FrameParams::no_face(0, 0, 1);
//! frame.face = true;
//! frame.pose = Pose { yaw_deg: 15.0, ..Pose::FRONTAL };
//! frame.translation = [320.0, 240.0];
//! frame.scale = 1.75;
//! frame.points = calib.project(frame.pose, frame.translation, frame.scale);
//! frame.points[20][1] += 12.0; // the jaw drops
//! frame.valid = [true; NUM_POINTS];
//! frame.eye_open = [1.0; 2];
//!
//! let t0 = Instant::now();
//! let mut receiver = Pipeline::new(builtin("female")?, ConcealConfig::default());
//! receiver.push_datagram(&encode(&frame, &calib), t0); // before its calibration: held
//! receiver.push_calibration(calib, t0 + Duration::from_millis(5)).unwrap();
//! let avatar = receiver.frame_at(t0 + Duration::from_millis(10));
//! assert!(avatar.posed.iter().all(|v| v.is_finite()));
//! assert_eq!(receiver.stats().order.delivered, 1);
//! # Ok::<(), facecast_receiver::avatar::AvatarError>(())
//! ```
#![warn(missing_docs)]

pub mod animate;
pub mod avatar;
pub mod bench;
pub mod builtin;
pub mod conceal;
pub mod daemon;
pub mod eval;
pub mod pipeline;
pub mod render;

pub use avatar::{Animator, Avatar, AvatarFrame, AvatarParts};
pub use pipeline::{Pipeline, PipelineStats};
