//! `facecast eval` as a user runs it: the whole pipeline on a shipped script, and bad
//! input.

use std::path::PathBuf;
use std::process::{Command, Output};

fn facecast(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_facecast"))
        .args(args)
        .output()
        .expect("the facecast binary runs")
}

fn script(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("sim/scripts")
        .join(name)
        .display()
        .to_string()
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("facecast-eval-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn num(v: &serde_json::Value, key: &str) -> f64 {
    let x = v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("`{key}` is not a number in {v}"));
    assert!(x.is_finite(), "`{key}` = {x}");
    x
}

#[test]
fn eval_of_the_expressions_script_reports_the_brief_keys_and_beats_the_baseline() {
    let report = temp("expressions.json");
    let expressions = script("expressions.toml");
    // The first 150 frames: calibration, a smile and a jaw opening.
    let out = facecast(&[
        "eval",
        "--script",
        &expressions,
        "--frames",
        "150",
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("| expressions | 150 |"), "{table}");
    assert!(table.contains("point_error_px_mean"), "{table}");

    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let point = num(&v, "point_error_px_mean");
    let ap = num(&v, "ap_error_iod_mean");
    assert!(point > 0.0 && point < 3.0, "point error {point} px");
    assert!(ap > 0.0 && ap < 0.05, "AP error {ap} iod");
    assert!(num(&v, "ap_error_true_points_iod_mean") < ap, "{v}");
    // What the receiver shows (its dead zone holds the resting points still) is
    // closer to the truth than each frame's own APs.
    let raw = num(&v["ap_before_concealment"], "ap_error_iod_mean");
    assert!(ap < 0.9 * raw, "shown {ap} vs before concealment {raw}");
    assert_eq!(v["avatar"], "male");
    for region in [
        "right_brow",
        "left_brow",
        "right_eye",
        "left_eye",
        "nose",
        "mouth",
    ] {
        let r = &v["per_region"][region];
        for k in ["tracked", "true_points", "baseline"] {
            num(r, k);
        }
    }

    let scripts = v["scripts"].as_array().unwrap();
    assert_eq!(scripts.len(), 1);
    let s = &scripts[0];
    assert_eq!(s["script"], "expressions");
    assert_eq!(s["frames"], 150);
    assert_eq!(num(s, "point_error_px_mean"), point);
    // Most face frames are scored, with most of their 22 points.
    let scored = num(s, "scored_frames");
    assert!(scored >= 0.9 * num(s, "truth_face_frames"), "{s}");
    assert!(num(s, "points") >= 18.0 * scored, "{s}");
    assert!(num(s, "p95_px") >= num(s, "point_error_px_mean"), "{s}");
    assert!(num(s, "invalid_fraction") <= 0.1, "{s}");
    // Expression moves the points: a tracker that ignored it (the neutral layout moved
    // by the true pose) would do worse.
    assert!(num(s, "expressive_frames") >= 30.0, "{s}");
    let (tracked, baseline) = (num(s, "expressive_px_mean"), num(s, "baseline_px_mean"));
    assert!(
        tracked * 1.5 < baseline,
        "tracker {tracked} px vs baseline {baseline} px"
    );
    let ap_t = &s["ap_tracked"];
    assert!(
        num(ap_t, "expressive_iod_mean") * 1.5 < num(ap_t, "expressive_baseline_iod_mean"),
        "{ap_t}"
    );
    for k in 0..3 {
        let e = s["pose_rms_deg"][k].as_f64().unwrap();
        assert!(e.is_finite() && e < 5.0, "pose rms {e}");
    }
    assert!(num(s, "eye_open_mae") < 0.1, "{s}");
    assert!(num(s, "gaze_rms_deg") < 5.0, "{s}");
    assert_eq!(s["false_faces"], 0);
    assert_eq!(s["epochs"], 1);
}

/// Issue 5's figures over every shipped script, pooled as `facecast eval` reports them,
/// in both geometries: the AP goals (true points ≤ 3 %, tracked ≤ 5 % of the IPD) and,
/// on the points the expression moves more than 5 % of the IPD from neutral, a neutral
/// avatar beaten threefold by both. (Over every point of an expressive frame, most of
/// which do not move, the tracked points beat it 1.8-fold: `docs/eval.md`.)
#[test]
fn eval_over_every_script_beats_the_neutral_avatar_threefold_where_the_expression_moves() {
    for geometry in [None, Some("--weak-perspective")] {
        let report = temp(&format!("all-{}.json", geometry.is_some()));
        let mut args = vec!["eval", "--report", report.to_str().unwrap()];
        args.extend(geometry);
        let out = facecast(&args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
        assert!(
            v["scripts"].as_array().unwrap().len() >= 10,
            "every shipped script"
        );
        assert!(
            num(&v, "ap_error_true_points_iod_mean") <= 0.03,
            "{geometry:?}: {v}"
        );
        assert!(num(&v, "ap_error_iod_mean") <= 0.05, "{geometry:?}: {v}");
        let e = &v["ap_expressive"];
        let baseline = num(e, "tracked_moved_baseline_iod_mean");
        assert!(baseline > 0.05, "the expressions move the points: {e}");
        let tracked = num(e, "tracked_moved_iod_mean");
        let truep = num(e, "true_points_moved_iod_mean");
        assert!(
            3.0 * tracked <= baseline,
            "{geometry:?}: tracked {tracked:.4} against the neutral avatar's {baseline:.4}"
        );
        assert!(
            3.0 * truep <= num(e, "true_points_moved_baseline_iod_mean"),
            "{geometry:?}: true points {truep:.4} against {baseline:.4}"
        );
    }
}

#[test]
fn a_missing_script_is_a_clear_error() {
    let out = facecast(&["eval", "--script", "no/such/script.toml", "--frames", "2"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no/such/script.toml"), "{err}");
    assert!(err.contains("--script"), "the message says what to do: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_malformed_script_is_a_clear_error() {
    let bad = temp("bad.toml");
    std::fs::write(&bad, "name = \"x\"\nduration_s = [oops\n").unwrap();
    let out = facecast(&["eval", "--script", bad.to_str().unwrap(), "--frames", "2"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.toml") && err.contains("not a performance script"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_dead_zone_out_of_range_is_a_clear_error() {
    let out = facecast(&["eval", "--dead-zone", "0.5", "--frames", "2"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("0.5") && err.contains("0 to 0.1"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_smoothing_cutoff_out_of_range_is_a_clear_error() {
    let out = facecast(&["eval", "--smooth", "45", "--frames", "2"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("45") && err.contains("0 to 30"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn an_unknown_avatar_is_an_error() {
    let out = facecast(&["eval", "--avatar", "mael", "--frames", "2"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("mael"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn bench_times_the_tracker() {
    let out = facecast(&["bench", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let s = num(&v, "track_frame_s");
    assert!(s > 0.0 && s < 1.0, "track_frame_s = {s}");
}
