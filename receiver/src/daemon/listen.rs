//! `facecast-receiver listen`: the receiver daemon. One caller at a time (a second is
//! refused as busy); Hello, Welcome, then datagrams and control messages into the
//! receiver's pipeline, each delivered frame rendered headless (and recorded), a live
//! status line, and the stats file when a call ends or the daemon stops.

use std::io::{IsTerminal, Write};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::Pipeline;
use crate::conceal::ConcealConfig;
use crate::render::{ColorY4mWriter, Gpu, LoadedAvatar, load_avatar};
use anyhow::{Context, bail};
use facecast_protocol::FrameDatagram;
use facecast_protocol::codec::peek;
use facecast_protocol::control::{Bye, Control, Hello, RefuseReason};
use facecast_session::{Acceptor, AdmissionPolicy, Identity, Pending, Session, default_state_dir};
use tokio::sync::{mpsc, watch};
use tokio::task::JoinSet;

use super::guard::{ControlCounters, MAX_SETUPS, read_control};
use super::shown::{Shown, ShownTap};
use super::stats::{Clocks, Latency, StatsFile};
pub use super::worker::Recording;
use super::worker::Worker;

/// The avatar shown when neither `--avatar` nor the caller's Hello names one.
pub const DEFAULT_AVATAR: &str = "female";

/// How long to keep reading datagrams after the caller's Bye: datagrams and the
/// control stream are not ordered with each other, so the last frames may trail it.
const AFTER_BYE: Duration = Duration::from_millis(250);

/// How long a stopping receiver waits for the caller to close after its Bye.
const BYE_GRACE: Duration = Duration::from_secs(1);

/// What `listen` was asked to do.
#[derive(Clone, Debug)]
pub struct ListenArgs {
    /// Address to bind.
    pub bind: SocketAddr,
    /// Avatar overriding the caller's wish.
    pub avatar: Option<String>,
    /// Render headless (no window).
    pub headless: bool,
    /// Y4M recording path.
    pub record: Option<PathBuf>,
    /// Stats file path.
    pub stats: Option<PathBuf>,
    /// Identity directory.
    pub state_dir: Option<PathBuf>,
    /// Required call token.
    pub token: Option<String>,
    /// Render size.
    pub size: (u32, u32),
    /// Stop after the first call that got past its handshake ends (scripts,
    /// `facecast demo`).
    pub once: bool,
    /// Print nothing but errors: no banner, no status line (the caller reports).
    pub quiet: bool,
    /// The zero of the caller's capture clock, when the caller runs in this process
    /// (`facecast demo`): latency is then measured on that one clock.
    pub same_clock: Option<Instant>,
    /// Called for every picture rendered, with the animation data shown
    /// (`facecast demo` scores it against the truth).
    pub shown: Option<ShownTap>,
}

/// Shared by the accept loop and the call.
#[derive(Clone)]
struct Shared {
    args: ListenArgs,
    gpu: Gpu,
    recording: Recording,
    stop: watch::Receiver<bool>,
}

