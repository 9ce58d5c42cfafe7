//! `facecast-sender send` as a library: source → tracker → `protocol::encode` → QUIC
//! datagrams, for the binary, `facecast demo` and `facecast call` alike.
//!
//! [`run`] owns one call from the sender's side:
//! - the capture thread ([`capture`]) reads the source, paces a clock-less one at its
//!   frame rate, stamps each frame on the sender's clock ([`clock::SenderClock`]) and
//!   tracks it;
//! - the network loop sends Hello (rate, frame size, token, avatar wish), then before the
//!   first frame of each epoch on each connection the Calibration it is coded against
//!   (`docs/protocol.md`), then every frame as a 64-byte datagram (RFC 9221), those
//!   without a face too (`face: false`), so the receiver knows the call is alive;
//! - it answers Ping with Pong on the control stream (NTP-style probes, RFC 5905 §8);
//! - when the receiver goes away it reconnects with backoff ([`link`]) while frames keep
//!   being captured and tracked (and dropped), so sequence numbers keep counting and the
//!   tracker keeps its face; the calibration is sent again on the new connection;
//! - it reports a camera that stalls or vanishes and keeps running;
//! - at the end (`--frames N`, the end of a file or performance, or the `shutdown`
//!   future, e.g. SIGINT/SIGTERM) it sends Bye with the frames sent on that connection.
//! - in a two-way call (`opts.peer`, `facecast call`) the peer's Bye only ends the
//!   peer's frames: the session stays up until both sides have said Bye.
//!
//! Errors are [`SendError`]; only what the user must fix ends the call (a wrong pin, a
//! refusal other than Busy, a broken source).
//!
//! # Example
//!
//! Five frames of the simulated camera to a receiver on loopback:
//!
//! ```
//! use facecast_protocol::control::Control;
//! use facecast_sender::daemon::{self, Capture, End, SendOptions, StatusOutput};
//! use facecast_sender::source::SourceSpec;
//! use facecast_session::{Acceptor, AdmissionPolicy, Identity, ServerTrust};
//!
//! # #[tokio::main]
//! # async fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let identity = Identity::generate()?;
//! let acceptor = Acceptor::bind("127.0.0.1:0".parse()?, &identity, AdmissionPolicy::open())?;
//! let addr = acceptor.local_addr()?;
//! let receiver = tokio::spawn(async move {
//!     let session = acceptor.accept().await?.handshake().await.ok()?.welcome("female").await.ok()?;
//!     loop {
//!         if let Ok(Some(Control::Bye(bye))) = session.recv_control().await {
//!             return Some(bye.frames_sent);
//!         }
//!     }
//! });
//! let mut opts = SendOptions::new(addr.to_string(), ServerTrust::Pin(identity.fingerprint()));
//! opts.frames = Some(5);
//! opts.output = StatusOutput::Quiet;
//! let capture = Capture::from_spec(&SourceSpec::Sim(None), None);
//! let report = daemon::run(opts, capture, std::future::pending()).await?;
//! assert_eq!((report.end, report.frames_sent), (End::FramesDone, 5));
//! assert_eq!(receiver.await?, Some(5));
//! # Ok(())
//! # }
//! ```

pub mod capture;
pub mod clock;
pub mod link;
pub mod status;

use std::future::Future;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use facecast_protocol::control::{Bye, Control, Hello};
use facecast_protocol::datagram::FrameDatagram;
use facecast_protocol::{Calibration, Epoch, PACKET_LEN, encode};
use facecast_session::{
    Connector, DirectionStats, Identity, ServerTrust, Session, SessionStats, TrustOutcome,
};
use facecast_track::{Status, TrackerConfig};
use tokio::sync::mpsc;
use tokio::task::JoinHandle;
use tokio::time::Instant;

pub use capture::{AnySource, Capture, CaptureError, Event, Tracked};
pub use clock::SenderClock;
pub use status::{Snapshot, StatusOutput};

use crate::source::Source;
use link::{Backoff, FailureLog, is_transient};
use status::Printer;

