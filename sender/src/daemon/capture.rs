//! The capture thread: source → tracker, paced, stamped on the sender's clock, each
//! frame handed to the network loop together with the calibration of its epoch.
//!
//! Sources block (a camera read, a simulator render, a file read), so they run on a
//! thread of their own rather than on the async runtime. A simulated or file source has
//! no real-time clock: the thread paces it at its frame rate against absolute
//! deadlines (no drift), and when it falls behind by more than a frame it skips ahead
//! rather than bursting. A live camera paces itself; its timestamps are mapped onto the
//! sender's clock ([`CameraClockMap`]). A live camera that fails is reopened every
//! second until it returns; any other source's failure ends the call.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use facecast_protocol::{Calibration, FrameParams, GrayFrame, Pinhole};
use facecast_track::{Status, TrackError, TrackOutput, Tracker, TrackerConfig};
use tokio::sync::mpsc;

use super::clock::{CameraClockMap, SenderClock};
use crate::source::file::FileSource;
#[cfg(feature = "sim")]
use crate::source::sim::{SimSource, load_script};
use crate::source::{self, Source, SourceError, SourceSpec};

/// How often a vanished live camera is looked for again.
pub const REOPEN_EVERY: Duration = Duration::from_secs(1);

/// Opens the source (again, for a live camera that vanished).
pub type Opener<S> = Box<dyn FnMut() -> Result<S, SourceError> + Send>;

/// Sees every captured frame in the capture thread: the source (e.g. a
/// [`SimSource`] for its truth), the frame with its sender-clock capture time, and what
/// the tracker made of it (with the sender's sequence number).
pub type Tap<S> = Box<dyn FnMut(&S, &GrayFrame, &TrackOutput) + Send>;

/// Where the frames come from and how they are paced.
pub struct Capture<S> {
    open: Opener<S>,
    live: bool,
    fps: Option<f64>,
    tap: Option<Tap<S>>,
}

impl<S> std::fmt::Debug for Capture<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Capture")
            .field("live", &self.live)
            .field("fps", &self.fps)
            .finish_non_exhaustive()
    }
}

impl<S: Source + 'static> Capture<S> {
    /// A source without a clock of its own (simulator, file), paced at `fps` or, for
    /// `None`, at the source's own nominal rate.
    pub fn paced(open: impl FnMut() -> Result<S, SourceError> + Send + 'static, fps: Option<f64>) -> Self {
        Capture {
            open: Box::new(open),
            live: false,
            fps,
            tap: None,
        }
    }

    /// A live camera: it paces itself, and is reopened when it vanishes.
    pub fn live(open: impl FnMut() -> Result<S, SourceError> + Send + 'static) -> Self {
        Capture {
            open: Box::new(open),
            live: true,
            fps: None,
            tap: None,
        }
    }

    /// Call `tap` on every captured frame (the demo takes the simulator's truth and the
    /// camera frames for its contact sheet this way).
    pub fn with_tap(mut self, tap: impl FnMut(&S, &GrayFrame, &TrackOutput) + Send + 'static) -> Self {
        self.tap = Some(Box::new(tap));
        self
    }

    /// Whether this is a live camera.
    pub fn is_live(&self) -> bool {
        self.live
    }
}

/// Any source named by a `--source` string.
pub struct AnySource(Box<dyn Source>);

impl std::fmt::Debug for AnySource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AnySource").field("size", &self.0.size()).finish()
    }
}

impl Source for AnySource {
    fn next_frame(&mut self) -> Result<Option<GrayFrame>, SourceError> {
        self.0.next_frame()
    }
    fn fps(&self) -> f64 {
        self.0.fps()
    }
    fn size(&self) -> (usize, usize) {
        self.0.size()
    }
    fn camera(&self) -> Option<facecast_protocol::Pinhole> {
        self.0.camera()
    }
}

