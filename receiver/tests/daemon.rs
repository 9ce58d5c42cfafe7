//! The `facecast-receiver` binary end to end: `listen` over real QUIC on 127.0.0.1
//! (fingerprint printed and pinned, a second caller refused as busy, Hello,
//! Calibration, frames, Bye, SIGTERM, the stats file and the recording checked), and
//! `render` of the same recorded packet file, offline.
//!
//! The packet file is made here from the simulated camera's truth through
//! `protocol::encode`, as `facecast-sender track --packets` would write it from a
//! perfect tracker, with its calibration file.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use facecast_protocol::calibration_file::write_calibrations;
use facecast_protocol::control::{Bye, Control, Hello, RefuseReason};
use facecast_protocol::y4m::Y4mReader;
use facecast_protocol::{Calibration, GrayFrame, PACKET_LEN, encode};
use facecast_receiver::eval::{calibration_from_truth, params_from_truth};
use facecast_session::{Error, Fingerprint, ServerTrust, connect};
use facecast_sim::script::Script;
use facecast_sim::simulator::Simulator;

#[path = "support/xvfb.rs"]
mod xvfb;
use xvfb::Xvfb;

const FRAMES: u64 = 45;
const BIN: &str = env!("CARGO_BIN_EXE_facecast-receiver");

