//! Hostile callers against the real `facecast-receiver listen` daemon over real QUIC on
//! 127.0.0.1: datagram floods, control-stream abuse before and after Hello, a caller
//! that never sends Hello, too many callers in set-up, extra streams, and the trust
//! checks with a call token. In every case the daemon stays up, answers as
//! `docs/security.md` says (Refuse with a reason, a close with a code, or counted and
//! dropped), and a legitimate call in progress or right after works.
//!
//! A hand-made quinn client (`raw`) sends what a facecast sender never would.

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

use bytes::Bytes;
use facecast_protocol::codec::{crc16, sample_frame};
use facecast_protocol::control::{
    Bye, Control, ControlDecoder, Hello, PROTOCOL_VERSION, RefuseReason, Welcome,
};
use facecast_protocol::{Calibration, PACKET_LEN, encode};
use facecast_session::{ALPN, Error, Fingerprint, ServerTrust, Session, client_tls, codes, connect};

const BIN: &str = env!("CARGO_BIN_EXE_facecast-receiver");

/// Generous: the machine is shared and the tests run in parallel.
const PATIENCE: Duration = Duration::from_secs(30);

fn temp_dir(tag: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    let d = std::env::temp_dir().join(format!("facecast-hostile-{tag}-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The daemon under test, its stderr in a file (checked for leaked secrets).
struct Daemon {
    child: Child,
    addr: SocketAddr,
    fp: Fingerprint,
    stats: PathBuf,
    stderr: PathBuf,
}

impl Daemon {
    fn start(dir: &Path, extra: &[&str]) -> Daemon {
        let stats = dir.join("stats.json");
        let stderr = dir.join("stderr.txt");
        let mut child = Command::new(BIN)
            .args(["listen", "--bind", "127.0.0.1:0", "--headless", "--size", "64x48"])
            .arg("--state-dir")
            .arg(dir.join("state"))
            .arg("--stats")
            .arg(&stats)
            .args(extra)
            .env("XDG_RUNTIME_DIR", dir)
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(&stderr).unwrap())
            .spawn()
            .unwrap();
        let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
        let mut addr = None;
        let mut fp = None;
        while fp.is_none() {
            let l = lines
                .next()
                .expect("the daemon ended before printing its fingerprint")
                .unwrap();
            if l.contains("listening on") {
                addr = l.rsplit(' ').next().and_then(|a| a.parse().ok());
            }
            if l.starts_with("fingerprint") {
                fp = Fingerprint::parse(l.rsplit(' ').next().unwrap()).ok();
            }
        }
        // Keep reading stdout so the daemon never blocks on a full pipe.
        std::thread::spawn(move || for _ in lines {});
        Daemon {
            child,
            addr: addr.expect("the address line"),
            fp: fp.unwrap(),
            stats,
            stderr,
        }
    }

    fn pin(&self) -> ServerTrust {
        ServerTrust::Pin(self.fp)
    }

    /// The stats file of the call whose Bye said `frames_sent`, once written.
    async fn stats_of(&self, frames_sent: u64) -> serde_json::Value {
        let deadline = Instant::now() + PATIENCE;
        loop {
            if let Ok(text) = std::fs::read_to_string(&self.stats) {
                if let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) {
                    if v["frames_sent"].as_u64() == Some(frames_sent) {
                        return v;
                    }
                }
            }
            assert!(
                Instant::now() < deadline,
                "no stats file for the call of {frames_sent} frames"
            );
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }

    /// Resident memory, KiB.
    fn rss_kib(&self) -> u64 {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.child.id())).unwrap();
        status
            .lines()
            .find_map(|l| l.strip_prefix("VmRSS:"))
            .and_then(|v| v.split_whitespace().next()?.parse().ok())
            .expect("VmRSS in /proc/PID/status")
    }

    fn assert_alive(&mut self) {
        assert!(
            self.child.try_wait().unwrap().is_none(),
            "the daemon died: {}",
            std::fs::read_to_string(&self.stderr).unwrap_or_default()
        );
    }

    /// SIGTERM, wait, and return what it printed on stderr.
    fn stop(mut self) -> String {
        self.assert_alive();
        let st = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status()
            .unwrap();
        assert!(st.success());
        let deadline = Instant::now() + PATIENCE;
        let status = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s;
            }
            assert!(Instant::now() < deadline, "the daemon did not stop on SIGTERM");
            std::thread::sleep(Duration::from_millis(50));
        };
        let err = std::fs::read_to_string(&self.stderr).unwrap();
        assert!(status.success(), "{status}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        err
    }
}

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap()
}

