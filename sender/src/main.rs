//! `facecast-sender`: the sender's command line.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand, ValueEnum};
use facecast_protocol::y4m::Chroma;
use facecast_sender::simulate::simulate;
use facecast_sender::source::sim::load_script;

/// facecast's sender: camera sources, the simulated camera and the tracker.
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
