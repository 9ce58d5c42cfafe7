//! `facecast demo`: a whole call on one host over real QUIC on 127.0.0.1.
//!
//! The simulated camera's built-in performance feeds the real sender daemon
//! (`facecast_sender::daemon::run`: tracker, encoder, session) and the real receiver
//! daemon (`facecast_receiver::daemon::listen`: ordering, concealment, animation,
//! headless rendering, recording) in one process. The sender's tap keeps what the
//! tracker made of every frame beside the simulator's truth, so the report can give the
//! tracking and animation error as well as the call's own figures.
//!
//! With an [`Impairment`] (`--loss`, `--delay`, `--jitter`, `--reorder`, `--duplicate`,
//! `--seed`) the call goes through the impairment relay ([`facecast_session::relay`])
//! on 127.0.0.1, and the report adds what the relay did, what quinn did with the
//! frames, and the error of what the receiver SHOWED: for every frame sent, the
//! animation data the receiver's pipeline produced for it (its own when it arrived,
//! the concealment's when it did not) against the simulator's 3D truth, scored by
//! `facecast_receiver::eval::ap_error_of_aps` (`docs/robustness.md`).
//!
//! It writes into the output directory: `avatar.y4m` (the rendered avatar, one picture
//! per frame received), `stats.json` (the receiver's figures), `contact_sheet.png`
//! (camera frames with the tracked points above the avatar frames) and, with
//! `--report`, the JSON report.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Read};
use std::net::{Ipv4Addr, SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use anyhow::{Context, bail};
use facecast_protocol::NUM_POINTS;
use facecast_protocol::record::FrameRecord;
use facecast_receiver::daemon::listen::{ListenArgs, listen};
use facecast_receiver::daemon::shown::{Shown, ShownTap};
use facecast_receiver::daemon::stats::StatsFile;
use facecast_receiver::eval::{EvalConfig, EvalError, ShownAps, ap_error_of_aps};
use facecast_sender::daemon::{Capture, SendOptions, SenderClock, StatusOutput, run};
use facecast_sender::overlay::{RgbImage, overlay};
use facecast_sender::source::sim::{SimSource, load_script};
use facecast_session::relay::DirectionCounters;
use facecast_session::{Identity, Impairment, Relay, ServerTrust};
use serde::Serialize;

use crate::eval::Scorer;

/// Render size of the avatar, as the camera's.
const SIZE: (u32, u32) = (640, 480);

/// How many moments the contact sheet shows.
const SHEET_COLUMNS: usize = 4;

/// What the demo was asked to do.
#[derive(Clone, Debug)]
pub struct DemoOptions {
    /// Stop after this many frames (default: the whole built-in performance).
    pub frames: Option<u64>,
    /// Frame rate of the camera and the call.
    pub fps: f64,
    /// Where the pictures, the recording and the stats go.
    pub out: PathBuf,
    /// The avatar the receiver shows.
    pub avatar: String,
    /// Ends the call early when notified (the demo's window being closed).
    pub stop: Option<Arc<tokio::sync::Notify>>,
    /// Route the call through the impairment relay: this impairment on the way to the
    /// receiver, the same with its own seed ([`Impairment::reverse`]) on the way back.
    pub impairment: Option<Impairment>,
    /// Leave quinn's congestion control as it is (no floor under the window,
    /// `Tuning::min_congestion_window`), to measure what the floor changes.
    pub quinn_congestion: bool,
}

/// The demo's figures: the keys of BRIEF.md ("Machine-readable reports") and a few more.
#[derive(Clone, Debug, Serialize)]
pub struct DemoReport {
    /// The call's figures as the receiver's stats file has them (BRIEF.md keys), with
    /// two taken from the sender's side: `frames_sent`, and `payload_kbps_up` over the
    /// time frames flowed (first capture to one frame period after the last) rather
    /// than over the whole connection. `wire_kbps_*` cover the whole connection.
    #[serde(flatten)]
    pub call: StatsFile,
    /// Mean distance of every point the truth shows from where the decoded packet puts
    /// it, px (scored as `facecast eval` does).
    pub point_error_px_mean: f64,
    /// The same on expressive frames (a point more than 5 % of the inter-pupil
    /// distance from neutral), px.
    pub expressive_point_error_px_mean: Option<f64>,
    /// The do-nothing baseline on those frames (the calibrated neutral layout moved by
    /// the true pose), px: the tracker must beat it.
    pub baseline_point_error_px_mean: Option<f64>,
    /// Mean error of the animation parameters the receiver derives from the packets,
    /// against the simulator's 3D truth, as a fraction of the inter-pupil distance.
    pub ap_error_iod_mean: Option<f64>,
    /// The same for a neutral avatar (the do-nothing baseline).
    pub ap_baseline_iod_mean: Option<f64>,
    /// Frames per second asked for.
    pub fps: f64,
    /// Frames in which the tracker found a face.
    pub frames_with_face: u64,
    /// Mean error of what the receiver showed for each frame sent (its own APs when it
    /// arrived, the concealment's in its place when it did not), against the 3D truth,
    /// inter-pupil distances; scored like `ap_error_iod_mean` (same points, same
    /// rotation limit) but over every frame whose truth has a face, whatever the packet
    /// or the network did.
    pub shown_ap_error_iod_mean: Option<f64>,
    /// What quinn did with the frames on the sender's side.
    pub quic: QuicFigures,
    /// The impairment asked for and what the relay did, when there was one.
    pub relay: Option<RelayFigures>,
    /// Where the files went.
    pub out: PathBuf,
}

/// quinn's side of the call (`facecast_sender::daemon::QuicReport`).
#[derive(Clone, Debug, Default, Serialize)]
pub struct QuicFigures {
    /// Frames the sender handed to quinn.
    pub frames_handed: u64,
    /// DATAGRAM frames quinn put into packets (fewer: it dropped some unsent).
    pub datagram_frames_sent: u64,
    /// QUIC packets sent.
    pub packets_sent: u64,
    /// Packets quinn declared lost.
    pub packets_lost: u64,
    /// Congestion events.
    pub congestion_events: u64,
    /// Smallest congestion window seen, bytes.
    pub min_cwnd_bytes: Option<u64>,
}

/// The impairment and the relay's counters.
#[derive(Clone, Debug, Serialize)]
pub struct RelayFigures {
    /// Loss probability, each direction.
    pub loss: f64,
    /// Fixed one-way delay, ms.
    pub delay_ms: f64,
    /// Uniform jitter around it, ± ms.
    pub jitter_ms: f64,
    /// Reorder probability.
    pub reorder: f64,
    /// Duplicate probability.
    pub duplicate: f64,
    /// Seed of the way up (the way down uses its reverse).
    pub seed: u64,
    /// Sender to receiver.
    pub up: RelayDirection,
    /// Receiver to sender.
    pub down: RelayDirection,
}

/// One direction of the relay (`facecast_session::relay::DirectionCounters`).
#[derive(Clone, Debug, Serialize)]
pub struct RelayDirection {
    /// UDP datagrams that reached the relay.
    pub received: u64,
    /// Sent on, copies included.
    pub forwarded: u64,
    /// Dropped.
    pub dropped: u64,
    /// Extra copies.
    pub duplicated: u64,
    /// Held back to swap with the next one.
    pub reordered: u64,
}

impl From<DirectionCounters> for RelayDirection {
    fn from(c: DirectionCounters) -> RelayDirection {
        RelayDirection {
            received: c.received,
            forwarded: c.forwarded,
            dropped: c.dropped,
            duplicated: c.duplicated,
            reordered: c.reordered,
        }
    }
}

/// What the sender's tap keeps of each frame.
struct Collected {
    /// The tracking and animation scores, as `facecast eval` computes them.
    scorer: Scorer,
    /// Frames seen.
    frames: u64,
    /// Capture times of the first and the last frame, sender clock, µs.
    span_us: Option<(u64, u64)>,
    /// The first scoring error, if any (the tap cannot return one).
    error: Option<anyhow::Error>,
    /// Camera frames with their tracking drawn, for the contact sheet, by sequence.
    shots: BTreeMap<u64, RgbImage>,
    /// The truth of each frame sent, by sequence, for the shown error.
    truth: BTreeMap<u64, FrameRecord>,
}

/// Run the demo.
///
/// # Errors
/// A failure to set up the receiver (renderer, port), a failed call, or a file that
/// cannot be written; each says what to do.
pub fn run_demo(opts: &DemoOptions) -> anyhow::Result<DemoReport> {
    if !(opts.fps.is_finite() && opts.fps > 0.0 && opts.fps <= 120.0) {
        bail!("--fps {}: give a frame rate between 1 and 120", opts.fps);
    }
    std::fs::create_dir_all(&opts.out)
        .with_context(|| format!("creating the output directory {}", opts.out.display()))?;
    let mut script = load_script(None, None)?;
    script.fps = opts.fps;
    let total = script.frame_count();
    let frames = opts.frames.unwrap_or(total).min(total).max(1);
    let shots: Vec<u64> = (0..SHEET_COLUMNS as u64)
        .map(|k| (frames * (2 * k + 1)) / (2 * SHEET_COLUMNS as u64))
        .collect();

    // A fresh identity for this run, so the demo never touches the user's own.
    let state = std::env::temp_dir().join(format!("facecast-demo-{}", std::process::id()));
    let identity = Identity::load_or_create(&state)
        .with_context(|| format!("creating a receiver identity in {}", state.display()))?;
    let fingerprint = identity.fingerprint();
    let bind = free_port().context("finding a free UDP port on 127.0.0.1")?;
    let stats_path = opts.out.join("stats.json");
    let record_path = opts.out.join("avatar.y4m");
    // Sender and receiver read one clock, so latency needs no estimate.
    let clock = SenderClock::start();
    // What the receiver showed, by the sequence number it stands for.
    let shown: Arc<Mutex<BTreeMap<u64, Shown>>> = Arc::default();
    let listen_args = ListenArgs {
        bind,
        avatar: Some(opts.avatar.clone()),
        headless: true,
        record: Some(record_path.clone()),
        stats: Some(stats_path),
        state_dir: Some(state.clone()),
        token: None,
        size: SIZE,
        once: true,
        quiet: true,
        same_clock: Some(clock.origin()),
        shown: Some({
            let shown = shown.clone();
            ShownTap::new(move |s| {
                if let Ok(mut m) = shown.lock() {
                    m.insert(s.sequence, *s);
                }
            })
        }),
    };

    let collected = Arc::new(Mutex::new(Collected {
        // The sender announces the simulated camera (its source knows it), so the
        // receiver inverts the pinhole; score as it does.
        scorer: Scorer::new("built-in performance").with_camera(sim_camera(&script)),
        frames: 0,
        span_us: None,
        error: None,
        shots: BTreeMap::new(),
        truth: BTreeMap::new(),
    }));
    let tap_into = collected.clone();
    let capture = Capture::paced(
        move || SimSource::from_script(script.clone(), Path::new("<built-in performance>")),
        Some(opts.fps),
    )
    .with_tap(move |src: &SimSource, frame, out| {
        let Ok(mut c) = tap_into.lock() else { return };
        c.frames += 1;
        let t = out.params.capture_time_us;
        c.span_us = Some(c.span_us.map_or((t, t), |(first, _)| (first, t)));
        if shots.contains(&out.params.sequence) {
            c.shots.insert(out.params.sequence, overlay(frame, &out.params));
        }
        if let Some(t) = src.last_truth() {
            let mut t = t.clone();
            // Truth is numbered by the simulator's frame; the scoring pairs it with the
            // packet by the sender's sequence number.
            t.frame = out.params.sequence;
            c.truth.insert(t.frame, t.clone());
            if let Err(e) = c.scorer.push(out, t)
                && c.error.is_none()
            {
                c.error = Some(e);
            }
        }
    });
    if let Some(i) = &opts.impairment {
        i.validate().map_err(|e| anyhow::anyhow!("the impairment: {e}"))?;
    }
    let mut send = SendOptions::new(bind.to_string(), ServerTrust::Pin(fingerprint));
    if opts.quinn_congestion {
        send.tuning.min_congestion_window = None;
    }
    send.frames = Some(frames);
    send.avatar = Some(opts.avatar.clone());
    send.output = StatusOutput::Quiet;
    send.clock = clock;

    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    let progress = progress_bar(frames);
    let (sent, stats, relay) = rt.block_on(async {
        let receiver = tokio::spawn(listen(listen_args));
        let relay = match opts.impairment {
            Some(i) => match Relay::start(bind, i, i.reverse()).await {
                Ok(r) => {
                    send.connect = r.local_addr().to_string();
                    Some(r)
                }
                Err(e) => return (Err(e), None, None),
            },
            None => None,
        };
        let ticker = {
            let collected = collected.clone();
            let progress = progress.clone();
            tokio::spawn(async move {
                loop {
                    tokio::time::sleep(std::time::Duration::from_millis(200)).await;
                    let n = collected.lock().map(|c| c.frames).unwrap_or(0);
                    progress.set_position(n);
                }
            })
        };
        let stop = opts.stop.clone();
        let shutdown = async move {
            match stop {
                Some(n) => n.notified().await,
                None => std::future::pending().await,
            }
        };
        let sent = run(send, capture, shutdown).await;
        let stats = receiver.await;
        ticker.abort();
        let counters = relay.as_ref().map(|r| r.counters());
        (Ok(sent), Some(stats), counters)
    });
    progress.finish_and_clear();
    let _ = std::fs::remove_dir_all(&state);
    let sent = sent
        .context("starting the impairment relay on 127.0.0.1")?
        .context("the sender failed")?;
    let stats = stats
        .context("the receiver never started")?
        .context("the receiver task failed")?
        .context("the receiver failed")?
        .context("the receiver saw no call")?;

    let mut c = collected
        .lock()
        .map_err(|_| anyhow::anyhow!("the sender's tap panicked"))?;
    if let Some(e) = c.error.take() {
        return Err(e.context("scoring the tracked frames against the simulator's truth"));
    }
    contact_sheet(&c.shots, &record_path, &opts.out.join("contact_sheet.png"))?;
    let score = std::mem::replace(&mut c.scorer, Scorer::new("")).finish()?;
    // Payload over the time frames flowed: from the first capture to one frame period
    // after the last. (Over the whole connection, set-up and Bye would dilute it.)
    let flowed_s = c.span_us.map_or(0.0, |(a, b)| (b - a) as f64 / 1e6) + 1.0 / opts.fps;
    let payload_up = (sent.frames_sent * 64 * 8) as f64 / flowed_s / 1000.0;
    let mut call = stats;
    call.frames_sent = Some(sent.frames_sent);
    // Exact even if the Bye did not reach the receiver (docs/robustness.md).
    call.settle_with_sender_count();
    call.payload_kbps_up = payload_up;
    let shown = shown
        .lock()
        .map_err(|_| anyhow::anyhow!("the receiver's tap panicked"))?
        .clone();
    let shown_error = shown_ap_error(&shown, &c.truth, sent.frames_sent)?;
    let quic = QuicFigures {
        frames_handed: sent.frames_sent,
        datagram_frames_sent: sent.quic.datagram_frames,
        packets_sent: sent.quic.sent_packets,
        packets_lost: sent.quic.lost_packets,
        congestion_events: sent.quic.congestion_events,
        min_cwnd_bytes: sent.quic.min_cwnd,
    };
    let relay = opts.impairment.zip(relay).map(|(i, c)| RelayFigures {
        loss: i.loss,
        delay_ms: i.delay_ms,
        jitter_ms: i.jitter_ms,
        reorder: i.reorder,
        duplicate: i.duplicate,
        seed: i.seed,
        up: c.up.into(),
        down: c.down.into(),
    });
    Ok(DemoReport {
        call,
        point_error_px_mean: score.point_error_px_mean,
        expressive_point_error_px_mean: (score.expressive_frames > 0).then_some(score.expressive_px_mean),
        baseline_point_error_px_mean: (score.expressive_frames > 0).then_some(score.baseline_px_mean),
        ap_error_iod_mean: (score.ap_tracked.points > 0).then_some(score.ap_error_iod_mean),
        ap_baseline_iod_mean: (score.ap_tracked.points > 0).then_some(score.ap_tracked.baseline_iod_mean),
        fps: opts.fps,
        frames_with_face: sent.frames_with_face,
        shown_ap_error_iod_mean: shown_error,
        quic,
        relay,
        out: opts.out.clone(),
    })
}

/// The error of what the receiver showed, for every frame sent (sequence numbers
/// `0..sent`): the picture of that frame when it was delivered, or one the
/// concealment rendered in its slot; otherwise the picture before it, which stayed on
/// screen (the concealment holds); before the first picture, the neutral face the
/// avatar waits in. Scored by the receiver's own AP scoring against the 3D truth.
fn shown_ap_error(
    shown: &BTreeMap<u64, Shown>,
    truth: &BTreeMap<u64, FrameRecord>,
    sent: u64,
) -> anyhow::Result<Option<f64>> {
    let mut frames = Vec::with_capacity(sent as usize);
    for seq in 0..sent {
        let mut aps = ShownAps {
            sequence: seq,
            deltas: Default::default(),
            valid: [true; NUM_POINTS],
            calib_ipd: 1.0,
        };
        if let Some((_, s)) = shown.range(..=seq).next_back() {
            aps.deltas = s.state.deltas;
            aps.calib_ipd = s.source_ipd;
        }
        frames.push(aps);
    }
    let truth: Vec<FrameRecord> = truth.values().cloned().collect();
    match ap_error_of_aps(&frames, &truth, &EvalConfig::default()) {
        Ok(r) => Ok((r.points > 0).then_some(r.ap_error_iod_mean)),
        Err(EvalError::NoFace) => Ok(None),
        Err(e) => Err(e).context("scoring what the receiver showed against the simulator's truth"),
    }
}

fn progress_bar(frames: u64) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(frames);
    bar.set_style(
        indicatif::ProgressStyle::with_template("demo call {bar:40} {pos}/{len} frames {elapsed}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

/// A UDP port that was free a moment ago on 127.0.0.1.
fn free_port() -> std::io::Result<SocketAddr> {
    let probe = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0))?;
    probe.local_addr()
}

/// Camera frames with the tracking drawn (top row) above the avatar as the receiver
/// rendered it (bottom row), each at half size.
fn contact_sheet(shots: &BTreeMap<u64, RgbImage>, recording: &Path, out: &Path) -> anyhow::Result<()> {
    let avatars = read_color_y4m(recording, shots.keys().copied().collect())
        .with_context(|| format!("reading the avatar recording {}", recording.display()))?;
    let (w, h) = (SIZE.0 as usize / 2, SIZE.1 as usize / 2);
    let mut sheet = RgbImage::new(w * shots.len().max(1), h * 2, [32, 32, 32]);
    for (col, (seq, cam)) in shots.iter().enumerate() {
        sheet.blit(&half(cam), col * w, 0);
        if let Some(av) = avatars.get(seq) {
            sheet.blit(&half(av), col * w, h);
        }
    }
    let file = File::create(out).with_context(|| format!("creating {}", out.display()))?;
    sheet
        .write_png(BufWriter::new(file))
        .with_context(|| format!("writing {}", out.display()))?;
    Ok(())
}

/// Half size by 2×2 averaging.
fn half(img: &RgbImage) -> RgbImage {
    let (w, h) = (img.width / 2, img.height / 2);
    let mut out = RgbImage::new(w, h, [0; 3]);
    for y in 0..h {
        for x in 0..w {
            let mut acc = [0u32; 3];
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let p = img.pixels[(2 * y + dy) * img.width + 2 * x + dx];
                for c in 0..3 {
                    acc[c] += p[c] as u32;
                }
            }
            out.pixels[y * w + x] = acc.map(|v| (v / 4) as u8);
        }
    }
    out
}

