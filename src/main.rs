//! `facecast`: the loopback demo, calls between machines, evaluation and benches.

use std::process::ExitCode;

use std::io::Write;

use anyhow::Context;
use clap::{Parser, Subcommand};

/// Low-bitrate avatar calls: 64 bytes per frame over QUIC.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    /// What to do; without one, the loopback demo with its defaults.
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// A whole call on this host over real QUIC on 127.0.0.1: the simulated camera's
    /// built-in performance, the real sender and receiver, and the report.
    Demo(DemoArgs),
    /// A video call between two machines over one QUIC connection: each end sends its
    /// own face and renders the other's. `--listen ADDR` on one, `HOST:PORT --pin FP`
    /// on the other.
    Call(CallArgs),
    /// The demo's call through the impairment relay at 0–50 % loss and 80 ± 40 ms of
    /// jitter: error of what the receiver showed and latency against loss, as JSON, CSV
    /// and a PNG plot (docs/robustness.md).
    Sweep {
        /// Where the tables, the plot and each call's files go.
        #[arg(long, value_name = "DIR", default_value = "out/sweep")]
        out: std::path::PathBuf,
        /// Frames per call, at 30 fps.
        #[arg(long, value_name = "N", default_value_t = 300, value_parser = clap::value_parser!(u64).range(30..))]
        frames: u64,
        /// Seed of the relay's draws.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// The sender keeps quinn's congestion control as it is (no floor under the
        /// window), for the before/after of docs/robustness.md.
        #[arg(long)]
        quinn_congestion: bool,
    },
    /// Per-stage timings on this machine, one core per stage.
    Bench {
        /// Print the machine-readable report instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Score the whole pipeline (simulator, tracker, 64-byte codec, receiver) against
    /// the simulator's ground truth; every shipped script when none is named.
    Eval {
        /// A performance script (TOML); repeat for several. Default: every shipped one.
        #[arg(long = "script", value_name = "SCRIPT.toml")]
        scripts: Vec<std::path::PathBuf>,
        /// The receiver avatar: "male", "female" or an OBJ with its landmark file.
        #[arg(long, default_value = "male")]
        avatar: String,
        /// Write the machine-readable report (JSON) here.
        #[arg(long, value_name = "report.json")]
        report: Option<std::path::PathBuf>,
        /// Evaluate at most this many frames of each script.
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
        frames: Option<u64>,
        /// Use the paper's weak perspective at both ends, as with a sender that does not
        /// know its camera (by default the sender announces the simulated camera).
        #[arg(long)]
        weak_perspective: bool,
        /// The receiver's dead zone, inter-pupil distances: an AP shorter than this is
        /// zero, a longer one is shortened by the non-negative garrote (0 turns it off).
        #[arg(long, value_name = "IOD", default_value_t = facecast_receiver::conceal::ConcealConfig::default().dead_zone_iod,
              value_parser = parse_dead_zone)]
        dead_zone: f32,
        /// The dead zone's hysteresis, in widths: an AP beyond this many widths opens
        /// its zone, so that the garrote stops shortening it, until it is back within
        /// one width (0 turns the hysteresis off).
        #[arg(long, value_name = "WIDTHS", default_value_t = facecast_receiver::conceal::ConcealConfig::default().dead_zone_open,
              value_parser = parse_dead_zone_open)]
        dead_zone_open: f32,
        /// The receiver's 1€ filter on the APs: its cutoff for a point at rest, hertz
        /// (0 turns it off).
        #[arg(long, value_name = "HZ", default_value_t = facecast_receiver::conceal::ConcealConfig::default().smooth_min_cutoff_hz,
              value_parser = parse_smooth)]
        smooth: f32,
    },
    /// Measure the redundancy mode (each datagram also carries the previous frame's
    /// packet) against concealment alone, in-process, under seeded Bernoulli and
    /// bursty loss; every shipped script when none is named.
    Redundancy {
        /// A performance script (TOML); repeat for several. Default: every shipped one.
        #[arg(long = "script", value_name = "SCRIPT.toml")]
        scripts: Vec<std::path::PathBuf>,
        /// Measure at most this many frames of each script.
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
        frames: Option<u64>,
        /// Seed of the loss patterns.
        #[arg(long, default_value_t = 8)]
        seed: u64,
        /// Write the machine-readable report (JSON) here.
        #[arg(long, value_name = "report.json")]
        report: Option<std::path::PathBuf>,
    },
    /// A long loopback call (the demo's, without recording) with memory, CPU and the
    /// call's counters sampled every second; writes the samples, a report and a plot.
    Soak {
        /// Minutes the call lasts.
        #[arg(long, default_value_t = 10.0, conflicts_with = "seconds")]
        minutes: f64,
        /// Seconds the call lasts (a short check), instead of --minutes.
        #[arg(long)]
        seconds: Option<f64>,
        /// Frames per second of the camera and the call.
        #[arg(long, default_value_t = 30.0)]
        fps: f64,
        /// Where samples.csv, soak.json and soak.png go.
        #[arg(long, value_name = "DIR", default_value = "out/soak")]
        out: std::path::PathBuf,
        /// Write the plot here instead of DIR/soak.png.
        #[arg(long, value_name = "PNG")]
        plot: Option<std::path::PathBuf>,
    },
}

