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

/// facecast's sender: camera sources, the simulated camera, and (to come) the tracker.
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

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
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
