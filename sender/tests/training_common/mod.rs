//! Simulated frames as the tracker's diagnostics on the training subjects (never the
//! test scripts) need them: `brow_fade.rs`, `lip_line.rs`, `lip_proportion.rs`.

#![allow(dead_code)] // each test binary uses its own part

use facecast_protocol::NUM_POINTS;
use facecast_sim::simulator::Simulator;
use facecast_track::fields::{Fields, Pyramid};
use glam::Vec2;

/// Frame `n` of `sim`: the dark-field pyramid the tracker would build, the true 2D
/// points and the true inter-pupil distance in pixels.
pub fn frame(sim: &mut Simulator, n: u64) -> (Pyramid, [Vec2; NUM_POINTS], f32) {
    let f = sim.render(n);
    let tp = f.truth.points.expect("simulated frames carry points");
    let mut fields = Fields::default();
    fields.split(&f.frame).unwrap();
    let mut pyr = Pyramid::default();
    pyr.build(&fields);
    let p: [Vec2; NUM_POINTS] = std::array::from_fn(|i| Vec2::from(tp[i]));
    let ipd = p[11].distance(p[10]);
    (pyr, p, ipd)
}

/// Frame 10 of each training subject (`facecast_sender::learn::TRAINING_SEEDS`), with
/// its seed.
pub fn frames() -> impl Iterator<Item = (u64, Pyramid, [Vec2; NUM_POINTS], f32)> {
    facecast_sender::learn::TRAINING_SEEDS.map(|seed| {
        let script = facecast_sender::learn::training_script(seed).unwrap();
        let mut sim = Simulator::new(script).unwrap();
        let (pyr, p, ipd) = frame(&mut sim, 10);
        (seed, pyr, p, ipd)
    })
}
