//! facecast's active-IR face tracker: one interlaced frame and its capture time in,
//! one [`facecast_protocol::FrameParams`] out (paper section 2).
//!
//! It is a library of plain stages over plain data and does no I/O: it never opens a
//! camera, reads the clock or sees ground truth (it does not depend on the simulated
//! camera). Frame sources and record files belong to the sender.
#![warn(missing_docs)]

pub mod calibrate;
pub mod ellipse;
pub mod error;
pub mod features;
pub mod fields;
pub mod gabor;
pub mod gaze;
pub mod glint;
pub mod jet;
pub mod kalman;
pub mod mouth;
pub mod parallax;
pub mod pattern;
pub mod pose;
pub mod pupil;
pub mod surface;
pub mod tracker;
pub mod verify;

pub use error::TrackError;
pub use features::ModelJets;
pub use tracker::{Status, TrackOutput, Tracker, TrackerConfig};