/// The pictures at the given frame indices of a 4:2:0 colour Y4M (BT.601 full range,
/// as the receiver's recorder writes it).
fn read_color_y4m(path: &Path, wanted: Vec<u64>) -> anyhow::Result<BTreeMap<u64, RgbImage>> {
    let mut r = BufReader::new(File::open(path)?);
    let mut header = String::new();
    r.read_line(&mut header)?;
    let field = |tag: char| -> Option<usize> {
        header
            .split_whitespace()
            .find_map(|f| f.strip_prefix(tag))
            .and_then(|v| v.parse().ok())
    };
    let (Some(w), Some(h)) = (field('W'), field('H')) else {
        bail!("not a Y4M header: {header:?}");
    };
    let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
    let mut buf = vec![0u8; w * h + 2 * cw * ch];
    let mut out = BTreeMap::new();
    let last = wanted.iter().copied().max().unwrap_or(0);
    for n in 0..=last {
        let mut line = String::new();
        if r.read_line(&mut line)? == 0 {
            break;
        }
        if !line.starts_with("FRAME") {
            bail!("frame {n}: expected FRAME, found {line:?}");
        }
        r.read_exact(&mut buf)?;
        if wanted.contains(&n) {
            let (y, uv) = buf.split_at(w * h);
            let (u, v) = uv.split_at(cw * ch);
            let mut img = RgbImage::new(w, h, [0; 3]);
            for py in 0..h {
                for px in 0..w {
                    let l = y[py * w + px] as f32;
                    let cb = u[(py / 2) * cw + px / 2] as f32 - 128.0;
                    let cr = v[(py / 2) * cw + px / 2] as f32 - 128.0;
                    let c = |x: f32| x.round().clamp(0.0, 255.0) as u8;
                    img.pixels[py * w + px] = [
                        c(l + 1.402 * cr),
                        c(l - 0.344_136 * cb - 0.714_136 * cr),
                        c(l + 1.772 * cb),
                    ];
                }
            }
            out.insert(n, img);
        }
    }
    Ok(out)
}

