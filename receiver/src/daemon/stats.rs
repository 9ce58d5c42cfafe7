//! The stats file of BRIEF.md ("Machine-readable reports") and the latency estimate.

use std::path::Path;

use crate::PipelineStats;
use anyhow::Context;
use serde::Serialize;

/// One call's figures, written as JSON when the daemon stops or the caller says Bye.
#[derive(Clone, Debug, Default, Serialize)]
pub struct StatsFile {
    /// Frames the sender says it sent (its Bye); `null` when no Bye came.
    pub frames_sent: Option<u64>,
    /// Frames delivered in sequence order.
    pub frames_received: u64,
    /// Frames the concealment stood in for: lost, late, malformed and held poses.
    pub frames_concealed: u64,
    /// Frames sent that the avatar never showed from their own data: they never
    /// arrived, or arrived after a later frame had been shown (`frames_late`). With the
    /// sender's count (its Bye) this is exact: `frames_received + frames_lost =
    /// frames_sent` ([`StatsFile::settle_with_sender_count`]).
    pub frames_lost: u64,
    /// Of `frames_lost`, those that did arrive, but after a later frame (reordered by
    /// the network); the receiver plays frames as they come, without a jitter buffer.
    pub frames_late: u64,
    /// Frame payload, sender to receiver, kbit/s (1000 bit/s).
    pub payload_kbps_up: f64,
    /// UDP bytes with UDP/IP headers, sender to receiver, kbit/s.
    pub wire_kbps_up: f64,
    /// UDP bytes with UDP/IP headers, receiver to sender, kbit/s.
    pub wire_kbps_down: f64,
    /// Median latency from capture (sender's clock) to the rendered picture (the
    /// receiver's headless render read back), ms. On one clock in `facecast demo`, with
    /// the Ping/Pong offset in `facecast call`, else estimated ([`Latency`]).
    pub latency_ms_p50: Option<f64>,
    /// 99th percentile of the same.
    pub latency_ms_p99: Option<f64>,
    /// Median latency from capture to the datagram's arrival, ms (the network's share).
    pub arrival_latency_ms_p50: Option<f64>,
    /// 99th percentile of the same.
    pub arrival_latency_ms_p99: Option<f64>,
    /// How the latencies were measured: `"one clock"`, `"ping offset"` or
    /// `"estimated"` (from the fastest frame and the RTT).
    pub latency_clock: Option<String>,
    /// Frames rendered.
    pub frames_rendered: u64,
    /// Frames written to the recording.
    pub frames_recorded: u64,
    /// Datagrams that did not decode.
    pub frames_malformed: u64,
    /// Frames delivered from the copy a redundant datagram carried because their own
    /// datagram never came (counted in `frames_received`, never in `frames_lost`).
    pub frames_recovered: u64,
    /// Datagrams that carried the previous frame's packet too (`--redundancy`).
    pub datagrams_redundant: u64,
    /// Seconds the call lasted.
    pub duration_s: f64,
    /// The avatar shown.
    pub avatar: String,
    /// The focal length of the sender's camera, pixels, when its Hello gave one: MP →
    /// AP then inverted that pinhole rather than weak perspective.
    pub sender_focal_px: Option<f32>,
    /// Datagrams over the caller's rate limit (4× its Hello's frame rate), dropped
    /// before decoding (`docs/security.md`).
    pub datagrams_rate_limited: u64,
    /// Datagrams that were not 64 bytes long, dropped before decoding.
    pub datagrams_wrong_length: u64,
    /// Control messages with no place in a running call (a second Hello, a Welcome,
    /// a Refuse, a Pong), dropped.
    pub control_ignored: u64,
    /// Pings and Calibrations over their rate limits, dropped.
    pub control_rate_limited: u64,
    /// Why the receiver closed the call as a protocol violation (bytes on the control
    /// stream that are not a valid message), if it did.
    pub protocol_violation: Option<String>,
}

impl StatsFile {
    /// Fill the frame counts from the pipeline's counters.
    pub fn set_pipeline(&mut self, s: &PipelineStats) {
        self.frames_received = s.order.delivered;
        self.frames_lost = s.order.lost + s.order.late;
        self.frames_late = s.order.late;
        self.frames_malformed = s.order.malformed;
        self.frames_recovered = s.order.recovered;
        self.datagrams_redundant = s.order.redundant;
        self.frames_concealed = s.order.lost + s.order.late + s.order.malformed + s.monitor.outlier_poses;
    }

    /// Fill the counts of what a hostile or broken caller sent: the session's
    /// datagram counters and the control reader's.
    pub fn set_hostile(&mut self, s: &facecast_session::SessionStats, c: &super::guard::ControlCounters) {
        use std::sync::atomic::Ordering::Relaxed;
        self.datagrams_rate_limited = s.rx_rate_limited;
        self.datagrams_wrong_length = s.rx_malformed;
        self.control_ignored = c.ignored.load(Relaxed);
        self.control_rate_limited = c.rate_limited.load(Relaxed);
        self.protocol_violation = c.violation.lock().ok().and_then(|v| v.clone());
    }