impl Capture<AnySource> {
    /// The capture for a `--source` string: `sim[:SCRIPT]` renders at `fps` (the
    /// performance keeps its timing), `file:` plays back paced at `fps` or the file's
    /// rate, `v4l:` is live (`fps` is the camera's own).
    pub fn from_spec(spec: &SourceSpec, fps: Option<f64>) -> Capture<AnySource> {
        match spec.clone() {
            #[cfg(feature = "sim")]
            SourceSpec::Sim(script) => Capture::paced(
                move || {
                    let mut s = load_script(script.as_deref(), None)?;
                    if let Some(f) = fps {
                        s.fps = f;
                    }
                    let label = script
                        .clone()
                        .unwrap_or_else(|| std::path::PathBuf::from("<built-in performance>"));
                    Ok(AnySource(Box::new(SimSource::from_script(s, &label)?)))
                },
                None,
            ),
            SourceSpec::File(path) => Capture::paced(
                move || Ok(AnySource(Box::new(FileSource::open(Path::new(&path))?))),
                fps,
            ),
            // Without the simulator, opening says so.
            #[cfg(not(feature = "sim"))]
            spec @ SourceSpec::Sim(_) => Capture::paced(move || Ok(AnySource(source::open(&spec)?)), fps),
            spec @ SourceSpec::V4l(_) => Capture::live(move || Ok(AnySource(source::open(&spec)?))),
        }
    }
}

/// One tracked frame for the network loop.
#[derive(Clone, Debug)]
pub struct Tracked {
    /// The frame's parameters: sequence numbered by the sender (it keeps counting over
    /// reconnections and tracker restarts), capture time on the sender's clock.
    pub params: FrameParams,
    /// The calibration `params.epoch` refers to (the generic layout for epoch 0).
    pub calibration: Arc<Calibration>,
    /// What the tracker is doing.
    pub status: Status,
}

/// Why the capture thread stopped or what it noticed.
#[derive(Debug)]
pub enum Event {
    /// The source is open: its pacing rate and frame size. The thread then waits for
    /// the go signal.
    Opened {
        /// Frames per second it will deliver.
        fps: f64,
        /// Frame size.
        size: (usize, usize),
        /// The camera the tracker calibrates through, if known.
        camera: Option<facecast_protocol::Pinhole>,
    },
    /// A frame.
    Frame(Box<Tracked>),
    /// The live camera failed; it is being looked for again.
    Vanished(String),
    /// The live camera is back.
    Back,
    /// The requested number of frames was captured.
    FramesDone,
    /// The source ended (end of file, end of the performance).
    SourceEnded,
    /// The source or tracker failed for good.
    Failed(CaptureError),
}

/// A failure that ends the capture.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CaptureError {
    /// The source could not be opened or read.
    #[error(transparent)]
    Source(#[from] SourceError),
    /// The tracker refused a frame (its size).
    #[error("frame {frame}: {source}")]
    Track {
        /// The sender's sequence number of the frame.
        frame: u64,
        /// What the tracker said.
        source: TrackError,
    },
    /// The source reports a rate the protocol cannot carry.
    #[error("the source runs at {0} frames per second; facecast carries 1 to 240 (use --fps)")]
    BadFps(f64),
}

/// What the thread needs besides the capture.
pub(crate) struct ThreadArgs {
    pub clock: SenderClock,
    pub tracker: TrackerConfig,
    pub focal_px: Option<f32>,
    pub frames: Option<u64>,
    pub events: mpsc::Sender<Event>,
    pub go: std::sync::mpsc::Receiver<()>,
    pub stop: Arc<AtomicBool>,
}

/// Start the capture thread.
pub(crate) fn spawn<S: Source + 'static>(
    capture: Capture<S>,
    args: ThreadArgs,
) -> std::io::Result<std::thread::JoinHandle<()>> {
    std::thread::Builder::new()
        .name("facecast-capture".into())
        .spawn(move || run(capture, args))
}

fn sleep_until(deadline: Instant, stop: &AtomicBool) {
    // In slices, so a stop is seen within 50 ms even at low frame rates.
    loop {
        let now = Instant::now();
        if now >= deadline || stop.load(Ordering::Relaxed) {
            return;
        }
        std::thread::sleep((deadline - now).min(Duration::from_millis(50)));
    }
}

