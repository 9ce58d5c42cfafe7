//! `facecast soak`: a long loopback call with memory and CPU sampled every second
//! (issue 8, item 4).
//!
//! The call is the demo's (`facecast demo`): the real sender daemon (simulated camera,
//! tracker, encoder, QUIC) and the real receiver daemon (ordering, concealment,
//! animation, headless rendering) in one process over QUIC on 127.0.0.1, but with no
//! recording (18 000 frames of Y4M would be gigabytes) and no scoring. The built-in
//! 20-second performance is played in a loop by one simulator (`SimSource::looping`), so
//! nothing is rebuilt per loop.
//!
//! Every second it samples the process's resident memory (`VmRSS` of
//! `/proc/self/status`), its CPU time (`utime + stime` of `/proc/self/stat`, proc(5))
//! and the call's counters: frames captured and sent (the sender's tap) and received,
//! lost and concealed (the receiver's pipeline, published by
//! `facecast_receiver::daemon::live`). It writes the samples (`samples.csv`), the report
//! (`soak.json`) and a plot of RSS and CPU over time (PNG).

use std::io::Write;
use std::net::{Ipv4Addr, SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use facecast_receiver::PipelineStats;
use facecast_receiver::daemon::listen::{ListenArgs, listen};
use facecast_receiver::daemon::stats::StatsFile;
use facecast_sender::daemon::{Capture, SendOptions, SenderClock, StatusOutput, run};
use facecast_sender::source::sim::SimSource;
use facecast_session::{Identity, ServerTrust};
use facecast_sim::script::Script;
use serde::Serialize;

use crate::plot::{Canvas, nice_ceiling};

/// Render size of the avatar, as the demo's.
const SIZE: (u32, u32) = (640, 480);

/// What the soak was asked to do.
#[derive(Clone, Debug)]
pub struct SoakOptions {
    /// How long the call lasts (its frame count is this times `fps`).
    pub duration: Duration,
    /// Frame rate of the camera and the call.
    pub fps: f64,
    /// Where `samples.csv`, `soak.json` and (by default) `soak.png` go.
    pub out: PathBuf,
    /// The plot's path (default `out/soak.png`).
    pub plot: Option<PathBuf>,
    /// Memory growth is fitted over the samples after this much time.
    pub warmup: Duration,
    /// Show progress on the terminal.
    pub progress: bool,
}

/// One second of the call.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Sample {
    /// Seconds since the call was started.
    pub t_s: f64,
    /// Resident memory, MiB.
    pub rss_mib: f64,
    /// CPU time used by the process so far, seconds.
    pub cpu_s: f64,
    /// CPU used since the previous sample, percent of one core.
    pub cpu_pct: f64,
    /// Frames captured and tracked by the sender.
    pub frames_captured: u64,
    /// Frames the receiver delivered.
    pub frames_received: u64,
    /// Frames the receiver counted lost.
    pub frames_lost: u64,
    /// Frames the receiver's concealment stood in for.
    pub frames_concealed: u64,
}

/// The soak's figures.
#[derive(Clone, Debug, Serialize)]
pub struct SoakReport {
    /// Seconds the call lasted (sender's start to the receiver's end).
    pub duration_s: f64,
    /// Frames per second asked for.
    pub fps: f64,
    /// Frames sent (the sender's report).
    pub frames_sent: u64,
    /// The receiver's figures at the end of the call.
    pub call: StatsFile,
    /// Resident memory at the first sample, MiB.
    pub rss_start_mib: f64,
    /// At the first sample after the warm-up.
    pub rss_warm_mib: f64,
    /// At the last sample.
    pub rss_end_mib: f64,
    /// The largest sample.
    pub rss_max_mib: f64,
    /// Least-squares slope of RSS over the samples after the warm-up, MiB per minute.
    pub rss_growth_mib_per_min: f64,
    /// Seconds of warm-up left out of the slope.
    pub warmup_s: f64,
    /// Mean CPU over the call, percent of one core.
    pub cpu_mean_pct: f64,
    /// The largest one-second CPU sample, percent of one core.
    pub cpu_max_pct: f64,
    /// The samples.
    pub samples: Vec<Sample>,
    /// Where the files went.
    pub out: PathBuf,
    /// The plot.
    pub plot: PathBuf,
}

