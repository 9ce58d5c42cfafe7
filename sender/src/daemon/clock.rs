//! The sender's clock (microseconds since the daemon started, the time base of every
//! frame's `capture_time_us` and of Ping/Pong), and the mapping of a live camera's own
//! timestamps onto it.

use std::time::{Duration, Instant};

/// Microseconds since the daemon started, on a monotonic clock. Cheap to copy; every
/// copy reads the same clock.
#[derive(Clone, Copy, Debug)]
pub struct SenderClock {
    origin: Instant,
}

impl SenderClock {
    /// A clock that reads 0 now.
    pub fn start() -> SenderClock {
        SenderClock {
            origin: Instant::now(),
        }
    }

    /// A clock that reads the wall clock's microseconds since the Unix epoch now and
    /// runs on the monotonic clock from there, so the clocks of two machines kept by NTP
    /// read nearly the same (a call measures what is left, RFC 5905 §8). `None` when
    /// the wall clock is before the epoch or the platform cannot express the origin.
    pub fn unix() -> Option<SenderClock> {
        let now = Instant::now();
        let since = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .ok()?;
        now.checked_sub(since).map(|origin| SenderClock { origin })
    }

    /// A clock whose zero is `origin`.
    pub fn from_origin(origin: Instant) -> SenderClock {
        SenderClock { origin }
    }

    /// The instant the clock reads 0.
    pub fn origin(&self) -> Instant {
        self.origin
    }

    /// The clock now, microseconds.
    pub fn now_us(&self) -> u64 {
        self.at_us(Instant::now())
    }

    /// The clock at `t`, microseconds (0 before the origin).
    pub fn at_us(&self, t: Instant) -> u64 {
        let us = t.saturating_duration_since(self.origin).as_micros();
        u64::try_from(us).unwrap_or(u64::MAX)
    }
}

/// How far a live camera's mapped timestamp may trail the sender's clock before the
/// mapping is anchored anew (a camera clock that jumped, or a device reopened).
pub const MAX_CAMERA_LAG: Duration = Duration::from_secs(1);

/// Maps a live camera's timestamps (its own clock, e.g. the kernel's buffer timestamp)
/// onto the sender's clock by a fixed offset taken at the first frame, so that the
/// spacing between exposures is the camera's, not the jitter of when the daemon got
/// round to reading them. The offset is taken again when the mapped time would be in
/// the future, more than [`MAX_CAMERA_LAG`] behind, or earlier than the previous frame.
#[derive(Clone, Copy, Debug, Default)]
pub struct CameraClockMap {
    offset: Option<i128>,
    last: Option<u64>,
}

impl CameraClockMap {
    /// The sender-clock time of a frame stamped `camera_us` that was read at
    /// `now_us` (sender clock).
    pub fn map(&mut self, camera_us: u64, now_us: u64) -> u64 {
        let anchor = i128::from(now_us) - i128::from(camera_us);
        let offset = *self.offset.get_or_insert(anchor);
        let mapped = i128::from(camera_us) + offset;
        let lag = MAX_CAMERA_LAG.as_micros() as i128;
        let usable = mapped <= i128::from(now_us)
            && i128::from(now_us) - mapped <= lag
            && self.last.is_none_or(|l| mapped >= i128::from(l));
        let t = if usable {
            mapped as u64
        } else {
            self.offset = Some(anchor);
            now_us.max(self.last.unwrap_or(0))
        };
        self.last = Some(t);
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_spacing_is_kept_and_jumps_reanchor() {
        let mut m = CameraClockMap::default();
        // First frame: read 2 ms after exposure would be unknowable, so it anchors.
        assert_eq!(m.map(5_000_000, 100_000), 100_000);
        // Read late by jitter, the camera's 33.3 ms spacing stays.
        assert_eq!(m.map(5_033_333, 140_000), 133_333);
        assert_eq!(m.map(5_066_666, 167_000), 166_666);
        // The camera clock jumps back (device reopened): anchored anew at the read time.
        assert_eq!(m.map(10, 300_000), 300_000);
        assert_eq!(m.map(33_343, 334_000), 333_333);
        // A mapped time in the future (camera clock ran fast) is clamped to now.
        assert_eq!(m.map(10_000_000, 400_000), 400_000);
        // Stale by more than a second: re-anchored.
        assert_eq!(m.map(10_000_001, 2_000_000), 2_000_000);
    }

    #[test]
    fn the_sender_clock_counts_from_its_origin() {
        let c = SenderClock::start();
        assert_eq!(c.at_us(c.origin()), 0);
        assert_eq!(c.at_us(c.origin() + Duration::from_millis(5)), 5_000);
        assert!(c.now_us() < 60_000_000);
    }

    #[test]
    fn the_unix_clock_reads_the_wall_clock() {
        let c = SenderClock::unix().expect("a wall clock after 1970");
        let wall = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_micros() as u64;
        // Read a moment apart: within a second of each other.
        assert!(c.now_us().abs_diff(wall) < 1_000_000, "{} vs {wall}", c.now_us());
    }
}
