//! Measure a session's bitrate on loopback: payload and on-the-wire kbit/s both ways.
//!
//! ```sh
//! cargo run --release -p facecast-session --example bitrate -- --fps 15
//! cargo run --release -p facecast-session --example bitrate -- --fps 30 --tuning quinn
//! cargo run --release -p facecast-session --example bitrate -- --fps 30 --delay-ms 50 --both-ways
//! cargo run --release -p facecast-session --example bitrate -- --fps 30 --redundancy
//! ```
//!
//! `--delay-ms` puts a user-space UDP relay between the two ends that holds every
//! datagram that long each way, so ACK behaviour can be seen at a real RTT (quinn caps
//! the ACK delay it asks for at the RTT). The frames are real packets from
//! `facecast_protocol::encode`.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::Parser;
use facecast_protocol::control::Hello;
use facecast_protocol::{Calibration, FrameDatagram, FrameParams, NUM_POINTS, Pose, encode};
use facecast_session::{
    Acceptor, AdmissionPolicy, Connector, Identity, ServerTrust, Session, SessionStats, Tuning,
};
use tokio::net::UdpSocket;
use tokio::time::MissedTickBehavior;

#[derive(Parser)]
struct Args {
    /// Frames per second.
    #[arg(long, default_value_t = 30.0)]
    fps: f64,
    /// Seconds measured (after the warm-up).
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// Seconds of frames sent before the measured window (0: count from the first
    /// frame, just after the handshake).
    #[arg(long, default_value_t = 1.0)]
    warmup: f64,
    /// Turn path-MTU discovery on (quinn's default) with the facecast tuning.
    #[arg(long)]
    mtu_discovery: bool,
    /// Transport tuning: `facecast` (the shipped choice) or `quinn` (quinn's defaults).
    #[arg(long, default_value = "facecast")]
    tuning: String,
    /// One-way delay added by a relay, milliseconds (0: direct).
    #[arg(long, default_value_t = 0)]
    delay_ms: u64,
    /// Send frames both ways at once (a two-way avatar call).
    #[arg(long)]
    both_ways: bool,
    /// Override the acceptor's connection-ID length, bytes (0..=20).
    #[arg(long)]
    acceptor_cid: Option<usize>,
    /// Override the connector's connection-ID length, bytes (0..=20).
    #[arg(long)]
    connector_cid: Option<usize>,
    /// Send each frame with the previous frame's packet (128-byte datagrams, the
    /// sender's `--redundancy`).
    #[arg(long)]
    redundancy: bool,
}

fn frame(i: u64, calib: &Calibration) -> FrameParams {
    let t = i as f32 / 30.0;
    let pose = Pose::from_array([5.0 * t.sin(), 10.0 * t.cos(), 20.0 * (0.5 * t).sin()]);
    let translation = [320.0, 240.0];
    FrameParams {
        sequence: i,
        capture_time_us: i * 33_333,
        epoch: calib.epoch,
        face: true,
        reset: false,
        points: calib.project(pose, translation, 2.0),
        valid: [true; NUM_POINTS],
        pose,
        translation,
        scale: 2.0,
        gaze_deg: [[0.0; 2]; 2],
        eye_open: [1.0; 2],
    }
}

/// Send frames at `fps` for `total` and return the stats at the start and end of the
/// measured window (after `warmup`).
async fn pump(
    session: Arc<Session>,
    fps: f64,
    warmup: Duration,
    total: Duration,
    redundancy: bool,
) -> Result<(SessionStats, SessionStats)> {
    let calib = Calibration::generic();
    let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / fps));
    tick.set_missed_tick_behavior(MissedTickBehavior::Burst);
    let n = (total.as_secs_f64() * fps).round() as u64;
    let skip = (warmup.as_secs_f64() * fps).round() as u64;
    let mut start = session.stats();
    let mut previous = None;
    for i in 0..n {
        tick.tick().await;
        // The window holds frames skip..n, n - skip frame periods (the last period
        // ends at the extra tick after the loop).
        if i == skip {
            start = session.stats();
        }
        let packet = encode(&frame(i, &calib), &calib);
        match previous {
            Some(prev) if redundancy => session.send_datagram(&FrameDatagram::pair(&packet, &prev))?,
            _ => session.send_frame(&packet)?,
        }
        previous = Some(packet);
    }
    tick.tick().await;
    Ok((start, session.stats()))
}

/// Drain frames until the session closes.
async fn sink(session: Arc<Session>) {
    while session.recv_frame().await.is_ok() {}
}

/// A UDP relay on 127.0.0.1 that delays each datagram by `delay` both ways.
async fn relay(server: SocketAddr, delay: Duration) -> Result<SocketAddr> {
    let front = Arc::new(UdpSocket::bind("127.0.0.1:0").await?);
    let back = Arc::new(UdpSocket::bind("127.0.0.1:0").await?);
    back.connect(server).await?;
    let addr = front.local_addr()?;
    let client: Arc<tokio::sync::Mutex<Option<SocketAddr>>> = Arc::default();
    {
        let (front, back, client) = (front.clone(), back.clone(), client.clone());
        tokio::spawn(async move {
            let mut buf = vec![0u8; 65536];
            while let Ok((n, from)) = front.recv_from(&mut buf).await {
                *client.lock().await = Some(from);
                let data = buf[..n].to_vec();
                let back = back.clone();
                tokio::spawn(async move {
                    tokio::time::sleep(delay).await;
                    let _ = back.send(&data).await;
                });
            }
        });
    }
    tokio::spawn(async move {
        let mut buf = vec![0u8; 65536];
        while let Ok(n) = back.recv(&mut buf).await {
            let Some(to) = *client.lock().await else { continue };
            let data = buf[..n].to_vec();
            let front = front.clone();
            tokio::spawn(async move {
                tokio::time::sleep(delay).await;
                let _ = front.send_to(&data, to).await;
            });
        }
    });
    Ok(addr)
}