/// Run the daemon until SIGINT or SIGTERM (or, with `once`, until the first call ends);
/// returns the last call's figures, which are also written to the stats file.
///
/// # Errors
/// Set-up failures (state directory, identity, port, renderer) and a failed stats or
/// recording write; a failed call is reported and the daemon goes on.
pub async fn listen(args: ListenArgs) -> anyhow::Result<Option<StatsFile>> {
    if !args.headless {
        eprintln!(
            "facecast-receiver: the window layer is not built yet; rendering headless (pass --headless to silence this)"
        );
    }
    if let Some(a) = &args.avatar {
        load_avatar(a).with_context(|| format!("--avatar {a}"))?;
    }
    let dir = match &args.state_dir {
        Some(d) => d.clone(),
        None => default_state_dir().context("finding the state directory; pass --state-dir DIR")?,
    };
    let identity = Identity::load_or_create(&dir)
        .with_context(|| format!("loading the receiver's identity from {}", dir.display()))?;
    let mut policy = AdmissionPolicy::open();
    if let Some(t) = &args.token {
        policy = policy.with_token(t.clone());
    }
    let acceptor = Acceptor::bind(args.bind, &identity, policy)
        .with_context(|| format!("listening on {}; is another receiver using that port?", args.bind))?;
    let addr = acceptor.local_addr()?;
    let gpu = tokio::task::spawn_blocking(Gpu::headless)
        .await?
        .context("setting up the renderer")?;
    let fp = acceptor.fingerprint();
    if !args.quiet {
        println!("facecast-receiver listening on {addr}");
        println!("fingerprint {fp}");
        println!("call with: facecast-sender send --connect {addr} --pin {fp}");
        println!("renderer: {}", gpu.describe());
        std::io::stdout().flush()?;
    }

    let (stop_tx, stop_rx) = watch::channel(false);
    let ctx = Shared {
        args: args.clone(),
        gpu,
        recording: Arc::new(Mutex::new(None)),
        stop: stop_rx,
    };
    let mut sigterm = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        .context("installing the SIGTERM handler")?;
    let mut call: Option<tokio::task::JoinHandle<anyhow::Result<StatsFile>>> = None;
    // Callers in set-up, each on its own task: a caller holds the call slot only once
    // its handshake and Hello have passed, so one that never sends Hello cannot keep
    // the receiver busy. Busy refusals linger a moment; both count towards MAX_SETUPS.
    let mut setups: JoinSet<(SocketAddr, facecast_session::Result<Pending>)> = JoinSet::new();
    let mut refusing: JoinSet<()> = JoinSet::new();
    let mut last = StatsFile::default();
    let mut calls = 0u64;
    loop {
        tokio::select! {
            _ = tokio::signal::ctrl_c() => break,
            _ = sigterm.recv() => break,
            r = async { call.as_mut().expect("guarded").await }, if call.is_some() => {
                call = None;
                // A caller whose handshake failed (a lossy link timing it out) will
                // try again: `once` waits for a call that got through.
                let through = matches!(r, Ok(Ok(_)));
                last = finish_call(r, &args, last)?;
                calls += 1;
                if args.once && through {
                    break;
                }
            }
            Some(done) = setups.join_next(), if !setups.is_empty() => {
                let Ok((from, set_up)) = done else { continue };
                match set_up {
                    Ok(p) if call.is_some() => {
                        eprintln!("\nfacecast-receiver: refused a second caller from {from}: busy");
                        refusing.spawn(p.refuse(RefuseReason::Busy));
                    }
                    Ok(p) => call = Some(tokio::spawn(run_call(p, ctx.clone()))),
                    // The session logged the reason; the caller was told or closed.
                    Err(e) if !args.quiet => eprintln!("\nfacecast-receiver: a caller from {from} was not admitted: {e}"),
                    Err(_) => {}
                }
            }
            Some(_) = refusing.join_next(), if !refusing.is_empty() => {}
            inc = acceptor.accept() => {
                let Some(inc) = inc else { break };
                let from = inc.remote_address();
                if setups.len() + refusing.len() >= MAX_SETUPS {
                    eprintln!("\nfacecast-receiver: refused a connection from {from}: {MAX_SETUPS} callers in set-up already");
                    inc.refuse();
                } else {
                    setups.spawn(async move { (from, inc.handshake().await) });
                }
            }
        }
    }
    let _ = stop_tx.send(true);
    if let Some(h) = call.take() {
        last = finish_call(h.await, &args, last)?;
        calls += 1;
    } else if let Some(p) = &args.stats {
        last.write(p)?;
    }
    let writer = ctx
        .recording
        .lock()
        .map_err(|_| anyhow::anyhow!("the recording's lock was poisoned"))?
        .take();
    if let Some(w) = writer {
        w.finish()?;
    }
    acceptor.close();
    if !args.quiet {
        eprintln!("facecast-receiver: stopped");
    }
    Ok((calls > 0).then_some(last))
}

fn finish_call(
    r: Result<anyhow::Result<StatsFile>, tokio::task::JoinError>,
    args: &ListenArgs,
    last: StatsFile,
) -> anyhow::Result<StatsFile> {
    match r {
        Ok(Ok(s)) => {
            if let Some(p) = &args.stats {
                s.write(p)?;
            }
            if !args.quiet {
                eprintln!(
                    "\ncall ended: {} frames received, {} concealed, {} lost (sender sent {})",
                    s.frames_received,
                    s.frames_concealed,
                    s.frames_lost,
                    s.frames_sent.map_or("?".into(), |n| n.to_string())
                );
            }
            Ok(s)
        }
        Ok(Err(e)) => {
            eprintln!("\nfacecast-receiver: call failed: {e:#}");
            Ok(last)
        }
        Err(e) => bail!("the call task failed: {e}"),
    }
}

