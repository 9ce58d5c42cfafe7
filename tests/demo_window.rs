//! `facecast demo --window` under a virtual X server: the call runs, the window
//! presents pictures, and both end cleanly. `.ci/run` installs xvfb before the tests;
//! without it (or a display) the test says why it skipped.

use std::process::Command;

#[path = "../receiver/tests/support/xvfb.rs"]
mod xvfb;
use xvfb::Xvfb;

#[test]
fn the_demo_shows_the_call_in_a_window() {
    let Some(x) = Xvfb::start() else {
        println!("skipped: Xvfb is not installed (.ci/run installs xvfb)");
        return;
    };
    let dir = std::env::temp_dir().join(format!("facecast-demo-window-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_facecast"))
        .args(["demo", "--window", "--frames", "45", "--out"])
        .arg(&dir)
        .env("DISPLAY", x.display_var())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let line = err
        .lines()
        .find(|l| l.starts_with("window: "))
        .unwrap_or_else(|| panic!("{err}"));
    let presented: u64 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
    assert!(presented > 0, "{line}");
    assert!(
        line.contains("for 45 frames received") || line.contains("for 44 frames received"),
        "{line}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
