//! `v4l:/dev/videoN`: V4L2 cameras.
//!
//! - [`convert`]: buffers to frames (pixel formats, field layouts, instants), pure and
//!   always built, so the default test run covers it.
//! - this module: the errors a camera gives, the choice of pixel format, and the text of
//!   `facecast-sender devices`, also pure and always built.
//! - `device` (only with the `v4l` cargo feature, whose `v4l` crate needs libclang to
//!   build): opening a device, negotiating a format, mmap streaming — `V4lSource` — and
//!   `list_devices`.
//!
//! A capture that stalls (no frame within [`DEFAULT_STALL_TIMEOUT`]) is
//! [`SourceError::Stalled`](super::SourceError::Stalled): the source stays open and the
//! next call waits again. A device that goes away (`ENODEV`) is
//! [`SourceError::Vanished`](super::SourceError::Vanished): the source is dead and must be
//! reopened. Both are distinct from the errors of opening a camera, [`V4lError`].

use std::io;
use std::path::{Path, PathBuf};
use std::time::Duration;

pub mod convert;
#[cfg(feature = "v4l")]
mod device;
#[cfg(feature = "v4l")]
pub mod wait;

#[cfg(feature = "v4l")]
pub use device::{V4lSource, list_devices, list_devices_in};

use convert::{ConvertError, PixelFormat, fourcc_name};

/// How long a camera may go without a frame before a read reports a stall: 30 frame
/// times at 30 fps, far beyond any jitter of a working camera.
pub const DEFAULT_STALL_TIMEOUT: Duration = Duration::from_secs(1);

/// The command that builds camera support, for messages.
pub const BUILD_HINT: &str = "cargo build --release --features facecast-sender/v4l";

/// Linux errno values (`asm-generic/errno-base.h`, `errno.h`), so that the pure code here
/// needs no libc.
mod errno {
    pub const EPERM: i32 = 1;
    pub const ENOENT: i32 = 2;
    pub const ENXIO: i32 = 6;
    pub const EACCES: i32 = 13;
    pub const EBUSY: i32 = 16;
    pub const ENODEV: i32 = 19;
    pub const EINVAL: i32 = 22;
    pub const ENOTTY: i32 = 25;
}

/// What went wrong opening or reading a camera.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum V4lError {
    /// No device node at the path.
    #[error("no such device: {}; list cameras with `facecast-sender devices`", .0.display())]
    NoSuchDevice(PathBuf),
    /// Another program holds the camera (`EBUSY`).
    #[error(
        "{}: the camera is in use by another program; close it (a browser tab, a video call, another facecast) and try again",
        .0.display()
    )]
    Busy(PathBuf),
    /// The device node may not be opened by this user.
    #[error(
        "{}: permission denied; add yourself to the `video` group (`sudo usermod -aG video $USER`, then log in again)",
        .0.display()
    )]
    PermissionDenied(PathBuf),
    /// The path is not a V4L2 video capture device that can stream.
    #[error("{}: not a V4L2 camera ({reason}); list cameras with `facecast-sender devices`", path.display())]
    NotACamera {
        /// The path.
        path: PathBuf,
        /// What it is or lacks.
        reason: String,
    },
    /// The camera offers none of the pixel formats facecast reads.
    #[error(
        "{}: the camera offers none of GREY (Y8), Y16 or YUYV; it offers: {}",
        path.display(),
        if offered.is_empty() { "nothing".to_string() } else { offered.join(", ") }
    )]
    UnsupportedFormat {
        /// The path.
        path: PathBuf,
        /// What it offers, as `FOURCC (description)`.
        offered: Vec<String>,
    },
    /// The negotiated format or a buffer does not make frames.
    #[error("{}: {source}", path.display())]
    Format {
        /// The path.
        path: PathBuf,
        /// What is wrong.
        source: ConvertError,
    },
    /// Any other failure of a device call.
    #[error("{}: {op} failed: {source}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// The call, e.g. `VIDIOC_S_FMT`.
        op: &'static str,
        /// The error.
        source: io::Error,
    },
}

