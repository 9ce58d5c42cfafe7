//! Learning the tracker's model jets (the bunch of section 2.2) from simulated subjects
//! that no shipped script uses, into `track/data/model_jets.json`.
//!
//! The training subjects are random subjects with seeds from [`TRAINING_SEEDS`], each
//! holding a neutral frontal face; the shipped scripts use the presets and seeds below
//! 100, which a test checks. The tracker crate embeds the file and never sees the
//! simulator.

use std::ops::Range;

use facecast_protocol::NUM_POINTS;
use facecast_sim::script::Script;
use facecast_sim::simulator::{SimError, Simulator};
use facecast_track::ModelJets;

/// Subject seeds of the training faces.
pub const TRAINING_SEEDS: Range<u64> = 1001..1011;

/// Where the learned bunch is kept, relative to the workspace root.
pub const MODEL_JETS_PATH: &str = "track/data/model_jets.json";

/// What can go wrong while learning.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LearnError {
    /// A training subject could not be simulated.
    #[error("training subject {seed}: {source}")]
    Sim {
        /// Its seed.
        seed: u64,
        /// What the simulator said.
        source: SimError,
    },
    /// The simulator's truth lacks what learning needs.
    #[error("training subject {seed}: the simulator's truth has no {what}")]
    Truth {
        /// Its seed.
        seed: u64,
        /// The missing part.
        what: &'static str,
    },
    /// The tracker refused a frame.
    #[error("learning the jets: {0}")]
    Track(#[from] facecast_track::TrackError),
}

/// The script of one training subject: a neutral frontal face at the default distance.
pub fn training_script(seed: u64) -> Result<Script, LearnError> {
    let text = format!(
        "name = \"train{seed}\"\nduration_s = 0.5\nseed = {seed}\n\n[subject]\nseed = {seed}\n\n[[key]]\nt = 0.0\n"
    );
    Script::parse(&text).map_err(|e| LearnError::Sim {
        seed,
        source: SimError::Script(e),
    })
}

/// The closed-mouth expressions the mouth corners' expression bunch is learned under
/// (script keys of `facecast_sim::script`, and their strengths).
pub const CORNER_EXPRESSIONS: [(&str, f32); 7] = [
    ("smile", 0.4),
    ("smile", 0.8),
    ("pucker", 0.7),
    ("lip_stretch", 0.7),
    ("lip_stretch", 0.4),
    ("jaw_open", 0.5),
    ("jaw_open", 1.0),
];

/// The script of one training subject holding expression `key` at `value` (a neutral
/// frontal face otherwise).
pub fn expression_script(seed: u64, key: &str, value: f32) -> Result<Script, LearnError> {
    let text = format!(
        "name = \"train{seed}-{key}\"\nduration_s = 0.5\nseed = {seed}\n\n[subject]\nseed = {seed}\n\n[[key]]\nt = 0.0\n{key} = {value}\n"
    );
    Script::parse(&text).map_err(|e| LearnError::Sim {
        seed,
        source: SimError::Script(e),
    })
}

/// Learn the bunch from the subjects of `seeds`: each one's jets at its true points in
/// one frame, its contour parameters, front view and depth pattern; and its mouth
/// corners' jets under each of [`CORNER_EXPRESSIONS`].
///
/// # Errors
/// [`LearnError`] when a subject cannot be simulated or its truth is incomplete.
pub fn learn_model_jets(seeds: Range<u64>) -> Result<ModelJets, LearnError> {
    let mut faces = Vec::new();
    for seed in seeds.clone() {
        let mut sim =
            Simulator::new(training_script(seed)?).map_err(|source| LearnError::Sim { seed, source })?;
        let f = sim.render(3);
        let points = f.truth.points.ok_or(LearnError::Truth { seed, what: "points" })?;
        let front: Option<[[f32; 3]; NUM_POINTS]> = f
            .truth
            .extra
            .get("neutral3d_front")
            .and_then(|v| serde_json::from_value::<Vec<[f32; 3]>>(v.clone()).ok())
            .and_then(|v| v.try_into().ok());
        let front = front.ok_or(LearnError::Truth {
            seed,
            what: "neutral3d_front",
        })?;
        faces.push((f.frame, points, Some(front)));
    }
    let mut model = ModelJets::learn(faces.iter().map(|(f, p, d)| (f, *p, *d)))?;
    let mut expressive = Vec::new();
    for seed in seeds {
        for (key, value) in CORNER_EXPRESSIONS {
            let mut sim = Simulator::new(expression_script(seed, key, value)?)
                .map_err(|source| LearnError::Sim { seed, source })?;
            let f = sim.render(3);
            let points = f.truth.points.ok_or(LearnError::Truth { seed, what: "points" })?;
            expressive.push((f.frame, points));
        }
    }
    model.learn_mouth_corners(expressive.iter().map(|(f, p)| (f, *p)))?;
    Ok(model)
}
