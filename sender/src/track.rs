//! `facecast-sender track`: the tracker run offline over any source, writing the frame
//! records, and on request the 64-byte packets and the calibrations issued.

use std::io::Write;

use facecast_protocol::record::{FrameRecord, write_record};
use facecast_protocol::{Calibration, encode};
use facecast_track::{Status, Tracker};

use crate::source::{Source, SourceError};

/// What a run produced.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrackSummary {
    /// Frames tracked.
    pub frames: u64,
    /// Frames with a face.
    pub with_face: u64,
    /// Every calibration issued, in order.
    pub calibrations: Vec<Calibration>,
    /// The last status, for advice (for example a camera without active IR).
    pub last_status: Option<Status>,
}

/// What can go wrong while tracking a source.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrackRunError {
    /// The source failed.
    #[error(transparent)]
    Source(#[from] SourceError),
    /// The tracker refused a frame.
    #[error("frame {frame}: {source}")]
    Track {
        /// Frame index.
        frame: u64,
        /// What the tracker said.
        source: facecast_track::TrackError,
    },
    /// Writing an output failed.
    #[error("writing the output: {0}")]
    Io(#[from] std::io::Error),
}

/// Track up to `frames` frames of `source`, writing one record per frame to `records`
/// and, when given, the packets back to back to `packets`. `progress` is called with
/// the frame count after each frame.
///
/// # Errors
/// [`TrackRunError`] for a failing source, a frame the tracker cannot take, or an
/// output that cannot be written.
pub fn track(
    source: &mut dyn Source,
    tracker: &mut Tracker,
    frames: Option<u64>,
    mut records: impl Write,
    mut packets: Option<&mut dyn Write>,
    mut progress: impl FnMut(u64),
) -> Result<TrackSummary, TrackRunError> {
    let mut summary = TrackSummary::default();
    let mut calib = Calibration::generic();
    while frames.is_none_or(|n| summary.frames < n) {
        let Some(frame) = source.next_frame()? else { break };
        let out = tracker.track(&frame).map_err(|source| TrackRunError::Track {
            frame: summary.frames,
            source,
        })?;
        if let Some(c) = &out.calibration {
            calib = c.clone();
            summary.calibrations.push(c.clone());
        }
        if out.params.face {
            summary.with_face += 1;
        }
        write_record(
            &mut records,
            &FrameRecord::from_params(summary.frames, &out.params),
        )?;
        if let Some(p) = packets.as_deref_mut() {
            // Frames before the first calibration refer to the generic layout (epoch 0).
            let c = if out.params.epoch == calib.epoch {
                &calib
            } else {
                &Calibration::generic()
            };
            p.write_all(&encode(&out.params, c))?;
        }
        summary.last_status = Some(out.status);
        summary.frames += 1;
        progress(summary.frames);
    }
    records.flush()?;
    if let Some(p) = packets {
        p.flush()?;
    }
    Ok(summary)
}
