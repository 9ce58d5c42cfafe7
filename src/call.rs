//! `facecast call`: a video call between two machines over one QUIC connection. Each
//! end sends its own face (the sender daemon, `facecast_sender::daemon`) and renders
//! the other's (the receiver daemon's per-call half,
//! `facecast_receiver::daemon::listen::receive_call`).
//!
//! The listening end accepts one caller, answers its Hello with Welcome and sends its
//! own Hello (`run_accepted`); the calling end connects (`run`). On each end the sender
//! daemon owns the control stream and passes the peer's Hello, Calibration, Bye and
//! Pong on through its [`PeerTap`]. Both ends' clocks read the wall clock's epoch
//! ([`SenderClock::unix`]); each end estimates the offset to the peer's clock with
//! Ping/Pong as NTP does (RFC 5905 §8) and uses it for the latency from capture on the
//! peer's clock to arrival on ours.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::{Context, bail};
use facecast_protocol::control::{Control, Hello};
use facecast_receiver::daemon::listen::{DEFAULT_AVATAR, PeerClock, ReceiveSide, receive_call};
use facecast_receiver::daemon::stats::StatsFile;
use facecast_receiver::render::{Gpu, LoadedAvatar, load_avatar};
use facecast_sender::daemon::{Capture, PeerTap, SendOptions, SendReport, SenderClock, StatusOutput};
use facecast_sender::source::SourceSpec;
use facecast_session::{Acceptor, AdmissionPolicy, Fingerprint, Identity, ServerTrust, default_state_dir};
use serde::Serialize;
use tokio::sync::{mpsc, watch};

/// Render size of the peer's avatar.
const SIZE: (u32, u32) = (640, 480);

/// Pings at the start of a call, this far apart, for a first offset estimate; then one
/// every [`PING_EVERY`].
const FIRST_PINGS: u32 = 8;
const FIRST_PING_GAP: Duration = Duration::from_millis(100);
const PING_EVERY: Duration = Duration::from_secs(1);

/// Which end of the call this is.
#[derive(Clone, Debug)]
pub enum Role {
    /// Listen on this address for one caller.
    Listen(SocketAddr),
    /// Call `HOST:PORT`, trusting the certificate with this fingerprint.
    Connect(String, Fingerprint),
}

/// What `facecast call` was asked to do.
#[derive(Clone, Debug)]
pub struct CallOptions {
    /// Listen or call.
    pub role: Role,
    /// The listening end's identity directory.
    pub state_dir: Option<PathBuf>,
    /// This end's camera (the simulated camera's built-in performance by default).
    pub source: SourceSpec,
    /// The avatar this end asks to be shown as.
    pub avatar: Option<String>,
    /// Y4M recording of the peer's avatar.
    pub record: Option<PathBuf>,
    /// Stats file of the receiving half.
    pub stats: Option<PathBuf>,
    /// Stop sending after this many frames.
    pub frames: Option<u64>,
}

/// The clock offset to the peer, RFC 5905 §8.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ClockOffset {
    /// The peer's clock minus ours, ms: `((t2 − t1) + (t3 − t4)) / 2`.
    pub offset_ms: f64,
    /// The round trip of the sample it came from, ms: `(t4 − t1) − (t3 − t2)`.
    pub delay_ms: f64,
}

impl ClockOffset {
    /// One Ping/Pong exchange: `t1` our Ping's departure, `t2` its arrival at the peer,
    /// `t3` the Pong's departure from the peer, `t4` its arrival here (µs; `t1`, `t4`
    /// on our clock, `t2`, `t3` on the peer's).
    pub fn sample(t1: u64, t2: u64, t3: u64, t4: u64) -> ClockOffset {
        let (t1, t2, t3, t4) = (t1 as i128, t2 as i128, t3 as i128, t4 as i128);
        ClockOffset {
            offset_ms: ((t2 - t1) + (t3 - t4)) as f64 / 2.0 / 1e3,
            delay_ms: ((t4 - t1) - (t3 - t2)) as f64 / 1e3,
        }
    }
}

/// Keeps the sample with the smallest delay (the one least disturbed by queueing, as
/// NTP's clock filter does, RFC 5905 §10).
#[derive(Clone, Copy, Debug, Default)]
pub struct OffsetFilter {
    best: Option<ClockOffset>,
    samples: u64,
}