/// A camera that delivers nothing for this long (or five frame periods, if longer) is
/// reported as stalled.
pub const STALL_AFTER: Duration = Duration::from_secs(1);

/// How long the last frames get to land before Bye, which travels on another path (the
/// stream) and could overtake them.
const BYE_LINGER: Duration = Duration::from_millis(100);

/// How long the receiver gets to close after Bye before this side closes.
const BYE_WAIT: Duration = Duration::from_secs(2);

/// How to call and what to say.
#[derive(Clone, Debug)]
pub struct SendOptions {
    /// The receiver, `HOST:PORT` (also the key of a known-hosts entry).
    pub connect: String,
    /// How to trust the receiver's certificate (`--pin` or `--known-hosts`).
    pub trust: ServerTrust,
    /// The call token, for receivers that require one.
    pub token: Option<String>,
    /// The avatar this sender would like to be shown as.
    pub avatar: Option<String>,
    /// A client certificate, for receivers that admit pinned callers only.
    pub identity: Option<Identity>,
    /// Stop after capturing this many frames.
    pub frames: Option<u64>,
    /// The tracker's configuration.
    pub tracker: TrackerConfig,
    /// The camera's focal length in pixels, principal point at the frame's centre, for
    /// a source that does not know its camera (a file, a V4L2 device); the simulated
    /// camera knows its own. Sent in Hello: the receiver then inverts the pinhole.
    pub focal_px: Option<f32>,
    /// Where the status goes.
    pub output: StatusOutput,
    /// The clock frames are stamped with (share it with an in-process receiver to
    /// measure latency from capture).
    pub clock: SenderClock,
    /// For a two-way call in-process: each new session and the peer's control
    /// messages the sender does not handle itself.
    pub peer: Option<PeerTap>,
    /// Redundancy (`--redundancy`): each datagram also carries the previous frame's
    /// packet (128 bytes, `facecast_protocol::datagram`), so that a single lost
    /// datagram costs no frame. Doubles the payload; off by default
    /// (`docs/robustness.md`, "Redundancy").
    pub redundancy: bool,
    /// QUIC transport tuning (facecast's by default; measurements compare others).
    pub tuning: facecast_session::Tuning,
}

/// What a two-way call's receiving half needs from the sending half, which owns the
/// session and its control stream: each session as it is established (to read the
/// peer's frames with [`Session::recv_frame`]) and every control message the sender
/// does not answer itself (the peer's Hello, Calibration and Bye; Ping is answered
/// here).
#[derive(Clone, Debug)]
pub struct PeerTap {
    /// Each session, when it is up.
    pub sessions: mpsc::UnboundedSender<Arc<Session>>,
    /// The peer's control messages other than Ping.
    pub control: mpsc::UnboundedSender<Control>,
}

impl SendOptions {
    /// Call `connect`, trusting it through `trust`, with defaults for the rest.
    pub fn new(connect: impl Into<String>, trust: ServerTrust) -> SendOptions {
        SendOptions {
            connect: connect.into(),
            trust,
            token: None,
            avatar: None,
            identity: None,
            frames: None,
            tracker: TrackerConfig::default(),
            focal_px: None,
            output: StatusOutput::Auto,
            clock: SenderClock::start(),
            peer: None,
            redundancy: false,
            tuning: facecast_session::Tuning::default(),
        }
    }
}

/// Why the call ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum End {
    /// `--frames N` frames were captured.
    FramesDone,
    /// The source ended (end of a file or performance).
    SourceEnded,
    /// The shutdown signal came.
    Shutdown,
    /// The session given to [`run_accepted`] ended (there is no reconnecting to a
    /// caller).
    PeerGone,
}

impl End {
    fn reason(self) -> &'static str {
        match self {
            End::FramesDone => "all requested frames sent",
            End::SourceEnded => "the source ended",
            End::Shutdown => "the sender was stopped",
            End::PeerGone => "the peer ended the call",
        }
    }
}