/// The error of a device call `op` on `path`, by errno: a missing node, a busy camera,
/// a permission problem or a node that is no V4L2 device each get their own variant
/// with advice; the rest stay [`V4lError::Io`].
pub fn classify(path: &Path, op: &'static str, err: io::Error) -> V4lError {
    let path = path.to_path_buf();
    match err.raw_os_error() {
        Some(errno::ENOENT) => V4lError::NoSuchDevice(path),
        // Opening a node whose driver is gone gives ENODEV or ENXIO: no such device either.
        Some(errno::ENODEV | errno::ENXIO) if op == "open" => V4lError::NoSuchDevice(path),
        Some(errno::EBUSY) => V4lError::Busy(path),
        Some(errno::EACCES | errno::EPERM) => V4lError::PermissionDenied(path),
        Some(errno::ENOTTY) if op == "VIDIOC_QUERYCAP" => V4lError::NotACamera {
            path,
            reason: "it does not answer VIDIOC_QUERYCAP".into(),
        },
        _ => V4lError::Io {
            path,
            op,
            source: err,
        },
    }
}

/// What a failed read of a streaming camera means for the caller.
#[derive(Debug, PartialEq, Eq, Clone, Copy)]
pub enum ReadFailure {
    /// The device went away (`ENODEV`): reopen it when it is back.
    Vanished,
    /// Anything else: report it.
    Other,
}

/// Classify a failed capture call (`VIDIOC_QBUF`/`VIDIOC_DQBUF`/`poll`).
pub fn read_failure(err: &io::Error) -> ReadFailure {
    match err.raw_os_error() {
        Some(errno::ENODEV | errno::ENXIO) => ReadFailure::Vanished,
        _ => ReadFailure::Other,
    }
}

/// Whether `err` is `EINVAL`, which `VIDIOC_QBUF` returns for a buffer index the driver
/// did not allocate.
pub fn is_einval(err: &io::Error) -> bool {
    err.raw_os_error() == Some(errno::EINVAL)
}

/// The format to ask for among the fourccs a camera offers, by
/// [`PixelFormat::PREFERENCE`]; `None` when it offers none facecast reads.
pub fn choose_format(offered: &[[u8; 4]]) -> Option<PixelFormat> {
    PixelFormat::PREFERENCE.into_iter().find(|want| {
        offered
            .iter()
            .any(|f| PixelFormat::from_fourcc(*f).is_ok_and(|got| got == *want))
    })
}

/// One pixel format a device offers.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FormatInfo {
    /// Its fourcc.
    pub fourcc: [u8; 4],
    /// The driver's description.
    pub description: String,
}

impl FormatInfo {
    /// `FOURCC (description)`.
    pub fn label(&self) -> String {
        format!("{} ({})", fourcc_name(self.fourcc), self.description)
    }
}

/// What `facecast-sender devices` learns of one device node.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DeviceInfo {
    /// The node.
    pub path: PathBuf,
    /// Its driver (`uvcvideo`, `bttv`, …).
    pub driver: String,
    /// The card's name.
    pub card: String,
    /// Where it sits (`usb-0000:00:14.0-5`).
    pub bus: String,
    /// Whether it captures video and streams (uvc also makes metadata-only nodes).
    pub capture: bool,
    /// Its capture formats.
    pub formats: Vec<FormatInfo>,
}

/// The `/dev/videoN` nodes in `dir`, sorted by N.
///
/// # Errors
/// The error of reading `dir`.
pub fn video_nodes(dir: &Path) -> io::Result<Vec<PathBuf>> {
    let mut nodes: Vec<(u32, PathBuf)> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name();
            let n = name.to_str()?.strip_prefix("video")?.parse::<u32>().ok()?;
            Some((n, e.path()))
        })
        .collect();
    nodes.sort();
    Ok(nodes.into_iter().map(|(_, p)| p).collect())
}