fn calibration() -> Calibration {
    let mut c = Calibration::generic();
    c.epoch = 1;
    c
}

/// A valid frame packet of `calibration()`, sequence `seq`.
fn packet(seq: u64) -> [u8; PACKET_LEN] {
    let calib = calibration();
    let mut p = sample_frame(&calib);
    p.sequence = seq;
    p.capture_time_us = seq * 33_333;
    p.pose.yaw_deg = 10.0 * (seq as f32 * 0.1).sin();
    encode(&p, &calib)
}

/// A legitimate caller: Hello at 30 fps, the calibration, then frames.
async fn legit(d: &Daemon) -> Session {
    let s = connect(d.addr, d.pin(), Hello::new(30.0, 640, 480))
        .await
        .expect("a legitimate call is admitted");
    s.send_control(&Control::Calibration(calibration()))
        .await
        .unwrap();
    s
}

/// Send frames `from..to` at 30 fps.
async fn send_frames(s: &Session, from: u64, to: u64) {
    let mut tick = tokio::time::interval(Duration::from_micros(33_333));
    for k in from..to {
        tick.tick().await;
        s.send_frame(&packet(k)).unwrap();
    }
}

/// Say Bye with `frames_sent` and wait for the receiver to close.
async fn bye(s: &Session, frames_sent: u64) {
    let b = Bye {
        reason: "test over".into(),
        frames_sent,
    };
    s.send_control(&Control::Bye(b)).await.unwrap();
    let _ = tokio::time::timeout(PATIENCE, s.closed()).await;
}

/// A short legitimate call of `n` frames, all of which must arrive.
async fn legit_call(d: &Daemon, n: u64) {
    let s = legit(d).await;
    send_frames(&s, 0, n).await;
    tokio::time::sleep(Duration::from_millis(100)).await;
    bye(&s, n).await;
    let st = d.stats_of(n).await;
    assert!(st["frames_received"].as_u64().unwrap() + 2 >= n, "{st}");
    assert!(st["protocol_violation"].is_null(), "{st}");
}

/// A QUIC connection that pins the daemon, outside the session API.
async fn raw(d: &Daemon) -> (quinn::Endpoint, quinn::Connection) {
    let tls = client_tls(Some(d.fp), None).unwrap();
    let quic = quinn::crypto::rustls::QuicClientConfig::try_from(tls).unwrap();
    let endpoint = quinn::Endpoint::client("127.0.0.1:0".parse().unwrap()).unwrap();
    let conn = endpoint
        .connect_with(quinn::ClientConfig::new(Arc::new(quic)), d.addr, "facecast")
        .unwrap()
        .await
        .unwrap();
    (endpoint, conn)
}

/// A raw connection that has sent Hello (at `fps`) and read the Welcome.
async fn raw_call(d: &Daemon, fps: f32) -> (quinn::Endpoint, quinn::Connection, quinn::SendStream, Reader) {
    let (ep, conn) = raw(d).await;
    let (mut send, recv) = conn.open_bi().await.unwrap();
    send.write_all(&Control::Hello(Hello::new(fps, 640, 480)).to_frame().unwrap())
        .await
        .unwrap();
    let mut r = Reader::new(recv);
    match r.next().await {
        Some(Control::Welcome(Welcome { .. })) => {}
        other => panic!("expected Welcome, got {other:?}"),
    }
    (ep, conn, send, r)
}

/// The control messages coming back on a raw stream.
struct Reader {
    recv: quinn::RecvStream,
    dec: ControlDecoder,
}

impl Reader {
    fn new(recv: quinn::RecvStream) -> Reader {
        Reader {
            recv,
            dec: ControlDecoder::new(),
        }
    }