/// What a call did.
#[derive(Clone, Debug, PartialEq)]
pub struct SendReport {
    /// Why it ended.
    pub end: End,
    /// Frames captured and tracked.
    pub frames_captured: u64,
    /// Frames sent (captured while connected).
    pub frames_sent: u64,
    /// Captured frames with a face.
    pub frames_with_face: u64,
    /// Calibration messages sent, over all connections.
    pub calibrations_sent: u64,
    /// Sessions established (1 without reconnection).
    pub connections: u64,
    /// Pings answered.
    pub pings_answered: u64,
    /// Times the camera stalled or vanished.
    pub camera_stalls: u64,
    /// The pacing rate, frames per second.
    pub fps: f64,
    /// What was sent, summed over all sessions (UDP counts include handshakes).
    pub tx: DirectionStats,
    /// Time connected, summed over all sessions.
    pub connected: Duration,
    /// UDP/IP header bytes per datagram on the path.
    pub header_bytes: u32,
    /// The tracker's last status.
    pub last_status: Option<Status>,
    /// What quinn did with the frames and how it saw the path, over all sessions.
    pub quic: QuicReport,
}

/// quinn's own counters (`quinn::ConnectionStats`), summed over the sessions of a call:
/// whether congestion control let every frame out (`datagram_frames` against
/// [`SendReport::frames_sent`], the frames handed to quinn) and what it made of the
/// path (`docs/robustness.md`, "Congestion control").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct QuicReport {
    /// DATAGRAM frames quinn put into packets. Fewer than the frames handed to it means
    /// it dropped some from its send buffer while congestion control held them back.
    pub datagram_frames: u64,
    /// QUIC packets sent.
    pub sent_packets: u64,
    /// Packets quinn declared lost (RFC 9002 §6).
    pub lost_packets: u64,
    /// Congestion events (each one shrinks the window, RFC 9002 §7.3.2).
    pub congestion_events: u64,
    /// The smallest congestion window seen (sampled every second and at the end),
    /// bytes.
    pub min_cwnd: Option<u64>,
}

impl QuicReport {
    /// The counters of one session so far.
    fn of(session: &Session) -> QuicReport {
        let q = session.connection_stats();
        QuicReport {
            datagram_frames: q.frame_tx.datagram,
            sent_packets: q.path.sent_packets,
            lost_packets: q.path.lost_packets,
            congestion_events: q.path.congestion_events,
            min_cwnd: Some(q.path.cwnd),
        }
    }

    fn sample_cwnd(&mut self, cwnd: Option<u64>) {
        self.min_cwnd = match (self.min_cwnd, cwnd) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
    }

    /// Add a finished session's counters.
    fn add(&mut self, o: QuicReport) {
        self.datagram_frames += o.datagram_frames;
        self.sent_packets += o.sent_packets;
        self.lost_packets += o.lost_packets;
        self.congestion_events += o.congestion_events;
        self.sample_cwnd(o.min_cwnd);
    }
}

impl SendReport {
    /// Payload and wire kbit/s sent over the time connected.
    pub fn kbps(&self) -> (f64, f64) {
        let s = SessionStats {
            elapsed: self.connected,
            header_bytes: self.header_bytes,
            tx: self.tx,
            ..SessionStats::default()
        }
        .bitrate();
        (s.payload_kbps_tx, s.wire_kbps_tx)
    }

    fn add(&mut self, s: &SessionStats) {
        self.tx.frames += s.tx.frames;
        self.tx.redundant += s.tx.redundant;
        self.tx.udp_datagrams += s.tx.udp_datagrams;
        self.tx.udp_bytes += s.tx.udp_bytes;
        self.tx.acks += s.tx.acks;
        self.connected += s.elapsed;
        self.header_bytes = s.header_bytes;
    }
}