fn run<S: Source>(mut cap: Capture<S>, a: ThreadArgs) {
    let send = |e: Event| a.events.blocking_send(e).is_ok();
    let mut src = match (cap.open)() {
        Ok(s) => s,
        Err(e) => {
            send(Event::Failed(e.into()));
            return;
        }
    };
    let fps = if cap.live {
        src.fps()
    } else {
        cap.fps.unwrap_or_else(|| src.fps())
    };
    if !(fps.is_finite() && (1.0..=240.0).contains(&fps)) {
        send(Event::Failed(CaptureError::BadFps(fps)));
        return;
    }
    // The camera the user named, else the one the source knows.
    let mut tracker_cfg = a.tracker.clone();
    let (w, h) = src.size();
    tracker_cfg.camera = tracker_cfg
        .camera
        .or_else(|| a.focal_px.map(|f| Pinhole::centred(f, w as u32, h as u32)))
        .or_else(|| src.camera());
    if !send(Event::Opened {
        fps,
        size: src.size(),
        camera: tracker_cfg.camera,
    }) || a.go.recv().is_err()
    {
        return;
    }
    let period = Duration::from_secs_f64(1.0 / fps);
    let generic = Arc::new(Calibration::generic());
    let mut current = generic.clone();
    let mut tracker = Tracker::new(tracker_cfg.clone());
    let mut camera_clock = CameraClockMap::default();
    let mut sequence = 0u64;
    let mut deadline = Instant::now();
    while a.frames.is_none_or(|n| sequence < n) {
        if !cap.live {
            sleep_until(deadline, &a.stop);
        }
        if a.stop.load(Ordering::Relaxed) {
            return;
        }
        let shutter = a.clock.now_us();
        let got = src.next_frame();
        if !cap.live {
            deadline += period;
            let now = Instant::now();
            if now > deadline + period {
                deadline = now;
            }
        }
        let mut frame = match got {
            Ok(Some(f)) => f,
            Ok(None) if !cap.live => {
                send(Event::SourceEnded);
                return;
            }
            Ok(None) => {
                if !reopen(
                    &mut cap,
                    &mut src,
                    &a,
                    "the camera stopped delivering frames".into(),
                ) {
                    return;
                }
                tracker = Tracker::new(tracker_cfg.clone());
                continue;
            }
            Err(e) if cap.live => {
                if !reopen(&mut cap, &mut src, &a, e.to_string()) {
                    return;
                }
                tracker = Tracker::new(tracker_cfg.clone());
                continue;
            }
            Err(e) => {
                send(Event::Failed(e.into()));
                return;
            }
        };
        frame.capture_time_us = if cap.live {
            camera_clock.map(frame.capture_time_us, a.clock.now_us())
        } else {
            shutter
        };
        let mut out = match tracker.track(&frame) {
            Ok(o) => o,
            Err(source) => {
                send(Event::Failed(CaptureError::Track {
                    frame: sequence,
                    source,
                }));
                return;
            }
        };
        out.params.sequence = sequence;
        sequence += 1;
        if let Some(c) = &out.calibration {
            current = Arc::new(c.clone());
        }
        let calibration = calibration_of(&mut out.params, &current, &generic, &tracker);
        if let Some(tap) = cap.tap.as_mut() {
            tap(&src, &frame, &out);
        }
        let tracked = Tracked {
            params: out.params,
            calibration,
            status: out.status,
        };
        if !send(Event::Frame(Box::new(tracked))) {
            return;
        }
    }
    send(Event::FramesDone);
}

/// The calibration a frame's epoch refers to. Epoch 0 is the generic layout (frames
/// before the first calibration, or after a reset). A face frame of an epoch whose
/// calibration the tracker never issued cannot be decoded by anyone, so it is sent as a
/// frame without a face rather than with wrong points.
fn calibration_of(
    params: &mut FrameParams,
    current: &Arc<Calibration>,
    generic: &Arc<Calibration>,
    tracker: &Tracker,
) -> Arc<Calibration> {
    if params.epoch == current.epoch {
        return current.clone();
    }
    if params.epoch == generic.epoch {
        return generic.clone();
    }
    if let Some(c) = tracker.calibration().filter(|c| c.epoch == params.epoch) {
        return Arc::new(c.clone());
    }
    *params = FrameParams::no_face(params.sequence, params.capture_time_us, current.epoch);
    current.clone()
}

/// Look for a vanished live camera every [`REOPEN_EVERY`] until it opens; false when
/// told to stop.
fn reopen<S: Source>(cap: &mut Capture<S>, src: &mut S, a: &ThreadArgs, why: String) -> bool {
    if a.events.blocking_send(Event::Vanished(why)).is_err() {
        return false;
    }
    loop {
        sleep_until(Instant::now() + REOPEN_EVERY, &a.stop);
        if a.stop.load(Ordering::Relaxed) {
            return false;
        }
        if let Ok(s) = (cap.open)() {
            *src = s;
            return a.events.blocking_send(Event::Back).is_ok();
        }
    }
}
