//! `facecast-sender`: the sender's command line.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand, ValueEnum};
use facecast_protocol::y4m::Chroma;
use facecast_sender::daemon::{self, Capture, SendOptions};
use facecast_sender::simulate::simulate;
use facecast_sender::source::sim::load_script;
use facecast_session::{Fingerprint, ServerTrust};

/// facecast's sender: camera sources, the simulated camera, the tracker, and `send`, the
/// call to a receiver.
#[derive(Parser, Debug)]
#[command(name = "facecast-sender", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Chroma layout of the written video.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum Layout {
    /// Luma only (`Cmono`).
    Mono,
    /// 4:2:0 with neutral chroma, for tools that do not know `Cmono`.
    C420,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Track a source offline: frame records, and optionally packets and calibrations.
    Track {
        /// Frame source: `sim[:SCRIPT.toml]` or `file:VIDEO.y4m`.
        #[arg(long, default_value = "sim")]
        source: String,
        /// Output frame records (.jsonl), one per frame.
        #[arg(long)]
        out: PathBuf,
        /// Also write the 64-byte packets back to back.
        #[arg(long)]
        packets: Option<PathBuf>,
        /// Also write every calibration issued (a JSON array), so the packets decode.
        #[arg(long)]
        calibration: Option<PathBuf>,
        /// Stop after this many frames.
        #[arg(long)]
        frames: Option<u64>,
    },
    /// Call a receiver and send the tracked face: 64 bytes per frame over QUIC.
    #[command(group(clap::ArgGroup::new("trust").required(true).args(["pin", "known_hosts"])))]
    Send {
        /// The receiver, HOST:PORT.
        #[arg(long, value_name = "HOST:PORT")]
        connect: String,
        /// Frame source: `sim[:SCRIPT.toml]`, `file:VIDEO.y4m` or `v4l:/dev/videoN`.
        #[arg(long, default_value = "sim")]
        source: String,
        /// The receiver's certificate fingerprint (`sha256:…`, as the receiver prints it).
        #[arg(long, value_name = "FINGERPRINT")]
        pin: Option<String>,
        /// Trust receivers through this file of `HOST:PORT sha256:…` lines; an unknown
        /// receiver is trusted on first use and recorded.
        #[arg(long, value_name = "FILE")]
        known_hosts: Option<PathBuf>,
        /// The call token, when the receiver requires one.
        #[arg(long)]
        token: Option<String>,
        /// The avatar you would like to be shown as.
        #[arg(long)]
        avatar: Option<String>,
        /// Stop after this many frames (default: until the source ends or Ctrl-C).
        #[arg(long)]
        frames: Option<u64>,
        /// Frame rate of a simulated or file source (a camera runs at its own).
        #[arg(long)]
        fps: Option<f64>,
        /// The camera's focal length in pixels (principal point at the frame's centre),
        /// for a file or camera source; the receiver then undoes the camera's
        /// perspective. The simulated camera knows its own.
        #[arg(long, value_name = "PIXELS")]
        focal_px: Option<f32>,
        /// Also carry the previous frame's packet in each datagram (128 bytes), so a
        /// single lost datagram costs no frame; doubles the payload.
        #[arg(long)]
        redundancy: bool,
    },
    /// Rebuild the tracker's model jets from simulated training subjects.
    LearnJets {
        /// Output file.
        #[arg(long, default_value = facecast_sender::learn::MODEL_JETS_PATH)]
        out: PathBuf,
    },
    /// The simulated IR camera to a Y4M video and a JSON Lines truth file.
    Simulate {
        /// Performance script (TOML); the built-in performance when absent.
        #[arg(long)]
        script: Option<PathBuf>,
        /// Frames to render (default: the whole performance; past its end the last state
        /// holds).
        #[arg(long)]
        frames: Option<u64>,
        /// Output video (.y4m).
        #[arg(long)]
        out: PathBuf,
        /// Output ground truth (.jsonl), one record per frame.
        #[arg(long)]
        truth: PathBuf,
        /// Seed of noise, drift and skin texture (overrides the script's).
        #[arg(long)]
        seed: Option<u64>,
        /// Chroma layout of the video.
        #[arg(long, value_enum, default_value_t = Layout::Mono)]
        layout: Layout,
    },
    /// List the V4L2 cameras (/dev/video*) with driver, card name and formats.
    Devices,
}

/// `facecast-sender devices`: what the build can see of the machine's cameras.
fn devices() -> anyhow::Result<()> {
    #[cfg(feature = "v4l")]
    {
        print!(
            "{}",
            facecast_sender::source::v4l::render_listing(&facecast_sender::source::v4l::list_devices())
        );
        Ok(())
    }
    #[cfg(not(feature = "v4l"))]
    {
        anyhow::bail!(
            "this build lacks camera support (the `v4l` cargo feature); build it with `{}` \
             (needs libclang: `apt-get install libclang-dev`)",
            facecast_sender::source::v4l::BUILD_HINT
        )
    }
}