/// What can end a call with an error.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SendError {
    /// The receiver cannot be called as configured (wrong pin, changed host, refused,
    /// version mismatch, unresolvable name): retrying would not help.
    #[error(transparent)]
    Session(#[from] facecast_session::Error),
    /// The source or tracker failed.
    #[error(transparent)]
    Capture(#[from] CaptureError),
    /// The source's frames cannot be announced in a Hello.
    #[error("{0}")]
    Hello(String),
    /// The capture thread could not start or died.
    #[error("capture thread: {0}")]
    Thread(String),
}

/// One established session and what was sent on it.
struct Link {
    session: Arc<Session>,
    /// The calibration last sent on this session.
    calibration: Option<Arc<Calibration>>,
    /// The packet last sent on this session, with its sequence number and epoch: the
    /// redundant copy the next datagram carries.
    previous: Option<(u64, Epoch, [u8; PACKET_LEN])>,
    /// Counters at the last status update.
    last: SessionStats,
}

/// Sets the capture thread's stop flag however [`run`] returns.
struct StopOnDrop(Arc<AtomicBool>);

impl Drop for StopOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

// One value per loop turn, moved once: boxing the large variant would buy nothing.
#[allow(clippy::large_enum_variant)]
enum Step {
    Shutdown,
    Event(Option<Event>),
    Control(facecast_session::Result<Option<Control>>),
    Attempt(Result<facecast_session::Result<Arc<Session>>, tokio::task::JoinError>),
    Retry,
    Stall,
    Tick,
}

async fn control(link: Option<&Link>) -> facecast_session::Result<Option<Control>> {
    match link {
        Some(l) => l.session.recv_control().await,
        None => std::future::pending().await,
    }
}

async fn joined<T>(h: Option<&mut JoinHandle<T>>) -> Result<T, tokio::task::JoinError> {
    match h {
        Some(h) => h.await,
        None => std::future::pending().await,
    }
}

async fn at(t: Option<Instant>) {
    match t {
        Some(t) => tokio::time::sleep_until(t).await,
        None => std::future::pending().await,
    }
}

/// The Hello announcing this source.
///
/// # Errors
/// [`SendError::Hello`] for a frame size over 65535 pixels a side.
pub fn hello_for(fps: f64, size: (usize, usize), opts: &SendOptions) -> Result<Hello, SendError> {
    let side = |v: usize, what: &str| {
        u16::try_from(v)
            .ok()
            .filter(|&v| v > 0)
            .ok_or_else(|| SendError::Hello(format!("the source's frame {what} {v} is not in 1..=65535")))
    };
    Ok(Hello {
        call_token: opts.token.clone(),
        avatar: opts.avatar.clone(),
        ..Hello::new(fps as f32, side(size.0, "width")?, side(size.1, "height")?)
    })
}

/// Run one call until the source ends, `opts.frames` frames were captured, or
/// `shutdown` completes. Frames are captured only once the first session is up, so a
/// call of N frames sends all N when nothing fails.
///
/// # Errors
/// [`SendError::Session`] for a receiver that cannot be called as configured (a wrong
/// pin, a refusal other than Busy; never for one that is merely absent, which is
/// retried), [`SendError::Capture`] for a source or tracker that fails for good,
/// [`SendError::Hello`], [`SendError::Thread`].
pub async fn run<S: Source + 'static>(
    opts: SendOptions,
    capture: Capture<S>,
    shutdown: impl Future<Output = ()>,
) -> Result<SendReport, SendError> {
    run_inner(opts, None, capture, shutdown).await
}

/// [`run`] on a session this side accepted (the listening end of `facecast call`):
/// the same loop, but it first sends its own Hello on the control stream (the first
/// message of each side that sends frames), and when the session ends the call ends
/// ([`End::PeerGone`]) instead of reconnecting. `opts.connect` only names the peer in
/// messages; `opts.trust`, `token` and `identity` are not used.
///
/// # Errors
/// As [`run`].
pub async fn run_accepted<S: Source + 'static>(
    opts: SendOptions,
    session: Arc<Session>,
    capture: Capture<S>,
    shutdown: impl Future<Output = ()>,
) -> Result<SendReport, SendError> {
    run_inner(opts, Some(session), capture, shutdown).await
}

