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
    /// Median capture-to-arrival latency estimate, ms.
    pub latency_ms_p50: Option<f64>,
    /// 99th percentile of the same.
    pub latency_ms_p99: Option<f64>,
    /// Frames rendered.
    pub frames_rendered: u64,
    /// Frames written to the recording.
    pub frames_recorded: u64,
    /// Datagrams that did not decode.
    pub frames_malformed: u64,
    /// Seconds the call lasted.
    pub duration_s: f64,
    /// The avatar shown.
    pub avatar: String,
}

impl StatsFile {
    /// Fill the frame counts from the pipeline's counters.
    pub fn set_pipeline(&mut self, s: &PipelineStats) {
        self.frames_received = s.order.delivered;
        self.frames_lost = s.order.lost + s.order.late;
        self.frames_late = s.order.late;
        self.frames_malformed = s.order.malformed;
        self.frames_concealed = s.order.lost + s.order.late + s.order.malformed + s.monitor.outlier_poses;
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

/// Capture-to-arrival latency without synchronised clocks: each frame's
/// `arrival − capture` on the two clocks is the latency plus a constant offset. The
/// smallest such value is taken as the path's one-way delay, half the RTT (a frame
/// with no queueing), so each frame's latency is `(arrival − capture) − min + RTT/2`.
#[derive(Clone, Debug, Default)]
pub struct Latency {
    offsets_ms: Vec<f64>,
    last_capture_ms: Option<u64>,
}

impl Latency {
    /// A frame captured at `capture_ms_wire` (the packet's 20-bit wrapped milliseconds)
    /// arrived at `arrival_ms` on the receiver's clock.
    pub fn push(&mut self, capture_ms_wire: u32, arrival_ms: f64) {
        let capture = match self.last_capture_ms {
            Some(r) => facecast_protocol::codec::extend(r, capture_ms_wire as u64, 20),
            None => capture_ms_wire as u64,
        };
        self.last_capture_ms = Some(capture);
        if self.offsets_ms.len() < 1_000_000 {
            self.offsets_ms.push(arrival_ms - capture as f64);
        }
    }

    /// The `p`-quantile (0..1) of the estimate with round-trip time `rtt_ms`.
    pub fn quantile(&self, p: f64, rtt_ms: f64) -> Option<f64> {
        if self.offsets_ms.is_empty() {
            return None;
        }
        let mut v = self.offsets_ms.clone();
        v.sort_by(f64::total_cmp);
        let min = v[0];
        let k = ((v.len() - 1) as f64 * p.clamp(0.0, 1.0)).round() as usize;
        Some(v[k] - min + rtt_ms / 2.0)
    }

    /// The `p`-quantile (0..1) when the arrival clock and the capture clock count from
    /// one epoch and differ by `offset_ms` (capture clock minus arrival clock, RFC 5905
    /// §8): each frame's latency is `arrival − capture + offset`, taken modulo the
    /// packet's 2^20 ms clock into −2^19..2^19 ms, since a packet carries only the low
    /// 20 bits of its capture time.
    pub fn quantile_synced(&self, p: f64, offset_ms: f64) -> Option<f64> {
        if self.offsets_ms.is_empty() {
            return None;
        }
        let wrap = (1u64 << 20) as f64;
        let mut v: Vec<f64> = self
            .offsets_ms
            .iter()
            .map(|d| (d + offset_ms + wrap / 2.0).rem_euclid(wrap) - wrap / 2.0)
            .collect();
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
        assert!(l.quantile(0.5, 10.0).is_none());
        // Clocks 5000 ms apart; delays 20, 20, 30, 60 ms.
        for (k, d) in [20.0, 20.0, 30.0, 60.0].iter().enumerate() {
            let cap = (k as u32) * 33;
            l.push(cap, 5000.0 + cap as f64 + d);
        }
        assert_eq!(l.quantile(0.0, 10.0), Some(5.0));
        assert_eq!(l.quantile(1.0, 10.0), Some(45.0));
    }

    #[test]
    fn synced_latency_adds_the_offset_and_ignores_the_wire_wrap() {
        let mut l = Latency::default();
        assert!(l.quantile_synced(0.5, 0.0).is_none());
        // The receiver's clock is 3 s behind the sender's and 40 wraps ahead of the
        // packet's 20-bit milliseconds; delays 20 and 30 ms.
        let wrap = (1u64 << 20) as f64;
        for (k, d) in [20.0, 30.0].iter().enumerate() {
            let cap = 1000 + (k as u32) * 33;
            l.push(cap, 40.0 * wrap + cap as f64 - 3000.0 + d);
        }
        assert_eq!(l.quantile_synced(0.0, 3000.0), Some(20.0));
        assert_eq!(l.quantile_synced(1.0, 3000.0), Some(30.0));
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
        assert_eq!(l.quantile(1.0, 0.0), Some(0.0));
    }
}
