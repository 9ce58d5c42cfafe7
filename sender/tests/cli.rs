//! `facecast-sender simulate` end to end, through the built binary, and the `file:`
//! source reading what it wrote.

use std::path::PathBuf;
use std::process::Command;

use facecast_protocol::record::read_records;
use facecast_sender::source::{self, SourceSpec};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_facecast-sender"))
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("facecast-sender-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn scripts() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../sim/scripts")
}

#[test]
fn simulate_writes_y4m_and_truth_that_read_back() {
    let (video, truth) = (tmp("a.y4m"), tmp("a.jsonl"));
    let out = bin()
        .args(["simulate", "--frames", "12", "--out"])
        .arg(&video)
        .arg("--truth")
        .arg(&truth)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let bytes = std::fs::read(&video).unwrap();
    let header = b"YUV4MPEG2 W640 H480 F30:1 It A1:1 Cmono\n";
    assert!(bytes.starts_with(header));
    assert_eq!(bytes.len(), header.len() + 12 * (6 + 640 * 480));
    let recs = read_records(std::io::BufReader::new(std::fs::File::open(&truth).unwrap())).unwrap();
    assert_eq!(recs.len(), 12);
    assert!(
        recs.iter()
            .all(|r| r.face && r.extra.contains_key("points3d_front"))
    );
    assert!((recs[1].t_ms - 50.0).abs() < 1e-6);

    // The file source reads the same frames the sim source yields.
    let spec: SourceSpec = format!("file:{}", video.display()).parse().unwrap();
    let mut src = source::open(&spec).unwrap();
    assert_eq!(src.size(), (640, 480));
    assert_eq!(src.fps(), 30.0);
    let mut sim = source::open(&SourceSpec::Sim(None)).unwrap();
    for n in 0..12u64 {
        let a = src.next_frame().unwrap().unwrap();
        let b = sim.next_frame().unwrap().unwrap();
        assert_eq!(a.data, b.data);
        // The sim source stamps each frame with its odd field's instant.
        assert_eq!(b.capture_time_us, ((n as f64 + 0.5) / 30.0 * 1e6).round() as u64);
        assert_eq!(a.capture_time_us, (n as f64 / 30.0 * 1e6).round() as u64);
    }
    assert!(src.next_frame().unwrap().is_none());

    // The same seed gives the same bytes; another seed does not.
    let video2 = tmp("b.y4m");
    let run = |seed: &str| {
        let st = bin()
            .args([
                "simulate", "--frames", "3", "--seed", seed, "--layout", "c420", "--out",
            ])
            .arg(&video2)
            .arg("--truth")
            .arg(tmp("b.jsonl"))
            .status()
            .unwrap();
        assert!(st.success());
        std::fs::read(&video2).unwrap()
    };
    let a = run("4");
    assert!(a.starts_with(b"YUV4MPEG2 W640 H480 F30:1 It A1:1 C420jpeg\n"));
    assert_eq!(a, run("4"));
    assert_ne!(a, run("5"));
}

#[test]
fn simulate_runs_a_script() {
    let (video, truth) = (tmp("g.y4m"), tmp("g.jsonl"));
    let st = bin()
        .args(["simulate", "--script"])
        .arg(scripts().join("glasses.toml"))
        .args(["--frames", "2", "--out"])
        .arg(&video)
        .arg("--truth")
        .arg(&truth)
        .status()
        .unwrap();
    assert!(st.success());
    assert_eq!(std::fs::read_to_string(&truth).unwrap().lines().count(), 2);
}

#[test]
fn bad_input_is_a_clear_error_not_a_panic() {
    let bad_script = tmp("bad.toml");
    std::fs::write(&bad_script, "duration_s = 2.0\n[[key]]\nt = 0.0\nyawn = 1.0\n").unwrap();
    let (v, t) = (tmp("x.y4m"), tmp("x.jsonl"));
    let (v, t) = (v.to_str().unwrap(), t.to_str().unwrap());
    for (args, needle) in [
        (
            vec![
                "simulate",
                "--script",
                "/nonexistent/x.toml",
                "--out",
                v,
                "--truth",
                t,
            ],
            "x.toml",
        ),
        (
            vec![
                "simulate",
                "--script",
                bad_script.to_str().unwrap(),
                "--out",
                v,
                "--truth",
                t,
            ],
            "yawn",
        ),
        (
            vec![
                "simulate",
                "--frames",
                "1",
                "--out",
                "/nonexistent/dir/v.y4m",
                "--truth",
                t,
            ],
            "writable",
        ),
        (
            vec!["simulate", "--frames", "lots", "--out", v, "--truth", t],
            "lots",
        ),
    ] {
        let out = bin().args(&args).output().unwrap();
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(needle) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
    // A truncated video is an error when read.
    let (video, truth) = (tmp("t.y4m"), tmp("t.jsonl"));
    assert!(
        bin()
            .args(["simulate", "--frames", "2", "--out"])
            .arg(&video)
            .arg("--truth")
            .arg(&truth)
            .status()
            .unwrap()
            .success()
    );
    let bytes = std::fs::read(&video).unwrap();
    std::fs::write(&video, &bytes[..bytes.len() - 1000]).unwrap();
    let mut src = source::open(&format!("file:{}", video.display()).parse().unwrap()).unwrap();
    assert!(src.next_frame().unwrap().is_some());
    let e = src.next_frame().unwrap_err().to_string();
    assert!(e.contains("truncated"), "{e}");
    // Garbage is refused at open.
    std::fs::write(&video, b"GIF89a....").unwrap();
    let e = source::open(&format!("file:{}", video.display()).parse().unwrap())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("not a Y4M"), "{e}");
}
