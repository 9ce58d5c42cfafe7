//! The shape parameters that make one subject, with presets and seeded random subjects.

use serde::{Deserialize, Serialize};

use crate::error::FaceError;
use crate::material::Reflectance;

/// Dimensions of one subject's head, in millimetres, plus its IR reflectances.
///
/// Defaults are those of an average adult; [`ShapeParams::male`] and
/// [`ShapeParams::female`] are two visibly different people and
/// [`ShapeParams::random`] draws further subjects. The generator keeps its topology
/// fixed (same vertex count and connectivity for every subject), so only positions,
/// materials' extents and reflectances differ between subjects.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ShapeParams {
    /// Face width at the cheekbones (bizygomatic breadth), ~140.
    pub face_width: f32,
    /// Nasion (between the eyes) to the bottom of the chin (menton), ~120.
    pub face_height: f32,
    /// Skull width above the ears, ~152.
    pub skull_width: f32,
    /// Front to back of the skull (glabella to the back of the head), ~195.
    pub head_depth: f32,
    /// Jaw width at the angles of the jaw (bigonial breadth), ~115.
    pub jaw_width: f32,
    /// Chin forward projection relative to the face plane, ~6.
    pub chin_projection: f32,
    /// Inter-pupil distance (eyeball centres), 58–70.
    pub ipd: f32,
    /// Width of the eye opening, corner to corner, ~28.
    pub eye_width: f32,
    /// Height of the open eye opening at its middle, ~10.
    pub eye_height: f32,
    /// Iris radius, ~5.8.
    pub iris_radius: f32,
    /// Pupil radius, ~2.8 (the dark-adapted pupil under IR light).
    pub pupil_radius: f32,
    /// Nasion to subnasale (where the nose meets the upper lip), ~50.
    pub nose_length: f32,
    /// Width across the nostril wings (alar breadth), ~34.
    pub nose_width: f32,
    /// How far the nose tip stands out of the face plane, ~22.
    pub nose_projection: f32,
    /// Height of the brow's centre line above the eye centre, ~20.
    pub brow_height: f32,
    /// Vertical thickness of a brow, ~8.
    pub brow_thickness: f32,
    /// Lip fullness factor, 1 = average vermilion (upper ~8, lower ~10 high).
    pub lip_fullness: f32,
    /// Mouth width, corner to corner, ~50.
    pub mouth_width: f32,
    /// Forehead height from the brow line to the hairline, ~50.
    pub forehead_height: f32,
    /// IR albedo of each material.
    pub reflectance: Reflectance,
}

impl Default for ShapeParams {
    fn default() -> Self {
        ShapeParams {
            face_width: 140.0,
            face_height: 120.0,
            skull_width: 152.0,
            head_depth: 195.0,
            jaw_width: 115.0,
            chin_projection: 6.0,
            ipd: 63.0,
            eye_width: 28.0,
            eye_height: 10.0,
            iris_radius: 5.8,
            pupil_radius: 2.8,
            nose_length: 50.0,
            nose_width: 34.0,
            nose_projection: 22.0,
            brow_height: 20.0,
            brow_thickness: 8.0,
            lip_fullness: 1.0,
            mouth_width: 50.0,
            forehead_height: 50.0,
            reflectance: Reflectance::default(),
        }
    }
}

impl ShapeParams {
    /// A man: broad square jaw, long face, large nose, heavy low brows, thin lips.
    pub fn male() -> ShapeParams {
        ShapeParams {
            face_width: 146.0,
            face_height: 128.0,
            skull_width: 156.0,
            head_depth: 200.0,
            jaw_width: 126.0,
            chin_projection: 9.0,
            ipd: 65.0,
            eye_width: 28.0,
            eye_height: 9.0,
            nose_length: 55.0,
            nose_width: 37.0,
            nose_projection: 25.0,
            brow_height: 17.0,
            brow_thickness: 10.0,
            lip_fullness: 0.85,
            mouth_width: 53.0,
            forehead_height: 56.0,
            reflectance: Reflectance {
                skin: 0.58,
                brow: 0.16,
                lip: 0.44,
                hair: 0.14,
                ..Reflectance::default()
            },
            ..ShapeParams::default()
        }
    }

    /// A woman: narrower face and tapered jaw, larger open eyes, small nose, high thin
    /// brows, full lips.
    pub fn female() -> ShapeParams {
        ShapeParams {
            face_width: 132.0,
            face_height: 112.0,
            skull_width: 146.0,
            head_depth: 186.0,
            jaw_width: 102.0,
            chin_projection: 4.0,
            ipd: 61.0,
            eye_width: 29.0,
            eye_height: 11.5,
            nose_length: 46.0,
            nose_width: 31.0,
            nose_projection: 19.0,
            brow_height: 23.0,
            brow_thickness: 6.0,
            lip_fullness: 1.25,
            mouth_width: 48.0,
            forehead_height: 46.0,
            reflectance: Reflectance {
                skin: 0.66,
                brow: 0.24,
                lip: 0.40,
                hair: 0.30,
                ..Reflectance::default()
            },
            ..ShapeParams::default()
        }
    }