    /// The next message; `None` when the stream or connection ends or nothing comes
    /// within the patience.
    async fn next(&mut self) -> Option<Control> {
        let mut buf = [0u8; 1024];
        loop {
            if let Some(m) = self.dec.next_message().unwrap() {
                return Some(m);
            }
            match tokio::time::timeout(PATIENCE, self.recv.read(&mut buf)).await {
                Ok(Ok(Some(n))) => self.dec.feed(&buf[..n]).unwrap(),
                _ => return None,
            }
        }
    }
}

/// How the receiver closed `conn`: its application error code and reason.
async fn closed_with(conn: &quinn::Connection) -> (u64, String) {
    match tokio::time::timeout(PATIENCE, conn.closed()).await {
        Ok(quinn::ConnectionError::ApplicationClosed(c)) => (
            c.error_code.into_inner(),
            String::from_utf8_lossy(&c.reason).into_owned(),
        ),
        Ok(other) => panic!("expected an application close, got {other}"),
        Err(_) => panic!("the receiver did not close the connection"),
    }
}

/// A length-prefixed frame around `body`.
fn frame(body: &[u8]) -> Vec<u8> {
    let mut f = (body.len() as u32).to_be_bytes().to_vec();
    f.extend_from_slice(body);
    f
}

/// A Calibration frame that decodes but fails validation: a point that is NaN.
fn invalid_calibration_frame() -> Vec<u8> {
    let mut f = Control::Calibration(calibration()).to_frame().unwrap();
    // Prefix (4), variant (4), epoch (1), then the first point's x as f32 BE.
    f[9..13].copy_from_slice(&f32::NAN.to_bits().to_be_bytes());
    f
}

/// `n` datagrams as fast as `rate` a second allows, of 64 bytes that look like frames
/// (version 1, an epoch with no calibration, half with a valid checksum) but are noise.
async fn flood(conn: &quinn::Connection, n: u64, rate: f64, seed: u64) -> u64 {
    let mut x = seed | 1;
    let t0 = Instant::now();
    let mut sent = 0;
    for k in 0..n {
        let mut b = [0u8; PACKET_LEN];
        for v in &mut b {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            *v = x as u8;
        }
        b[0] = (b[0] & 0x0F) | 0x10;
        b[1] = 0xEE;
        if k % 2 == 0 {
            let crc = crc16(&b[..62]);
            b[62..].copy_from_slice(&crc.to_be_bytes());
        }
        if conn.send_datagram(Bytes::copy_from_slice(&b)).is_err() {
            break;
        }
        sent += 1;
        if k % 100 == 99 {
            let due = t0 + Duration::from_secs_f64((k + 1) as f64 / rate);
            tokio::time::sleep_until(due.into()).await;
        }
    }
    sent
}