fn create(path: &std::path::Path) -> anyhow::Result<BufWriter<File>> {
    Ok(BufWriter::new(File::create(path).with_context(|| {
        format!(
            "creating {}: check that its directory exists and is writable",
            path.display()
        )
    })?))
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Devices => devices(),
        Command::Track {
            source,
            out,
            packets,
            calibration,
            frames,
        } => {
            let spec: facecast_sender::source::SourceSpec = source.parse()?;
            let mut src = facecast_sender::source::open(&spec)?;
            let mut tracker = facecast_track::Tracker::new(facecast_track::TrackerConfig::default());
            let records = create(&out)?;
            let mut packet_file = packets.as_deref().map(create).transpose()?;
            let bar = match frames {
                Some(n) => indicatif::ProgressBar::new(n),
                None => indicatif::ProgressBar::new_spinner(),
            };
            bar.set_style(
                indicatif::ProgressStyle::with_template("tracking {bar:40} {pos} frames {per_sec} {msg}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            let summary = facecast_sender::track::track(
                src.as_mut(),
                &mut tracker,
                frames,
                records,
                packet_file.as_mut().map(|f| f as &mut dyn std::io::Write),
                |n| bar.set_position(n),
            )
            .with_context(|| format!("tracking {source}"))?;
            bar.finish_and_clear();
            if let Some(path) = &calibration {
                let text = serde_json::to_string_pretty(&summary.calibrations)?;
                std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
            }
            eprintln!(
                "tracked {} frames ({} with a face, {} calibration(s)) to {}",
                summary.frames,
                summary.with_face,
                summary.calibrations.len(),
                out.display()
            );
            if let Some(advice) = summary.last_status.and_then(|s| s.advice()) {
                eprintln!("note: {advice}");
            }
            Ok(())
        }
        Command::Send {
            connect,
            source,
            pin,
            known_hosts,
            token,
            avatar,
            frames,
            fps,
            focal_px,
            redundancy,
        } => {
            let spec: facecast_sender::source::SourceSpec = source.parse()?;
            if let Some(f) = focal_px {
                let (lo, hi) = facecast_protocol::camera::FOCAL_PX_RANGE;
                if !(f.is_finite() && (lo..=hi).contains(&f)) {
                    anyhow::bail!("--focal-px {f}: give the focal length in pixels, {lo} to {hi}");
                }
            }
            if let Some(f) = fps
                && !(f.is_finite() && (1.0..=240.0).contains(&f))
            {
                anyhow::bail!("--fps {f}: give a rate from 1 to 240 frames per second");
            }
            let trust = match (pin, known_hosts) {
                (Some(p), _) => ServerTrust::Pin(Fingerprint::parse(&p).context(
                    "--pin takes the fingerprint the receiver prints at start (sha256: and 64 hex digits)",
                )?),
                (None, Some(file)) => ServerTrust::KnownHosts(file),
                (None, None) => anyhow::bail!("give --pin FINGERPRINT or --known-hosts FILE"),
            };
            let mut opts = SendOptions::new(connect.clone(), trust);
            opts.token = token;
            opts.avatar = avatar;
            opts.frames = frames;
            opts.focal_px = focal_px;
            opts.redundancy = redundancy;
            if fps.is_some() && matches!(spec, facecast_sender::source::SourceSpec::V4l(_)) {
                eprintln!("note: --fps paces simulated and file sources; a camera runs at its own rate");
            }
            let capture = Capture::from_spec(&spec, fps);
            let runtime = tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .enable_all()
                .build()
                .context("starting the async runtime")?;
            let report = runtime
                .block_on(daemon::run(opts, capture, shutdown_signal()))
                .with_context(|| format!("calling {connect}"))?;
            if report.frames_sent == 0 && report.end != daemon::End::Shutdown {
                anyhow::bail!("no frame was sent to {connect}");
            }
            if let Some(advice) = report.last_status.and_then(|s| s.advice()) {
                eprintln!("note: {advice}");
            }
            Ok(())
        }
        Command::LearnJets { out } => {
            let model = facecast_sender::learn::learn_model_jets(facecast_sender::learn::TRAINING_SEEDS)?;
            std::fs::write(&out, model.to_json()).with_context(|| format!("writing {}", out.display()))?;
            eprintln!(
                "wrote {} training faces' jets to {}",
                model.faces.len(),
                out.display()
            );
            Ok(())
        }
        Command::Simulate {
            script,
            frames,
            out,
            truth,
            seed,
            layout,
        } => {
            let script = load_script(script.as_deref(), seed).context("loading the performance")?;
            let frames = frames.unwrap_or_else(|| script.frame_count());
            let video = File::create(&out).with_context(|| {
                format!(
                    "creating {}: check that its directory exists and is writable",
                    out.display()
                )
            })?;
            let truth_file = File::create(&truth).with_context(|| {
                format!(
                    "creating {}: check that its directory exists and is writable",
                    truth.display()
                )
            })?;
            let bar = indicatif::ProgressBar::new(frames);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "simulating {bar:40} {pos}/{len} frames {per_sec} eta {eta}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            let chroma = match layout {
                Layout::Mono => Chroma::Mono,
                Layout::C420 => Chroma::C420,
            };
            simulate(
                script,
                frames,
                chroma,
                BufWriter::new(video),
                BufWriter::new(truth_file),
                |n| bar.set_position(n),
            )
            .with_context(|| format!("simulating to {} and {}", out.display(), truth.display()))?;
            bar.finish_and_clear();
            eprintln!(
                "wrote {frames} frames to {} and truth to {}",
                out.display(),
                truth.display()
            );
            Ok(())
        }
    }
}

/// Completes on SIGINT (Ctrl-C) or SIGTERM; if the handlers cannot be installed, never
/// (the call then ends with its source or `--frames`).
async fn shutdown_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        match (signal(SignalKind::interrupt()), signal(SignalKind::terminate())) {
            (Ok(mut int), Ok(mut term)) => {
                tokio::select! {
                    _ = int.recv() => {}
                    _ = term.recv() => {}
                }
            }
            _ => std::future::pending().await,
        }
    }
    #[cfg(not(unix))]
    {
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("facecast-sender: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
