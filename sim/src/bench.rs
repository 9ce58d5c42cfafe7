//! A plain timing of the simulated camera, for `facecast bench`'s `simulate_frame_s`.
//!
//! The criterion bench (`cargo bench -p facecast-sim`) is the careful measurement; this
//! is the quick one a user runs on their machine. It reads the clock, which no stage
//! does: it is a tool, not a stage.

use std::time::Instant;

use facecast_protocol::GrayFrame;

use crate::script::Script;
use crate::simulator::{SimError, Simulator};

/// Seconds per interlaced frame (two fields, shading, sensor and truth) of the built-in
/// performance at 640×480 on the calling thread, the mean over `frames` frames spread
/// through the performance, after two warm-up frames.
///
/// # Errors
/// [`SimError`] if the built-in subject cannot be built (it always can).
pub fn simulate_frame_s(frames: u64) -> Result<f64, SimError> {
    let script = Script::default_performance();
    let count = script.frame_count().max(1);
    let mut sim = Simulator::new(script)?;
    let mut frame = GrayFrame::new(sim.camera().width, sim.camera().height);
    for n in 0..2 {
        sim.render_into(n, &mut frame);
    }
    let frames = frames.max(1);
    let start = Instant::now();
    for k in 0..frames {
        sim.render_into((k * 7) % count, &mut frame);
    }
    Ok(start.elapsed().as_secs_f64() / frames as f64)
}

#[cfg(test)]
mod tests {
    #[test]
    fn timing_is_a_positive_number() {
        let s = super::simulate_frame_s(3).unwrap();
        assert!(s.is_finite() && s > 0.0);
    }
}