#[test]
fn a_datagram_flood_from_the_caller_is_rate_limited_and_counted() {
    let dir = temp_dir("flood-self");
    let mut d = Daemon::start(&dir, &[]);
    let rt = runtime();
    let (rss_before, rss_after) = rt.block_on(async {
        let s = Arc::new(legit(&d).await);
        send_frames(&s, 0, 30).await;
        let rss_before = d.rss_kib();
        // 20,000 datagrams a second for 2 s from the caller's own connection, while it
        // pings and a second caller knocks.
        let flooding = {
            let s = s.clone();
            tokio::spawn(async move {
                let mut x = 0x9E37_79B9_7F4A_7C15u64;
                let t0 = Instant::now();
                for k in 0..40_000u64 {
                    let mut b = [0u8; PACKET_LEN];
                    for v in &mut b {
                        x ^= x << 13;
                        x ^= x >> 7;
                        x ^= x << 17;
                        *v = x as u8;
                    }
                    b[0] = (b[0] & 0x0F) | 0x10;
                    let _ = s.send_frame(&b);
                    // Small bursts: the caller's own datagram send buffer holds ~20.
                    if k % 16 == 15 {
                        tokio::time::sleep_until((t0 + Duration::from_micros(50 * (k + 1))).into()).await;
                    }
                }
            })
        };
        tokio::time::sleep(Duration::from_millis(300)).await;
        s.send_control(&Control::Ping { id: 42, t_us: 0 }).await.unwrap();
        let pong = tokio::time::timeout(PATIENCE, async {
            loop {
                if let Ok(Some(Control::Pong { id, .. })) = s.recv_control().await {
                    return id;
                }
            }
        })
        .await
        .expect("the receiver answers a Ping during the flood");
        assert_eq!(pong, 42);
        let second = connect(d.addr, d.pin(), Hello::new(30.0, 640, 480)).await;
        assert!(
            matches!(second, Err(Error::Refused(RefuseReason::Busy))),
            "{:?}",
            second.err()
        );
        flooding.await.unwrap();
        let rss_after = d.rss_kib();
        // The bucket refills; the call goes on.
        tokio::time::sleep(Duration::from_secs(1)).await;
        send_frames(&s, 30, 90).await;
        tokio::time::sleep(Duration::from_millis(100)).await;
        bye(&s, 90).await;
        (rss_before, rss_after)
    });
    let st = rt.block_on(d.stats_of(90));
    println!("{st}\nRSS {rss_before} KiB before the flood, {rss_after} KiB after");
    let n = |k: &str| st[k].as_u64().unwrap_or_else(|| panic!("{k} in {st}"));
    // Most of the flood was dropped unread; what passed is bounded by the bucket: a
    // burst of 240 and 120 a second over the call.
    assert!(n("datagrams_rate_limited") > 5_000, "{st}");
    let passed = n("frames_received") + n("frames_malformed");
    let allowance = 240.0 + 120.0 * st["duration_s"].as_f64().unwrap();
    assert!(
        (passed as f64) <= allowance,
        "{passed} passed, allowance {allowance}: {st}"
    );
    // The noise never became a frame; the real frames after the flood arrived.
    assert!(n("frames_received") <= 90, "{st}");
    assert!(n("frames_received") >= 30 + 55, "{st}");
    // Bounded buffers: the flood did not grow the daemon.
    assert!(
        rss_after < rss_before + 32 * 1024,
        "{rss_before} -> {rss_after} KiB"
    );
    d.assert_alive();
    d.stop();
}

#[test]
fn floods_from_other_connections_do_not_disturb_the_call() {
    let dir = temp_dir("flood-other");
    let mut d = Daemon::start(&dir, &[]);
    let rt = runtime();
    let (rss_before, rss_after) = rt.block_on(async {
        let s = legit(&d).await;
        // The call is fully up (renderer warm) before the baseline is taken.
        send_frames(&s, 0, 30).await;
        let rss_before = d.rss_kib();
        let call = send_frames(&s, 30, 150);
        let attack = async {
            tokio::time::sleep(Duration::from_millis(500)).await;
            // A second caller that is refused as busy floods while it is refused.
            let (_ep, busy) = raw(&d).await;
            let (mut send, recv) = busy.open_bi().await.unwrap();
            send.write_all(&Control::Hello(Hello::new(30.0, 640, 480)).to_frame().unwrap())
                .await
                .unwrap();
            // A caller that never sends Hello floods too.
            let (_ep2, silent) = raw(&d).await;
            let (a, b) = tokio::join!(
                flood(&busy, 20_000, 20_000.0, 7),
                flood(&silent, 20_000, 20_000.0, 9)
            );
            assert!(a > 1_000 && b > 1_000, "{a} {b}");
            let mut r = Reader::new(recv);
            match r.next().await {
                Some(Control::Refuse(rf)) => assert_eq!(rf.reason, RefuseReason::Busy),
                other => panic!("expected Refuse(Busy), got {other:?}"),
            }
            assert_eq!(closed_with(&busy).await.0, u64::from(codes::REFUSED));
        };
        tokio::join!(call, attack);
        let rss_after = d.rss_kib();
        tokio::time::sleep(Duration::from_millis(100)).await;
        bye(&s, 150).await;
        (rss_before, rss_after)
    });
    let st = rt.block_on(d.stats_of(150));
    println!("{st}\nRSS {rss_before} KiB before the floods, {rss_after} KiB after");
    // The floods sat in bounded quinn buffers of connections nobody reads.
    assert!(
        rss_after < rss_before + 32 * 1024,
        "{rss_before} -> {rss_after} KiB"
    );
    let n = |k: &str| st[k].as_u64().unwrap();
    // Nothing of the other connections reached this call.
    assert!(n("frames_received") >= 147, "{st}");
    assert_eq!(n("frames_malformed"), 0, "{st}");
    assert_eq!(n("datagrams_rate_limited"), 0, "{st}");
    d.assert_alive();
    rt.block_on(legit_call(&d, 10));
    d.stop();
}

