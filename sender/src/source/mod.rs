//! Frame sources behind one trait, and the `--source` strings that name them.
//!
//! | string | source |
//! |---|---|
//! | `sim` | the simulated camera playing the built-in performance |
//! | `sim:PATH.toml` | the simulated camera playing a performance script |
//! | `file:PATH.y4m` | a Y4M file (mono, 4:2:0, 4:2:2 or 4:4:4; the luma is taken) |
//! | `v4l:/dev/videoN` | a V4L2 camera (needs the `v4l` cargo feature; see [`v4l`]) |

use std::path::PathBuf;
use std::str::FromStr;
use std::time::Duration;

use facecast_protocol::GrayFrame;

pub mod file;
#[cfg(feature = "sim")]
pub mod sim;
pub mod v4l;

/// A stream of interlaced grey frames with capture times.
pub trait Source {
    /// The next frame, or `None` at the end of the stream. A frame's `capture_time_us`
    /// is its odd field's instant on the source's clock.
    ///
    /// # Errors
    /// [`SourceError`] when the stream is broken (a truncated file, a failing device).
    fn next_frame(&mut self) -> Result<Option<GrayFrame>, SourceError>;

    /// Nominal frames per second.
    fn fps(&self) -> f64;

    /// Frame `(width, height)` in pixels.
    fn size(&self) -> (usize, usize);

    /// The camera as a pinhole, when the source knows it (the simulated camera does; a
    /// file or a device does not say, `--focal-px` tells the sender instead).
    fn camera(&self) -> Option<facecast_protocol::Pinhole> {
        None
    }
}

/// What a `--source` string names.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SourceSpec {
    /// The simulated camera, with a script or the built-in performance.
    Sim(Option<PathBuf>),
    /// A Y4M file.
    File(PathBuf),
    /// A V4L2 device.
    V4l(PathBuf),
}

/// What can go wrong naming or opening a source or reading from it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SourceError {
    /// The string names no known kind of source.
    #[error("unknown source `{0}`: use `sim`, `sim:SCRIPT.toml`, `file:VIDEO.y4m` or `v4l:/dev/videoN`")]
    Unknown(String),
    /// A kind that needs a path got none.
    #[error("source `{0}` needs a path after the colon, e.g. `file:video.y4m`")]
    MissingPath(String),
    /// This build has no camera support (the `v4l` cargo feature is off).
    #[error(
        "camera {}: this build has no camera support; build it with `{}` (needs libclang: `apt-get install libclang-dev`), or use `file:VIDEO.y4m` or `sim`",
        .0.display(),
        v4l::BUILD_HINT
    )]
    V4lNotBuilt(PathBuf),
    /// Opening a camera or reading its buffers failed.
    #[error(transparent)]
    Camera(#[from] v4l::V4lError),
    /// No frame came within the stall timeout. The source is still open and the next
    /// call waits again: a daemon keeps running and reports it.
    #[error("{}: no frame for {} ms, the camera stalled; still waiting", device.display(), waited.as_millis())]
    Stalled {
        /// The device.
        device: PathBuf,
        /// How long it waited.
        waited: Duration,
    },
    /// The device went away (`ENODEV`: unplugged, or its driver unloaded). The source is
    /// dead; a daemon reports it and reopens the device when it is back.
    #[error("{}: the camera vanished (unplugged?); plug it back in and open it again", .0.display())]
    Vanished(PathBuf),
    /// A file could not be opened or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A video file is not usable Y4M.
    #[error("{path}: {source}")]
    Y4m {
        /// The file.
        path: PathBuf,
        /// The error.
        source: facecast_protocol::y4m::Y4mError,
    },
    /// A performance script could not be read.
    #[cfg(feature = "sim")]
    #[error("{path}: {source}")]
    Script {
        /// The script.
        path: PathBuf,
        /// The error.
        source: facecast_sim::simulator::SimError,
    },
    /// This build has no simulator.
    #[error("the simulated camera is not in this build: rebuild with the `sim` feature (on by default)")]
    SimNotBuilt,
}

impl FromStr for SourceSpec {
    type Err = SourceError;

    fn from_str(s: &str) -> Result<SourceSpec, SourceError> {
        let (kind, rest) = match s.split_once(':') {
            Some((k, r)) => (k, Some(r)),
            None => (s, None),
        };
        let path = |r: Option<&str>| match r {
            Some(p) if !p.is_empty() => Ok(PathBuf::from(p)),
            _ => Err(SourceError::MissingPath(s.to_string())),
        };
        match kind {
            "sim" => Ok(SourceSpec::Sim(match rest {
                None => None,
                r => Some(path(r)?),
            })),
            "file" => Ok(SourceSpec::File(path(rest)?)),
            "v4l" => Ok(SourceSpec::V4l(path(rest)?)),
            _ => Err(SourceError::Unknown(s.to_string())),
        }
    }
}

/// Open a source.
///
/// # Errors
/// [`SourceError`] saying what is wrong with the file, script or device.
pub fn open(spec: &SourceSpec) -> Result<Box<dyn Source>, SourceError> {
    Ok(match spec {
        #[cfg(feature = "sim")]
        SourceSpec::Sim(script) => Box::new(sim::SimSource::open(script.as_deref(), None)?),
        #[cfg(not(feature = "sim"))]
        SourceSpec::Sim(_) => return Err(SourceError::SimNotBuilt),
        SourceSpec::File(path) => Box::new(file::FileSource::open(path)?),
        #[cfg(feature = "v4l")]
        SourceSpec::V4l(dev) => Box::new(v4l::V4lSource::open(dev)?),
        #[cfg(not(feature = "v4l"))]
        SourceSpec::V4l(dev) => return Err(SourceError::V4lNotBuilt(dev.clone())),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn source_strings_parse() {
        assert_eq!("sim".parse::<SourceSpec>().unwrap(), SourceSpec::Sim(None));
        assert_eq!(
            "sim:a/b.toml".parse::<SourceSpec>().unwrap(),
            SourceSpec::Sim(Some("a/b.toml".into()))
        );
        assert_eq!(
            "file:x.y4m".parse::<SourceSpec>().unwrap(),
            SourceSpec::File("x.y4m".into())
        );
        assert_eq!(
            "v4l:/dev/video0".parse::<SourceSpec>().unwrap(),
            SourceSpec::V4l("/dev/video0".into())
        );
        assert!(matches!(
            "file:".parse::<SourceSpec>(),
            Err(SourceError::MissingPath(_))
        ));
        assert!(matches!(
            "file".parse::<SourceSpec>(),
            Err(SourceError::MissingPath(_))
        ));
        assert!(matches!(
            "rtsp://cam".parse::<SourceSpec>(),
            Err(SourceError::Unknown(_))
        ));
        // Without the feature the camera is a clear error naming the build; with it,
        // this machine's missing /dev/video0 is (tests/v4l.rs covers both for real).
        let e = open(&"v4l:/dev/nonexistent-video7".parse().unwrap())
            .err()
            .unwrap()
            .to_string();
        if cfg!(feature = "v4l") {
            assert!(e.starts_with("no such device: /dev/nonexistent-video7"), "{e}");
        } else {
            assert!(
                e.contains("cargo build --release --features facecast-sender/v4l"),
                "{e}"
            );
        }
    }
}
