//! A token bucket, the rate limit on what a peer can make this side process: frame
//! datagrams (sized from the caller's Hello) and, in the receiver daemon, Pings.
//!
//! Sans-IO: every call passes `now`, so the bucket is tested on made-up instants.

use std::time::{Duration, Instant};

/// How many times the announced frame rate a peer may send datagrams at before the
/// excess is dropped. A sender sends one datagram per frame; the headroom covers
/// duplicates, bursts after a stall on the path, and a redundancy mode with a second
/// datagram per frame.
pub const DATAGRAM_HEADROOM: f64 = 4.0;

/// Seconds of datagrams at the limited rate a peer may send in one burst.
pub const DATAGRAM_BURST_S: f64 = 2.0;

/// The highest frame rate a Hello may announce; the limit when the peer's rate is not
/// known.
pub use facecast_protocol::control::MAX_FPS;

/// A token bucket (RFC 2697's single-rate form without colours): `rate` tokens a second
/// up to `burst`; each event takes one token or is refused.
#[derive(Clone, Debug)]
pub struct RateLimit {
    rate: f64,
    burst: f64,
    tokens: f64,
    last: Option<Instant>,
}

impl RateLimit {
    /// A full bucket: `burst` events at once, then `rate` a second. `rate` and `burst`
    /// are clamped to at least one.
    pub fn new(rate_per_s: f64, burst: f64) -> RateLimit {
        let rate = if rate_per_s.is_finite() {
            rate_per_s.max(1.0)
        } else {
            1.0
        };
        let burst = if burst.is_finite() { burst.max(1.0) } else { 1.0 };
        RateLimit {
            rate,
            burst,
            tokens: burst,
            last: None,
        }
    }

    /// The limit on frame datagrams from a peer that announced `fps` frames a second:
    /// [`DATAGRAM_HEADROOM`] times that rate, bursts of [`DATAGRAM_BURST_S`] seconds
    /// of it (at least 64 datagrams).
    pub fn for_frames(fps: f32) -> RateLimit {
        let fps = if fps.is_finite() && fps > 0.0 {
            fps.min(MAX_FPS)
        } else {
            MAX_FPS
        };
        let rate = DATAGRAM_HEADROOM * f64::from(fps);
        RateLimit::new(rate, (rate * DATAGRAM_BURST_S).max(64.0))
    }

    /// Events a second allowed in the long run.
    pub fn rate(&self) -> f64 {
        self.rate
    }

    /// Events allowed at once.
    pub fn burst(&self) -> f64 {
        self.burst
    }

    /// Take one token at `now`: `true` if the event is allowed. Instants before the
    /// last one add no tokens.
    pub fn allow(&mut self, now: Instant) -> bool {
        if let Some(last) = self.last {
            let dt = now.saturating_duration_since(last).as_secs_f64();
            self.tokens = (self.tokens + dt * self.rate).min(self.burst);
        }
        self.last = Some(self.last.map_or(now, |l| l.max(now)));
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            true
        } else {
            false
        }
    }

    /// The time until one more event is allowed, from the last `allow`.
    pub fn wait(&self) -> Duration {
        Duration::from_secs_f64(((1.0 - self.tokens) / self.rate).max(0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_burst_then_the_rate() {
        let t0 = Instant::now();
        let mut l = RateLimit::new(10.0, 5.0);
        let first: usize = (0..100).filter(|_| l.allow(t0)).count();
        assert_eq!(first, 5);
        // One second later: 10 more, never more than the burst at once.
        let t1 = t0 + Duration::from_secs(1);
        assert_eq!((0..100).filter(|_| l.allow(t1)).count(), 5);
        // Spread evenly at the rate, every event passes.
        let mut l = RateLimit::new(10.0, 1.0);
        let passed = (0..50)
            .filter(|k| l.allow(t0 + Duration::from_millis(100 * k)))
            .count();
        assert_eq!(passed, 50);
        assert!(!l.allow(t0 + Duration::from_millis(4_950)));
        assert!(l.wait() > Duration::ZERO);
        // A clock that steps back adds nothing.
        assert!(!l.allow(t0));
    }

    #[test]
    fn a_flood_passes_at_the_rate_only() {
        // 20,000 datagrams a second for 3 s against a 30 fps caller's limit.
        let t0 = Instant::now();
        let mut l = RateLimit::for_frames(30.0);
        assert_eq!(l.rate(), 120.0);
        assert_eq!(l.burst(), 240.0);
        let passed = (0..60_000u64)
            .filter(|k| l.allow(t0 + Duration::from_micros(50 * k)))
            .count() as f64;
        assert!((passed - (240.0 + 3.0 * 120.0)).abs() <= 2.0, "{passed}");
        // Nonsense rates fall back to the protocol's maximum, never to zero.
        assert_eq!(RateLimit::for_frames(f32::NAN).rate(), 960.0);
        assert_eq!(RateLimit::for_frames(1e9).rate(), 960.0);
        assert_eq!(RateLimit::new(0.0, 0.0).burst(), 1.0);
    }
}
