//! The `facecast` binary as a user runs it.

use std::process::Command;

fn facecast() -> Command {
    Command::new(env!("CARGO_BIN_EXE_facecast"))
}

#[test]
fn bench_json_has_the_brief_keys() {
    let out = facecast().args(["bench", "--json"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "simulate_frame_s",
        "track_frame_s",
        "encode_s",
        "decode_s",
        "animate_frame_s",
        "render_frame_s",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    for key in [
        "simulate_frame_s",
        "track_frame_s",
        "encode_s",
        "decode_s",
        "animate_frame_s",
        "render_frame_s",
    ] {
        let s = v[key].as_f64().unwrap_or_else(|| panic!("{key} is not a number"));
        assert!(s > 0.0 && s < 1.0, "{key} = {s}");
    }
    assert!(v["machine"]["cores"].as_u64().unwrap() >= 1);
}

#[test]
fn unknown_command_is_an_error_not_a_panic() {
    let out = facecast().arg("frobnicate").output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("frobnicate"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}