#[derive(clap::Args)]
struct DemoArgs {
    /// Stop after this many frames (default: the whole 20-second performance).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    frames: Option<u64>,
    /// Frames per second of the camera and the call.
    #[arg(long, default_value_t = 30.0)]
    fps: f64,
    /// Where the recording, the contact sheet and the stats go.
    #[arg(long, value_name = "DIR", default_value = "out/demo")]
    out: std::path::PathBuf,
    /// The avatar the receiver shows: "male", "female" or an OBJ path.
    #[arg(long, default_value = "female")]
    avatar: String,
    /// Write the machine-readable report (JSON) here.
    #[arg(long, value_name = "report.json")]
    report: Option<std::path::PathBuf>,
    /// Show the avatar live in a window as the call goes (60 Hz, interpolated);
    /// closing it ends the call.
    #[arg(long)]
    window: bool,
    #[command(flatten)]
    link: LinkArgs,
}

/// The impairment relay's settings (`docs/robustness.md`); any of them routes the
/// call through the relay on 127.0.0.1, each direction impaired on its own.
#[derive(clap::Args, Clone, Debug, Default)]
struct LinkArgs {
    /// Drop this fraction of the datagrams each way (0 to 1).
    #[arg(long, value_name = "P")]
    loss: Option<f64>,
    /// Delay every datagram by this many ms each way.
    #[arg(long, value_name = "MS")]
    delay: Option<f64>,
    /// Add a uniform ±MS to each datagram's delay (reorders when larger than the
    /// frame interval).
    #[arg(long, value_name = "MS")]
    jitter: Option<f64>,
    /// Hold back this fraction of the datagrams to swap with the next one (0 to 1).
    #[arg(long, value_name = "P")]
    reorder: Option<f64>,
    /// Send this fraction of the datagrams twice (0 to 1).
    #[arg(long, value_name = "P")]
    duplicate: Option<f64>,
    /// Seed of the relay's draws (the same seed drops the same datagrams).
    #[arg(long, value_name = "N", default_value_t = 1)]
    seed: u64,
    /// The sender keeps quinn's congestion control as it is, without facecast's floor
    /// under the window (to measure what the floor changes; docs/robustness.md).
    #[arg(long)]
    quinn_congestion: bool,
}

impl LinkArgs {
    fn impairment(&self) -> anyhow::Result<Option<facecast_session::Impairment>> {
        if [self.loss, self.delay, self.jitter, self.reorder, self.duplicate]
            .iter()
            .all(Option::is_none)
        {
            return Ok(None);
        }
        let i = facecast_session::Impairment {
            loss: self.loss.unwrap_or(0.0),
            delay_ms: self.delay.unwrap_or(0.0),
            jitter_ms: self.jitter.unwrap_or(0.0),
            reorder: self.reorder.unwrap_or(0.0),
            duplicate: self.duplicate.unwrap_or(0.0),
            seed: self.seed,
        };
        i.validate().map_err(|e| anyhow::anyhow!("--{e}"))?;
        Ok(Some(i))
    }
}

