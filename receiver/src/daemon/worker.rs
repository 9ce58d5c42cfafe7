//! The render thread: wgpu calls block, so the daemon hands each frame's vertices to
//! a thread that renders them headless and appends them to the recording.

use std::fs::File;
use std::io::BufWriter;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;

use glam::Vec3;

use super::stats::{Latency, MAX_LATENCY_SAMPLES};
use crate::render::{ColorY4mWriter, Framing, Gpu, Headless, RenderMesh};

/// The recording, shared by the calls of one daemon run.
pub type Recording = Arc<Mutex<Option<ColorY4mWriter<BufWriter<File>>>>>;

/// Frames waiting when not recording; more are dropped, the display wants new ones.
const QUEUE_WITHOUT_RECORDING: usize = 2;

/// Counters of a render thread.
#[derive(Debug, Default)]
pub struct Counters {
    /// Frames rendered.
    pub rendered: AtomicU64,
    /// Frames appended to the recording.
    pub recorded: AtomicU64,
    /// Frames dropped because the renderer was behind (only when not recording).
    pub dropped: AtomicU64,
    /// For each stamped frame rendered, [`Latency::sample`] of its capture time and the
    /// moment its picture was read back: the end of the capture-to-rendered latency.
    pub rendered_ms: Mutex<Vec<f64>>,
}

/// One frame for the render thread.
struct Job {
    positions: Vec<Vec3>,
    /// The capture time of the frame shown, ms, sender clock (extended), when this
    /// picture is the one that frame's arrival caused.
    capture_ms: Option<u64>,
}

/// A render thread for one call.
pub struct Worker {
    tx: Option<mpsc::Sender<Job>>,
    queued: Arc<AtomicUsize>,
    recording: bool,
    handle: Option<JoinHandle<anyhow::Result<()>>>,
    /// What it did.
    pub counters: Arc<Counters>,
}

impl Worker {
    /// Start a thread rendering `mesh` at `width × height` on `gpu`, recording into
    /// `record` when it holds a writer. Render times are read on the clock whose zero is
    /// `origin` (the arrival clock of the call).
    pub fn start(
        gpu: Gpu,
        mesh: RenderMesh,
        framing: Framing,
        (width, height): (u32, u32),
        record: Recording,
        origin: Instant,
    ) -> anyhow::Result<Worker> {
        super::display::avatar(&mesh, framing);
        let samples = gpu.live_samples();
        let mut headless = Headless::on(gpu, mesh, framing, width, height, samples)?;
        let recording = record.lock().map(|r| r.is_some()).unwrap_or(false);
        let (tx, rx) = mpsc::channel::<Job>();
        let queued = Arc::new(AtomicUsize::new(0));
        let counters = Arc::new(Counters::default());
        let (q, c) = (queued.clone(), counters.clone());
        let handle = std::thread::Builder::new().name("render".into()).spawn(move || {
            for job in rx {
                // `render` returns once the picture is read back: it exists then.
                let img = headless.render(&job.positions);
                let done_ms = origin.elapsed().as_secs_f64() * 1e3;
                q.fetch_sub(1, Ordering::Relaxed);
                let img = img?;
                c.rendered.fetch_add(1, Ordering::Relaxed);
                if let (Some(capture), Ok(mut v)) = (job.capture_ms, c.rendered_ms.lock())
                    && v.len() < MAX_LATENCY_SAMPLES
                {
                    v.push(Latency::sample(capture, done_ms));
                }
                let mut guard = record
                    .lock()
                    .map_err(|_| anyhow::anyhow!("the recording's lock was poisoned"))?;
                if let Some(w) = guard.as_mut() {
                    w.write(&img)?;
                    c.recorded.fetch_add(1, Ordering::Relaxed);
                }
            }
            let mut guard = record
                .lock()
                .map_err(|_| anyhow::anyhow!("the recording's lock was poisoned"))?;
            if let Some(w) = guard.as_mut() {
                w.flush()?;
            }
            Ok(())
        })?;
        Ok(Worker {
            tx: Some(tx),
            queued,
            recording,
            handle: Some(handle),
            counters,
        })
    }

    /// Hand over one frame (to the window too, when one is shown); without a recording,
    /// dropped when the headless renderer is behind. `capture_ms` (sender clock,
    /// extended) stamps the picture for the capture-to-rendered latency.
    pub fn submit(&self, positions: &[Vec3], capture_ms: Option<u64>) {
        super::display::frame(positions);
        if !self.recording && self.queued.load(Ordering::Relaxed) >= QUEUE_WITHOUT_RECORDING {
            self.counters.dropped.fetch_add(1, Ordering::Relaxed);
            return;
        }
        if let Some(tx) = &self.tx {
            self.queued.fetch_add(1, Ordering::Relaxed);
            let job = Job {
                positions: positions.to_vec(),
                capture_ms,
            };
            if tx.send(job).is_err() {
                self.queued.fetch_sub(1, Ordering::Relaxed);
            }
        }
    }

    /// Render what is queued, stop the thread and report its error, if any.
    pub fn finish(mut self) -> anyhow::Result<()> {
        drop(self.tx.take());
        match self.handle.take().map(|h| h.join()) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(anyhow::anyhow!("the render thread panicked")),
            None => Ok(()),
        }
    }
}