fn temp_dir(tag: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    let d = std::env::temp_dir().join(format!("facecast-{tag}-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The default performance's first frames as packets, with their calibration.
fn recorded() -> (Vec<[u8; PACKET_LEN]>, Calibration, Vec<u64>) {
    let mut sim = Simulator::new(Script::default_performance()).unwrap();
    let cam = *sim.camera();
    let mut frame = GrayFrame::new(cam.width, cam.height);
    let truth: Vec<_> = (0..FRAMES).map(|k| sim.render_into(k, &mut frame)).collect();
    let first = truth.iter().find(|r| r.face).expect("a face in the performance");
    let calib = calibration_from_truth(first, 1).unwrap();
    let params = params_from_truth(&truth, &calib).unwrap();
    let times = params.iter().map(|p| p.capture_time_us).collect();
    (params.iter().map(|p| encode(p, &calib)).collect(), calib, times)
}

fn write_recording(dir: &Path) -> (PathBuf, PathBuf, usize) {
    let (packets, calib, _) = recorded();
    let p = dir.join("frames.bin");
    std::fs::write(&p, packets.concat()).unwrap();
    let c = dir.join("calib.json");
    write_calibrations(std::fs::File::create(&c).unwrap(), &[calib]).unwrap();
    (p, c, packets.len())
}

fn y4m_frames(path: &Path) -> (usize, usize, Vec<GrayFrame>) {
    let bytes = std::fs::read(path).unwrap();
    let mut r = Y4mReader::new(&bytes[..]).unwrap();
    let (w, h) = (r.header().width, r.header().height);
    let mut frames = Vec::new();
    while let Some(f) = r.next_frame().unwrap() {
        frames.push(f);
    }
    (w, h, frames)
}

/// A picture shows something: its luma spreads.
fn spread(f: &GrayFrame) -> f64 {
    let n = f.data.len() as f64;
    let mean = f.data.iter().map(|&v| v as f64).sum::<f64>() / n;
    (f.data.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n).sqrt()
}

struct Daemon {
    child: Child,
    lines: mpsc::Receiver<String>,
}

impl Daemon {
    fn line_with(&self, what: &str) -> String {
        let deadline = Instant::now() + Duration::from_secs(60);
        while Instant::now() < deadline {
            if let Ok(l) = self.lines.recv_timeout(Duration::from_millis(200)) {
                if l.contains(what) {
                    return l;
                }
            }
        }
        panic!("the daemon never printed `{what}`");
    }

    fn stop(mut self) -> std::process::ExitStatus {
        let st = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status()
            .unwrap();
        assert!(st.success());
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                return s;
            }
            assert!(Instant::now() < deadline, "the daemon did not stop on SIGTERM");
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

fn spawn_listen(dir: &Path, extra: &[&str]) -> Daemon {
    let mut child = Command::new(BIN)
        .args([
            "listen",
            "--bind",
            "127.0.0.1:0",
            "--headless",
            "--size",
            "128x96",
        ])
        .arg("--state-dir")
        .arg(dir.join("state"))
        .args(extra)
        .env("XDG_RUNTIME_DIR", dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let out = child.stdout.take().unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for l in BufReader::new(out).lines() {
            let Ok(l) = l else { break };
            if tx.send(l).is_err() {
                break;
            }
        }
    });
    Daemon { child, lines: rx }
}

#[test]
fn listen_takes_one_call_over_quic_records_it_and_writes_the_stats() {
    let dir = temp_dir("listen");
    let (packets, calib, times) = recorded();
    let record = dir.join("call.y4m");
    let stats_path = dir.join("stats.json");
    let daemon = spawn_listen(
        &dir,
        &[
            "--record",
            record.to_str().unwrap(),
            "--stats",
            stats_path.to_str().unwrap(),
        ],
    );
    let addr: std::net::SocketAddr = daemon
        .line_with("listening on")
        .rsplit(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let fp_line = daemon.line_with("fingerprint");
    let fp = Fingerprint::parse(fp_line.rsplit(' ').next().unwrap()).unwrap();

    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        let mut hello = Hello::new(30.0, 640, 480);
        hello.avatar = Some("male".into());
        let s = connect(addr, ServerTrust::Pin(fp), hello)
            .await
            .expect("the pinned call");
        assert_eq!(s.welcome().avatar, "male");
        let t0 = Instant::now();
        for (k, p) in packets.iter().enumerate() {
            let at = t0 + Duration::from_micros(times[k] - times[0]);
            tokio::time::sleep_until(at.into()).await;
            s.send_frame(p).unwrap();
            if k == 2 {
                // The first frames overtake their calibration: held, then rendered.
                s.send_control(&Control::Calibration(calib.clone()))
                    .await
                    .unwrap();
            }
            if k == 10 {
                // A second caller while the first is live is refused, and says why.
                let second = connect(addr, ServerTrust::Pin(fp), Hello::new(30.0, 640, 480)).await;
                assert!(
                    matches!(second, Err(Error::Refused(RefuseReason::Busy))),
                    "{:?}",
                    second.err()
                );
            }
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
        s.send_control(&Control::Bye(Bye {
            reason: "test over".into(),
            frames_sent: packets.len() as u64,
        }))
        .await
        .unwrap();
        // The receiver closes after the Bye; wait for it.
        let _ = tokio::time::timeout(Duration::from_secs(10), s.closed()).await;
    });
    let deadline = Instant::now() + Duration::from_secs(60);
    while !stats_path.exists() {
        assert!(Instant::now() < deadline, "no stats file after the Bye");
        std::thread::sleep(Duration::from_millis(100));
    }
    let status = daemon.stop();
    assert!(status.success(), "{status}");

    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats_path).unwrap()).unwrap();
    let n = |k: &str| stats[k].as_f64().unwrap_or_else(|| panic!("{k} in {stats}"));
    assert_eq!(n("frames_sent"), FRAMES as f64);
    let received = n("frames_received");
    assert!(received >= FRAMES as f64 - 3.0, "{stats}");
    assert!(received + n("frames_lost") <= FRAMES as f64, "{stats}");
    assert!(n("frames_concealed") >= n("frames_lost"));
    // 30 fps of 64-byte frames is 15.36 kbit/s while they flow; the call is longer.
    let payload = n("payload_kbps_up");
    assert!(payload > 3.0 && payload <= 15.4, "{stats}");
    assert!(n("wire_kbps_up") > payload, "{stats}");
    assert!(n("wire_kbps_down") > 0.0, "{stats}");
    let (p50, p99) = (n("latency_ms_p50"), n("latency_ms_p99"));
    assert!((0.0..1000.0).contains(&p50) && p99 >= p50, "{stats}");
    // Separate processes, unknown clocks: estimated from the fastest frame, and the
    // rendered picture comes after the arrival.
    assert_eq!(stats["latency_clock"], "estimated", "{stats}");
    assert!(p50 > n("arrival_latency_ms_p50"), "{stats}");
    assert_eq!(stats["avatar"], "male");

    // One recorded picture per frame received, of the size asked, showing the avatar,
    // and moving (the performance talks).
    let (w, h, frames) = y4m_frames(&record);
    assert_eq!((w, h), (128, 96));
    assert_eq!(frames.len() as f64, received, "{stats}");
    assert_eq!(n("frames_recorded"), received);
    assert!(frames.iter().all(|f| spread(f) > 10.0));
    let (a, b) = (&frames[0], &frames[frames.len() - 1]);
    let changed = a
        .data
        .iter()
        .zip(&b.data)
        .filter(|(x, y)| x.abs_diff(**y) > 8)
        .count();
    assert!(changed > 20, "{changed} pixels changed over the call");
}

#[test]
fn render_turns_a_packet_file_into_pngs_or_a_y4m() {
    let dir = temp_dir("render");
    let (packets, calib, count) = write_recording(&dir);
    let pngs = dir.join("pngs");
    let out = Command::new(BIN)
        .args(["render", "--avatar", "female", "--size", "96x72"])
        .arg("--packets")
        .arg(&packets)
        .arg("--calibration")
        .arg(&calib)
        .arg("--out")
        .arg(&pngs)
        .env("XDG_RUNTIME_DIR", &dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mut names: Vec<_> = std::fs::read_dir(&pngs)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names.len(), count);
    assert_eq!(names[0], "frame_00000.png");
    let img = facecast_receiver::render::RgbaImage::read_png(&pngs.join(&names[count - 1])).unwrap();
    assert_eq!((img.width, img.height), (96, 72));

    let y4m = dir.join("out.y4m");
    let out = Command::new(BIN)
        .args(["render", "--avatar", "male", "--size", "64x48", "--fps", "30"])
        .arg("--packets")
        .arg(&packets)
        .arg("--calibration")
        .arg(&calib)
        .arg("--out")
        .arg(&y4m)
        .env("XDG_RUNTIME_DIR", &dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (w, h, frames) = y4m_frames(&y4m);
    assert_eq!((w, h, frames.len()), (64, 48, count));
    assert!(frames.iter().all(|f| spread(f) > 5.0));
}

#[test]
fn bad_input_is_a_clear_error_not_a_panic() {
    let dir = temp_dir("bad");
    let (packets, calib, _) = write_recording(&dir);
    let run = |args: &[&std::ffi::OsStr]| {
        let out = Command::new(BIN)
            .args(args)
            .env("XDG_RUNTIME_DIR", &dir)
            // No screen: `--window` must say so, not hang or panic.
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY")
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let missing = dir.join("missing.bin");
    let garbage = dir.join("garbage.json");
    std::fs::write(&garbage, "{not json\n").unwrap();
    let o = dir.join("o");
    let cases: Vec<(Vec<&std::ffi::OsStr>, &str)> = vec![
        (
            vec![
                "render".as_ref(),
                "--packets".as_ref(),
                missing.as_os_str(),
                "--calibration".as_ref(),
                calib.as_os_str(),
                "--out".as_ref(),
                o.as_os_str(),
            ],
            "reading the packet file",
        ),
        (
            vec![
                "render".as_ref(),
                "--packets".as_ref(),
                packets.as_os_str(),
                "--calibration".as_ref(),
                garbage.as_os_str(),
                "--out".as_ref(),
                o.as_os_str(),
            ],
            "not a calibration",
        ),
        (
            vec![
                "render".as_ref(),
                "--packets".as_ref(),
                packets.as_os_str(),
                "--calibration".as_ref(),
                calib.as_os_str(),
                "--avatar".as_ref(),
                "robot".as_ref(),
                "--out".as_ref(),
                o.as_os_str(),
            ],
            "no built-in avatar",
        ),
        (
            vec![
                "listen".as_ref(),
                "--bind".as_ref(),
                "127.0.0.1:0".as_ref(),
                "--window".as_ref(),
            ],
            "is DISPLAY set?",
        ),
    ];
    for (args, says) in cases {
        let (code, err) = run(&args);
        assert_eq!(code, Some(1), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn sigterm_during_a_call_says_bye_to_the_caller_and_writes_the_stats() {
    let dir = temp_dir("sigterm");
    let (packets, calib, _) = recorded();
    let stats_path = dir.join("stats.json");
    let daemon = spawn_listen(
        &dir,
        &["--stats", stats_path.to_str().unwrap(), "--avatar", "female"],
    );
    let addr: std::net::SocketAddr = daemon
        .line_with("listening on")
        .rsplit(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let fp = Fingerprint::parse(daemon.line_with("fingerprint").rsplit(' ').next().unwrap()).unwrap();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .unwrap();
    let s = rt.block_on(async {
        let mut hello = Hello::new(30.0, 640, 480);
        hello.avatar = Some("male".into()); // overridden by --avatar
        let s = connect(addr, ServerTrust::Pin(fp), hello).await.unwrap();
        assert_eq!(s.welcome().avatar, "female");
        s.send_control(&Control::Calibration(calib)).await.unwrap();
        for p in &packets[..15] {
            s.send_frame(p).unwrap();
            tokio::time::sleep(Duration::from_millis(33)).await;
        }
        tokio::time::sleep(Duration::from_millis(300)).await;
        s
    });
    // Listen for the receiver's Bye while it is stopped, as a sender does.
    let told = rt.spawn(async move {
        let got = loop {
            match tokio::time::timeout(Duration::from_secs(30), s.recv_control()).await {
                Ok(Ok(Some(Control::Bye(b)))) => break Some(b.reason),
                Ok(Ok(Some(_))) => continue,
                _ => break None,
            }
        };
        s.close("bye");
        got
    });
    let status = daemon.stop();
    assert!(status.success(), "{status}");
    let told = rt.block_on(told).unwrap();
    assert!(
        told.as_deref().is_some_and(|r| r.contains("stopping")),
        "{told:?}"
    );
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats_path).unwrap()).unwrap();
    assert!(stats["frames_sent"].is_null(), "{stats}");
    let received = stats["frames_received"].as_u64().unwrap();
    assert!((12..=15).contains(&received), "{stats}");
    assert_eq!(stats["avatar"], "female");
}

/// `listen --window --once` under its own Xvfb: a call's frames reach the window, which
/// presents them, and the daemon ending closes it; skipped without Xvfb.
#[test]
fn listen_window_shows_a_call_and_closes_when_the_daemon_ends() {
    let Some(xvfb) = Xvfb::start() else {
        println!("skipped: Xvfb is not installed (.ci/window installs xvfb)");
        return;
    };
    let dir = temp_dir("window");
    let (packets, calib, times) = recorded();
    let mut child = Command::new(BIN)
        .args([
            "listen",
            "--bind",
            "127.0.0.1:0",
            "--window",
            "--once",
            "--size",
            "160x120",
        ])
        .arg("--state-dir")
        .arg(dir.join("state"))
        .env("XDG_RUNTIME_DIR", &dir)
        .env("DISPLAY", xvfb.display_var())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap())
        .lines()
        .map(|l| l.unwrap());
    let addr: std::net::SocketAddr = lines
        .find(|l| l.contains("listening on"))
        .unwrap()
        .rsplit(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let fp = lines.find(|l| l.contains("fingerprint")).unwrap();
    let fp = Fingerprint::parse(fp.rsplit(' ').next().unwrap()).unwrap();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        let s = connect(addr, ServerTrust::Pin(fp), Hello::new(30.0, 640, 480))
            .await
            .unwrap();
        s.send_control(&Control::Calibration(calib.clone()))
            .await
            .unwrap();
        let t0 = Instant::now();
        for (k, p) in packets.iter().enumerate() {
            tokio::time::sleep_until((t0 + Duration::from_micros(times[k] - times[0])).into()).await;
            s.send_frame(p).unwrap();
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
        let bye = Bye {
            reason: "test over".into(),
            frames_sent: packets.len() as u64,
        };
        s.send_control(&Control::Bye(bye)).await.unwrap();
        let _ = tokio::time::timeout(Duration::from_secs(10), s.closed()).await;
    });
    let out = child.wait_with_output().unwrap();
    drop(xvfb);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let report = err.lines().find(|l| l.starts_with("window: ")).expect(&err);
    println!("{report}");
    let num = |after: &str| -> u64 {
        let (_, rest) = report.split_once(after).unwrap();
        rest.split_whitespace().next().unwrap().parse().unwrap()
    };
    // "window: N pictures presented in … for M frames received, on …"
    let (presented, frames) = (num("window: "), num(" for "));
    assert!((FRAMES - 3..=FRAMES).contains(&frames), "{report}");
    assert!(presented > 0, "{report}");
}
