//! `facecast demo` as a user runs it: a short call over real QUIC on 127.0.0.1, the
//! real sender and receiver, rendered on the software adapter.

use std::process::Command;

#[test]
fn a_short_demo_reports_the_call_and_writes_its_pictures() {
    let dir = std::env::temp_dir().join(format!("facecast-demo-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let report = dir.join("report.json");
    let out = Command::new(env!("CARGO_BIN_EXE_facecast"))
        .args(["demo", "--frames", "90", "--out"])
        .arg(&dir)
        .arg("--report")
        .arg(&report)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("kbit/s"), "{stdout}");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let n = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k} missing: {v}"));
    assert_eq!(n("frames_sent"), 90.0);
    // Every frame sent is accounted for, and on loopback nearly all arrive.
    assert_eq!(n("frames_received") + n("frames_lost"), n("frames_sent"));
    assert!(n("frames_received") >= 85.0, "{v}");
    // 64 bytes at 30 fps is 15.36 kbit/s while frames flow; a sender that falls behind
    // its pacing on a loaded machine skips frames and sends less (14.0 seen with five
    // builds beside it). Half or double the rate would still fail.
    assert!((12.0..=15.5).contains(&n("payload_kbps_up")), "{v}");
    assert!(n("wire_kbps_up") > n("payload_kbps_up"), "{v}");
    // Capture to rendered picture on the one clock sender and receiver share: no
    // earlier than the datagram's arrival, which is no earlier than the capture.
    assert_eq!(v["latency_clock"], "one clock", "{v}");
    // The simulated camera is announced, so the receiver inverts its pinhole.
    assert_eq!(v["sender_focal_px"], 1050.0, "{v}");
    assert!(n("arrival_latency_ms_p50") > 0.0, "{v}");
    assert!(n("latency_ms_p50") > n("arrival_latency_ms_p50"), "{v}");
    assert!(n("latency_ms_p99") >= n("latency_ms_p50"), "{v}");
    // The tracker found the face and its error is a few pixels, not the frame size.
    let err = n("point_error_px_mean");
    assert!(err > 0.0 && err < 10.0, "point error {err}");
    assert!(
        n("ap_error_iod_mean") > 0.0 && n("ap_error_iod_mean") < 0.2,
        "{v}"
    );
    // One avatar picture per frame received, and the contact sheet.
    let y4m = std::fs::read(dir.join("avatar.y4m")).unwrap();
    let frames = y4m.windows(6).filter(|w| w == b"FRAME\n").count();
    assert_eq!(frames as f64, n("frames_received"));
    let png = std::fs::read(dir.join("contact_sheet.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_frame_rate_is_a_clear_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_facecast"))
        .args(["demo", "--fps", "0", "--out"])
        .arg(std::env::temp_dir().join("facecast-demo-bad-fps"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--fps") && !err.contains("panicked"), "{err}");
}

#[test]
fn at_20_percent_loss_every_frame_is_accounted_for_and_the_shown_error_is_scored() {
    let dir = std::env::temp_dir().join(format!("facecast-demo-loss-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let report = dir.join("report.json");
    let out = Command::new(env!("CARGO_BIN_EXE_facecast"))
        .args(["demo", "--frames", "90", "--loss", "0.2", "--seed", "3", "--out"])
        .arg(&dir)
        .arg("--report")
        .arg(&report)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let n = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k} missing: {v}"));
    assert_eq!(n("frames_sent"), 90.0);
    // Exact: every frame sent was shown from its packet or counted lost.
    assert_eq!(n("frames_received") + n("frames_lost"), 90.0, "{v}");
    assert!(n("frames_concealed") >= n("frames_lost"), "{v}");
    // The relay really dropped about a fifth of the datagrams each way (seeded).
    let dropped = v["relay"]["up"]["dropped"].as_f64().unwrap();
    let through = v["relay"]["up"]["received"].as_f64().unwrap();
    assert!((0.08..0.35).contains(&(dropped / through)), "{v}");
    assert!(v["relay"]["down"]["dropped"].as_f64().unwrap() > 0.0, "{v}");
    assert!((5.0..40.0).contains(&n("frames_lost")), "{v}");
    // quinn sent every frame it was handed: loss is the link's, not congestion control's.
    assert_eq!(
        v["quic"]["datagram_frames_sent"], v["quic"]["frames_handed"],
        "{v}"
    );
    // What the avatar showed, lost frames included, is scored against the truth: a few
    // per cent of the inter-pupil distance, not a broken avatar.
    let shown = n("shown_ap_error_iod_mean");
    assert!(shown > 0.0 && shown < 0.2, "{v}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_loss_rate_is_a_clear_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_facecast"))
        .args(["demo", "--loss", "1.5", "--out"])
        .arg(std::env::temp_dir().join("facecast-demo-bad-loss"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--loss") && !err.contains("panicked"), "{err}");
}