/// The text of `facecast-sender devices`: each node with driver, card and formats (the
/// usable ones marked, and the `--source` to use), or why it cannot be used; a clear
/// line when there are none.
pub fn render_listing(entries: &[(PathBuf, Result<DeviceInfo, V4lError>)]) -> String {
    if entries.is_empty() {
        return "no cameras found: no /dev/video* device exists. Plug a camera in (and check `dmesg` \
                for its driver), then run `facecast-sender devices` again.\n"
            .to_string();
    }
    let mut out = String::new();
    let mut usable = 0;
    for (path, info) in entries {
        match info {
            Err(e) => out.push_str(&format!("{}: cannot be used: {e}\n", path.display())),
            Ok(d) if !d.capture => out.push_str(&format!(
                "{}: {}, \"{}\" ({}): not a video capture node (metadata or output), skip it\n",
                path.display(),
                d.driver,
                d.card,
                d.bus
            )),
            Ok(d) => {
                out.push_str(&format!(
                    "{}: {}, \"{}\" ({})\n",
                    path.display(),
                    d.driver,
                    d.card,
                    d.bus
                ));
                let labels: Vec<String> = d
                    .formats
                    .iter()
                    .map(|f| match PixelFormat::from_fourcc(f.fourcc) {
                        Ok(_) => format!("{} [usable]", f.label()),
                        Err(_) => f.label(),
                    })
                    .collect();
                out.push_str(&format!(
                    "    formats: {}\n",
                    if labels.is_empty() {
                        "none".to_string()
                    } else {
                        labels.join(", ")
                    }
                ));
                let fourccs: Vec<[u8; 4]> = d.formats.iter().map(|f| f.fourcc).collect();
                match choose_format(&fourccs) {
                    Some(f) => {
                        usable += 1;
                        out.push_str(&format!(
                            "    use: --source v4l:{} (captures {})\n",
                            path.display(),
                            f.name()
                        ));
                    }
                    None => out.push_str("    not usable: offers none of GREY (Y8), Y16 or YUYV\n"),
                }
            }
        }
    }
    if usable == 0 {
        out.push_str("no usable camera: none of these captures GREY (Y8), Y16 or YUYV video\n");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_by_errno_say_what_to_do() {
        let p = Path::new("/dev/video0");
        let e = classify(p, "open", io::Error::from_raw_os_error(errno::ENOENT));
        assert_eq!(
            e.to_string(),
            "no such device: /dev/video0; list cameras with `facecast-sender devices`"
        );
        for op in ["open", "VIDIOC_S_FMT", "VIDIOC_REQBUFS", "VIDIOC_STREAMON"] {
            let e = classify(p, op, io::Error::from_raw_os_error(errno::EBUSY));
            assert!(matches!(e, V4lError::Busy(_)), "{op}");
            assert!(e.to_string().contains("in use by another program"), "{e}");
        }
        let e = classify(p, "open", io::Error::from_raw_os_error(errno::EACCES));
        assert!(e.to_string().contains("`video` group"), "{e}");
        let e = classify(p, "VIDIOC_QUERYCAP", io::Error::from_raw_os_error(errno::ENOTTY));
        assert!(matches!(e, V4lError::NotACamera { .. }), "{e}");
        assert!(matches!(
            classify(p, "open", io::Error::from_raw_os_error(errno::ENODEV)),
            V4lError::NoSuchDevice(_)
        ));
        let e = classify(p, "VIDIOC_S_FMT", io::Error::from_raw_os_error(errno::EINVAL));
        assert!(matches!(
            e,
            V4lError::Io {
                op: "VIDIOC_S_FMT",
                ..
            }
        ));
        assert!(
            e.to_string().starts_with("/dev/video0: VIDIOC_S_FMT failed: "),
            "{e}"
        );

        assert_eq!(
            read_failure(&io::Error::from_raw_os_error(errno::ENODEV)),
            ReadFailure::Vanished
        );
        assert_eq!(
            read_failure(&io::Error::from_raw_os_error(errno::EINVAL)),
            ReadFailure::Other
        );
        assert!(is_einval(&io::Error::from_raw_os_error(errno::EINVAL)));
        assert!(!is_einval(&io::Error::from_raw_os_error(errno::EBUSY)));

        let e = V4lError::UnsupportedFormat {
            path: p.into(),
            offered: vec!["MJPG (Motion-JPEG)".into(), "NV12 (Y/UV 4:2:0)".into()],
        };
        assert_eq!(
            e.to_string(),
            "/dev/video0: the camera offers none of GREY (Y8), Y16 or YUYV; it offers: MJPG (Motion-JPEG), NV12 (Y/UV 4:2:0)"
        );
    }

    #[test]
    fn format_choice_follows_the_preference() {
        assert_eq!(
            choose_format(&[*b"YUYV", *b"Y16 ", *b"GREY"]),
            Some(PixelFormat::Grey)
        );
        assert_eq!(choose_format(&[*b"YUYV", *b"Y16 "]), Some(PixelFormat::Y16));
        assert_eq!(choose_format(&[*b"MJPG", *b"YUYV"]), Some(PixelFormat::Yuyv));
        assert_eq!(choose_format(&[*b"Y8  "]), Some(PixelFormat::Grey));
        assert_eq!(choose_format(&[*b"MJPG", *b"NV12"]), None);
        assert_eq!(choose_format(&[]), None);
    }

    #[test]
    fn listing_of_nodes() {
        assert!(render_listing(&[]).starts_with("no cameras found"));
        let cam = DeviceInfo {
            path: "/dev/video0".into(),
            driver: "uvcvideo".into(),
            card: "IR Camera".into(),
            bus: "usb-1".into(),
            capture: true,
            formats: vec![
                FormatInfo {
                    fourcc: *b"MJPG",
                    description: "Motion-JPEG".into(),
                },
                FormatInfo {
                    fourcc: *b"YUYV",
                    description: "YUYV 4:2:2".into(),
                },
            ],
        };
        let meta = DeviceInfo {
            path: "/dev/video1".into(),
            capture: false,
            formats: vec![],
            ..cam.clone()
        };
        let text = render_listing(&[
            ("/dev/video0".into(), Ok(cam)),
            ("/dev/video1".into(), Ok(meta)),
            ("/dev/video2".into(), Err(V4lError::Busy("/dev/video2".into()))),
        ]);
        assert_eq!(
            text,
            "/dev/video0: uvcvideo, \"IR Camera\" (usb-1)\n    formats: MJPG (Motion-JPEG), YUYV (YUYV 4:2:2) [usable]\n    use: --source v4l:/dev/video0 (captures YUYV)\n\
             /dev/video1: uvcvideo, \"IR Camera\" (usb-1): not a video capture node (metadata or output), skip it\n\
             /dev/video2: cannot be used: /dev/video2: the camera is in use by another program; close it (a browser tab, a video call, another facecast) and try again\n"
        );
        let mjpg_only = DeviceInfo {
            path: "/dev/video0".into(),
            driver: "d".into(),
            card: "c".into(),
            bus: "b".into(),
            capture: true,
            formats: vec![FormatInfo {
                fourcc: *b"MJPG",
                description: "Motion-JPEG".into(),
            }],
        };
        let text = render_listing(&[("/dev/video0".into(), Ok(mjpg_only))]);
        assert!(text.contains("not usable: offers none of"), "{text}");
        assert!(text.ends_with("no usable camera: none of these captures GREY (Y8), Y16 or YUYV video\n"));
    }

    #[test]
    fn video_nodes_are_found_and_sorted_by_number() {
        let dir = std::env::temp_dir().join(format!("facecast-v4l-nodes-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for n in ["video10", "video2", "video0", "videox", "vbi0", "video"] {
            std::fs::write(dir.join(n), b"").unwrap();
        }
        let nodes = video_nodes(&dir).unwrap();
        let names: Vec<_> = nodes
            .iter()
            .map(|p| p.file_name().unwrap().to_str().unwrap())
            .collect();
        assert_eq!(names, ["video0", "video2", "video10"]);
        assert!(video_nodes(&dir.join("missing")).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