impl OffsetFilter {
    /// Take a sample; negative delays (a clock that stepped) are ignored.
    pub fn push(&mut self, s: ClockOffset) {
        if !(s.delay_ms >= 0.0 && s.offset_ms.is_finite()) {
            return;
        }
        self.samples += 1;
        if self.best.is_none_or(|b| s.delay_ms < b.delay_ms) {
            self.best = Some(s);
        }
    }

    /// The best sample so far.
    pub fn best(&self) -> Option<ClockOffset> {
        self.best
    }

    /// Samples taken.
    pub fn samples(&self) -> u64 {
        self.samples
    }
}

/// One direction of the call.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Direction {
    /// Frames sent (ours, or the peer's Bye).
    pub frames_sent: Option<u64>,
    /// Frames received in sequence order (incoming direction only).
    pub frames_received: Option<u64>,
    /// Sequence numbers that never arrived (incoming direction only).
    pub frames_lost: Option<u64>,
    /// Frame payload, kbit/s.
    pub payload_kbps: f64,
    /// UDP bytes with UDP/IPv4 headers, kbit/s.
    pub wire_kbps: f64,
    /// Median latency from capture on the peer's clock to our rendered picture, ms
    /// (incoming direction only).
    pub latency_ms_p50: Option<f64>,
    /// 99th percentile of the same.
    pub latency_ms_p99: Option<f64>,
}

/// What a call did, seen from one end.
#[derive(Clone, Debug, Serialize)]
pub struct CallReport {
    /// The peer's address.
    pub peer: String,
    /// Our frames to the peer.
    pub outgoing: Direction,
    /// The peer's frames to us.
    pub incoming: Direction,
    /// The peer's clock minus ours, ms (best Ping/Pong sample).
    pub clock_offset_ms: Option<f64>,
    /// That sample's round-trip delay, ms.
    pub clock_delay_ms: Option<f64>,
    /// Ping/Pong samples taken.
    pub clock_samples: u64,
    /// Frames of the peer rendered.
    pub frames_rendered: u64,
    /// The avatar the peer was shown as.
    pub avatar: String,
}

