//! `facecast-sender send` over real QUIC on 127.0.0.1 against an acceptor built from
//! `facecast_session` in the test: Hello, the Calibration before the first frame, N
//! frames that decode to what the tracker produced, Pong to a Ping, Bye with the count;
//! a reconnection after the receiver is dropped and bound again on the same port; a
//! refusal and a wrong pin as clear errors.

mod send_common;

use std::time::Duration;

use facecast_protocol::codec::Reference;
use facecast_protocol::control::{Control, RefuseReason};
use facecast_sender::daemon::{self, End, SendError};
use facecast_session::{Acceptor, AdmissionPolicy, Error, Identity};
use send_common::{bind, options, rebind, receive_one, sim_capture};

const EIGHTH: f32 = 0.125 / 2.0 + 1e-3;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn n_frames_follow_hello_and_calibration_and_end_with_bye() {
    const N: u64 = 75;
    let identity = Identity::generate().unwrap();
    let acceptor = bind(&identity, 0);
    let addr = acceptor.local_addr().unwrap();
    let mut opts = options(addr, &acceptor, N);
    opts.token = Some("tea".into());
    opts.avatar = Some("male".into());
    let clock = opts.clock;
    let (capture, tracked) = sim_capture(None);
    let receiver = tokio::spawn(async move { receive_one(&acceptor, None).await });
    let report = daemon::run(opts, capture, std::future::pending()).await.unwrap();
    let seen = receiver.await.unwrap();

    // Hello: the simulated camera's rate and size, the token and the avatar wish.
    let hello = seen.hello.as_ref().unwrap();
    assert_eq!(
        (hello.fps, hello.frame_width, hello.frame_height),
        (30.0, 640, 480)
    );
    assert_eq!(hello.call_token.as_deref(), Some("tea"));
    assert_eq!(hello.avatar.as_deref(), Some("male"));

    // The first control message is a Calibration; Bye is the last, with the count.
    assert!(
        matches!(seen.controls.first(), Some(Control::Calibration(_))),
        "{:?}",
        seen.controls.first()
    );
    let bye = seen.bye().expect("a Bye");
    assert_eq!(bye.frames_sent, N);
    assert!(matches!(seen.controls.last(), Some(Control::Bye(_))));
    assert_eq!(report.end, End::FramesDone);
    assert_eq!(
        (report.frames_captured, report.frames_sent, report.connections),
        (N, N, 1)
    );
    assert_eq!(report.calibrations_sent as usize, seen.calibrations().len());

    // Every frame decodes against the calibration of its epoch, in sequence, carrying
    // what the tracker produced (to the wire's resolution).
    let decoded = seen.decoded(Reference::default());
    assert!(
        decoded.len() as u64 >= N - 3,
        "{} of {N} frames arrived",
        decoded.len()
    );
    let tracked = tracked.lock().unwrap();
    assert_eq!(tracked.len() as u64, N);
    let mut faces = 0;
    for (i, d) in decoded.iter().enumerate() {
        if i > 0 {
            assert!(d.sequence > decoded[i - 1].sequence, "sequence must count up");
        }
        let t = &tracked[d.sequence as usize];
        assert_eq!(d.sequence, t.sequence);
        assert_eq!(d.capture_time_us, t.capture_time_us / 1000 * 1000);
        assert_eq!((d.face, d.epoch), (t.face, t.epoch));
        if d.face {
            faces += 1;
            assert!(
                (d.pose.yaw_deg - t.pose.yaw_deg).abs() <= EIGHTH,
                "{d:?} vs {t:?}"
            );
            assert!((d.translation[0] - t.translation[0]).abs() <= EIGHTH);
            assert!((d.translation[1] - t.translation[1]).abs() <= EIGHTH);
        }
    }
    assert!(faces > 0, "the tracker found no face in the built-in performance");
    assert!(
        decoded.iter().any(|d| d.face && d.epoch > 0),
        "no frame against a subject calibration"
    );
    // Capture times are the sender's clock, spaced by the pacing (about 33 ms).
    let span = tracked.last().unwrap().capture_time_us - tracked[0].capture_time_us;
    assert!(
        span >= (N - 1) * 30_000,
        "{N} frames paced at 30 fps took only {span} us"
    );
    assert!(tracked.last().unwrap().capture_time_us <= clock.now_us());

    // The Ping got its Pong on the sender's clock.
    let (id, origin, receive, transmit) = seen.pong.expect("a Pong");
    assert_eq!((id, origin), (7, seen.ping_t_us.unwrap()));
    assert!(receive <= transmit && transmit <= clock.now_us());
    assert_eq!(report.pings_answered, 1);

    let (payload, wire) = report.kbps();
    assert!(payload > 10.0 && payload < 16.0, "payload {payload} kbit/s");
    assert!(wire > payload, "wire {wire} kbit/s");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_sender_comes_back_to_a_receiver_bound_again_on_the_same_port() {
    const N: u64 = 150;
    let identity = Identity::generate().unwrap();
    let first = bind(&identity, 0);
    let addr = first.local_addr().unwrap();
    let mut opts = options(addr, &first, N);
    let (sessions, mut sessions_rx) = tokio::sync::mpsc::unbounded_channel();
    let (control, _control_rx) = tokio::sync::mpsc::unbounded_channel();
    opts.peer = Some(facecast_sender::daemon::PeerTap { sessions, control });
    let (capture, _tracked) = sim_capture(None);
    let sender = tokio::spawn(daemon::run(opts, capture, std::future::pending()));

    // The first receiver hangs up after 20 frames and goes away entirely.
    let one = receive_one(&first, Some(20)).await;
    drop(first);
    tokio::time::sleep(Duration::from_millis(300)).await;
    let second = rebind(&identity, addr.port()).await;
    let two = receive_one(&second, None).await;
    let report = sender.await.unwrap().unwrap();

    assert!(matches!(one.controls.first(), Some(Control::Calibration(_))));
    // The new connection gets the calibration again before its first frame.
    assert!(
        matches!(two.controls.first(), Some(Control::Calibration(_))),
        "{:?}",
        two.controls
    );
    let a = one.decoded(Reference::default());
    let last_one = a.last().unwrap().sequence;
    let b = two.decoded(Reference {
        sequence: last_one,
        capture_time_us: a.last().unwrap().capture_time_us,
    });
    assert!(b.len() > 10, "only {} frames after reconnecting", b.len());
    // Sequence numbers kept counting over the gap: the frames captured while the
    // receiver was away are missing, not renumbered.
    assert!(b[0].sequence > last_one + 1, "{} after {last_one}", b[0].sequence);
    assert_eq!(b.last().unwrap().sequence, N - 1);
    let bye = two.bye().expect("a Bye").frames_sent as usize;
    assert!(
        bye >= b.len() && bye <= b.len() + 3,
        "Bye says {bye}, {} arrived",
        b.len()
    );
    assert_eq!(report.connections, 2);
    assert!(sessions_rx.try_recv().is_ok() && sessions_rx.try_recv().is_ok());
    assert_eq!(report.frames_captured, N);
    assert!(report.frames_sent < N);
    assert!(report.calibrations_sent >= 2);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_refusal_ends_the_call_with_its_reason() {
    let identity = Identity::generate().unwrap();
    let acceptor = Acceptor::bind(
        "127.0.0.1:0".parse().unwrap(),
        &identity,
        AdmissionPolicy::open().with_token("right"),
    )
    .unwrap();
    let addr = acceptor.local_addr().unwrap();
    let mut opts = options(addr, &acceptor, 30);
    opts.token = Some("wrong".into());
    let server = tokio::spawn(async move {
        let r = acceptor.accept().await.unwrap().handshake().await;
        assert!(r.is_err());
        acceptor
    });
    let (capture, tracked) = sim_capture(None);
    let err = daemon::run(opts, capture, std::future::pending())
        .await
        .unwrap_err();
    assert!(
        matches!(err, SendError::Session(Error::Refused(RefuseReason::BadToken))),
        "{err:?}"
    );
    assert!(err.to_string().contains("--token"), "{err}");
    // Nothing was captured for a call that never started.
    assert!(tracked.lock().unwrap().is_empty());
    drop(server.await.unwrap());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_binary_exits_with_a_clear_error_on_a_wrong_pin() {
    let identity = Identity::generate().unwrap();
    let acceptor = bind(&identity, 0);
    let addr = acceptor.local_addr().unwrap();
    let wrong = format!("sha256:{}", "ab".repeat(32));
    // The handshake runs only for callers the acceptor takes.
    let server = tokio::spawn(async move {
        while let Some(incoming) = acceptor.accept().await {
            let _ = incoming.handshake().await;
        }
    });
    let out = tokio::task::spawn_blocking(move || {
        std::process::Command::new(env!("CARGO_BIN_EXE_facecast-sender"))
            .args([
                "send",
                "--connect",
                &addr.to_string(),
                "--pin",
                &wrong,
                "--frames",
                "5",
            ])
            .output()
            .unwrap()
    })
    .await
    .unwrap();
    server.abort();
    let stderr = String::from_utf8_lossy(&out.stderr);
    eprintln!("{stderr}");
    assert!(!out.status.success(), "{stderr}");
    assert!(stderr.contains("not the pinned"), "{stderr}");
    assert!(stderr.contains("fingerprint the receiver prints"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn the_binary_explains_bad_trust_arguments() {
    let run = |args: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_facecast-sender"))
            .args(args)
            .output()
            .unwrap();
        assert!(!out.status.success());
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let e = run(&["send", "--connect", "127.0.0.1:9", "--pin", "deadbeef"]);
    assert!(e.contains("64 hex digits"), "{e}");
    let e = run(&["send", "--connect", "127.0.0.1:9"]);
    assert!(e.contains("--pin") && e.contains("--known-hosts"), "{e}");
    let e = run(&["send", "--connect", "127.0.0.1:9", "--pin", "x", "--fps", "0"]);
    assert!(e.contains("--fps"), "{e}");
    let e = run(&[
        "send",
        "--connect",
        "127.0.0.1:9",
        "--pin",
        "x",
        "--source",
        "rtsp://cam",
    ]);
    assert!(e.contains("unknown source"), "{e}");
}

/// A camera built on the simulator that delivers at 30 fps by itself, stalls once and
/// fails once, and whose first attempt at reopening fails too.
struct FlakyCamera {
    inner: facecast_sender::source::sim::SimSource,
    n: u64,
}

const STALL_AT: u64 = 15;
const FAIL_AT: u64 = 30;

impl facecast_sender::source::Source for FlakyCamera {
    fn next_frame(
        &mut self,
    ) -> Result<Option<facecast_protocol::GrayFrame>, facecast_sender::source::SourceError> {
        self.n += 1;
        std::thread::sleep(Duration::from_millis(33));
        if self.n == STALL_AT {
            std::thread::sleep(Duration::from_millis(1600));
        }
        if self.n == FAIL_AT {
            return Err(facecast_sender::source::SourceError::Io {
                path: "/dev/video9".into(),
                source: std::io::Error::other("device unplugged"),
            });
        }
        self.inner.next_frame()
    }
    fn fps(&self) -> f64 {
        30.0
    }
    fn size(&self) -> (usize, usize) {
        self.inner.size()
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stalling_and_vanishing_camera_is_reported_and_the_call_goes_on() {
    const N: u64 = 60;
    let identity = Identity::generate().unwrap();
    let acceptor = bind(&identity, 0);
    let addr = acceptor.local_addr().unwrap();
    let opts = options(addr, &acceptor, N);
    let opens = std::sync::Arc::new(std::sync::atomic::AtomicU32::new(0));
    let o = opens.clone();
    let capture = facecast_sender::daemon::Capture::live(move || {
        // Opened at start; after the failure the first look finds nothing.
        match o.fetch_add(1, std::sync::atomic::Ordering::SeqCst) {
            1 => Err(facecast_sender::source::SourceError::Io {
                path: "/dev/video9".into(),
                source: std::io::Error::from(std::io::ErrorKind::NotFound),
            }),
            k => Ok(FlakyCamera {
                inner: send_common::sim_source(),
                n: if k == 0 { 0 } else { FAIL_AT },
            }),
        }
    });
    let receiver = tokio::spawn(async move { receive_one(&acceptor, None).await });
    let report = daemon::run(opts, capture, std::future::pending()).await.unwrap();
    let seen = receiver.await.unwrap();

    assert_eq!(report.camera_stalls, 2, "{report:?}");
    assert_eq!(opens.load(std::sync::atomic::Ordering::SeqCst), 3);
    assert_eq!(
        (report.end, report.frames_captured, report.connections),
        (End::FramesDone, N, 1)
    );
    assert_eq!(seen.bye().unwrap().frames_sent, N);
    // Over the stall and the reopened camera (whose own clock starts again at zero),
    // sequence numbers count on and capture times on the sender's clock never go back.
    let headers: Vec<_> = seen
        .frames
        .iter()
        .map(|f| facecast_protocol::codec::peek(f).unwrap())
        .collect();
    assert!(headers.len() as u64 >= N - 3);
    for w in headers.windows(2) {
        assert!(w[1].sequence > w[0].sequence);
        assert!(w[1].time_ms >= w[0].time_ms, "{:?}", w);
    }
    let gap = headers
        .windows(2)
        .map(|w| w[1].time_ms - w[0].time_ms)
        .max()
        .unwrap();
    assert!(
        gap >= 1500,
        "the stall does not show in the capture times ({gap} ms)"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_shutdown_signal_ends_the_call_with_bye() {
    let identity = Identity::generate().unwrap();
    let acceptor = bind(&identity, 0);
    let addr = acceptor.local_addr().unwrap();
    let mut opts = options(addr, &acceptor, 0);
    opts.frames = None;
    let (capture, tracked) = sim_capture(Some(15.0));
    let receiver = tokio::spawn(async move { receive_one(&acceptor, None).await });
    let stop = tokio::time::sleep(Duration::from_millis(1500));
    let report = daemon::run(opts, capture, stop).await.unwrap();
    let seen = receiver.await.unwrap();
    assert_eq!(report.end, End::Shutdown);
    assert_eq!(seen.hello.as_ref().unwrap().fps, 15.0);
    let bye = seen.bye().expect("a Bye");
    assert_eq!(bye.frames_sent, report.frames_sent);
    assert_eq!(bye.reason, "the sender was stopped");
    let captured = tracked.lock().unwrap().len() as u64;
    // The tap sees a frame as it is tracked; one tracked just as the stop came may not
    // have reached the count of captured frames.
    assert!(
        captured == report.frames_captured || captured == report.frames_captured + 1,
        "tapped {captured}, captured {}",
        report.frames_captured
    );
    // 1.5 s at 15 fps, whatever the connection set-up took of it.
    assert!((5..=24).contains(&captured), "{captured} frames");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_listening_end_of_a_call_sends_on_the_session_it_accepted() {
    use facecast_protocol::Calibration;
    use facecast_protocol::control::Hello;
    use facecast_sender::daemon::PeerTap;
    use facecast_session::ServerTrust;
    use std::sync::Arc;
    use tokio::sync::mpsc;

    const N: u64 = 40;
    let identity = Identity::generate().unwrap();
    let acceptor = bind(&identity, 0);
    let addr = acceptor.local_addr().unwrap();
    let fp = acceptor.fingerprint();
    let (control_tx, mut control_rx) = mpsc::unbounded_channel();
    let (sessions_tx, mut sessions_rx) = mpsc::unbounded_channel();
    let mut opts = options(addr, &acceptor, N);
    opts.peer = Some(PeerTap {
        sessions: sessions_tx,
        control: control_tx,
    });
    let listener = tokio::spawn(async move {
        let pending = acceptor.accept().await.unwrap().handshake().await.unwrap();
        let session = Arc::new(pending.welcome("female").await.unwrap());
        daemon::run_accepted(opts, session, sim_capture(None).0, std::future::pending()).await
    });

    // The caller sends its own calibration and reads what the listening end sends.
    let caller = facecast_session::connect(addr, ServerTrust::Pin(fp), Hello::new(15.0, 320, 240))
        .await
        .unwrap();
    caller
        .send_control(&Control::Calibration(Calibration::generic()))
        .await
        .unwrap();
    let (mut controls, mut frames) = (Vec::new(), 0u64);
    loop {
        tokio::select! {
            f = caller.recv_frame() => { f.unwrap(); frames += 1; }
            m = caller.recv_control() => match m.unwrap() {
                Some(Control::Bye(b)) => { controls.push(Control::Bye(b)); break; }
                Some(other) => controls.push(other),
                None => break,
            }
        }
    }
    drop(caller);
    let report = listener.await.unwrap().unwrap();

    let Some(Control::Hello(h)) = controls.first() else {
        panic!("the listening end must send its Hello first: {controls:?}")
    };
    assert_eq!((h.fps, h.frame_width, h.frame_height), (30.0, 640, 480));
    assert!(
        matches!(controls.get(1), Some(Control::Calibration(_))),
        "{controls:?}"
    );
    let Some(Control::Bye(bye)) = controls.last() else {
        panic!()
    };
    assert_eq!(bye.frames_sent, N);
    assert!(frames >= N - 3);
    assert_eq!((report.end, report.frames_sent), (End::FramesDone, N));
    // The receiving half got the session and the caller's calibration.
    assert!(sessions_rx.try_recv().is_ok());
    assert_eq!(
        control_rx.try_recv().unwrap(),
        Control::Calibration(Calibration::generic())
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unknown_receiver_is_learned_into_the_known_hosts_file() {
    let identity = Identity::generate().unwrap();
    let acceptor = bind(&identity, 0);
    let addr = acceptor.local_addr().unwrap();
    let file = std::env::temp_dir().join(format!("facecast-send-known-hosts-{}", std::process::id()));
    let _ = std::fs::remove_file(&file);
    let mut opts = options(addr, &acceptor, 5);
    opts.trust = facecast_session::ServerTrust::KnownHosts(file.clone());
    let receiver = tokio::spawn(async move { receive_one(&acceptor, None).await });
    let report = daemon::run(opts, sim_capture(None).0, std::future::pending())
        .await
        .unwrap();
    assert_eq!(receiver.await.unwrap().bye().unwrap().frames_sent, 5);
    assert_eq!(report.frames_sent, 5);
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(
        text.contains(&format!("{addr} {}", identity.fingerprint())),
        "{text}"
    );
    let _ = std::fs::remove_file(&file);
}