fn choose_avatar(args: &ListenArgs, wish: Option<&str>) -> anyhow::Result<LoadedAvatar> {
    if let Some(a) = &args.avatar {
        return Ok(load_avatar(a)?);
    }
    if let Some(l) = peer_avatar(wish, "facecast-receiver: the caller") {
        return Ok(l);
    }
    Ok(load_avatar(DEFAULT_AVATAR)?)
}

/// The avatar a peer's Hello asks for, if it names a built-in one. A peer never names
/// a file: an OBJ path from the network would make this side read whatever file the
/// peer picks (and block on a FIFO or a huge file), so only the receiver's own
/// `--avatar` may. `who` starts the line printed when the wish is not taken; the wish
/// is printed escaped, since it is text from the network.
pub fn peer_avatar(wish: Option<&str>, who: &str) -> Option<LoadedAvatar> {
    let w = wish?;
    if !crate::builtin::BUILTIN.contains(&w) {
        eprintln!(
            "{who} asked for avatar {w:?}, which is not a built-in one ({}); showing {DEFAULT_AVATAR}",
            crate::builtin::BUILTIN.join(", ")
        );
        return None;
    }
    match load_avatar(w) {
        Ok(l) => Some(l),
        Err(e) => {
            eprintln!("{who} asked for avatar {w:?} ({e}); showing {DEFAULT_AVATAR}");
            None
        }
    }
}

fn open_recording(ctx: &ReceiveSide, fps: f32) -> anyhow::Result<()> {
    let Some(path) = &ctx.record else {
        return Ok(());
    };
    let mut guard = ctx
        .recording
        .lock()
        .map_err(|_| anyhow::anyhow!("the recording's lock was poisoned"))?;
    if guard.is_none() {
        let file = std::fs::File::create(path)
            .with_context(|| format!("creating the recording {}", path.display()))?;
        let fps_milli = if fps.is_finite() && fps > 0.0 {
            (fps * 1000.0).round() as u32
        } else {
            30_000
        };
        let (w, h) = ctx.size;
        *guard = Some(ColorY4mWriter::new(
            std::io::BufWriter::new(file),
            w,
            h,
            fps_milli,
            1000,
        )?);
    }
    Ok(())
}

async fn run_call(pending: Pending, ctx: Shared) -> anyhow::Result<StatsFile> {
    let from = pending.remote_address();
    let hello = pending.hello().clone();
    let loaded = choose_avatar(&ctx.args, hello.avatar.as_deref())?;
    let session = Arc::new(pending.welcome(loaded.avatar.name()).await?);
    if !ctx.args.quiet {
        eprintln!(
            "call from {from}: {} fps, avatar {}",
            hello.fps,
            loaded.avatar.name()
        );
    }
    // This daemon owns the control stream: one task reads it, answers Ping and passes
    // Calibration and Bye on, within rate limits; the channel closes when the stream
    // ends, and bytes that are not a control message close the call.
    let (tx, rx) = mpsc::unbounded_channel();
    let counters = Arc::new(ControlCounters::default());
    let reader = tokio::spawn(read_control(
        session.clone(),
        tx,
        counters.clone(),
        Instant::now(),
        ctx.args.quiet,
    ));
    let side = ReceiveSide {
        gpu: ctx.gpu.clone(),
        size: ctx.args.size,
        record: ctx.args.record.clone(),
        recording: ctx.recording.clone(),
        quiet: ctx.args.quiet,
        owns_session: true,
        origin: ctx.args.same_clock.unwrap_or_else(Instant::now),
        peer_clock: match ctx.args.same_clock {
            Some(_) => PeerClock::Same,
            None => PeerClock::Unknown,
        },
        stop: ctx.stop.clone(),
        shown: ctx.args.shown.clone(),
    };
    let r = receive_call(session.clone(), &hello, loaded, rx, side).await;
    reader.abort();
    r.map(|mut s| {
        s.set_hostile(&session.stats(), &counters);
        s
    })
}

