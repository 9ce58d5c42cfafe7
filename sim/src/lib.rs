//! facecast's simulated active-IR camera.
//!
//! It renders the parametric head of `facecast-face` on the CPU as an interlaced
//! active-IR camera sees it — even rows lit by the on-axis LED ring (bright pupils),
//! odd rows by the outer ring 1/60 s later (dark pupils) — and writes the ground truth
//! of every frame in the record format of BRIEF.md. Performances are TOML scripts
//! ([`script`]).
//!
//! It is not part of the tracker: the sender uses it only as a frame source, and the
//! tracker never depends on it. Nothing in its images helps a tracker more than a real
//! face would: no markers, no special shading at feature points; the bright pupil is
//! drawn only where the pupil is visible through the lids, and glare hides what it
//! covers.
//!
//! Modules, one job each:
//! - [`camera`] — the pinhole camera and the pixel convention;
//! - [`raster`] — z-buffered triangle rasterization into one field;
//! - [`light`] — the two LED rings, falloff and Lambert;
//! - [`eyes`] — the eyeball shader and the bright pupil;
//! - [`texture`] — the skin texture fixed to the surface;
//! - [`background`] — the room behind the subject;
//! - [`props`] — glasses and a hand;
//! - [`sensor`] — blur, gain, noise, quantisation;
//! - [`noise`] — deterministic random numbers;
//! - [`head`] — the head as the renderer sees it;
//! - [`subject`] — the face crate's head made renderable;
//! - [`script`] — performances;
//! - [`simulator`] — the camera that runs a performance;
//! - [`truth`] — the ground truth of each frame;
//! - [`bench`] — a plain timing for `facecast bench`.
#![warn(missing_docs)]

pub mod background;
pub mod bench;
pub mod camera;
pub mod eyes;
pub mod head;
pub mod light;
pub mod noise;
pub mod props;
pub mod raster;
pub mod script;
pub mod sensor;
pub mod simulator;
pub mod subject;
pub mod texture;
pub mod truth;
