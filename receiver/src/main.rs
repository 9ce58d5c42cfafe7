//! `facecast-receiver`: the receiver daemon (`listen`) and the offline renderer
//! (`render`). See BRIEF.md "Commands" and `docs/receiver.md`.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use facecast_receiver::daemon::listen::{ListenArgs, listen};
use facecast_receiver::daemon::offline::{RenderArgs, render};
use facecast_receiver::daemon::parse_size;
use facecast_receiver::render::window::{Display, Shown};

#[derive(Parser)]
#[command(
    name = "facecast-receiver",
    version,
    about = "facecast's receiver: animate and render the caller's avatar"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Wait for a caller over QUIC and animate their avatar.
    Listen {
        /// Address to listen on, e.g. 0.0.0.0:4433.
        #[arg(long)]
        bind: SocketAddr,
        /// Avatar to show instead of the caller's wish: "male", "female" or an OBJ path.
        #[arg(long)]
        avatar: Option<String>,
        /// Render without a window.
        #[arg(long)]
        headless: bool,
        /// Show the avatar live in a window (60 Hz, interpolated); closing it stops the daemon.
        #[arg(long, conflicts_with = "headless")]
        window: bool,
        /// Record the rendered avatar to this Y4M file.
        #[arg(long)]
        record: Option<PathBuf>,
        /// Write the call's stats (BRIEF.md) to this JSON file when a call ends or the daemon stops.
        #[arg(long)]
        stats: Option<PathBuf>,
        /// Directory of the receiver's identity (default $XDG_STATE_HOME/facecast).
        #[arg(long)]
        state_dir: Option<PathBuf>,
        /// Admit only callers with this call token.
        #[arg(long)]
        token: Option<String>,
        /// Render size, WIDTHxHEIGHT.
        #[arg(long, default_value = "640x480", value_parser = parse_size)]
        size: (u32, u32),
        /// Stop after the first call ends.
        #[arg(long)]
        once: bool,
    },
    /// Render a packet file offline to PNG frames or a Y4M.
    Render {
        /// The packet file (64-byte packets back to back).
        #[arg(long)]
        packets: PathBuf,
        /// The calibration file (JSON Lines of calibrations, see docs/receiver.md).
        #[arg(long)]
        calibration: PathBuf,
        /// "male", "female" or an OBJ path.
        #[arg(long, default_value = "female")]
        avatar: String,
        /// A directory for PNG frames, or a .y4m path.
        #[arg(long)]
        out: PathBuf,
        /// Render size, WIDTHxHEIGHT.
        #[arg(long, default_value = "640x480", value_parser = parse_size)]
        size: (u32, u32),
        /// Frame rate written into a Y4M.
        #[arg(long, default_value_t = 30.0)]
        fps: f32,
    },
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Listen {
            bind,
            avatar,
            headless,
            window,
            record,
            stats,
            state_dir,
            token,
            size,
            once,
        } => {
            let args = ListenArgs {
                bind,
                avatar,
                // With a window the headless worker still runs (recording, counters);
                // `headless` only silences the notice that nothing is shown.
                headless: headless || window,
                record,
                stats,
                state_dir,
                token,
                size,
                once,
                quiet: false,
                same_clock: None,
                shown: None,
            };
            if window {
                return listen_in_window(args);
            }
            let rt = tokio::runtime::Builder::new_multi_thread().enable_all().build()?;
            rt.block_on(listen(args)).map(|_| ())
        }
        Command::Render {
            packets,
            calibration,
            avatar,
            out,
            size,
            fps,
        } => render(&RenderArgs {
            packets,
            calibration,
            avatar,
            out,
            size,
            fps,
        }),
    }
}

/// `listen --window`: winit's event loop on the main thread, the daemon's tokio runtime
/// on another handing it frames (`daemon::display`). Closing the window raises SIGINT,
/// so the daemon stops as on Ctrl-C (Bye, stats, recording); the daemon ending (`--once`,
/// a signal, an error) closes the window.
fn listen_in_window(args: ListenArgs) -> anyhow::Result<()> {
    let size = args.size;
    let display = Display::new(false)?;
    facecast_receiver::daemon::display::show_in(display.sender());
    let closer = display.sender();
    let daemon = std::thread::Builder::new().name("daemon".into()).spawn(move || {
        let r = tokio::runtime::Builder::new_multi_thread()
            .enable_all()
            .build()
            .map_err(anyhow::Error::from)
            .and_then(|rt| rt.block_on(listen(args)).map(|_| ()));
        closer.send(Shown::Stop);
        r
    })?;
    // SAFETY: kill(2) on our own pid; the daemon's tokio handler catches SIGINT.
    let stop_daemon = || unsafe {
        libc::kill(libc::getpid(), libc::SIGINT);
    };
    let report = display.run("facecast", size, stop_daemon);
    if report.is_err() {
        stop_daemon();
    }
    let daemon = daemon
        .join()
        .map_err(|_| anyhow::anyhow!("the daemon thread panicked"))?;
    let report = report?;
    eprintln!(
        "window: {} pictures presented in {:.1} s ({:.1} fps) for {} frames received, on {}",
        report.presented,
        report.seconds,
        report.presented as f64 / report.seconds.max(1e-9),
        report.frames,
        report.adapter
    );
    daemon
}

fn main() -> ExitCode {
    // SAFETY: first thing in main, before any thread starts.
    unsafe { facecast_receiver::render::gpu::ensure_runtime_dir() };
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("facecast-receiver: {e:#}");
            ExitCode::FAILURE
        }
    }
}
