//! The training subjects' frames for the diagnostics that measure a tracker constant
//! on them (never on the test scripts): `brow_fade.rs`, `lip_line.rs`.

use facecast_protocol::NUM_POINTS;
use facecast_sim::simulator::Simulator;
use facecast_track::fields::{Fields, Pyramid};
use glam::Vec2;

/// Frame 10 of each training subject (`facecast_sender::learn::TRAINING_SEEDS`): its
/// seed, the dark-field pyramid the tracker would build, the true 2D points and the
/// true inter-pupil distance in pixels.
pub fn frames() -> impl Iterator<Item = (u64, Pyramid, [Vec2; NUM_POINTS], f32)> {
    facecast_sender::learn::TRAINING_SEEDS.map(|seed| {
        let script = facecast_sender::learn::training_script(seed).unwrap();
        let mut sim = Simulator::new(script).unwrap();
        let f = sim.render(10);
        let tp = f.truth.points.expect("training frames carry points");
        let mut fields = Fields::default();
        fields.split(&f.frame).unwrap();
        let mut pyr = Pyramid::default();
        pyr.build(&fields);
        let p: [Vec2; NUM_POINTS] = std::array::from_fn(|i| Vec2::from(tp[i]));
        let ipd = p[11].distance(p[10]);
        (seed, pyr, p, ipd)
    })
}