    /// Make the loss count exact with the sender's count of frames sent (its Bye):
    /// every frame sent was either shown from its own packet (`frames_received`,
    /// distinct: QUIC delivers a datagram once) or not, so `frames_lost = frames_sent −
    /// frames_received`. The gaps in the sequence numbers alone miss the frames lost
    /// before the first frame delivered, after the last one and across a change of
    /// calibration epoch (where the orderer starts the sequence over), and under heavy
    /// reordering around such a change can count a frame or two twice; they stand only
    /// when no Bye came. What the gap count missed is concealed too (the avatar held or
    /// eased in its place).
    pub fn settle_with_sender_count(&mut self) {
        let Some(sent) = self.frames_sent else { return };
        let lost = sent.saturating_sub(self.frames_received);
        self.frames_concealed = (self.frames_concealed + lost).saturating_sub(self.frames_lost);
        self.frames_lost = lost;
        self.frames_late = self.frames_late.min(lost);
    }

    /// Write as pretty JSON.
    pub fn write(&self, path: &Path) -> anyhow::Result<()> {
        let text = serde_json::to_string_pretty(self)?;
        std::fs::write(path, text + "\n").with_context(|| {
            format!(
                "writing the stats file {}; check the directory exists",
                path.display()
            )
        })
    }
}

/// Latency from capture on the sender's clock to a moment on the receiver's clock
/// (arrival, or the rendered picture), frame by frame.
///
/// Each sample is `t − capture` read on the two clocks: the latency plus the clocks'
/// offset. When the offset is known (the two ends share a clock, as in `facecast demo`,
/// or a call estimated it with Ping/Pong, RFC 5905 §8) it is added back
/// ([`Clocks::Synced`]). Otherwise the smallest `arrival − capture` is taken as the
/// path's one-way delay, half the RTT (a frame with no queueing), and every sample is
/// measured from there ([`Clocks::Estimated`]).
#[derive(Clone, Debug, Default)]
pub struct Latency {
    arrivals_ms: Vec<f64>,
    last_capture_ms: Option<u64>,
}

/// How the sender's clock relates to the receiver's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Clocks {
    /// The capture clock minus the receiver's clock is `offset_ms`, both counting from
    /// one epoch.
    Synced {
        /// Capture clock minus receiver clock, ms.
        offset_ms: f64,
    },
    /// Unknown offset: estimated from the fastest frame and the round-trip time.
    Estimated {
        /// The connection's round-trip time, ms.
        rtt_ms: f64,
    },
}

/// Samples kept per call at most (a 30 fps call of over nine hours), so a long call
/// cannot grow them without bound.
pub const MAX_LATENCY_SAMPLES: usize = 1_000_000;

impl Latency {
    /// A frame captured at `capture_ms_wire` (the packet's 20-bit wrapped milliseconds)
    /// arrived at `arrival_ms` on the receiver's clock. Returns the capture time
    /// extended past the wire's wrap, the base of [`Latency::sample`].
    pub fn push(&mut self, capture_ms_wire: u32, arrival_ms: f64) -> u64 {
        let capture = match self.last_capture_ms {
            Some(r) => facecast_protocol::codec::extend(r, capture_ms_wire as u64, 20),
            None => capture_ms_wire as u64,
        };
        self.last_capture_ms = Some(capture);
        if self.arrivals_ms.len() < MAX_LATENCY_SAMPLES {
            self.arrivals_ms.push(Latency::sample(capture, arrival_ms));
        }
        capture
    }

    /// The raw sample of a frame captured at `capture_ms` (extended, sender clock) and
    /// seen at `at_ms` (receiver clock): latency plus the clocks' offset.
    pub fn sample(capture_ms: u64, at_ms: f64) -> f64 {
        at_ms - capture_ms as f64
    }

    /// The `p`-quantile (0..1) of capture-to-arrival latency, ms.
    pub fn arrival_quantile(&self, p: f64, clocks: Clocks) -> Option<f64> {
        self.quantile_of(&self.arrivals_ms, p, clocks)
    }

