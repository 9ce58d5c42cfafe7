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
//! The renderer ([`render`], wgpu) and the daemon (the `facecast-receiver` binary)
//! sit on top of these stages.
#![warn(missing_docs)]

pub mod animate;
pub mod avatar;
pub mod builtin;
pub mod conceal;
pub mod eval;
pub mod pipeline;
pub mod render;

pub use avatar::{Animator, Avatar, AvatarFrame, AvatarParts};
pub use pipeline::{Pipeline, PipelineStats};