/// Run one call, listening or calling, until both ends are done sending (or the
/// session ends, or SIGINT). `on_listening` gets the bound address and the
/// fingerprint callers must pin, before the call is awaited.
///
/// # Errors
/// Set-up failures (identity, port, renderer, source), a failed handshake, a failed
/// sender, or a file that cannot be written.
pub async fn run_call(
    opts: CallOptions,
    on_listening: impl FnOnce(SocketAddr, Fingerprint),
) -> anyhow::Result<CallReport> {
    let gpu = tokio::task::spawn_blocking(Gpu::headless)
        .await?
        .context("setting up the renderer")?;
    let clock = SenderClock::unix().unwrap_or_else(|| {
        eprintln!("facecast call: the wall clock is unusable; latency will assume equal clocks");
        SenderClock::start()
    });
    let (sessions_tx, mut sessions_rx) = mpsc::unbounded_channel();
    let (control_tx, mut control_rx) = mpsc::unbounded_channel();
    let (connect, trust) = match &opts.role {
        Role::Listen(a) => (a.to_string(), ServerTrust::Pin(Fingerprint([0; 32]))),
        Role::Connect(t, fp) => (t.clone(), ServerTrust::Pin(*fp)),
    };
    let mut send = SendOptions::new(connect, trust);
    send.frames = opts.frames;
    send.avatar = opts.avatar.clone();
    send.output = StatusOutput::Quiet;
    send.clock = clock;
    send.peer = Some(PeerTap {
        sessions: sessions_tx,
        control: control_tx,
    });
    let capture = Capture::from_spec(&opts.source, None);
    let (hang_up, hung_up) = watch::channel(false);
    let shutdown = {
        let mut hung_up = hung_up.clone();
        async move {
            tokio::select! {
                _ = tokio::signal::ctrl_c() => {}
                _ = hung_up.wait_for(|v| *v) => {}
            }
        }
    };

    let (sender, session, hello, loaded) = match &opts.role {
        Role::Listen(addr) => {
            let dir = match &opts.state_dir {
                Some(d) => d.clone(),
                None => default_state_dir().context("finding the state directory; pass --state-dir DIR")?,
            };
            let identity = Identity::load_or_create(&dir)
                .with_context(|| format!("loading the identity from {}", dir.display()))?;
            let acceptor = Acceptor::bind(*addr, &identity, AdmissionPolicy::open())
                .with_context(|| format!("listening on {addr}; is the port in use?"))?;
            on_listening(acceptor.local_addr()?, acceptor.fingerprint());
            let inc = acceptor.accept().await.context("the listener closed")?;
            let from = inc.remote_address();
            let pending = inc
                .handshake()
                .await
                .with_context(|| format!("handshake with {from}"))?;
            let hello = pending.hello().clone();
            let loaded = peer_avatar(&hello)?;
            let session = Arc::new(pending.welcome(loaded.avatar.name()).await?);
            let sender = tokio::spawn(facecast_sender::daemon::run_accepted(
                send,
                session.clone(),
                capture,
                shutdown,
            ));
            (sender, session, hello, loaded)
        }
        Role::Connect(..) => {
            let sender = tokio::spawn(facecast_sender::daemon::run(send, capture, shutdown));
            // The tap closes when the sender ends without a session (a wrong pin).
            let Some(session) = sessions_rx.recv().await else {
                let r = sender.await?;
                r.context("calling the peer")?;
                bail!("the call ended before it was established");
            };
            // The listening end's Hello is the first message on its side of the stream.
            let hello = loop {
                match tokio::time::timeout(Duration::from_secs(10), control_rx.recv()).await {
                    Ok(Some(Control::Hello(h))) => break h,
                    Ok(Some(_)) => continue,
                    Ok(None) => bail!("the call ended before the peer said Hello"),
                    Err(_) => bail!("the peer sent no Hello within 10 s; is it a `facecast call --listen`?"),
                }
            };
            let loaded = peer_avatar(&hello)?;
            (sender, session, hello, loaded)
        }
    };

    // Pongs feed the offset filter; everything else goes to the receiving half.
    let (offset_tx, offset_rx) = watch::channel(None::<f64>);
    let filter = Arc::new(Mutex::new(OffsetFilter::default()));
    let (to_rx, rx) = mpsc::unbounded_channel();
    let forward = {
        let filter = filter.clone();
        tokio::spawn(async move {
            while let Some(c) = control_rx.recv().await {
                match c {
                    Control::Pong {
                        origin_us,
                        receive_us,
                        transmit_us,
                        ..
                    } => {
                        let s = ClockOffset::sample(origin_us, receive_us, transmit_us, clock.now_us());
                        if let Ok(mut f) = filter.lock() {
                            f.push(s);
                            let _ = offset_tx.send(f.best().map(|b| b.offset_ms));
                        }
                    }
                    other => {
                        let _ = to_rx.send(other);
                    }
                }
            }
        })
    };
    let pinger = {
        let session = session.clone();
        tokio::spawn(async move {
            for id in 0u32.. {
                let ping = Control::Ping {
                    id,
                    t_us: clock.now_us(),
                };
                if session.send_control(&ping).await.is_err() {
                    break;
                }
                let gap = if id < FIRST_PINGS {
                    FIRST_PING_GAP
                } else {
                    PING_EVERY
                };
                tokio::time::sleep(gap).await;
            }
        })
    };
    let watcher = {
        let session = session.clone();
        tokio::spawn(async move {
            session.closed().await;
            let _ = hang_up.send(true);
        })
    };

    let recording = Arc::new(Mutex::new(None));
    let (_stop_tx, stop) = watch::channel(false);
    let side = ReceiveSide {
        gpu,
        size: SIZE,
        record: opts.record.clone(),
        recording: recording.clone(),
        quiet: true,
        owns_session: false,
        origin: clock.origin(),
        peer_clock: PeerClock::Offset(offset_rx),
        stop,
        shown: None,
    };
    let peer = session.remote_address().to_string();
    let received = receive_call(session.clone(), &hello, loaded, rx, side).await;
    let sent = sender.await;
    pinger.abort();
    watcher.abort();
    forward.abort();
    session.close("the call is over");
    let writer = recording
        .lock()
        .map_err(|_| anyhow::anyhow!("the recording's lock was poisoned"))?
        .take();
    if let Some(w) = writer {
        w.finish()?;
    }
    let sent: SendReport = sent
        .context("the sending task failed")?
        .context("sending our frames")?;
    let received: StatsFile = received.context("receiving the peer's frames")?;
    if let Some(p) = &opts.stats {
        received.write(p)?;
    }
    let f = filter.lock().map(|f| *f).unwrap_or_default();
    let (payload, wire) = sent.kbps();
    Ok(CallReport {
        peer,
        outgoing: Direction {
            frames_sent: Some(sent.frames_sent),
            payload_kbps: payload,
            wire_kbps: wire,
            ..Direction::default()
        },
        incoming: Direction {
            frames_sent: received.frames_sent,
            frames_received: Some(received.frames_received),
            frames_lost: Some(received.frames_lost),
            payload_kbps: received.payload_kbps_up,
            wire_kbps: received.wire_kbps_up,
            latency_ms_p50: received.latency_ms_p50,
            latency_ms_p99: received.latency_ms_p99,
        },
        clock_offset_ms: f.best().map(|b| b.offset_ms),
        clock_delay_ms: f.best().map(|b| b.delay_ms),
        clock_samples: f.samples(),
        frames_rendered: received.frames_rendered,
        avatar: received.avatar,
    })
}