/// How the receiving half of one call runs, whoever set the call up.
#[derive(Clone)]
pub struct ReceiveSide {
    /// The renderer.
    pub gpu: Gpu,
    /// Render size.
    pub size: (u32, u32),
    /// Y4M recording path (opened at the first call, at the caller's frame rate).
    pub record: Option<PathBuf>,
    /// The recording, shared by the calls of one daemon.
    pub recording: Recording,
    /// Print nothing but errors.
    pub quiet: bool,
    /// This half owns the session: it says Bye when stopped and closes the session at
    /// the end. A two-way call's sending half owns it instead (`facecast call`).
    pub owns_session: bool,
    /// Arrival and render times are read on a clock whose zero is this instant.
    pub origin: Instant,
    /// How the peer's capture clock relates to that clock.
    pub peer_clock: PeerClock,
    /// Becomes true when the daemon stops.
    pub stop: watch::Receiver<bool>,
    /// Called for every picture rendered ([`ListenArgs::shown`]).
    pub shown: Option<ShownTap>,
}

/// How the peer's capture clock relates to the receiving side's clock, which decides
/// how latency is measured.
#[derive(Clone, Debug)]
pub enum PeerClock {
    /// Nothing is known: latency is estimated from the fastest frame ([`Latency`]).
    Unknown,
    /// The peer's capture clock is ours (one process, one origin): latency is exact.
    Same,
    /// The peer's clock minus ours, ms, as a call estimates it with Ping/Pong (RFC 5905
    /// §8), both counting from one epoch; `None` until the first estimate.
    Offset(watch::Receiver<Option<f64>>),
}