async fn run_inner<S: Source + 'static>(
    opts: SendOptions,
    mut accepted: Option<Arc<Session>>,
    capture: Capture<S>,
    shutdown: impl Future<Output = ()>,
) -> Result<SendReport, SendError> {
    let is_accepted = accepted.is_some();
    let mut out = Printer::new(opts.output);
    let (events_tx, mut events) = mpsc::channel(64);
    let (go, go_rx) = std::sync::mpsc::channel();
    let stop = Arc::new(AtomicBool::new(false));
    let _stop = StopOnDrop(stop.clone());
    let live = capture.is_live();
    capture::spawn(
        capture,
        capture::ThreadArgs {
            clock: opts.clock,
            tracker: opts.tracker.clone(),
            focal_px: opts.focal_px,
            frames: opts.frames,
            events: events_tx,
            go: go_rx,
            stop: stop.clone(),
        },
    )
    .map_err(|e| SendError::Thread(e.to_string()))?;
    tokio::pin!(shutdown);

    let (fps, size, camera) = tokio::select! {
        e = events.recv() => match e {
            Some(Event::Opened { fps, size, camera }) => (fps, size, camera),
            Some(Event::Failed(e)) => return Err(e.into()),
            other => return Err(SendError::Thread(format!("expected the source to open, got {other:?}"))),
        },
        _ = &mut shutdown => return Err(SendError::Thread("stopped while opening the source".into())),
    };
    let hello = Hello {
        camera,
        ..hello_for(fps, size, &opts)?
    };
    let stall_after = STALL_AFTER.max(Duration::from_secs_f64(5.0 / fps));
    let mut connector = Connector::new(opts.trust.clone()).tuning(opts.tuning.clone());
    if let Some(id) = &opts.identity {
        connector = connector.identity(id.clone());
    }
    let mut connect = || {
        let (c, target, hello) = (connector.clone(), opts.connect.clone(), hello.clone());
        match accepted.take() {
            Some(session) => tokio::spawn(async move {
                session.send_control(&Control::Hello(hello)).await?;
                Ok(session)
            }),
            None => tokio::spawn(async move { c.connect_to(&target, hello).await.map(Arc::new) }),
        }
    };
    out.event(&format!(
        "source open: {}x{} at {fps:.2} fps{}; calling {}",
        size.0,
        size.1,
        if live { " (live camera)" } else { " (paced)" },
        opts.connect
    ));

    let mut report = SendReport {
        end: End::Shutdown,
        frames_captured: 0,
        frames_sent: 0,
        frames_with_face: 0,
        calibrations_sent: 0,
        connections: 0,
        pings_answered: 0,
        camera_stalls: 0,
        fps,
        tx: DirectionStats::default(),
        connected: Duration::ZERO,
        header_bytes: facecast_session::UDP_IPV4_HEADER,
        last_status: None,
        quic: QuicReport::default(),
    };
    let mut link: Option<Link> = None;
    let mut attempt = Some(connect());
    let mut retry_at: Option<Instant> = None;
    let mut backoff = Backoff::default();
    let mut failures = FailureLog::default();
    let mut started = false;
    let mut stall_at: Option<Instant> = None;
    let mut stalled = false;
    let mut tick = tokio::time::interval(Duration::from_secs(1));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    // Frames and their capture times since the last status update.
    let mut tick_frames = 0u64;
    let mut tick_first_us: Option<u64> = None;
    let mut tick_last_us = 0u64;
    let mut peer_said_bye = false;

    let end = loop {
        if is_accepted && link.is_none() && attempt.is_none() {
            break End::PeerGone;
        }
        let step = tokio::select! {
            _ = &mut shutdown => Step::Shutdown,
            e = events.recv() => Step::Event(e),
            c = control(link.as_ref()) => Step::Control(c),
            r = joined(attempt.as_mut()) => Step::Attempt(r),
            _ = at(retry_at) => Step::Retry,
            _ = at(stall_at) => Step::Stall,
            _ = tick.tick() => Step::Tick,
        };
        match step {
            Step::Shutdown => break End::Shutdown,
            Step::Event(None) => {
                return Err(SendError::Thread("the capture thread ended unexpectedly".into()));
            }
            Step::Event(Some(Event::Frame(t))) => {
                report.frames_captured += 1;
                tick_frames += 1;
                tick_first_us.get_or_insert(t.params.capture_time_us);
                tick_last_us = t.params.capture_time_us;
                report.frames_with_face += u64::from(t.params.face);
                report.last_status = Some(t.status);
                if stalled {
                    stalled = false;
                    out.event("the camera delivers frames again");
                }
                stall_at = Some(Instant::now() + stall_after);
                if let Some(l) = link.as_mut() {
                    match send_frame(l, &t, opts.redundancy).await {
                        Ok(calibrated) => {
                            report.frames_sent += 1;
                            report.calibrations_sent += u64::from(calibrated);
                        }
                        Err(e) => {
                            lose(&mut link, &mut report, &mut out, &opts.connect, &e.to_string());
                            retry_at = Some(Instant::now() + backoff.next_delay());
                        }
                    }
                }
            }
            Step::Event(Some(Event::Vanished(why))) => {
                report.camera_stalls += 1;
                stall_at = None;
                stalled = true;
                out.event(&format!(
                    "the camera vanished ({why}); looking for it every second"
                ));
            }
            Step::Event(Some(Event::Back)) => {
                stalled = false;
                stall_at = Some(Instant::now() + stall_after);
                out.event("the camera is back");
            }
            Step::Event(Some(Event::FramesDone)) => break End::FramesDone,
            Step::Event(Some(Event::SourceEnded)) => break End::SourceEnded,
            Step::Event(Some(Event::Failed(e))) => {
                if let Some(l) = link.take() {
                    say_bye(l, "the sender's source failed", &mut report).await;
                }
                out.finish();
                return Err(e.into());
            }
            Step::Event(Some(Event::Opened { .. })) => {}
            Step::Control(Ok(Some(Control::Ping { id, t_us }))) => {
                let receive_us = opts.clock.now_us();
                if let Some(l) = link.as_ref() {
                    let pong = Control::Pong {
                        id,
                        origin_us: t_us,
                        receive_us,
                        transmit_us: opts.clock.now_us(),
                    };
                    match l.session.send_control(&pong).await {
                        Ok(()) => report.pings_answered += 1,
                        Err(e) => {
                            lose(&mut link, &mut report, &mut out, &opts.connect, &e.to_string());
                            retry_at = Some(Instant::now() + backoff.next_delay());
                        }
                    }
                }
            }
            Step::Control(Ok(Some(Control::Bye(b)))) => {
                if let Some(p) = &opts.peer {
                    // In a two-way call the peer's Bye ends its frames, not ours: the
                    // session stays up until both have said Bye.
                    let _ = p.control.send(Control::Bye(b));
                    peer_said_bye = true;
                    continue;
                }
                let why = format!("the receiver ended the call ({})", b.reason);
                lose(&mut link, &mut report, &mut out, &opts.connect, &why);
                retry_at = Some(Instant::now() + backoff.next_delay());
            }
            // Other messages (the peer's Hello and Calibration in a two-way call, a
            // Pong) are the receiving half's business.
            Step::Control(Ok(Some(other))) => {
                if let Some(p) = &opts.peer {
                    let _ = p.control.send(other);
                }
            }
            Step::Control(Ok(None)) => {
                lose(
                    &mut link,
                    &mut report,
                    &mut out,
                    &opts.connect,
                    "the receiver closed the control stream",
                );
                retry_at = Some(Instant::now() + backoff.next_delay());
            }
            Step::Control(Err(e)) => {
                lose(&mut link, &mut report, &mut out, &opts.connect, &e.to_string());
                retry_at = Some(Instant::now() + backoff.next_delay());
            }
            Step::Attempt(r) => {
                attempt = None;
                let r = r.map_err(|e| SendError::Thread(format!("connection task: {e}")))?;
                match r {
                    Ok(session) => {
                        let again = report.connections > 0;
                        report.connections += 1;
                        if let Some(TrustOutcome::Learned { file, fingerprint }) = session.trust() {
                            out.event(&format!(
                                "trusted {} on first use: {fingerprint} (recorded in {}); check it with the receiver's owner",
                                opts.connect,
                                file.display()
                            ));
                        }
                        let tries = failures.count();
                        out.event(&format!(
                            "{} {} ({}), shown as {}{}",
                            if again { "reconnected to" } else { "connected to" },
                            opts.connect,
                            session.remote_address(),
                            session.welcome().avatar,
                            if tries > 0 {
                                format!(" after {tries} failed attempt(s)")
                            } else {
                                String::new()
                            }
                        ));
                        backoff.reset();
                        failures.reset();
                        if let Some(p) = &opts.peer {
                            let _ = p.sessions.send(session.clone());
                        }
                        link = Some(Link {
                            last: session.stats(),
                            session,
                            calibration: None,
                            previous: None,
                        });
                        if !started {
                            started = true;
                            if go.send(()).is_err() {
                                return Err(SendError::Thread(
                                    "the capture thread ended before starting".into(),
                                ));
                            }
                            stall_at = Some(Instant::now() + stall_after);
                        }
                    }
                    Err(e) if is_transient(&e, report.connections > 0) => {
                        if let Some(n) = failures.failed(std::time::Instant::now()) {
                            out.event(&format!(
                                "cannot reach the receiver at {} ({e}); retrying{}",
                                opts.connect,
                                if n > 1 {
                                    format!(", {n} attempts so far")
                                } else {
                                    String::new()
                                }
                            ));
                        }
                        retry_at = Some(Instant::now() + backoff.next_delay());
                    }
                    Err(e) => {
                        out.finish();
                        return Err(e.into());
                    }
                }
            }
            Step::Retry => {
                retry_at = None;
                attempt = Some(connect());
            }
            Step::Stall => {
                stall_at = None;
                stalled = true;
                report.camera_stalls += 1;
                out.event(&format!(
                    "the camera stalled: no frame for {:.1} s; waiting for it",
                    stall_after.as_secs_f64()
                ));
            }
            Step::Tick => {
                // The rate of the frames' own capture times, not of when they reached
                // this loop: a one-second window holds 14 or 15 frames at 15 fps.
                let span_s = tick_first_us.map_or(0.0, |f| tick_last_us.saturating_sub(f) as f64 * 1e-6);
                let rate = if tick_frames >= 2 && span_s > 0.0 {
                    (tick_frames - 1) as f64 / span_s
                } else {
                    tick_frames as f64
                };
                tick_frames = 0;
                tick_first_us = None;
                let mut snap = Snapshot {
                    target: opts.connect.clone(),
                    connected: link.is_some(),
                    fps: rate,
                    tracking: report.last_status,
                    payload_kbps: 0.0,
                    wire_kbps: 0.0,
                    rtt: Duration::ZERO,
                    frames_sent: report.frames_sent,
                };
                if let Some(l) = link.as_mut() {
                    let s = l.session.stats();
                    let b = s.since(&l.last).bitrate();
                    l.last = s;
                    snap.payload_kbps = b.payload_kbps_tx;
                    snap.wire_kbps = b.wire_kbps_tx;
                    snap.rtt = s.rtt;
                    report.quic.sample_cwnd(QuicReport::of(&l.session).min_cwnd);
                }
                if started {
                    out.status(&snap);
                }
            }
        }
    };
    stop.store(true, Ordering::Relaxed);
    if let Some(a) = attempt {
        a.abort();
    }
    report.end = end;
    if let Some(l) = link.take() {
        match &opts.peer {
            Some(p) => say_bye_two_way(l, end.reason(), &mut report, p, peer_said_bye, is_accepted).await,
            None => say_bye(l, end.reason(), &mut report).await,
        }
    }
    out.finish();
    let (payload, wire) = report.kbps();
    out.event(&format!(
        "{}: {} frames captured, {} sent over {} connection(s), {payload:.2} kbit/s payload, {wire:.2} kbit/s wire",
        end.reason(),
        report.frames_captured,
        report.frames_sent,
        report.connections
    ));
    Ok(report)
}