/// Resident memory and CPU time of this process: `(MiB, seconds)`.
///
/// # Errors
/// When `/proc/self` cannot be read or parsed (not Linux).
pub fn process_usage() -> anyhow::Result<(f64, f64)> {
    let status = std::fs::read_to_string("/proc/self/status").context("reading /proc/self/status")?;
    let rss_kib: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .context("no VmRSS in /proc/self/status")?;
    let stat = std::fs::read_to_string("/proc/self/stat").context("reading /proc/self/stat")?;
    // Fields after the command name, which is in parentheses and may hold spaces:
    // state is field 3, utime 14 and stime 15 (proc(5)), in clock ticks.
    let rest = stat
        .rsplit_once(')')
        .map(|(_, r)| r)
        .context("malformed /proc/self/stat")?;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| -> anyhow::Result<f64> {
        f.get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .context("malformed /proc/self/stat")
    };
    // `rest` starts at field 3, so field k is at index k - 3.
    let ticks = tick(14 - 3)? + tick(15 - 3)?;
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    let hz = if hz > 0 { hz as f64 } else { 100.0 };
    Ok((rss_kib / 1024.0, ticks / hz))
}

/// A UDP port that was free a moment ago on 127.0.0.1.
fn free_port() -> std::io::Result<SocketAddr> {
    UdpSocket::bind((Ipv4Addr::LOCALHOST, 0))?.local_addr()
}