/// The receiving half of one established call: the peer's datagrams and control
/// messages (Calibration, Bye; `control` closing ends the call) into the receiver's
/// pipeline, each delivered frame rendered (and recorded), a live status line, and the
/// call's figures at the end. `hello` is the peer's Hello, `loaded` the avatar shown.
///
/// # Errors
/// The renderer or the recording cannot start.
pub async fn receive_call(
    session: Arc<Session>,
    hello: &Hello,
    loaded: LoadedAvatar,
    mut control: mpsc::UnboundedReceiver<Control>,
    mut side: ReceiveSide,
) -> anyhow::Result<StatsFile> {
    let from = session.remote_address();
    open_recording(&side, hello.fps)?;
    let worker = Worker::start(
        side.gpu.clone(),
        loaded.mesh.clone(),
        loaded.framing,
        side.size,
        side.recording.clone(),
        side.origin,
    )?;
    let mut stats = StatsFile {
        avatar: loaded.avatar.name().to_string(),
        ..StatsFile::default()
    };
    // A sender that knows its camera sends metric calibrations and wants its pinhole
    // inverted (a camera no real lens has made the Hello invalid at decoding).
    let camera = hello.camera;
    stats.sender_focal_px = camera.map(|c| c.focal_px);
    let conceal = ConcealConfig {
        camera,
        ..ConcealConfig::default()
    };
    let mut pipeline = Pipeline::new(loaded.avatar, conceal);
    let tap = side.shown.clone();
    // While frames are missing for longer than the long-loss timeout, pictures go on at
    // the sender's frame rate so that the ease to neutral is shown (and recorded);
    // shorter gaps hold the last picture, which is what the concealment shows then.
    let interval = Duration::from_secs_f64(1.0 / f64::from(hello.fps).clamp(1.0, 120.0));
    let mut gap = Gap::default();
    let t0 = Instant::now();
    let origin = side.origin;
    let base = session.stats();
    let mut latency = Latency::default();
    let mut status = Status::new(!side.quiet);
    let mut tick = tokio::time::interval(Duration::from_millis(500));
    let mut bye = false;
    let on_frame = |d: FrameDatagram, pipeline: &mut Pipeline, latency: &mut Latency, gap: &mut Gap| {
        let now = Instant::now();
        let capture_ms = peek(d.current()).ok().map(|h| {
            latency.push(
                h.time_ms,
                now.saturating_duration_since(origin).as_secs_f64() * 1e3,
            )
        });
        let before = pipeline.stats().order.delivered;
        pipeline.push_datagram(d.as_bytes(), now);
        render_delivered(pipeline, &worker, before, now, capture_ms, tap.as_ref(), gap);
    };
    loop {
        tokio::select! {
            _ = side.stop.changed() => {
                if side.owns_session {
                    let bye = Control::Bye(Bye { reason: "the receiver is stopping".into(), frames_sent: 0 });
                    // Bounded: a caller that reads nothing must not hold up the stop.
                    let sent = tokio::time::timeout(BYE_GRACE, session.send_control(&bye)).await;
                    if matches!(sent, Ok(Ok(()))) {
                        // Closing at once would abandon the Bye unsent; a caller closes when
                        // it reads it.
                        let _ = tokio::time::timeout(BYE_GRACE, session.closed()).await;
                    }
                }
                break;
            }
            f = session.recv_datagram() => match f {
                Ok(bytes) => on_frame(bytes, &mut pipeline, &mut latency, &mut gap),
                Err(e) => {
                    if !side.quiet {
                        eprintln!("\ncall from {from} ended: {e}");
                    }
                    break;
                }
            },
            c = control.recv() => match c {
                Some(Control::Calibration(c)) => {
                    let epoch = c.epoch;
                    let (now, before) = (Instant::now(), pipeline.stats().order.delivered);
                    match pipeline.push_calibration(c, now) {
                        // Datagrams that overtook it are delivered now.
                        Ok(()) => render_delivered(&mut pipeline, &worker, before, now, None, tap.as_ref(), &mut gap),
                        Err(why) => eprintln!("\nignored the calibration of epoch {epoch}: {why}"),
                    }
                }
                Some(Control::Bye(b)) => {
                    stats.frames_sent = Some(b.frames_sent);
                    bye = true;
                    break;
                }
                Some(_) => {}
                None => break,
            },
            _ = tick.tick() => {
                status.show(&session, &pipeline, &latency);
                super::live::publish(&pipeline.stats());
            }
            _ = Gap::wait(gap.deadline(interval)) => {
                gap.conceal(&mut pipeline, &worker, Instant::now(), interval, conceal.reset_after, tap.as_ref());
            }
        }
    }
    if bye {
        while let Ok(Ok(bytes)) = tokio::time::timeout(AFTER_BYE, session.recv_datagram()).await {
            on_frame(bytes, &mut pipeline, &mut latency, &mut gap);
        }
    }
    let s = session.stats();
    let rate = s.since(&base).bitrate();
    let rtt_ms = s.rtt.as_secs_f64() * 1e3;
    if side.owns_session {
        session.close("bye");
    }
    let counters = worker.counters.clone();
    tokio::task::spawn_blocking(move || worker.finish()).await??;
    stats.set_pipeline(&pipeline.stats());
    stats.settle_with_sender_count();
    stats.payload_kbps_up = rate.payload_kbps_rx;
    stats.wire_kbps_up = rate.wire_kbps_rx;
    stats.wire_kbps_down = rate.wire_kbps_tx;
    let (clocks, how) = match &side.peer_clock {
        PeerClock::Same => (Clocks::Synced { offset_ms: 0.0 }, "one clock"),
        PeerClock::Offset(o) => match *o.borrow() {
            Some(offset_ms) => (Clocks::Synced { offset_ms }, "ping offset"),
            None => (Clocks::Estimated { rtt_ms }, "estimated"),
        },
        PeerClock::Unknown => (Clocks::Estimated { rtt_ms }, "estimated"),
    };
    let rendered = counters.rendered_ms.lock().map(|v| v.clone()).unwrap_or_default();
    stats.latency_ms_p50 = latency.quantile_of(&rendered, 0.5, clocks);
    stats.latency_ms_p99 = latency.quantile_of(&rendered, 0.99, clocks);
    stats.arrival_latency_ms_p50 = latency.arrival_quantile(0.5, clocks);
    stats.arrival_latency_ms_p99 = latency.arrival_quantile(0.99, clocks);
    stats.latency_clock = Some(how.to_string());
    stats.frames_rendered = counters.rendered.load(std::sync::atomic::Ordering::Relaxed);
    stats.frames_recorded = counters.recorded.load(std::sync::atomic::Ordering::Relaxed);
    stats.duration_s = t0.elapsed().as_secs_f64();
    Ok(stats)
}

