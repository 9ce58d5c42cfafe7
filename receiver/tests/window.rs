//! The window layer (`listen --window`) on a real X server: frames fed at 30 fps for a
//! second are presented (vsync-paced, interpolated) and the loop ends when told to stop.
//!
//! Runs under its own Xvfb when `Xvfb` is installed (`.ci/window` installs it), else on
//! `DISPLAY` when one is set, else it is skipped with the reason printed.

use std::time::Duration;

use facecast_receiver::Animator;
use facecast_receiver::render::load_avatar;
use facecast_receiver::render::showcase::{Look, source, state};
use facecast_receiver::render::window::{Display, Shown};

#[path = "support/xvfb.rs"]
mod xvfb;
use xvfb::Xvfb;

/// Start Xvfb and point `DISPLAY` at it; `None` when Xvfb is not installed.
fn start_xvfb() -> Option<Xvfb> {
    let x = Xvfb::start()?;
    // SAFETY: this is the only test in this binary and it sets DISPLAY before any
    // thread of its own (or winit's) reads the environment.
    unsafe { std::env::set_var("DISPLAY", x.display_var()) };
    Some(x)
}

#[test]
fn a_window_presents_fed_frames_and_stops_when_asked() {
    let xvfb = start_xvfb();
    if xvfb.is_none() && std::env::var_os("DISPLAY").is_none() {
        println!("skipped: Xvfb is not installed and DISPLAY is not set (.ci/window installs xvfb)");
        return;
    }
    let display = Display::new(true).expect("an X display");
    let tx = display.sender();
    let loaded = load_avatar("male").unwrap();
    let mut anim = Animator::new(loaded.avatar.clone(), &source(&loaded.head));
    let frames: Vec<Vec<_>> = (0..30)
        .map(|k| {
            anim.animate(&state(&loaded.head, Look::ALL[(k / 6) % 5]))
                .posed
                .to_vec()
        })
        .collect();
    let feeder = std::thread::spawn(move || {
        assert!(tx.send(Shown::Avatar(loaded.mesh.clone(), loaded.framing)));
        for f in frames {
            assert!(tx.send(Shown::Frame(f)));
            std::thread::sleep(Duration::from_millis(33));
        }
        assert!(tx.send(Shown::Stop));
    });
    let report = display
        .run("facecast window test", (320, 240), || {
            panic!("nobody closed the window; it must stop on Shown::Stop")
        })
        .expect("the window runs");
    feeder.join().unwrap();
    println!(
        "window: {} pictures presented in {:.2} s ({:.1} fps) for {} frames, on {}",
        report.presented,
        report.seconds,
        report.presented as f64 / report.seconds.max(1e-9),
        report.frames,
        report.adapter
    );
    assert_eq!(report.frames, 30);
    assert!(report.presented > 0, "{report:?}");
    drop(xvfb);
}
