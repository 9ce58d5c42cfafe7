//! Holding a display rate above the data rate: frames arrive at 15–30 fps, a window
//! shows 60 Hz. The display runs one frame interval behind the data and blends the
//! last two frames' vertices, so motion is smooth and never extrapolated.

use glam::Vec3;

/// The last two frames' vertices and when each arrived.
#[derive(Clone, Debug, Default)]
pub struct Interpolator {
    prev: Option<(f64, Vec<Vec3>)>,
    last: Option<(f64, Vec<Vec3>)>,
    out: Vec<Vec3>,
}

impl Interpolator {
    /// An empty interpolator.
    pub fn new() -> Interpolator {
        Interpolator::default()
    }

    /// A frame's vertices arrived at `t` seconds. A frame with another vertex count (a
    /// new avatar) starts afresh.
    pub fn push(&mut self, t: f64, positions: &[Vec3]) {
        let fits = self
            .last
            .as_ref()
            .is_some_and(|(_, v)| v.len() == positions.len());
        if !fits {
            self.prev = None;
        }
        let mut buf = match self.prev.take() {
            Some((_, b)) => b,
            None => Vec::new(),
        };
        buf.clear();
        buf.extend_from_slice(positions);
        self.prev = if fits { self.last.take() } else { None };
        self.last = Some((t, buf));
    }

    /// The vertices to show at display time `t`: from the previous frame at the last
    /// frame's arrival to the last frame one interval later, then held. `None` before
    /// any frame.
    pub fn sample(&mut self, t: f64) -> Option<&[Vec3]> {
        let (tl, last) = self.last.as_ref()?;
        let Some((tp, prev)) = self.prev.as_ref() else {
            return Some(last);
        };
        let span = tl - tp;
        let f = if span > 0.0 {
            ((t - tl) / span).clamp(0.0, 1.0) as f32
        } else {
            1.0
        };
        self.out.clear();
        self.out.extend(prev.iter().zip(last).map(|(a, b)| a.lerp(*b, f)));
        Some(&self.out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blends_the_last_two_frames_one_interval_behind() {
        let mut i = Interpolator::new();
        assert!(i.sample(0.0).is_none());
        i.push(0.0, &[Vec3::ZERO]);
        assert_eq!(i.sample(0.01).unwrap(), &[Vec3::ZERO]);
        i.push(1.0 / 30.0, &[Vec3::X * 3.0]);
        // At 60 Hz: the arrival shows the previous frame, half an interval later half-way.
        assert_eq!(i.sample(1.0 / 30.0).unwrap(), &[Vec3::ZERO]);
        let mid = i.sample(1.0 / 30.0 + 1.0 / 60.0).unwrap()[0];
        assert!((mid.x - 1.5).abs() < 1e-4, "{mid}");
        // Held after one interval: no extrapolation.
        assert_eq!(i.sample(1.0).unwrap(), &[Vec3::X * 3.0]);
    }

    #[test]
    fn a_new_vertex_count_starts_afresh() {
        let mut i = Interpolator::new();
        i.push(0.0, &[Vec3::ZERO]);
        i.push(0.1, &[Vec3::ONE, Vec3::ONE]);
        assert_eq!(i.sample(0.1).unwrap(), &[Vec3::ONE, Vec3::ONE]);
    }
}
