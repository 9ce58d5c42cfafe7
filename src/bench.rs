//! `facecast bench`: per-stage timings on this machine (brief, "Machine-readable
//! reports").
//!
//! Each stage runs on the calling thread only (one core) for a fixed number of
//! iterations after a warm-up; the figure is the median of several batches, which
//! shrugs off the odd descheduling on a shared machine. Criterion benches in each
//! crate's `benches/` give the same stages with confidence intervals.

use std::hint::black_box;
use std::time::Instant;

use anyhow::Context;
use facecast_protocol::codec::{Reference, sample_frame};
use facecast_protocol::{Calibration, decode, encode};
use facecast_sim::script::Script;
use facecast_sim::simulator::Simulator;
use facecast_track::{Status, Tracker, TrackerConfig};
use serde::Serialize;

/// The machine the figures were taken on.
#[derive(Debug, Serialize)]
pub struct Machine {
    /// Logical cores.
    pub cores: usize,
    /// The CPU model, from `/proc/cpuinfo` where there is one.
    pub cpu: String,
}

/// Seconds per call of each stage.
#[derive(Debug, Serialize)]
pub struct BenchReport {
    /// One simulated 640×480 interlaced frame.
    pub simulate_frame_s: f64,
    /// Tracking one 640×480 frame after acquisition.
    pub track_frame_s: f64,
    /// Encoding one 64-byte packet.
    pub encode_s: f64,
    /// Decoding one 64-byte packet.
    pub decode_s: f64,
    /// Animating one frame of a ~3000-vertex avatar.
    pub animate_frame_s: f64,
    /// Rendering one 640×480 frame headless and reading it back (the software adapter
    /// runs its own threads, so this one is not a one-core figure).
    pub render_frame_s: f64,
    /// Where it ran.
    pub machine: Machine,
}

/// Median seconds per call of `f`, over `batches` batches of `iters` calls.
pub fn time_per_call(iters: u32, batches: usize, mut f: impl FnMut()) -> f64 {
    for _ in 0..iters.div_ceil(10) {
        f();
    }
    let mut samples: Vec<f64> = (0..batches)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..iters {
                f();
            }
            start.elapsed().as_secs_f64() / iters as f64
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

fn machine() -> Machine {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    Machine { cores, cpu }
}

/// Run every stage this build has.
///
/// # Errors
/// When a stage's fixture (the built-in performance or avatar) cannot be built.
pub fn run() -> anyhow::Result<BenchReport> {
    let calib = Calibration::generic();
    let p = sample_frame(&calib);
    let bytes = encode(&p, &calib);
    let encode_s = time_per_call(20_000, 7, || {
        black_box(encode(black_box(&p), &calib));
    });
    let decode_s = time_per_call(20_000, 7, || {
        black_box(decode(black_box(&bytes), &calib, Reference::default()).ok());
    });
    let simulate_frame_s =
        facecast_sim::bench::simulate_frame_s(60).context("simulating the built-in performance")?;
    let track_frame_s = track_frame_s(60, 5)?;
    let animate_frame_s =
        facecast_receiver::bench::animate_frame_s(3000).context("animating the built-in avatar")?;
    Ok(BenchReport {
        simulate_frame_s,
        track_frame_s,
        encode_s,
        decode_s,
        animate_frame_s,
        render_frame_s: facecast_receiver::render::render_frame_s(640, 480, 30, None)
            .context("rendering the avatar headless")?,
        machine: machine(),
    })
}

/// Seconds per [`Tracker::track`] of a 640×480 frame of the built-in performance once
/// the face is acquired and calibrated: the tracker is run up to the first frame it
/// tracks a calibrated face, then each of `batches` batches tracks the next `frames`
/// frames (rendered beforehand) from a copy of that state; the median batch's mean.
///
/// # Errors
/// When the built-in performance cannot be simulated, a frame cannot be tracked, or
/// the tracker never reaches a calibrated face.
pub fn track_frame_s(frames: u64, batches: usize) -> anyhow::Result<f64> {
    let script = Script::default_performance();
    let count = script.frame_count();
    let mut sim = Simulator::new(script).context("simulating the built-in performance")?;
    let mut tracker = Tracker::new(TrackerConfig::default());
    let mut n = 0;
    loop {
        if n >= count {
            anyhow::bail!("the tracker never calibrated on the built-in performance");
        }
        let out = tracker
            .track(&sim.render(n).frame)
            .context("tracking the built-in performance")?;
        n += 1;
        if out.status == Status::Tracking {
            break;
        }
    }
    let run: Vec<_> = (n..(n + frames.max(1)).min(count))
        .map(|k| sim.render(k).frame)
        .collect();
    let mut samples = Vec::with_capacity(batches.max(1));
    for _ in 0..batches.max(1) {
        let mut t = tracker.clone();
        let start = Instant::now();
        for f in &run {
            black_box(
                t.track(black_box(f))
                    .context("tracking the built-in performance")?,
            );
        }
        samples.push(start.elapsed().as_secs_f64() / run.len().max(1) as f64);
    }
    samples.sort_by(f64::total_cmp);
    Ok(samples[samples.len() / 2])
}

impl std::fmt::Display for BenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "facecast bench on {} ({} cores), one core per stage (the renderer: llvmpipe's own threads):",
            self.machine.cpu, self.machine.cores
        )?;
        let rows = [
            ("simulate a 640x480 frame", self.simulate_frame_s),
            ("track a 640x480 frame", self.track_frame_s),
            ("encode a packet", self.encode_s),
            ("decode a packet", self.decode_s),
            ("animate an avatar frame", self.animate_frame_s),
            ("render a frame headless", self.render_frame_s),
        ];
        for (name, secs) in rows {
            writeln!(f, "  {name:<26} {}", human(secs))?;
        }
        Ok(())
    }
}

fn human(s: f64) -> String {
    if s < 1e-6 {
        format!("{:8.1} ns", s * 1e9)
    } else if s < 1e-3 {
        format!("{:8.2} us", s * 1e6)
    } else {
        format!("{:8.3} ms", s * 1e3)
    }
}