    /// A random subject, the same for the same seed on every machine.
    ///
    /// Each dimension is drawn uniformly within an adult range around the default
    /// (for instance the inter-pupil distance in 58–70 mm) with a small splitmix64
    /// generator, so no global RNG state is involved.
    pub fn random(seed: u64) -> ShapeParams {
        let mut rng = SplitMix64(seed);
        let mut u = |lo: f32, hi: f32| lo + (hi - lo) * rng.next_f32();
        ShapeParams {
            face_width: u(128.0, 150.0),
            face_height: u(108.0, 132.0),
            skull_width: u(144.0, 160.0),
            head_depth: u(182.0, 205.0),
            jaw_width: u(98.0, 128.0),
            chin_projection: u(3.0, 10.0),
            ipd: u(58.5, 69.5),
            eye_width: u(26.0, 30.0),
            eye_height: u(8.5, 12.0),
            iris_radius: u(5.5, 6.1),
            pupil_radius: u(2.4, 3.3),
            nose_length: u(44.0, 57.0),
            nose_width: u(30.0, 39.0),
            nose_projection: u(17.0, 27.0),
            brow_height: u(16.0, 24.0),
            brow_thickness: u(5.5, 11.0),
            lip_fullness: u(0.75, 1.3),
            mouth_width: u(45.0, 56.0),
            forehead_height: u(42.0, 60.0),
            reflectance: Reflectance {
                skin: u(0.5, 0.7),
                brow: u(0.12, 0.3),
                lip: u(0.36, 0.5),
                hair: u(0.1, 0.4),
                sclera: u(0.7, 0.8),
                iris: u(0.25, 0.45),
                ..Reflectance::default()
            },
        }
    }
}

impl ShapeParams {
    /// Every dimension with its accepted range (millimetres, or a factor/albedo), in
    /// declaration order: what [`ShapeParams::validate`] checks and
    /// [`ShapeParams::clamped`] enforces. The ranges are wide adult ranges; outside them
    /// the generator's features would collide.
    fn fields_mut(&mut self) -> [(&'static str, &mut f32, f32, f32); 28] {
        let r = &mut self.reflectance;
        [
            ("face_width", &mut self.face_width, 110.0, 165.0),
            ("face_height", &mut self.face_height, 95.0, 145.0),
            ("skull_width", &mut self.skull_width, 130.0, 175.0),
            ("head_depth", &mut self.head_depth, 165.0, 220.0),
            ("jaw_width", &mut self.jaw_width, 85.0, 140.0),
            ("chin_projection", &mut self.chin_projection, 0.0, 15.0),
            ("ipd", &mut self.ipd, 52.0, 75.0),
            ("eye_width", &mut self.eye_width, 22.0, 34.0),
            ("eye_height", &mut self.eye_height, 6.0, 14.0),
            ("iris_radius", &mut self.iris_radius, 4.5, 7.0),
            ("pupil_radius", &mut self.pupil_radius, 1.0, 4.0),
            ("nose_length", &mut self.nose_length, 38.0, 62.0),
            ("nose_width", &mut self.nose_width, 24.0, 45.0),
            ("nose_projection", &mut self.nose_projection, 12.0, 32.0),
            ("brow_height", &mut self.brow_height, 13.0, 28.0),
            ("brow_thickness", &mut self.brow_thickness, 3.0, 14.0),
            ("lip_fullness", &mut self.lip_fullness, 0.5, 1.6),
            ("mouth_width", &mut self.mouth_width, 38.0, 62.0),
            ("forehead_height", &mut self.forehead_height, 35.0, 70.0),
            ("reflectance.skin", &mut r.skin, 0.0, 1.0),
            ("reflectance.brow", &mut r.brow, 0.0, 1.0),
            ("reflectance.lip", &mut r.lip, 0.0, 1.0),
            ("reflectance.hair", &mut r.hair, 0.0, 1.0),
            ("reflectance.sclera", &mut r.sclera, 0.0, 1.0),
            ("reflectance.iris", &mut r.iris, 0.0, 1.0),
            ("reflectance.pupil", &mut r.pupil, 0.0, 1.0),
            ("reflectance.mouth_inside", &mut r.mouth_inside, 0.0, 1.0),
            ("reflectance.nostril", &mut r.nostril, 0.0, 1.0),
        ]
    }

    /// Check that every dimension is a number within its accepted range (use it on
    /// parameters read from a file, to report them rather than silently clamp).
    ///
    /// # Errors
    /// [`FaceError::Shape`] naming the first field out of range, its value and range.
    pub fn validate(&self) -> Result<(), FaceError> {
        let mut copy = self.clone();
        let pupil = copy.pupil_radius;
        let iris = copy.iris_radius;
        for (name, v, lo, hi) in copy.fields_mut() {
            if !(v.is_finite() && *v >= lo && *v <= hi) {
                return Err(FaceError::Shape(format!("{name} is {v}, expected {lo}..={hi}")));
            }
        }
        if pupil >= iris {
            return Err(FaceError::Shape(format!(
                "pupil_radius {pupil} must be smaller than iris_radius {iris}"
            )));
        }
        Ok(())
    }

    /// These parameters with every dimension clamped into its range (a non-number
    /// becomes the default's value), as the generator uses them, so that
    /// [`crate::Head::generate`] never fails.
    pub fn clamped(&self) -> ShapeParams {
        let mut out = self.clone();
        let mut defaults = ShapeParams::default();
        let fallback: Vec<f32> = defaults.fields_mut().iter().map(|(_, v, _, _)| **v).collect();
        for ((_, v, lo, hi), d) in out.fields_mut().into_iter().zip(fallback) {
            *v = if v.is_finite() { v.clamp(lo, hi) } else { d };
        }
        out.pupil_radius = out.pupil_radius.min(out.iris_radius - 0.5);
        out
    }
}

/// splitmix64 (Steele, Lea, Flood 2014): a tiny, well-mixed, seedable generator.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1) with 24 bits of precision.
    fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
}
