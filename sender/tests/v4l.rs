//! The camera source's device paths that run for real on a machine without a camera:
//! `facecast-sender devices`, a missing device, and nodes that are not cameras. With the
//! `v4l` feature off, the same calls must say how to build camera support.

use std::path::Path;
use std::process::Command;

use facecast_sender::source::{self, SourceError, SourceSpec};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_facecast-sender"))
}

fn open_err(spec: &str) -> SourceError {
    source::open(&spec.parse::<SourceSpec>().unwrap()).err().unwrap()
}

#[test]
fn devices_lists_what_the_machine_has() {
    let out = bin().arg("devices").output().unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    if cfg!(feature = "v4l") {
        assert!(out.status.success(), "{stderr}");
        let nodes = facecast_sender::source::v4l::video_nodes(Path::new("/dev")).unwrap();
        if nodes.is_empty() {
            assert!(
                stdout.starts_with("no cameras found: no /dev/video* device exists."),
                "{stdout}"
            );
        } else {
            for n in nodes {
                assert!(stdout.contains(&format!("{}: ", n.display())), "{stdout}");
            }
        }
    } else {
        assert!(!out.status.success());
        assert!(stdout.is_empty());
        assert!(stderr.contains("this build lacks camera support"), "{stderr}");
        assert!(
            stderr.contains("cargo build --release --features facecast-sender/v4l"),
            "{stderr}"
        );
    }
}

#[test]
fn a_missing_device_names_the_listing_command() {
    let e = open_err("v4l:/dev/video-facecast-missing");
    if cfg!(feature = "v4l") {
        assert!(matches!(e, SourceError::Camera(_)), "{e:?}");
        assert_eq!(
            e.to_string(),
            "no such device: /dev/video-facecast-missing; list cameras with `facecast-sender devices`"
        );
    } else {
        assert!(matches!(e, SourceError::V4lNotBuilt(_)), "{e:?}");
        assert!(e.to_string().contains("this build has no camera support"), "{e}");
    }
}

#[test]
fn nodes_that_are_not_cameras_are_refused() {
    let file = std::env::temp_dir().join(format!("facecast-not-a-camera-{}", std::process::id()));
    std::fs::write(&file, [0u8; 64]).unwrap();
    for path in [Path::new("/dev/null"), file.as_path()] {
        let e = open_err(&format!("v4l:{}", path.display()));
        let text = e.to_string();
        if cfg!(feature = "v4l") {
            assert!(
                text.starts_with(&format!("{}: not a V4L2 camera (", path.display())),
                "{text}"
            );
            assert!(
                text.ends_with("list cameras with `facecast-sender devices`"),
                "{text}"
            );
        } else {
            assert!(matches!(e, SourceError::V4lNotBuilt(_)), "{e:?}");
        }
    }
    std::fs::remove_file(&file).unwrap();
}

/// The listing opens each node for real: nodes that are not cameras are listed with why.
#[cfg(feature = "v4l")]
#[test]
fn the_listing_says_why_a_node_cannot_be_used() {
    use facecast_sender::source::v4l::{V4lError, list_devices_in, render_listing};
    let dir = std::env::temp_dir().join(format!("facecast-fake-dev-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("video3"), b"not a camera").unwrap();
    std::os::unix::fs::symlink("/dev/null", dir.join("video1")).unwrap();
    std::fs::write(dir.join("vbi0"), b"").unwrap();
    let entries = list_devices_in(&dir);
    assert_eq!(entries.len(), 2);
    assert_eq!(entries[0].0, dir.join("video1"));
    assert_eq!(entries[1].0, dir.join("video3"));
    for (_, e) in &entries {
        assert!(matches!(e, Err(V4lError::NotACamera { .. })), "{e:?}");
    }
    let text = render_listing(&entries);
    assert!(
        text.starts_with(&format!("{}: cannot be used: ", dir.join("video1").display())),
        "{text}"
    );
    assert!(text.ends_with("no usable camera: none of these captures GREY (Y8), Y16 or YUYV video\n"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The two read failures a daemon acts on (keep running and report; reopen) say so.
#[test]
fn stall_and_vanish_are_distinct_and_say_what_happens() {
    let stall = SourceError::Stalled {
        device: "/dev/video0".into(),
        waited: facecast_sender::source::v4l::DEFAULT_STALL_TIMEOUT,
    };
    assert_eq!(
        stall.to_string(),
        "/dev/video0: no frame for 1000 ms, the camera stalled; still waiting"
    );
    let gone = SourceError::Vanished("/dev/video0".into());
    assert_eq!(
        gone.to_string(),
        "/dev/video0: the camera vanished (unplugged?); plug it back in and open it again"
    );
}
