//! The animation stages of the paper's sections 3 and 4: MP → AP ([`mp_to_ap`]) and
//! the dynamic inference of non-feature vertices ([`inference`]).

pub mod adapt;
pub mod depth;
pub mod eyelid;
pub mod inference;
pub mod mp_to_ap;

pub use mp_to_ap::{ApError, FrameAps, Pinhole, ViewTransform, frame_aps, frame_aps_with};