/// Send one frame, with the calibration of its epoch first when this session has not
/// had it yet; true when a calibration was sent. With `redundancy` the datagram also
/// carries the previous frame's packet when that frame went out on this session just
/// before, in the same epoch (the pairing `facecast_protocol::datagram` requires).
async fn send_frame(l: &mut Link, t: &Tracked, redundancy: bool) -> facecast_session::Result<bool> {
    let needed = l.calibration.as_ref().is_none_or(|c| **c != *t.calibration);
    if needed {
        l.session
            .send_control(&Control::Calibration((*t.calibration).clone()))
            .await?;
        l.calibration = Some(t.calibration.clone());
    }
    let packet = encode(&t.params, &t.calibration);
    let (seq, epoch) = (t.params.sequence, t.params.epoch);
    let datagram = match &l.previous {
        Some((s, e, prev)) if redundancy && *e == epoch && s.wrapping_add(1) == seq => {
            FrameDatagram::pair(&packet, prev)
        }
        _ => FrameDatagram::single(&packet),
    };
    l.session.send_datagram(&datagram)?;
    l.previous = Some((seq, epoch, packet));
    Ok(needed)
}

/// The session is gone: count it and say so.
fn lose(link: &mut Option<Link>, report: &mut SendReport, out: &mut Printer, target: &str, why: &str) {
    if let Some(l) = link.take() {
        report.add(&l.session.stats());
        report.quic.add(QuicReport::of(&l.session));
        l.session.close("the sender lost the session");
        out.event(&format!("lost the receiver at {target}: {why}; reconnecting"));
    }
}