    /// The `p`-quantile (0..1) of latency from capture to the moments in `samples`
    /// (raw samples from [`Latency::sample`], e.g. when each picture was rendered), ms,
    /// on the same clock base as the arrivals.
    pub fn quantile_of(&self, samples: &[f64], p: f64, clocks: Clocks) -> Option<f64> {
        if samples.is_empty() {
            return None;
        }
        let wrap = (1u64 << 20) as f64;
        let mut v: Vec<f64> = match clocks {
            // A packet carries only the low 20 bits of its capture time, so with the
            // receiver's clock counting from another epoch the sum is taken modulo
            // 2^20 ms into −2^19..2^19 ms.
            Clocks::Synced { offset_ms } => samples
                .iter()
                .map(|d| (d + offset_ms + wrap / 2.0).rem_euclid(wrap) - wrap / 2.0)
                .collect(),
            Clocks::Estimated { rtt_ms } => {
                let min = self.arrivals_ms.iter().copied().fold(f64::INFINITY, f64::min);
                if !min.is_finite() {
                    return None;
                }
                samples.iter().map(|d| d - min + rtt_ms / 2.0).collect()
            }
        };
        v.sort_by(f64::total_cmp);
        let k = ((v.len() - 1) as f64 * p.clamp(0.0, 1.0)).round() as usize;
        Some(v[k])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latency_is_relative_to_the_fastest_frame_plus_half_the_rtt() {
        let mut l = Latency::default();
        let est = Clocks::Estimated { rtt_ms: 10.0 };
        assert!(l.arrival_quantile(0.5, est).is_none());
        // Clocks 5000 ms apart; delays 20, 20, 30, 60 ms.
        for (k, d) in [20.0, 20.0, 30.0, 60.0].iter().enumerate() {
            let cap = (k as u32) * 33;
            l.push(cap, 5000.0 + cap as f64 + d);
        }
        assert_eq!(l.arrival_quantile(0.0, est), Some(5.0));
        assert_eq!(l.arrival_quantile(1.0, est), Some(45.0));
    }

    #[test]
    fn synced_latency_adds_the_offset_and_ignores_the_wire_wrap() {
        let mut l = Latency::default();
        let synced = Clocks::Synced { offset_ms: 3000.0 };
        assert!(l.arrival_quantile(0.5, synced).is_none());
        // The receiver's clock is 3 s behind the sender's and 40 wraps ahead of the
        // packet's 20-bit milliseconds; delays 20 and 30 ms.
        let wrap = (1u64 << 20) as f64;
        for (k, d) in [20.0, 30.0].iter().enumerate() {
            let cap = 1000 + (k as u32) * 33;
            l.push(cap, 40.0 * wrap + cap as f64 - 3000.0 + d);
        }
        assert_eq!(l.arrival_quantile(0.0, synced), Some(20.0));
        assert_eq!(l.arrival_quantile(1.0, synced), Some(30.0));
    }

    #[test]
    fn the_senders_count_makes_the_loss_exact() {
        let mut s = StatsFile {
            frames_sent: Some(100),
            frames_received: 80,
            // Gaps saw 15 (3 of them late), one frame held as an outlier.
            frames_lost: 15,
            frames_late: 3,
            frames_concealed: 16,
            ..StatsFile::default()
        };
        s.settle_with_sender_count();
        assert_eq!((s.frames_lost, s.frames_late, s.frames_concealed), (20, 3, 21));
        s.settle_with_sender_count();
        assert_eq!((s.frames_lost, s.frames_concealed), (20, 21));
        // An over-count of the gaps is corrected too; without a Bye nothing changes.
        let mut over = StatsFile {
            frames_sent: Some(100),
            frames_received: 80,
            frames_lost: 22,
            frames_concealed: 22,
            ..StatsFile::default()
        };
        over.settle_with_sender_count();
        assert_eq!(over.frames_received + over.frames_lost, 100);
        assert!(over.frames_concealed >= over.frames_lost);
        let mut none = StatsFile {
            frames_lost: 4,
            ..StatsFile::default()
        };
        none.settle_with_sender_count();
        assert_eq!(none.frames_lost, 4);
    }

    #[test]
    fn the_wire_clock_wrap_is_followed() {
        let mut l = Latency::default();
        let wrap = 1u32 << 20;
        l.push(wrap - 10, 0.0);
        l.push(5, 15.0);
        assert_eq!(
            l.arrival_quantile(1.0, Clocks::Estimated { rtt_ms: 0.0 }),
            Some(0.0)
        );
    }

    #[test]
    fn rendered_latency_adds_the_time_after_arrival_on_either_clock_base() {
        let mut l = Latency::default();
        // Clocks 5000 ms apart, 20 ms on the wire; rendered 9 and 12 ms after arrival.
        let mut rendered = Vec::new();
        for (k, r) in [9.0, 12.0].iter().enumerate() {
            let cap = (k as u32) * 33;
            let arrival = 5000.0 + cap as f64 + 20.0;
            let c = l.push(cap, arrival);
            rendered.push(Latency::sample(c, arrival + r));
        }
        let est = Clocks::Estimated { rtt_ms: 40.0 };
        assert_eq!(l.quantile_of(&rendered, 0.0, est), Some(29.0));
        assert_eq!(l.quantile_of(&rendered, 1.0, est), Some(32.0));
        let synced = Clocks::Synced { offset_ms: -5000.0 };
        assert_eq!(l.quantile_of(&rendered, 1.0, synced), Some(32.0));
        assert_eq!(l.arrival_quantile(1.0, synced), Some(20.0));
    }
}