/// Render one picture per frame the pipeline delivered since `before` (several at
/// once when held datagrams are released), so a recording keeps one picture per
/// frame received and its frame rate stays the sender's (plus, in a loss longer than
/// the long-loss timeout, the pictures of the ease to neutral, see [`Gap`]).
///
/// The last picture is stamped with `capture_ms`, the capture time of the datagram that
/// caused it, for the capture-to-rendered latency.
fn render_delivered(
    pipeline: &mut Pipeline,
    worker: &Worker,
    before: u64,
    now: Instant,
    capture_ms: Option<u64>,
    tap: Option<&ShownTap>,
    gap: &mut Gap,
) {
    let delivered = pipeline.stats().order.delivered.saturating_sub(before);
    if delivered > 0 {
        gap.delivered(now);
        if let (Some(tap), Some(sequence)) = (tap, pipeline.last_sequence()) {
            tap.call(&Shown {
                sequence,
                delivered: true,
                at: now,
                status: pipeline.status(),
                state: pipeline.state_at(now),
                source_ipd: pipeline.source_ipd(),
            });
        }
        let posed = pipeline.frame_at(now).posed;
        for k in 1..=delivered {
            worker.submit(posed, capture_ms.filter(|_| k == delivered));
        }
    }
}

/// Pictures while frames are missing: after the long-loss timeout the concealment
/// eases the avatar to neutral, and these pictures show it, one per frame interval,
/// until the neutral pose is reached (then the avatar waits, unchanged).
#[derive(Debug, Default)]
struct Gap {
    /// Arrival of the last delivered frame.
    last_delivery: Option<Instant>,
    /// When the last picture (or check) was made.
    last_picture: Option<Instant>,
    /// The neutral pose has been shown since the last delivery.
    neutral: bool,
}

impl Gap {
    fn delivered(&mut self, now: Instant) {
        *self = Gap {
            last_delivery: Some(now),
            last_picture: Some(now),
            neutral: false,
        };
    }

    /// One frame interval after the last picture, while there may be a gap to fill.
    fn deadline(&self, interval: Duration) -> Option<Instant> {
        self.last_picture.filter(|_| !self.neutral).map(|t| t + interval)
    }

    async fn wait(at: Option<Instant>) {
        match at {
            Some(t) => tokio::time::sleep_until(t.into()).await,
            None => std::future::pending().await,
        }
    }

    fn conceal(
        &mut self,
        pipeline: &mut Pipeline,
        worker: &Worker,
        now: Instant,
        interval: Duration,
        reset_after: Duration,
        tap: Option<&ShownTap>,
    ) {
        self.last_picture = Some(now);
        let Some(last) = self.last_delivery else { return };
        let idle = now.saturating_duration_since(last);
        if idle <= reset_after {
            return;
        }
        let state = pipeline.state_at(now);
        let status = pipeline.status();
        if let (Some(tap), Some(seq)) = (tap, pipeline.last_sequence()) {
            tap.call(&Shown {
                sequence: seq + (idle.as_secs_f64() / interval.as_secs_f64()).round() as u64,
                delivered: false,
                at: now,
                status,
                state,
                source_ipd: pipeline.source_ipd(),
            });
        }
        worker.submit(pipeline.frame_at(now).posed, None);
        self.neutral = status == crate::conceal::Status::Waiting;
    }
}

/// The live status line on a terminal (stderr), rates over the last interval.
struct Status {
    tty: bool,
    last: Option<facecast_session::SessionStats>,
}

impl Status {
    fn new(show: bool) -> Status {
        Status {
            tty: show && std::io::stderr().is_terminal(),
            last: None,
        }
    }

    fn show(&mut self, session: &Session, pipeline: &Pipeline, latency: &Latency) {
        let now = session.stats();
        let rate = self.last.map(|l| now.since(&l).bitrate()).unwrap_or_default();
        self.last = Some(now);
        if !self.tty {
            return;
        }
        let mut s = StatsFile::default();
        s.set_pipeline(&pipeline.stats());
        let rtt_ms = now.rtt.as_secs_f64() * 1e3;
        let lat = latency
            .arrival_quantile(0.5, Clocks::Estimated { rtt_ms })
            .map_or("–".into(), |l| format!("{l:.0} ms"));
        eprint!(
            "\r\x1b[K{:?}  up {:.2} kbit/s payload, {:.2} wire; down {:.2} wire | frames {} received, {} concealed, {} lost | latency {lat}",
            pipeline.status(),
            rate.payload_kbps_rx,
            rate.wire_kbps_rx,
            rate.wire_kbps_tx,
            s.frames_received,
            s.frames_concealed,
            s.frames_lost,
        );
    }
}
