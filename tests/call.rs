//! `facecast call` as two users run it: a listening end and a calling end, two
//! processes on 127.0.0.1, each sending the simulated camera's performance and
//! rendering the other's.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};

fn frames_in(y4m: &Path) -> usize {
    let bytes = std::fs::read(y4m).unwrap_or_default();
    bytes.windows(6).filter(|w| w == b"FRAME\n").count()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .unwrap()
}

#[test]
fn two_ends_each_render_the_others_frames() {
    let dir = std::env::temp_dir().join(format!("facecast-call-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let exe = env!("CARGO_BIN_EXE_facecast");
    let end = |name: &str, cmd: &mut Command| {
        cmd.args(["--frames", "60", "--record"])
            .arg(dir.join(format!("{name}.y4m")))
            .arg("--stats")
            .arg(dir.join(format!("{name}.stats.json")))
            .arg("--report")
            .arg(dir.join(format!("{name}.report.json")));
    };
    let mut listen = Command::new(exe);
    listen
        .args(["call", "--listen", "127.0.0.1:0", "--state-dir"])
        .arg(dir.join("state"));
    end("listen", &mut listen);
    let mut listener = listen
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(listener.stdout.take().unwrap()).lines();
    let (mut addr, mut fp) = (None, None);
    for line in lines.by_ref() {
        let line = line.unwrap();
        if let Some(a) = line.strip_prefix("facecast call listening on ") {
            addr = Some(a.trim().to_string());
        }
        if let Some(f) = line.strip_prefix("fingerprint ") {
            fp = Some(f.trim().to_string());
            break;
        }
    }
    let (addr, fp) = (addr.expect("the bound address"), fp.expect("the fingerprint"));
    let mut connect = Command::new(exe);
    connect.args(["call", &addr, "--pin", &fp]);
    end("connect", &mut connect);
    let caller = connect.output().unwrap();
    let rest: Vec<String> = lines.map_while(Result::ok).collect();
    let listened = listener.wait_with_output().unwrap();
    assert!(
        caller.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&caller.stdout),
        String::from_utf8_lossy(&caller.stderr)
    );
    assert!(
        listened.status.success(),
        "{}\n{}",
        rest.join("\n"),
        String::from_utf8_lossy(&listened.stderr)
    );
    for name in ["listen", "connect"] {
        let frames = frames_in(&dir.join(format!("{name}.y4m")));
        assert!((55..=60).contains(&frames), "{name}: {frames} frames recorded");
        let stats = json(&dir.join(format!("{name}.stats.json")));
        let received = stats["frames_received"].as_u64().unwrap();
        assert!(received >= 55, "{name}: {stats}");
        assert_eq!(
            stats["frames_sent"].as_u64(),
            Some(60),
            "{name}: the peer's Bye: {stats}"
        );
        let report = json(&dir.join(format!("{name}.report.json")));
        assert_eq!(report["outgoing"]["frames_sent"].as_u64(), Some(60), "{report}");
        // One host, one wall clock: the offset is a fraction of the round trip.
        let offset = report["clock_offset_ms"].as_f64().unwrap();
        let delay = report["clock_delay_ms"].as_f64().unwrap();
        assert!(
            offset.abs() < 5.0 && (0.0..100.0).contains(&delay),
            "{name}: {report}"
        );
        let p50 = report["incoming"]["latency_ms_p50"].as_f64().unwrap();
        let p99 = report["incoming"]["latency_ms_p99"].as_f64().unwrap();
        assert!(p50 > -5.0 && p99 >= p50, "{name}: {report}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
