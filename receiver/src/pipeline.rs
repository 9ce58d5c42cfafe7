//! The receiver's stages joined: datagrams and calibrations in, avatar frames out
//! (BRIEF.md, "Shape": decode → order/loss by sequence → MP→AP → outlier check on the
//! APs → adapt → animate). Sans-IO: the daemon passes every datagram, calibration and
//! instant, and asks for a frame whenever it renders.

use std::time::Instant;

use facecast_protocol::Calibration;

use crate::avatar::{Animator, Avatar, AvatarFrame};
use crate::conceal::{ConcealConfig, Concealer, FaceState, MonitorStats, OrderStats, Orderer, Status};

/// Counters of both concealment stages.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PipelineStats {
    /// Sequence and epoch ordering.
    pub order: OrderStats,
    /// The animation-data check.
    pub monitor: MonitorStats,
}

/// One avatar driven by one incoming stream.
#[derive(Debug)]
pub struct Pipeline {
    orderer: Orderer,
    concealer: Concealer,
    animator: Animator,
    /// Sequence number of the last frame delivered.
    last_sequence: Option<u64>,
}

impl Pipeline {
    /// A pipeline for `avatar`; until a calibration arrives the source is the generic
    /// subject (epoch 0).
    pub fn new(avatar: Avatar, cfg: ConcealConfig) -> Pipeline {
        let orderer = Orderer::new();
        let animator = Animator::new(avatar, orderer.calibration());
        Pipeline {
            orderer,
            concealer: Concealer::new(cfg),
            animator,
            last_sequence: None,
        }
    }

    /// A calibration from the control stream, received at `now`; datagrams held for it
    /// are animated.
    ///
    /// # Errors
    /// The calibration's validation message when it is unusable; it is then ignored.
    pub fn push_calibration(&mut self, calib: Calibration, now: Instant) -> Result<(), &'static str> {
        self.orderer.push_calibration(calib)?;
        self.drain(now);
        Ok(())
    }

    /// A datagram received at `now`. Never fails: what is wrong is counted.
    pub fn push_datagram(&mut self, bytes: &[u8], now: Instant) {
        self.orderer.push_datagram(bytes);
        self.drain(now);
    }

    fn drain(&mut self, now: Instant) {
        while let Some(d) = self.orderer.poll_frame() {
            let calib = self.orderer.calibration();
            if d.new_epoch {
                let ratio = calib.ipd / self.animator.source_ipd();
                self.concealer.new_epoch(ratio);
                self.animator.set_source(calib);
            }
            self.concealer.push(&d.params, calib, now);
            self.last_sequence = Some(d.params.sequence);
        }
    }

    /// The avatar as it should look at `now`.
    pub fn frame_at(&mut self, now: Instant) -> AvatarFrame<'_> {
        let state = *self.concealer.state_at(now);
        self.animator.animate(&state)
    }

    /// The concealed animation data as of `now` (what [`Pipeline::frame_at`] animates),
    /// APs in the source's calibration units (see [`Pipeline::source_ipd`]).
    pub fn state_at(&mut self, now: Instant) -> FaceState {
        *self.concealer.state_at(now)
    }

    /// The source subject's inter-pupil distance in its current calibration's units:
    /// the scale of [`FaceState::deltas`].
    pub fn source_ipd(&self) -> f32 {
        self.animator.source_ipd()
    }

    /// Sequence number of the last frame delivered, if any.
    pub fn last_sequence(&self) -> Option<u64> {
        self.last_sequence
    }

    /// The current calibration of the incoming stream.
    pub fn calibration(&self) -> &Calibration {
        self.orderer.calibration()
    }

    /// Where the concealment stands.
    pub fn status(&self) -> Status {
        self.concealer.status()
    }

    /// The counters so far.
    pub fn stats(&self) -> PipelineStats {
        PipelineStats {
            order: self.orderer.stats(),
            monitor: self.concealer.stats(),
        }
    }

    /// The animator (avatar and adaptation).
    pub fn animator(&self) -> &Animator {
        &self.animator
    }
}
