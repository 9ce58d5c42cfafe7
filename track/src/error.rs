//! [`TrackError`]: what the tracker refuses, as one enum at the library boundary.

/// An input the tracker cannot work with. Frames that merely show no face are not
/// errors: they give `face: false` (see [`crate::Status`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TrackError {
    /// The frame's size cannot be split into two fields.
    #[error(
        "frame of {width}x{height} with {len} bytes cannot be tracked: it needs an even height, \
         at least 8x8 pixels and width x height bytes (one interlaced 8-bit grey frame)"
    )]
    FrameSize {
        /// Width of the frame.
        width: usize,
        /// Height of the frame.
        height: usize,
        /// Bytes in its buffer.
        len: usize,
    },
    /// The frame's size changed while tracking.
    #[error(
        "frame size changed from {was_w}x{was_h} to {width}x{height}; start a new tracker for the new source"
    )]
    SizeChanged {
        /// Earlier width.
        was_w: usize,
        /// Earlier height.
        was_h: usize,
        /// New width.
        width: usize,
        /// New height.
        height: usize,
    },
    /// The model-jet file could not be used.
    #[error("model jets: {0}; rebuild them with the command in docs (facecast-sender learn-jets)")]
    ModelJets(String),
}
