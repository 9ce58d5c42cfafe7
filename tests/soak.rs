//! `facecast soak`: a loopback call with memory and CPU sampled every second. A short
//! one runs here; the 10-minute one is ignored by default (see its reason).
//!
//! Its own test binary: the receiver publishes its counters into one slot per process.

use std::time::Duration;

use facecast::soak::{SoakOptions, SoakReport, run_soak};

fn soak(seconds: u64, tag: &str) -> SoakReport {
    let out = std::env::temp_dir().join(format!("facecast-soak-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let duration = Duration::from_secs(seconds);
    let r = run_soak(&SoakOptions {
        duration,
        fps: 30.0,
        out: out.clone(),
        plot: None,
        warmup: (duration / 4).min(Duration::from_secs(60)),
        progress: false,
    })
    .unwrap();
    let csv = std::fs::read_to_string(out.join("samples.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        r.samples.len() + 1,
        "a header and a line per sample"
    );
    let png = std::fs::read(&r.plot).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("soak.json")).unwrap()).unwrap();
    assert_eq!(json["frames_sent"].as_u64(), Some(r.frames_sent));
    let _ = std::fs::remove_dir_all(&out);
    r
}

/// Every frame accounted for, the counters sampled as the call went, memory flat
/// after the warm-up.
fn check(r: &SoakReport, seconds: u64, max_growth_mib_per_min: f64) {
    let frames = seconds * 30;
    assert_eq!(r.frames_sent, frames, "{r}");
    assert_eq!(r.call.frames_sent, Some(frames), "{r}");
    assert_eq!(r.call.frames_received + r.call.frames_lost, frames, "{r}");
    // Loopback injects no loss; a frame or two may go under heavy load.
    assert!(r.call.frames_lost <= frames / 100, "{r}");
    assert!(r.call.frames_concealed >= r.call.frames_lost, "{r}");
    assert!(r.samples.len() as u64 >= seconds - 1, "{r}");
    for w in r.samples.windows(2) {
        assert!(w[1].t_s > w[0].t_s && w[1].cpu_s >= w[0].cpu_s, "{w:?}");
        assert!(w[1].frames_captured >= w[0].frames_captured, "{w:?}");
        assert!(w[1].frames_received >= w[0].frames_received, "{w:?}");
    }
    let last = r.samples.last().unwrap();
    assert!(last.frames_captured >= frames * 3 / 4, "{last:?}");
    assert!(r.cpu_mean_pct > 0.0, "{r}");
    assert!(r.rss_end_mib < r.rss_warm_mib + 64.0, "{r}");
    assert!(r.rss_growth_mib_per_min.abs() < max_growth_mib_per_min, "{r}");
}

#[test]
fn a_short_soak_accounts_for_every_frame_and_does_not_grow() {
    let r = soak(10, "short");
    // Ten seconds say little about a slow leak, but a per-frame allocation kept (a
    // frame's worth of vertices is 36 KiB, 30 a second) would show as over 60 MiB/min.
    check(&r, 10, 30.0);
}

#[test]
#[ignore = "a 10-minute call: cargo test --release --test soak -- --ignored (or `cargo run --release -- soak --minutes 10`)"]
fn a_ten_minute_soak_holds_its_memory() {
    let r = soak(600, "long");
    eprintln!("{r}");
    check(&r, 600, 1.0);
}
