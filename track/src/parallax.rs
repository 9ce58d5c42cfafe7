//! The parallax of a point's patch: where a jet finds a point on a turned head.
//!
//! A jet matches the patch around its point, and a face is not flat there: an eye
//! corner lies in its socket under the brow's ridge, a mouth corner behind the lips
//! round it. The calibrated jets are taken on a frontal face; when the head nods or
//! turns, the parts of the patch that stand in front of the point move across the image
//! by their depth times the sine of the angle, and the jet's best match follows them,
//! not the point (`head_motion`, camera known: at 24° of pitch either way the eye
//! corners 2 px, the mouth corners 3–4 px and the brows 4 px off, each with the pitch's
//! sign, the pupils and nostrils not; the calibrated jet looked for from the neutral
//! model's place lands there too). A point's patch thus shows it as if it stood at
//! another depth, its *patch depth*, different across and along the image's axes
//! because the structure round it is (the brow's ridge lies above an eye corner, not
//! beside it). The point reported is the jets' less that depth's parallax under the
//! fitted pose, which is zero at the frontal pose the jets were calibrated at.
//!
//! The depths ([`PATCH_DEPTH`]) are learned from the training subjects, whom no shipped
//! script uses, held at head turns to ±25° of yaw and ±18° of pitch (`cargo test
//! --release -p facecast-sender --test learn -- --ignored patch_depth --nocapture`
//! prints them and checks the table against them).
use facecast_protocol::{Calibration, NUM_POINTS};
use glam::{Vec2, Vec3};

use facecast_protocol::pose::rotation;

use crate::pose::PoseFit;

/// Each point's patch depth in front of the point, inter-pupil distances, for the
/// image's x and y axes (the parallax along x is the yaw's, along y the pitch's). Zero
/// for the pupils, which are measured from their own blob, not by jets.
pub const PATCH_DEPTH: [[f32; 2]; NUM_POINTS] = [
    [0.007, 0.073],
    [0.005, 0.029],
    [0.005, 0.053],
    [-0.040, 0.126],
    [0.010, 0.011],
    [-0.080, 0.128],
    [0.010, 0.037],
    [0.009, 0.068],
    [0.011, 0.067],
    [0.026, 0.041],
    [0.000, 0.000],
    [0.000, 0.000],
    [0.104, 0.034],
    [0.042, 0.086],
    [0.068, 0.041],
    [0.066, 0.027],
    [0.063, 0.049],
    [0.055, 0.033],
    [0.037, 0.031],
    [0.063, 0.035],
    [0.077, 0.043],
    [0.083, 0.048],
];

/// Image displacement, under `fit`, of a patch one inter-pupil distance in front of
/// `calib`'s points (towards the camera, the layout's `−z`) relative to the points
/// themselves, less the same at the frontal pose, where the jets are calibrated: the
/// direction a patch depth is measured along. By the rotation alone (weak perspective,
/// with the camera known too: a patch's depth magnifies it with the distance, but the
/// calibrated jets already saw it so).
pub fn per_depth(fit: &PoseFit, calib: &Calibration) -> Vec2 {
    let toward = Vec3::NEG_Z * calib.ipd;
    fit.scale * (rotation(fit.pose) * toward - toward).truncate()
}

/// `points` (the jets' places) moved to where their points are: each less its patch
/// depth's parallax under `fit` (see the module's description).
pub fn correct(points: &mut [Vec2; NUM_POINTS], fit: &PoseFit, calib: &Calibration, depth: &[[f32; 2]; NUM_POINTS]) {
    let d = per_depth(fit, calib);
    for (i, p) in points.iter_mut().enumerate() {
        let kx = if std::env::var("FC_NOX").is_ok() { 0.0 } else { 1.0 };
        *p -= Vec2::new(kx * depth[i][0] * d.x, depth[i][1] * d.y);
    }
}