#[test]
fn control_stream_abuse_before_hello_is_closed_with_a_reason() {
    let dir = temp_dir("before-hello");
    let d = Daemon::start(&dir, &[]);
    let rt = runtime();
    rt.block_on(async {
        let mut hello = Control::Hello(Hello::new(30.0, 640, 480)).to_frame().unwrap();
        let mut bad_fps = hello.clone();
        // Prefix (4), variant (4), version (2), then fps as f32 BE.
        bad_fps[10..14].copy_from_slice(&f32::NAN.to_bits().to_be_bytes());
        let cases: Vec<(&str, Vec<u8>, bool, &str)> = vec![
            (
                "oversized length prefix",
                vec![0xff, 0xff, 0xff, 0xff, 1, 2, 3],
                false,
                "limit",
            ),
            (
                "length just over the limit",
                (4097u32).to_be_bytes().to_vec(),
                false,
                "limit",
            ),
            (
                "truncated Hello, then the stream ends",
                hello[..12].to_vec(),
                true,
                "ended inside",
            ),
            ("garbage body", frame(&[0, 0, 0, 99, 1, 2, 3]), false, "malformed"),
            ("empty body", frame(&[]), false, "malformed"),
            ("Hello with fps NaN", bad_fps, false, "fps"),
            (
                "Calibration before Hello",
                Control::Calibration(calibration()).to_frame().unwrap(),
                false,
                "Hello",
            ),
            (
                "Ping before Hello",
                Control::Ping { id: 1, t_us: 2 }.to_frame().unwrap(),
                false,
                "Hello",
            ),
            ("stream ended before Hello", vec![], true, "before Hello"),
        ];
        for (what, bytes, finish, says) in cases {
            let (_ep, conn) = raw(&d).await;
            let (mut send, _recv) = conn.open_bi().await.unwrap();
            send.write_all(&bytes).await.unwrap();
            if finish {
                send.finish().unwrap();
            }
            let (code, reason) = closed_with(&conn).await;
            println!("{what}: closed with code {code}, \"{reason}\"");
            assert_eq!(code, u64::from(codes::PROTOCOL), "{what}: {reason}");
            assert!(reason.contains(says), "{what}: {reason}");
        }
        // A Hello of a later version is refused with the reason, not just closed.
        hello[8..10].copy_from_slice(&(PROTOCOL_VERSION + 1).to_be_bytes());
        let (_ep, conn) = raw(&d).await;
        let (mut send, recv) = conn.open_bi().await.unwrap();
        send.write_all(&hello).await.unwrap();
        match Reader::new(recv).next().await {
            Some(Control::Refuse(r)) => assert!(matches!(r.reason, RefuseReason::VersionMismatch { .. })),
            other => panic!("expected Refuse, got {other:?}"),
        }
        assert_eq!(closed_with(&conn).await.0, u64::from(codes::REFUSED));
        legit_call(&d, 10).await;
    });
    d.stop();
}