/// The avatar the peer asked to be shown as, or the default.
fn peer_avatar(hello: &Hello) -> anyhow::Result<LoadedAvatar> {
    // Built-in avatars only: a peer must not make this side read a file it names.
    if let Some(l) =
        facecast_receiver::daemon::listen::peer_avatar(hello.avatar.as_deref(), "facecast call: the peer")
    {
        return Ok(l);
    }
    load_avatar(DEFAULT_AVATAR).context("loading the default avatar")
}

impl std::fmt::Display for CallReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let opt = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.1} ms"));
        let n = |v: Option<u64>| v.map_or("?".to_string(), |v| v.to_string());
        writeln!(f, "facecast call with {} (shown as {})", self.peer, self.avatar)?;
        writeln!(
            f,
            "  outgoing  {} frames sent; {:.2} kbit/s payload, {:.2} kbit/s wire",
            n(self.outgoing.frames_sent),
            self.outgoing.payload_kbps,
            self.outgoing.wire_kbps
        )?;
        writeln!(
            f,
            "  incoming  {} frames sent, {} received, {} lost; {:.2} kbit/s payload, {:.2} kbit/s wire",
            n(self.incoming.frames_sent),
            n(self.incoming.frames_received),
            n(self.incoming.frames_lost),
            self.incoming.payload_kbps,
            self.incoming.wire_kbps
        )?;
        writeln!(
            f,
            "  latency   {} median, {} 99th percentile (capture on the peer's clock to the picture rendered on ours)",
            opt(self.incoming.latency_ms_p50),
            opt(self.incoming.latency_ms_p99)
        )?;
        writeln!(
            f,
            "  clock     peer − ours {} (round trip {} of the best of {} pings)",
            opt(self.clock_offset_ms),
            opt(self.clock_delay_ms),
            self.clock_samples
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ntp_offset_and_delay_of_one_exchange() {
        // Peer 5 ms ahead; 2 ms each way; the peer holds it 1 ms.
        let s = ClockOffset::sample(1_000, 8_000, 9_000, 6_000);
        assert_eq!(
            s,
            ClockOffset {
                offset_ms: 5.0,
                delay_ms: 4.0
            }
        );
    }

    #[test]
    fn the_filter_keeps_the_least_delayed_sample() {
        let mut f = OffsetFilter::default();
        assert!(f.best().is_none());
        f.push(ClockOffset {
            offset_ms: 9.0,
            delay_ms: 20.0,
        });
        f.push(ClockOffset {
            offset_ms: 5.0,
            delay_ms: 2.0,
        });
        f.push(ClockOffset {
            offset_ms: 7.0,
            delay_ms: 8.0,
        });
        f.push(ClockOffset {
            offset_ms: 1.0,
            delay_ms: -1.0,
        });
        assert_eq!(
            f.best(),
            Some(ClockOffset {
                offset_ms: 5.0,
                delay_ms: 2.0
            })
        );
        assert_eq!(f.samples(), 3);
    }
}