impl std::fmt::Display for DemoReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let opt = |v: Option<f64>, unit: &str, digits: usize| {
            v.map_or("–".to_string(), |v| format!("{v:.digits$}{unit}"))
        };
        writeln!(
            f,
            "facecast demo: one call over QUIC on 127.0.0.1, {} fps, {:.1} s",
            self.fps, self.call.duration_s
        )?;
        writeln!(
            f,
            "  frames      {} sent, {} received, {} concealed, {} lost ({} with a face)",
            self.call.frames_sent.unwrap_or(0),
            self.call.frames_received,
            self.call.frames_concealed,
            self.call.frames_lost,
            self.frames_with_face
        )?;
        writeln!(
            f,
            "  bitrate     up {:.2} kbit/s payload, {:.2} kbit/s on the wire; down {:.2} kbit/s on the wire",
            self.call.payload_kbps_up, self.call.wire_kbps_up, self.call.wire_kbps_down
        )?;
        writeln!(
            f,
            "  latency     {} median, {} 99th percentile, capture to rendered picture ({}); of which capture to arrival {} / {}",
            opt(self.call.latency_ms_p50, " ms", 1),
            opt(self.call.latency_ms_p99, " ms", 1),
            self.call.latency_clock.as_deref().unwrap_or("no frames"),
            opt(self.call.arrival_latency_ms_p50, " ms", 1),
            opt(self.call.arrival_latency_ms_p99, " ms", 1)
        )?;
        writeln!(
            f,
            "  tracking    {:.2} px mean point error; on expressive frames {} (do-nothing baseline {})",
            self.point_error_px_mean,
            opt(self.expressive_point_error_px_mean, " px", 2),
            opt(self.baseline_point_error_px_mean, " px", 2)
        )?;
        writeln!(
            f,
            "  animation   {} of the inter-pupil distance mean AP error (neutral avatar {})",
            opt(self.ap_error_iod_mean.map(|v| v * 100.0), " %", 2),
            opt(self.ap_baseline_iod_mean.map(|v| v * 100.0), " %", 2)
        )?;
        writeln!(
            f,
            "  files       {0}/avatar.y4m, {0}/contact_sheet.png, {0}/stats.json",
            self.out.display()
        )
    }
}

/// The simulated camera a script is rendered through, as the sender announces it.
fn sim_camera(script: &facecast_sim::script::Script) -> Option<facecast_protocol::Pinhole> {
    Some(facecast_sim::camera::Camera::with_size(script.width, script.height).pinhole())
}