/// Run the soak.
///
/// # Errors
/// A bad duration or frame rate, a failure to set up the receiver, a failed call, or a
/// file that cannot be written.
pub fn run_soak(opts: &SoakOptions) -> anyhow::Result<SoakReport> {
    if !(opts.fps.is_finite() && opts.fps >= 1.0 && opts.fps <= 120.0) {
        bail!("--fps {}: give a frame rate between 1 and 120", opts.fps);
    }
    let frames = (opts.duration.as_secs_f64() * opts.fps).round() as u64;
    if frames < 2 {
        bail!("the soak needs at least two frames: give --seconds or --minutes");
    }
    std::fs::create_dir_all(&opts.out)
        .with_context(|| format!("creating the output directory {}", opts.out.display()))?;
    process_usage().context("the soak samples /proc/self (Linux only)")?;
    let plot = opts.plot.clone().unwrap_or_else(|| opts.out.join("soak.png"));
    let mut script = Script::default_performance();
    script.fps = opts.fps;

    let state = std::env::temp_dir().join(format!("facecast-soak-{}", std::process::id()));
    let identity = Identity::load_or_create(&state)
        .with_context(|| format!("creating a receiver identity in {}", state.display()))?;
    let bind = free_port().context("finding a free UDP port on 127.0.0.1")?;
    // Sender and receiver read one clock, as in the demo.
    let clock = SenderClock::start();
    let listen_args = ListenArgs {
        bind,
        avatar: Some("female".into()),
        headless: true,
        record: None,
        stats: None,
        state_dir: Some(state.clone()),
        token: None,
        size: SIZE,
        once: true,
        quiet: true,
        same_clock: Some(clock.origin()),
        shown: None,
    };
    let live = Arc::new(Mutex::new(PipelineStats::default()));
    facecast_receiver::daemon::live::observe(live.clone());
    let captured = Arc::new(AtomicU64::new(0));
    let tap = captured.clone();
    let capture = Capture::paced(
        move || {
            SimSource::from_script(script.clone(), Path::new("<built-in performance>"))
                .map(SimSource::looping)
        },
        Some(opts.fps),
    )
    .with_tap(move |_: &SimSource, _, _| {
        tap.fetch_add(1, Ordering::Relaxed);
    });
    let mut send = SendOptions::new(bind.to_string(), ServerTrust::Pin(identity.fingerprint()));
    send.frames = Some(frames);
    send.output = StatusOutput::Quiet;
    send.clock = clock;

    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    let bar = if opts.progress {
        indicatif::ProgressBar::new(frames)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("soak {bar:40} {pos}/{len} frames {elapsed} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let t0 = Instant::now();
    let samples: Arc<Mutex<Vec<Sample>>> = Arc::default();
    let (sent, stats) = rt.block_on(async {
        let receiver = tokio::spawn(listen(listen_args));
        let sampler = {
            let (samples, live, captured, bar) =
                (samples.clone(), live.clone(), captured.clone(), bar.clone());
            tokio::spawn(async move {
                let mut tick = tokio::time::interval(Duration::from_secs(1));
                tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
                let mut prev: Option<(f64, f64)> = None;
                loop {
                    tick.tick().await;
                    let Ok((rss, cpu)) = process_usage() else { continue };
                    let t = t0.elapsed().as_secs_f64();
                    let cpu_pct = prev.map_or(0.0, |(pt, pc)| {
                        if t > pt {
                            (cpu - pc) / (t - pt) * 100.0
                        } else {
                            0.0
                        }
                    });
                    prev = Some((t, cpu));
                    let p = live.lock().map(|s| *s).unwrap_or_default();
                    let mut f = StatsFile::default();
                    f.set_pipeline(&p);
                    let s = Sample {
                        t_s: t,
                        rss_mib: rss,
                        cpu_s: cpu,
                        cpu_pct,
                        frames_captured: captured.load(Ordering::Relaxed),
                        frames_received: f.frames_received,
                        frames_lost: f.frames_lost,
                        frames_concealed: f.frames_concealed,
                    };
                    bar.set_position(s.frames_captured);
                    bar.set_message(format!("RSS {rss:.0} MiB, CPU {cpu_pct:.0} %"));
                    if let Ok(mut v) = samples.lock() {
                        v.push(s);
                    }
                }
            })
        };
        let sent = run(send, capture, std::future::pending()).await;
        let stats = receiver.await;
        sampler.abort();
        (sent, stats)
    });
    bar.finish_and_clear();
    let duration_s = t0.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&state);
    let sent = sent.context("the sender failed")?;
    let call = stats
        .context("the receiver task failed")?
        .context("the receiver failed")?
        .context("the receiver saw no call")?;
    let samples = samples
        .lock()
        .map_err(|_| anyhow::anyhow!("the sampler panicked"))?
        .clone();
    if samples.is_empty() {
        bail!("no sample was taken: the call ended within a second");
    }
    let warmup_s = opts.warmup.as_secs_f64();
    let report = SoakReport {
        duration_s,
        fps: opts.fps,
        frames_sent: sent.frames_sent,
        rss_start_mib: samples[0].rss_mib,
        rss_warm_mib: samples
            .iter()
            .find(|s| s.t_s >= warmup_s)
            .unwrap_or(&samples[samples.len() - 1])
            .rss_mib,
        rss_end_mib: samples[samples.len() - 1].rss_mib,
        rss_max_mib: samples.iter().map(|s| s.rss_mib).fold(0.0, f64::max),
        rss_growth_mib_per_min: slope(
            samples
                .iter()
                .filter(|s| s.t_s >= warmup_s)
                .map(|s| (s.t_s, s.rss_mib)),
        ) * 60.0,
        warmup_s,
        cpu_mean_pct: {
            let last = samples[samples.len() - 1];
            if last.t_s > 0.0 {
                last.cpu_s / last.t_s * 100.0
            } else {
                0.0
            }
        },
        cpu_max_pct: samples.iter().map(|s| s.cpu_pct).fold(0.0, f64::max),
        call,
        samples,
        out: opts.out.clone(),
        plot: plot.clone(),
    };
    write_csv(&report.samples, &opts.out.join("samples.csv"))?;
    let json = serde_json::to_string_pretty(&report).context("serializing the report")? + "\n";
    let json_path = opts.out.join("soak.json");
    std::fs::write(&json_path, json).with_context(|| format!("writing {}", json_path.display()))?;
    if let Some(dir) = plot.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    plot_samples(&report.samples, report.warmup_s, &plot)?;
    Ok(report)
}

/// The least-squares slope of `y` over `x`; 0 with fewer than two points.
pub fn slope(points: impl Iterator<Item = (f64, f64)>) -> f64 {
    let p: Vec<(f64, f64)> = points.collect();
    if p.len() < 2 {
        return 0.0;
    }
    let n = p.len() as f64;
    let mx = p.iter().map(|q| q.0).sum::<f64>() / n;
    let my = p.iter().map(|q| q.1).sum::<f64>() / n;
    let sxx: f64 = p.iter().map(|q| (q.0 - mx).powi(2)).sum();
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    if sxx > 0.0 { sxy / sxx } else { 0.0 }
}

fn write_csv(samples: &[Sample], path: &Path) -> anyhow::Result<()> {
    let mut w = std::io::BufWriter::new(
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?,
    );
    writeln!(
        w,
        "t_s,rss_mib,cpu_s,cpu_pct,frames_captured,frames_received,frames_lost,frames_concealed"
    )?;
    for s in samples {
        writeln!(
            w,
            "{:.3},{:.2},{:.3},{:.1},{},{},{},{}",
            s.t_s,
            s.rss_mib,
            s.cpu_s,
            s.cpu_pct,
            s.frames_captured,
            s.frames_received,
            s.frames_lost,
            s.frames_concealed
        )?;
    }
    w.flush().with_context(|| format!("writing {}", path.display()))
}

/// Two panels over time: RSS (MiB) above, CPU (% of one core) below; the warm-up left
/// out of the growth fit is shaded.
fn plot_samples(samples: &[Sample], warmup_s: f64, path: &Path) -> anyhow::Result<()> {
    const W: i64 = 900;
    const PANEL: i64 = 260;
    const LEFT: i64 = 80;
    const RIGHT: i64 = 20;
    const TOP: i64 = 30;
    const GAP: i64 = 60;
    let h = TOP + 2 * PANEL + GAP + 50;
    let (bg, axis, grid, ink) = ([255; 3], [40; 3], [225; 3], [60; 3]);
    let mut cv = Canvas::new(W as usize, h as usize, bg);
    let t_max = samples.last().map_or(1.0, |s| s.t_s).max(1.0);
    let minutes = t_max >= 120.0;
    let x_of = |t: f64| LEFT + ((t / t_max) * (W - LEFT - RIGHT) as f64).round() as i64;
    let rss: fn(&Sample) -> f64 = |s| s.rss_mib;
    let cpu: fn(&Sample) -> f64 = |s| s.cpu_pct;
    let panels = [
        ("RSS (MIB)", [31, 119, 180], rss),
        ("CPU (% OF ONE CORE)", [214, 39, 40], cpu),
    ];
    for (k, (label, color, value)) in panels.iter().enumerate() {
        let top = TOP + k as i64 * (PANEL + GAP);
        let bottom = top + PANEL;
        let vmax = samples.iter().map(value).fold(0.0, f64::max);
        let ymax = nice_ceiling(vmax.max(1.0) * 1.1);
        let y_of = |v: f64| bottom - ((v / ymax) * PANEL as f64).round() as i64;
        // Warm-up shading.
        let xw = x_of(warmup_s.min(t_max));
        for x in LEFT..xw {
            for y in top..bottom {
                cv.set(x, y, [245, 245, 245]);
            }
        }
        for i in 0..=4 {
            let v = ymax * i as f64 / 4.0;
            let y = y_of(v);
            cv.line((LEFT, y), (W - RIGHT, y), grid, 1);
            let txt = if ymax >= 10.0 {
                format!("{v:.0}")
            } else {
                format!("{v:.1}")
            };
            cv.text(LEFT - 8 - txt.len() as i64 * 8, y - 5, 2, &txt, ink);
        }
        cv.line((LEFT, top), (LEFT, bottom), axis, 1);
        cv.line((LEFT, bottom), (W - RIGHT, bottom), axis, 1);
        cv.text(LEFT, top - 18, 2, label, ink);
        let step = if minutes {
            60.0
        } else {
            (t_max / 10.0).ceil().max(1.0)
        };
        let mut t = 0.0;
        while t <= t_max + 1e-9 {
            let x = x_of(t);
            cv.line((x, bottom), (x, bottom + 4), axis, 1);
            let txt = if minutes {
                format!("{:.0}", t / 60.0)
            } else {
                format!("{t:.0}")
            };
            cv.text(x - txt.len() as i64 * 4, bottom + 8, 2, &txt, ink);
            t += step;
        }
        let mut prev: Option<(i64, i64)> = None;
        // The first sample has no CPU interval before it.
        for s in samples.iter().skip(k) {
            let p = (x_of(s.t_s), y_of(value(s)));
            if let Some(q) = prev {
                cv.line(q, p, *color, 2);
            }
            prev = Some(p);
        }
    }
    let xlabel = if minutes { "TIME (MIN)" } else { "TIME (S)" };
    cv.text(W / 2 - 40, h - 22, 2, xlabel, ink);
    cv.write_png(path)
}

impl std::fmt::Display for SoakReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "facecast soak: one call over QUIC on 127.0.0.1, {} fps, {:.1} s ({} samples)",
            self.fps,
            self.duration_s,
            self.samples.len()
        )?;
        writeln!(
            f,
            "  frames      {} sent, {} received, {} lost, {} concealed, {} malformed",
            self.frames_sent,
            self.call.frames_received,
            self.call.frames_lost,
            self.call.frames_concealed,
            self.call.frames_malformed
        )?;
        writeln!(
            f,
            "  memory      RSS {:.1} MiB at start, {:.1} after {:.0} s of warm-up, {:.1} at end, {:.1} max; {:+.3} MiB/min after the warm-up",
            self.rss_start_mib,
            self.rss_warm_mib,
            self.warmup_s,
            self.rss_end_mib,
            self.rss_max_mib,
            self.rss_growth_mib_per_min
        )?;
        writeln!(
            f,
            "  cpu         {:.1} % of one core on average, {:.1} % at most in one second",
            self.cpu_mean_pct, self.cpu_max_pct
        )?;
        writeln!(
            f,
            "  files       {}/samples.csv, {}/soak.json, {}",
            self.out.display(),
            self.out.display(),
            self.plot.display()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_of_a_line() {
        let pts = (0..10).map(|k| (k as f64, 3.0 + 0.5 * k as f64));
        assert!((slope(pts) - 0.5).abs() < 1e-12);
        assert_eq!(slope(std::iter::once((1.0, 1.0))), 0.0);
    }

    #[test]
    fn this_process_has_memory_and_cpu_time() {
        let (rss, cpu) = process_usage().unwrap();
        assert!(rss > 1.0 && rss < 1e6, "{rss}");
        assert!(cpu >= 0.0, "{cpu}");
    }
}