fn line(name: &str, s: &SessionStats, sent: bool) {
    let d = if sent { &s.tx } else { &s.rx };
    let b = s.bitrate();
    let (payload, wire) = if sent {
        (b.payload_kbps_tx, b.wire_kbps_tx)
    } else {
        (b.payload_kbps_rx, b.wire_kbps_rx)
    };
    let per_frame = if d.frames > 0 {
        format!(
            ", {:.1} B on the wire per frame",
            d.wire_bytes(s.header_bytes) as f64 / d.frames as f64
        )
    } else {
        String::new()
    };
    println!(
        "{name}: payload {payload:6.2} kbit/s, wire {wire:6.2} kbit/s ({} UDP datagrams, {} frames, {} ACK frames{per_frame})",
        d.udp_datagrams, d.frames, d.acks
    );
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() -> Result<()> {
    let args = Args::parse();
    anyhow::ensure!(args.fps > 0.0 && args.fps <= 240.0, "--fps must be in (0, 240]");
    anyhow::ensure!(args.seconds >= 1.0, "--seconds must be at least 1");
    let tuning = match args.tuning.as_str() {
        "facecast" => Tuning::default(),
        "quinn" => Tuning::quinn_defaults(),
        other => anyhow::bail!("unknown --tuning {other:?}; use facecast or quinn"),
    };
    let mut tuning = tuning;
    anyhow::ensure!(args.warmup >= 0.0, "--warmup must not be negative");
    tuning.mtu_discovery |= args.mtu_discovery;
    for (flag, value, field) in [
        ("--acceptor-cid", args.acceptor_cid, &mut tuning.acceptor_cid_len),
        (
            "--connector-cid",
            args.connector_cid,
            &mut tuning.connector_cid_len,
        ),
    ] {
        if let Some(v) = value {
            anyhow::ensure!(v <= 20, "{flag} must be at most 20 (RFC 9000 §17.2)");
            *field = v;
        }
    }
    let id = Identity::generate()?;
    let acc = Acceptor::bind_with("127.0.0.1:0".parse()?, &id, AdmissionPolicy::open(), &tuning)?;
    let server_addr = acc.local_addr()?;
    let addr = if args.delay_ms > 0 {
        relay(server_addr, Duration::from_millis(args.delay_ms)).await?
    } else {
        server_addr
    };
    let accepting = tokio::spawn(async move {
        let s = acc
            .accept()
            .await
            .context("acceptor closed")?
            .handshake()
            .await?
            .welcome("male")
            .await?;
        anyhow::Ok((acc, s))
    });
    let hello = Hello::new(args.fps as f32, 640, 480);
    let up = Arc::new(
        Connector::new(ServerTrust::Pin(id.fingerprint()))
            .tuning(tuning.clone())
            .connect(addr, hello)
            .await?,
    );
    let (_acc, down) = accepting.await??;
    let down = Arc::new(down);

    let warmup = Duration::from_secs_f64(args.warmup);
    let total = warmup + Duration::from_secs_f64(args.seconds);
    let sinks = [tokio::spawn(sink(down.clone())), tokio::spawn(sink(up.clone()))];
    let back = args
        .both_ways
        .then(|| tokio::spawn(pump(down.clone(), args.fps, warmup, total, args.redundancy)));
    let (start, end) = pump(up.clone(), args.fps, warmup, total, args.redundancy).await?;
    // Both directions from the sender's own counters over the same window: what it
    // sent is "up", what it received (ACKs, and the peer's frames with --both-ways)
    // is "down".
    let sender = end.since(&start);
    if let Some(h) = back {
        h.await??;
    }
    println!(
        "{} fps for {:.1} s, tuning {} (CIDs {}/{} B, MTU discovery {}), one-way delay {} ms, frames {}, RTT {:.1} ms",
        args.fps,
        sender.elapsed.as_secs_f64(),
        args.tuning,
        tuning.acceptor_cid_len,
        tuning.connector_cid_len,
        if tuning.mtu_discovery { "on" } else { "off" },
        args.delay_ms,
        if args.both_ways {
            "both ways"
        } else {
            "sender -> receiver"
        },
        end.rtt.as_secs_f64() * 1000.0
    );
    line("up   (sender sends)    ", &sender, true);
    line("down (sender receives) ", &sender, false);
    if std::env::var_os("FACECAST_DEBUG_FRAMES").is_some() {
        let q = up.connection_stats();
        println!(
            "sender frames sent: {:?}\nsender frames received: {:?}",
            q.frame_tx, q.frame_rx
        );
        println!("whole connection: udp_tx {:?}, udp_rx {:?}", q.udp_tx, q.udp_rx);
    }
    up.close("measurement over");
    down.close("measurement over");
    for s in sinks {
        let _ = s.await;
    }
    Ok(())
}