#[test]
fn control_stream_abuse_in_a_call_is_counted_or_closed_and_the_next_call_works() {
    let dir = temp_dir("in-call");
    let d = Daemon::start(&dir, &[]);
    let rt = runtime();
    rt.block_on(async {
        let cal = Control::Calibration(calibration()).to_frame().unwrap();
        let bye_frame = |n: u64| {
            Control::Bye(Bye {
                reason: "x".into(),
                frames_sent: n,
            })
            .to_frame()
            .unwrap()
        };

        // 1. Messages with no place in a call: a second Hello, a Welcome, a Refuse, a
        //    Pong nobody asked for; then old, repeated and out-of-order calibrations.
        //    Counted and dropped; the frames still arrive.
        let (_ep, conn, mut send, _r) = raw_call(&d, 30.0).await;
        send.write_all(&cal).await.unwrap();
        let odd = [
            Control::Hello(Hello::new(30.0, 640, 480)),
            Control::Welcome(Welcome {
                version: 1,
                avatar: "male".into(),
            }),
            Control::Refuse(facecast_protocol::control::Refuse {
                reason: RefuseReason::Busy,
            }),
            Control::Pong {
                id: 9,
                origin_us: 1,
                receive_us: 2,
                transmit_us: 3,
            },
        ];
        for m in &odd {
            send.write_all(&m.to_frame().unwrap()).await.unwrap();
        }
        for k in 0..10 {
            conn.send_datagram(Bytes::copy_from_slice(&packet(k))).unwrap();
            tokio::time::sleep(Duration::from_millis(33)).await;
        }
        // The same epoch again, then the generic epoch 0 (older), then epoch 1 again:
        // each starts the stream over; frames of epoch 1 decode after the last.
        let mut old = Calibration::generic();
        old.epoch = 0;
        for c in [calibration(), old, calibration()] {
            send.write_all(&Control::Calibration(c).to_frame().unwrap())
                .await
                .unwrap();
        }
        tokio::time::sleep(Duration::from_millis(200)).await;
        for k in 10..20 {
            conn.send_datagram(Bytes::copy_from_slice(&packet(k))).unwrap();
            tokio::time::sleep(Duration::from_millis(33)).await;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
        send.write_all(&bye_frame(1001)).await.unwrap();
        let st = d.stats_of(1001).await;
        println!("odd messages: {st}");
        assert_eq!(st["control_ignored"].as_u64(), Some(odd.len() as u64), "{st}");
        assert!(st["frames_received"].as_u64().unwrap() >= 18, "{st}");
        assert!(st["protocol_violation"].is_null(), "{st}");
        drop(conn);

        // 2. A Ping flood: answered at the limit, the rest counted; a Calibration
        //    flood likewise.
        let (_ep, conn, mut send, mut r) = raw_call(&d, 30.0).await;
        let mut pings = Vec::new();
        for id in 0..500u32 {
            pings.extend(Control::Ping { id, t_us: 0 }.to_frame().unwrap());
        }
        let t0 = Instant::now();
        send.write_all(&pings).await.unwrap();
        let mut cals = Vec::new();
        for _ in 0..200 {
            cals.extend_from_slice(&cal);
        }
        send.write_all(&cals).await.unwrap();
        tokio::time::sleep(Duration::from_millis(300)).await;
        send.write_all(&bye_frame(1002)).await.unwrap();
        let mut pongs = 0u64;
        while let Some(m) = r.next().await {
            if matches!(m, Control::Pong { .. }) {
                pongs += 1;
            }
            if matches!(m, Control::Bye(_)) {
                break;
            }
        }
        let secs = t0.elapsed().as_secs_f64();
        let st = d.stats_of(1002).await;
        println!("{pongs} Pongs for 500 Pings in {secs:.2} s; {st}");
        assert!(
            pongs >= 20 && (pongs as f64) <= 20.0 + 20.0 * secs + 1.0,
            "{pongs} in {secs} s"
        );
        let limited = st["control_rate_limited"].as_u64().unwrap();
        assert!(limited >= 500 - pongs + 100, "{st}");
        drop(conn);

        // 3. Bytes that are no valid message in a running call close it with code
        //    PROTOCOL and the reason, which the stats file keeps.
        let cases: Vec<(&str, Vec<u8>, bool, &str)> = vec![
            (
                "Calibration that fails validation",
                invalid_calibration_frame(),
                false,
                "not a finite",
            ),
            (
                "oversized length prefix",
                u32::MAX.to_be_bytes().to_vec(),
                false,
                "limit",
            ),
            (
                "garbage body",
                frame(&[0xde, 0xad, 0xbe, 0xef, 0, 1]),
                false,
                "malformed",
            ),
            (
                "truncated Calibration, then the stream ends",
                cal[..40].to_vec(),
                true,
                "ended inside",
            ),
        ];
        for (k, (what, bytes, finish, says)) in cases.into_iter().enumerate() {
            let (_ep, conn, mut send, _r) = raw_call(&d, 30.0).await;
            send.write_all(&cal).await.unwrap();
            for s in 0..5 {
                conn.send_datagram(Bytes::copy_from_slice(&packet(s))).unwrap();
            }
            tokio::time::sleep(Duration::from_millis(200)).await;
            send.write_all(&bytes).await.unwrap();
            if finish {
                send.finish().unwrap();
            }
            let (code, reason) = closed_with(&conn).await;
            println!("{what}: closed with code {code}, \"{reason}\"");
            assert_eq!(code, u64::from(codes::PROTOCOL), "{what}: {reason}");
            assert!(reason.contains(says), "{what}: {reason}");
            // No Bye came: the stats file of this call has frames_sent null; wait for
            // it to name this violation.
            let deadline = Instant::now() + PATIENCE;
            let st = loop {
                let st: serde_json::Value = std::fs::read_to_string(&d.stats)
                    .ok()
                    .and_then(|t| serde_json::from_str(&t).ok())
                    .unwrap_or_default();
                if st["protocol_violation"]
                    .as_str()
                    .is_some_and(|v| v.contains(says))
                    && st["frames_sent"].is_null()
                {
                    break st;
                }
                assert!(Instant::now() < deadline, "{what}: no stats naming the violation");
                tokio::time::sleep(Duration::from_millis(100)).await;
            };
            assert!(st["frames_received"].as_u64().unwrap() >= 4, "{what}: {st}");
            let _ = k;
        }

        // 4. More streams than the one control stream: the transport grants none, so
        //    the caller cannot even open them; the call goes on.
        let (_ep, conn, mut send, _r) = raw_call(&d, 30.0).await;
        send.write_all(&cal).await.unwrap();
        let extra_bi = tokio::time::timeout(Duration::from_secs(1), conn.open_bi()).await;
        assert!(extra_bi.is_err(), "a second bidirectional stream was granted");
        let uni = tokio::time::timeout(Duration::from_secs(1), conn.open_uni()).await;
        assert!(uni.is_err(), "a unidirectional stream was granted");
        for s in 0..10 {
            conn.send_datagram(Bytes::copy_from_slice(&packet(s))).unwrap();
            tokio::time::sleep(Duration::from_millis(33)).await;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
        send.write_all(&bye_frame(1003)).await.unwrap();
        let st = d.stats_of(1003).await;
        assert!(st["frames_received"].as_u64().unwrap() >= 9, "{st}");
        drop(conn);

        legit_call(&d, 10).await;
    });
    d.stop();
}

#[test]
fn a_caller_that_never_sends_hello_is_closed_and_holds_no_slot() {
    let dir = temp_dir("silent");
    let d = Daemon::start(&dir, &[]);
    let rt = runtime();
    rt.block_on(async {
        let t0 = Instant::now();
        let (_ep, silent) = raw(&d).await;
        // The call slot is free: a caller right after is welcomed, not refused busy.
        let s = legit(&d).await;
        // Fill the set-up slots with more silent callers: the one after is refused
        // before its handshake.
        let ep = quinn::Endpoint::client("127.0.0.1:0".parse().unwrap()).unwrap();
        let tls = client_tls(Some(d.fp), None).unwrap();
        let cfg = quinn::ClientConfig::new(Arc::new(
            quinn::crypto::rustls::QuicClientConfig::try_from(tls).unwrap(),
        ));
        let mut more = Vec::new();
        for _ in 1..facecast_receiver::daemon::guard::MAX_SETUPS {
            more.push(
                ep.connect_with(cfg.clone(), d.addr, "facecast")
                    .unwrap()
                    .await
                    .unwrap(),
            );
        }
        tokio::time::sleep(Duration::from_millis(300)).await;
        let over = ep.connect_with(cfg.clone(), d.addr, "facecast").unwrap().await;
        match over {
            Err(quinn::ConnectionError::ConnectionClosed(c)) => {
                assert_eq!(c.error_code, quinn::TransportErrorCode::CONNECTION_REFUSED)
            }
            other => panic!("expected CONNECTION_REFUSED, got {other:?}"),
        }
        // Meanwhile the call goes on.
        send_frames(&s, 0, 60).await;
        // The silent caller is closed at the handshake timeout, with the reason.
        let (code, reason) = closed_with(&silent).await;
        let waited = t0.elapsed();
        println!("silent caller closed after {waited:?}: code {code}, \"{reason}\"");
        assert_eq!(code, u64::from(codes::PROTOCOL));
        assert!(reason.contains("Hello"), "{reason}");
        assert!(waited >= facecast_session::HANDSHAKE_TIMEOUT - Duration::from_secs(1));
        for c in &more {
            assert_eq!(closed_with(c).await.0, u64::from(codes::PROTOCOL));
        }
        // The set-up slots are free again: a new caller gets an answer (busy).
        let second = connect(d.addr, d.pin(), Hello::new(30.0, 640, 480)).await;
        assert!(
            matches!(second, Err(Error::Refused(RefuseReason::Busy))),
            "{:?}",
            second.err()
        );
        send_frames(&s, 60, 90).await;
        tokio::time::sleep(Duration::from_millis(100)).await;
        bye(&s, 90).await;
        let st = d.stats_of(90).await;
        println!("the call beside the silent callers: {st}");
        assert!(st["frames_received"].as_u64().unwrap() >= 87, "{st}");
    });
    d.stop();
}

#[test]
fn trust_checks_against_the_daemon_and_no_token_in_its_output() {
    const TOKEN: &str = "hunter2-do-not-log";
    let dir = temp_dir("trust");
    let d = Daemon::start(&dir, &["--token", TOKEN]);
    let rt = runtime();
    rt.block_on(async {
        let with = |t: Option<&str>| Hello {
            call_token: t.map(Into::into),
            ..Hello::new(30.0, 640, 480)
        };
        // A receiver that is not the pinned one.
        let wrong = Fingerprint::of(b"another receiver");
        match connect(d.addr, ServerTrust::Pin(wrong), with(Some(TOKEN))).await {
            Err(Error::WrongPin { expected, actual }) => assert_eq!((expected, actual), (wrong, d.fp)),
            other => panic!("expected WrongPin, got {:?}", other.err()),
        }
        // Another ALPN: the TLS handshake fails.
        let mut tls = client_tls(Some(d.fp), None).unwrap();
        assert_eq!(tls.alpn_protocols, vec![ALPN.to_vec()]);
        tls.alpn_protocols = vec![b"h3".to_vec()];
        let quic = quinn::crypto::rustls::QuicClientConfig::try_from(tls).unwrap();
        let ep = quinn::Endpoint::client("127.0.0.1:0".parse().unwrap()).unwrap();
        let err = ep
            .connect_with(quinn::ClientConfig::new(Arc::new(quic)), d.addr, "facecast")
            .unwrap()
            .await
            .unwrap_err();
        assert!(
            err.to_string().contains("120") || err.to_string().contains("protocol"),
            "{err}"
        );
        // Missing and wrong tokens (one byte off, a prefix, longer).
        for t in [
            None,
            Some("hunter2-do-not-loG"),
            Some("hunter2"),
            Some("hunter2-do-not-log!"),
        ] {
            match connect(d.addr, d.pin(), with(t)).await {
                Err(Error::Refused(RefuseReason::BadToken)) => {}
                other => panic!("{t:?}: expected BadToken, got {:?}", other.err()),
            }
        }
        // The right one, asking to be shown as an OBJ file that exists on the
        // receiver's machine: a peer cannot make the receiver read a file it names.
        let head = facecast_face::Head::male();
        let obj = dir.join("bust.obj");
        let mut text = Vec::new();
        head.write_obj(head.positions(), &mut text).unwrap();
        std::fs::write(&obj, &text).unwrap();
        std::fs::write(dir.join("bust.landmarks.json"), head.landmarks_json()).unwrap();
        let hello = Hello {
            avatar: Some(obj.to_str().unwrap().into()),
            ..with(Some(TOKEN))
        };
        let s = connect(d.addr, d.pin(), hello).await.unwrap();
        assert_eq!(s.welcome().avatar, "female", "the peer's OBJ path was loaded");
        s.send_control(&Control::Calibration(calibration()))
            .await
            .unwrap();
        send_frames(&s, 0, 10).await;
        tokio::time::sleep(Duration::from_millis(100)).await;
        bye(&s, 10).await;
        d.stats_of(10).await;
    });
    let stats = std::fs::read_to_string(&d.stats).unwrap();
    let err = d.stop();
    println!("{err}");
    assert!(err.contains("token"), "the refusals are reported: {err}");
    assert!(err.contains("not a built-in one"), "{err}");
    assert!(
        !err.contains(TOKEN) && !err.contains("hunter2"),
        "a token was printed: {err}"
    );
    assert!(!stats.contains("hunter2"), "{stats}");
}
