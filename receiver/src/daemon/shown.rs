//! A tap on what the receiver shows: for each picture the daemon renders, the
//! concealed animation data behind it, keyed by the sequence number it stands for.
//! `facecast demo` joins it with the sender's truth to score what the avatar SHOWED
//! under loss (lost frames included), not only what was tracked.

use std::sync::Arc;
use std::time::Instant;

use crate::conceal::{FaceState, Status};

/// One picture the receiver rendered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shown {
    /// The frame the picture stands for: the frame just delivered, or, for a picture
    /// rendered while frames are missing, the last delivered one plus the frame
    /// intervals since it arrived.
    pub sequence: u64,
    /// The picture shows that frame's own data (`false`: concealment stood in).
    pub delivered: bool,
    /// When it was rendered.
    pub at: Instant,
    /// The concealment's status then.
    pub status: Status,
    /// The animation data shown (APs in the source's calibration units).
    pub state: FaceState,
    /// The source's inter-pupil distance in those units.
    pub source_ipd: f32,
}

/// A callback for every [`Shown`] picture, called on the receiving task (keep it
/// short).
#[derive(Clone)]
pub struct ShownTap(Arc<dyn Fn(&Shown) + Send + Sync>);

impl ShownTap {
    /// A tap calling `f`.
    pub fn new(f: impl Fn(&Shown) + Send + Sync + 'static) -> ShownTap {
        ShownTap(Arc::new(f))
    }

    /// Report one picture.
    pub fn call(&self, s: &Shown) {
        (self.0)(s)
    }
}

impl std::fmt::Debug for ShownTap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ShownTap")
    }
}