/// How long a two-way call's side that is done sending waits for the peer's Bye.
pub const PEER_BYE_WAIT: Duration = Duration::from_secs(30);

/// End a two-way call's session: our Bye (this side is done sending), then, as the peer
/// may not be, its control messages passed on until its Bye (or [`PEER_BYE_WAIT`], or
/// the session's end), so the session stays up for its last frames. Once both have
/// said Bye the accepting side closes (after [`BYE_LINGER`], for its Bye to leave) and
/// the calling side waits for that close, as in a one-way call.
async fn say_bye_two_way(
    l: Link,
    reason: &str,
    report: &mut SendReport,
    peer: &PeerTap,
    peer_said_bye: bool,
    accepted: bool,
) {
    tokio::time::sleep(BYE_LINGER).await;
    let bye = Control::Bye(Bye {
        reason: reason.into(),
        frames_sent: l.session.stats().tx.frames,
    });
    let sent = l.session.send_control(&bye).await.is_ok();
    report.add(&l.session.stats());
    report.quic.add(QuicReport::of(&l.session));
    if sent && !peer_said_bye {
        await_peer_bye(&l, peer).await;
    }
    if accepted {
        tokio::time::sleep(BYE_LINGER).await;
    } else if sent {
        let _ = tokio::time::timeout(BYE_WAIT, l.session.closed()).await;
    }
    l.session.close(reason);
    let _ = tokio::time::timeout(Duration::from_secs(1), l.session.closed()).await;
}

