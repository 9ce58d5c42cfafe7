//! `sim[:SCRIPT.toml]`: the simulated active-IR camera as a source.

use std::path::Path;

use facecast_protocol::GrayFrame;
use facecast_protocol::record::FrameRecord;
use facecast_sim::script::Script;
use facecast_sim::simulator::{SimError, Simulator};

use super::{Source, SourceError};

/// The simulator playing a performance; it ends with the performance, or, made
/// [`SimSource::looping`], plays it over and over.
#[derive(Debug)]
pub struct SimSource {
    sim: Simulator,
    last_truth: Option<FrameRecord>,
    looping: bool,
    next: u64,
}

/// Load a script file, or the built-in performance for `None`; `seed` overrides the
/// script's seed.
///
/// # Errors
/// [`SourceError::Io`] for an unreadable file, [`SourceError::Script`] for a bad script.
pub fn load_script(path: Option<&Path>, seed: Option<u64>) -> Result<Script, SourceError> {
    let mut script = match path {
        None => Script::default_performance(),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|source| SourceError::Io {
                path: p.to_path_buf(),
                source,
            })?;
            let mut s = Script::parse(&text).map_err(|e| SourceError::Script {
                path: p.to_path_buf(),
                source: SimError::Script(e),
            })?;
            if s.name.is_empty() {
                s.name = p
                    .file_stem()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
            }
            s
        }
    };
    if let Some(seed) = seed {
        script.seed = seed;
    }
    Ok(script)
}

impl SimSource {
    /// The simulator on a script file, or on the built-in performance.
    ///
    /// # Errors
    /// As [`load_script`], and [`SourceError::Script`] when the subject cannot be built.
    pub fn open(path: Option<&Path>, seed: Option<u64>) -> Result<SimSource, SourceError> {
        let script = load_script(path, seed)?;
        let sim = Simulator::new(script).map_err(|source| SourceError::Script {
            path: path.unwrap_or(Path::new("<built-in performance>")).to_path_buf(),
            source,
        })?;
        Ok(SimSource {
            sim,
            last_truth: None,
            looping: false,
            next: 0,
        })
    }

    /// The simulator on a script already loaded (for example with its `fps` changed);
    /// `label` names it in errors.
    ///
    /// # Errors
    /// [`SourceError::Script`] when the subject cannot be built.
    pub fn from_script(script: Script, label: &Path) -> Result<SimSource, SourceError> {
        let sim = Simulator::new(script).map_err(|source| SourceError::Script {
            path: label.to_path_buf(),
            source,
        })?;
        Ok(SimSource {
            sim,
            last_truth: None,
            looping: false,
            next: 0,
        })
    }

    /// The same source playing the performance over and over (frame `n` is the
    /// performance's frame `n mod length`), for calls longer than it (`facecast soak`).
    /// The capture thread stamps frames on the sender's clock, so the loop shows only as
    /// the face jumping back to its first pose.
    pub fn looping(self) -> SimSource {
        SimSource {
            looping: true,
            ..self
        }
    }

    /// The truth of the frame last returned.
    pub fn last_truth(&self) -> Option<&FrameRecord> {
        self.last_truth.as_ref()
    }
}

impl Source for SimSource {
    fn next_frame(&mut self) -> Result<Option<GrayFrame>, SourceError> {
        let len = self.sim.frame_count();
        if len == 0 || (!self.looping && self.next >= len) {
            return Ok(None);
        }
        let f = self.sim.render(self.next % len);
        self.next += 1;
        self.last_truth = Some(f.truth);
        Ok(Some(f.frame))
    }

    fn fps(&self) -> f64 {
        self.sim.fps()
    }

    fn size(&self) -> (usize, usize) {
        (self.sim.camera().width, self.sim.camera().height)
    }

    fn camera(&self) -> Option<facecast_protocol::Pinhole> {
        Some(self.sim.camera().pinhole())
    }
}