#[derive(clap::Args)]
struct CallArgs {
    /// The listening end's `HOST:PORT` to call.
    #[arg(required_unless_present = "listen", conflicts_with = "listen")]
    peer: Option<String>,
    /// Listen on this address for one caller (prints the fingerprint to pin).
    #[arg(long, value_name = "ADDR")]
    listen: Option<std::net::SocketAddr>,
    /// The listening end's fingerprint, as it printed it.
    #[arg(long, value_name = "FP", required_unless_present = "listen")]
    pin: Option<String>,
    /// The listening end's identity directory.
    #[arg(long, value_name = "DIR")]
    state_dir: Option<std::path::PathBuf>,
    /// This end's camera: `sim`, `sim:SCRIPT.toml`, `file:VIDEO.y4m`, `v4l:/dev/videoN`.
    #[arg(long, value_name = "SRC", default_value = "sim")]
    source: String,
    /// The avatar this end asks to be shown as.
    #[arg(long, value_name = "NAME")]
    avatar: Option<String>,
    /// Record the peer's avatar (Y4M).
    #[arg(long, value_name = "out.y4m")]
    record: Option<std::path::PathBuf>,
    /// Write the receiving half's stats (JSON).
    #[arg(long, value_name = "stats.json")]
    stats: Option<std::path::PathBuf>,
    /// Write the machine-readable report (JSON).
    #[arg(long, value_name = "report.json")]
    report: Option<std::path::PathBuf>,
    /// Stop sending after this many frames.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    frames: Option<u64>,
}

