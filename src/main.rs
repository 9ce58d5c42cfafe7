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
}

impl Default for DemoArgs {
    fn default() -> DemoArgs {
        DemoArgs {
            frames: None,
            fps: 30.0,
            out: "out/demo".into(),
            avatar: "female".into(),
            report: None,
        }
    }
}

fn demo(args: DemoArgs) -> anyhow::Result<()> {
    let opts = facecast::demo::DemoOptions {
        frames: args.frames,
        fps: args.fps,
        out: args.out,
        avatar: args.avatar,
    };
    let report = facecast::demo::run_demo(&opts)?;
    if let Some(path) = &args.report {
        let json = serde_json::to_string_pretty(&report).context("serializing the report")? + "\n";
        std::fs::write(path, json).with_context(|| format!("writing the report {}", path.display()))?;
    }
    std::io::stdout()
        .lock()
        .write_all(report.to_string().as_bytes())
        .context("writing to stdout")?;
    Ok(())
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command.unwrap_or(Command::Demo(DemoArgs::default())) {
        Command::Demo(args) => demo(args)?,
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
        } => eval(&scripts, &avatar, report.as_deref(), frames)?,
    }
    Ok(())
}

fn eval(
    scripts: &[std::path::PathBuf],
    avatar: &str,
    report: Option<&std::path::Path>,
    frames: Option<u64>,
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
        let r = facecast::eval::evaluate(s, frames, |n| bar.set_position(n));
        bar.finish_and_clear();
        reports.push(r?);
    }
    let summary = facecast::eval::summarize(reports, avatar);
    if let Some(path) = report {
        let json = serde_json::to_string_pretty(&summary).context("serializing the report")? + "\n";
        std::fs::write(path, json).with_context(|| format!("writing the report {}", path.display()))?;
    }
    std::io::stdout()
        .lock()
        .write_all(summary.to_string().as_bytes())
        .context("writing to stdout")?;
    Ok(())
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