async fn await_peer_bye(l: &Link, peer: &PeerTap) {
    let wait = async {
        loop {
            match l.session.recv_control().await {
                Ok(Some(Control::Bye(b))) => {
                    let _ = peer.control.send(Control::Bye(b));
                    return;
                }
                Ok(Some(Control::Ping { .. })) => {}
                Ok(Some(other)) => {
                    let _ = peer.control.send(other);
                }
                Ok(None) | Err(_) => return,
            }
        }
    };
    let _ = tokio::time::timeout(PEER_BYE_WAIT, wait).await;
}

/// End a session politely: Bye with this session's frame count, then wait a little for
/// the receiver to close (its close confirms the Bye arrived) before closing.
async fn say_bye(l: Link, reason: &str, report: &mut SendReport) {
    tokio::time::sleep(BYE_LINGER).await;
    let bye = Control::Bye(Bye {
        reason: reason.into(),
        frames_sent: l.session.stats().tx.frames,
    });
    let sent = l.session.send_control(&bye).await.is_ok();
    report.add(&l.session.stats());
    report.quic.add(QuicReport::of(&l.session));
    if sent {
        let _ = tokio::time::timeout(BYE_WAIT, l.session.closed()).await;
    }
    l.session.close(reason);
    let _ = tokio::time::timeout(Duration::from_secs(1), l.session.closed()).await;
}