fn call(args: CallArgs) -> anyhow::Result<()> {
    use facecast::call::{CallOptions, Role};
    let role = match (args.listen, args.peer, args.pin) {
        (Some(a), _, _) => Role::Listen(a),
        (None, Some(p), Some(fp)) => Role::Connect(
            p,
            facecast_session::Fingerprint::parse(&fp).with_context(|| format!("--pin {fp}"))?,
        ),
        _ => anyhow::bail!("give --listen ADDR, or HOST:PORT and --pin FP"),
    };
    let opts = CallOptions {
        role,
        state_dir: args.state_dir,
        source: args
            .source
            .parse()
            .with_context(|| format!("--source {}", args.source))?,
        avatar: args.avatar,
        record: args.record,
        stats: args.stats,
        frames: args.frames,
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    let report = rt.block_on(facecast::call::run_call(opts, |addr, fp| {
        println!("facecast call listening on {addr}");
        println!("fingerprint {fp}");
        println!("call with: facecast call {addr} --pin {fp}");
        let _ = std::io::stdout().flush();
    }))?;
    emit(&report, args.report.as_deref())
}

impl Default for DemoArgs {
    fn default() -> DemoArgs {
        DemoArgs {
            frames: None,
            fps: 30.0,
            out: "out/demo".into(),
            avatar: "female".into(),
            report: None,
            window: false,
            link: LinkArgs::default(),
        }
    }
}

fn demo(args: DemoArgs) -> anyhow::Result<()> {
    let opts = facecast::demo::DemoOptions {
        frames: args.frames,
        fps: args.fps,
        out: args.out,
        avatar: args.avatar,
        stop: None,
        impairment: args.link.impairment()?,
        quinn_congestion: args.link.quinn_congestion,
    };
    let report = if args.window {
        demo_in_window(opts)?
    } else {
        facecast::demo::run_demo(&opts)?
    };
    emit(&report, args.report.as_deref())
}

/// The demo with a window: winit's event loop on the main thread, the call on another
/// (the receiver hands the window its frames, as `facecast-receiver listen --window`
/// does). Closing the window ends the call; the call ending closes the window.
fn demo_in_window(mut opts: facecast::demo::DemoOptions) -> anyhow::Result<facecast::demo::DemoReport> {
    use facecast_receiver::render::window::{Display, Shown};
    let display =
        Display::new(false).context("opening the demo's window; without a screen leave out --window")?;
    facecast_receiver::daemon::display::show_in(display.sender());
    let stop = std::sync::Arc::new(tokio::sync::Notify::new());
    opts.stop = Some(stop.clone());
    let closer = display.sender();
    let call = std::thread::Builder::new().name("demo".into()).spawn(move || {
        let r = facecast::demo::run_demo(&opts);
        closer.send(Shown::Stop);
        r
    })?;
    let shown = display.run("facecast demo", (640, 480), move || stop.notify_one());
    let report = call
        .join()
        .map_err(|_| anyhow::anyhow!("the demo thread panicked"))??;
    let shown = shown?;
    eprintln!(
        "window: {} pictures presented in {:.1} s for {} frames received",
        shown.presented, shown.seconds, shown.frames
    );
    Ok(report)
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command.unwrap_or(Command::Demo(DemoArgs::default())) {
        Command::Demo(args) => demo(args)?,
        Command::Call(args) => call(args)?,
        Command::Sweep {
            out,
            frames,
            seed,
            quinn_congestion,
        } => {
            let opts = facecast::sweep::SweepOptions {
                out,
                frames,
                seed,
                quinn_congestion,
            };
            let n = facecast::sweep::POINTS.len();
            let report = facecast::sweep::run_sweep(&opts, |k, r| {
                eprintln!(
                    "[{}/{n}] loss {:.0} %, {} ± {} ms: shown AP error {:.2} %, latency p99 {:.0} ms, {} of {} received",
                    k + 1,
                    r.loss * 100.0,
                    r.delay_ms,
                    r.jitter_ms,
                    r.shown_ap_error_pct.unwrap_or(f64::NAN),
                    r.latency_ms_p99.unwrap_or(f64::NAN),
                    r.received,
                    r.sent
                );
            })?;
            emit(&report, None)?;
        }
        Command::Bench { json } => {
            let report = facecast::bench::run()?;
            let text = if json {
                serde_json::to_string_pretty(&report).context("serializing the report")? + "\n"
            } else {
                report.to_string()
            };
            std::io::stdout()
                .lock()
                .write_all(text.as_bytes())
                .context("writing to stdout")?;
        }
        Command::Eval {
            scripts,
            avatar,
            report,
            frames,
            weak_perspective,
            dead_zone,
            dead_zone_open,
            smooth,
        } => {
            let geometry = if weak_perspective {
                facecast::eval::Geometry::WeakPerspective
            } else {
                facecast::eval::Geometry::Pinhole
            };
            let setup = facecast::eval::Setup {
                geometry,
                dead_zone_iod: dead_zone,
                dead_zone_open,
                smooth_min_cutoff_hz: smooth,
            };
            eval(&scripts, &avatar, report.as_deref(), frames, setup)?
        }
        Command::Soak {
            minutes,
            seconds,
            fps,
            out,
            plot,
        } => {
            let secs = seconds.unwrap_or(minutes * 60.0);
            if !(secs.is_finite() && secs > 0.0 && secs <= 24.0 * 3600.0) {
                anyhow::bail!("the soak lasts {secs} s: give --minutes or --seconds between 0 and 24 hours");
            }
            let duration = std::time::Duration::from_secs_f64(secs);
            let opts = facecast::soak::SoakOptions {
                duration,
                fps,
                out,
                plot,
                warmup: (duration / 4).min(std::time::Duration::from_secs(60)),
                progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
            };
            emit(&facecast::soak::run_soak(&opts)?, None)?
        }
        Command::Redundancy {
            scripts,
            frames,
            seed,
            report,
        } => {
            let named = if scripts.is_empty() {
                facecast::eval::shipped()?
            } else {
                facecast::eval::load(&scripts)?
            };
            let bar = indicatif::ProgressBar::new(named.len() as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template("redundancy {bar:40} {pos}/{len} scripts {msg}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            let r = facecast::redundancy::measure(&named, frames, seed, |name| {
                bar.inc(1);
                bar.set_message(name.to_string());
            });
            bar.finish_and_clear();
            emit(&r?, report.as_deref())?
        }
    }
    Ok(())
}

/// `--dead-zone`: a fraction of the inter-pupil distance, 0 to 0.1 (beyond, the
/// avatar would hold still through real expressions).
fn parse_dead_zone(s: &str) -> Result<f32, String> {
    parse_within(
        s,
        0.0..=0.1,
        "a fraction of the inter-pupil distance, e.g. 0.01",
        "inter-pupil distances (0 turns the dead zone off)",
    )
}

/// `--dead-zone-open`: 0 (no hysteresis) to 10 widths (beyond, no expression opens it).
fn parse_dead_zone_open(s: &str) -> Result<f32, String> {
    parse_within(
        s,
        0.0..=10.0,
        "a number of dead-zone widths, e.g. 2",
        "widths (0 turns the hysteresis off)",
    )
}

/// `--smooth`: the 1€ filter's resting cutoff, 0 (off) to 30 Hz (at the frame rate's
/// Nyquist frequency and beyond it filters nothing).
fn parse_smooth(s: &str) -> Result<f32, String> {
    parse_within(
        s,
        0.0..=30.0,
        "a cutoff in hertz, e.g. 1",
        "Hz (0 turns the filter off)",
    )
}

/// A number within `range`; the errors say what was expected (`what`) and in which
/// `unit` the range is.
fn parse_within(
    s: &str,
    range: std::ops::RangeInclusive<f32>,
    what: &str,
    unit: &str,
) -> Result<f32, String> {
    let v: f32 = s.parse().map_err(|_| format!("`{s}` is not a number ({what})"))?;
    if range.contains(&v) {
        Ok(v)
    } else {
        Err(format!(
            "{v} is outside {} to {} {unit}",
            range.start(),
            range.end()
        ))
    }
}

fn eval(
    scripts: &[std::path::PathBuf],
    avatar: &str,
    report: Option<&std::path::Path>,
    frames: Option<u64>,
    setup: facecast::eval::Setup,
) -> anyhow::Result<()> {
    // The AP error is scored in the source subject's front view and needs no avatar;
    // the name is still checked so that a typo is an error, not a silent default.
    facecast_receiver::builtin::avatar(avatar)
        .with_context(|| format!("the avatar `{avatar}` (use \"male\", \"female\" or an OBJ path)"))?;
    let named = if scripts.is_empty() {
        facecast::eval::shipped()?
    } else {
        facecast::eval::load(scripts)?
    };
    let mut reports = Vec::with_capacity(named.len());
    for (k, s) in named.iter().enumerate() {
        let total = frames.map_or(s.script.frame_count(), |n| n.min(s.script.frame_count()));
        let bar = indicatif::ProgressBar::new(total);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{msg:<24} {bar:40} {pos}/{len} frames {per_sec} eta {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar.set_message(format!("[{}/{}] {}", k + 1, named.len(), s.name));
        let r = facecast::eval::evaluate_with(s, frames, setup, |n| bar.set_position(n));
        bar.finish_and_clear();
        reports.push(r?);
    }
    let summary = facecast::eval::summarize(reports, avatar);
    emit(&summary, report)
}

/// Print a report on stdout and, when asked, write it as JSON too.
fn emit(
    report: &(impl serde::Serialize + std::fmt::Display),
    json: Option<&std::path::Path>,
) -> anyhow::Result<()> {
    if let Some(path) = json {
        let text = serde_json::to_string_pretty(report).context("serializing the report")? + "\n";
        std::fs::write(path, text).with_context(|| format!("writing the report {}", path.display()))?;
    }
    std::io::stdout()
        .lock()
        .write_all(report.to_string().as_bytes())
        .context("writing to stdout")
}

fn main() -> ExitCode {
    // SAFETY: first thing in main, before any thread starts.
    unsafe { facecast_receiver::render::gpu::ensure_runtime_dir() };
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        // A closed pipe (`facecast bench | head`) is the reader's choice, not a failure.
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("facecast: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
