//! The V4L2 device itself (`v4l` feature): open, negotiate a format, stream through mmap
//! buffers, and list the cameras of the machine.
//!
//! Everything that turns bytes into frames lives in [`super::convert`]; this module only
//! talks to the driver. The `v4l` crate does the ioctls; its own parsing of driver
//! answers can panic on text that is not UTF-8 or on enum values newer than it, so every
//! call of it here runs under [`guarded`], which turns such a panic into an error.

use std::io;
use std::os::fd::BorrowedFd;
use std::os::raw::c_void;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::time::Duration;

use facecast_protocol::GrayFrame;
use v4l::buffer::Type;
use v4l::io::mmap::Stream as MmapStream;
use v4l::io::traits::{CaptureStream, Stream as _};
use v4l::video::Capture;
use v4l::{Device, Format, FourCC};

use super::convert::{self, Arrangement, BufferLayout, BufferMeta, FrameAssembler, PixelFormat, fourcc_name};
use super::wait::{Wait, wait_readable};
use super::{
    DEFAULT_STALL_TIMEOUT, DeviceInfo, FormatInfo, ReadFailure, V4lError, choose_format, classify, is_einval,
    read_failure, video_nodes,
};
use crate::source::{Source, SourceError};

/// `V4L2_CAP_VIDEO_CAPTURE`, `V4L2_CAP_STREAMING`, `V4L2_CAP_DEVICE_CAPS` (`videodev2.h`).
const CAP_VIDEO_CAPTURE: u32 = 0x0000_0001;
const CAP_STREAMING: u32 = 0x0400_0000;
const CAP_DEVICE_CAPS: u32 = 0x8000_0000;
/// Buffers asked of the driver: one being read, the others filling.
const BUFFERS: u32 = 4;
/// Buffers in a row that may fail conversion before a read reports it.
const BAD_BUFFERS_IN_A_ROW: u32 = 30;

/// Run a call of the `v4l` crate, classifying its error and catching its panics.
fn guarded<T>(path: &Path, op: &'static str, f: impl FnOnce() -> io::Result<T>) -> Result<T, V4lError> {
    match std::panic::catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(classify(path, op, e)),
        Err(_) => Err(V4lError::NotACamera {
            path: path.to_path_buf(),
            reason: format!("its answer to {op} could not be read"),
        }),
    }
}

/// What `VIDIOC_QUERYCAP` says, with the node's own capabilities (`device_caps`) where the
/// driver gives them: uvc makes a metadata node beside each camera that shares the
/// physical device's capabilities but captures no video.
struct Caps {
    driver: String,
    card: String,
    bus: String,
    node_caps: u32,
}

fn query_caps(dev: &Device, path: &Path) -> Result<Caps, V4lError> {
    let text = |b: &[u8]| {
        let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
        String::from_utf8_lossy(&b[..end]).into_owned()
    };
    // SAFETY: v4l2_capability is a plain C struct for which all-zero bytes are valid, and
    // VIDIOC_QUERYCAP writes at most its size through the pointer, which lives across the
    // call.
    let caps = unsafe {
        let mut caps: v4l::v4l_sys::v4l2_capability = std::mem::zeroed();
        v4l::v4l2::ioctl(
            dev.handle().fd(),
            v4l::v4l2::vidioc::VIDIOC_QUERYCAP,
            &mut caps as *mut _ as *mut c_void,
        )
        .map_err(|e| classify(path, "VIDIOC_QUERYCAP", e))?;
        caps
    };
    Ok(Caps {
        driver: text(&caps.driver),
        card: text(&caps.card),
        bus: text(&caps.bus_info),
        node_caps: if caps.capabilities & CAP_DEVICE_CAPS != 0 {
            caps.device_caps
        } else {
            caps.capabilities
        },
    })
}

/// The device's current video standard (`VIDIOC_G_STD`), or `None` for devices without
/// one (cameras answer `ENOTTY` or `ENODATA`).
fn video_standard(dev: &Device) -> Option<u64> {
    let mut id: u64 = 0;
    // SAFETY: v4l2_std_id is a u64 that VIDIOC_G_STD writes through the pointer.
    let r = unsafe {
        v4l::v4l2::ioctl(
            dev.handle().fd(),
            v4l::v4l2::vidioc::VIDIOC_G_STD,
            &mut id as *mut u64 as *mut c_void,
        )
    };
    r.ok().map(|()| id)
}

fn open_device(path: &Path) -> Result<Device, V4lError> {
    if !path.exists() {
        return Err(V4lError::NoSuchDevice(path.to_path_buf()));
    }
    guarded(path, "open", || Device::with_path(path))
}

fn formats(dev: &Device, path: &Path) -> Result<Vec<FormatInfo>, V4lError> {
    Ok(guarded(path, "VIDIOC_ENUM_FMT", || dev.enum_formats())?
        .into_iter()
        .map(|d| FormatInfo {
            fourcc: d.fourcc.repr,
            description: d.description,
        })
        .collect())
}

/// What the listing says of one node.
fn describe(path: &Path) -> Result<DeviceInfo, V4lError> {
    let dev = open_device(path)?;
    let caps = query_caps(&dev, path)?;
    let capture = caps.node_caps & CAP_VIDEO_CAPTURE != 0 && caps.node_caps & CAP_STREAMING != 0;
    let formats = if capture { formats(&dev, path)? } else { Vec::new() };
    Ok(DeviceInfo {
        path: path.to_path_buf(),
        driver: caps.driver,
        card: caps.card,
        bus: caps.bus,
        capture,
        formats,
    })
}

/// Every `/dev/videoN` with what it is or why it cannot be used, sorted by N; empty
/// when there are none (or `/dev` cannot be read).
pub fn list_devices() -> Vec<(PathBuf, Result<DeviceInfo, V4lError>)> {
    list_devices_in(Path::new("/dev"))
}

/// As [`list_devices`], for the `videoN` nodes of another directory.
pub fn list_devices_in(dir: &Path) -> Vec<(PathBuf, Result<DeviceInfo, V4lError>)> {
    video_nodes(dir)
        .unwrap_or_default()
        .into_iter()
        .map(|p| {
            let info = describe(&p);
            (p, info)
        })
        .collect()
}

/// A V4L2 camera streaming grey frames in the layout of BRIEF.md.
///
/// Reads block until a frame is ready or the stall timeout passes (then
/// [`SourceError::Stalled`]; the next read waits again). A vanished device gives
/// [`SourceError::Vanished`] on this and every later read.
pub struct V4lSource {
    path: PathBuf,
    // Declared before `device` so that it is dropped (streaming stopped, buffers unmapped)
    // before the device is closed.
    stream: MmapStream<'static>,
    device: Device,
    format: PixelFormat,
    arrangement: Arrangement,
    assembler: FrameAssembler,
    interval_us: u64,
    stall_timeout: Duration,
    vanished: bool,
}

impl std::fmt::Debug for V4lSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("V4lSource")
            .field("path", &self.path)
            .field("format", &self.format)
            .field("arrangement", &self.arrangement)
            .field("interval_us", &self.interval_us)
            .finish_non_exhaustive()
    }
}

impl V4lSource {
    /// Open a camera: check it captures video, negotiate the first of GREY, Y16 and YUYV
    /// it offers at its current size, map its buffers and start streaming.
    ///
    /// # Errors
    /// [`V4lError::NoSuchDevice`] for a missing node, [`V4lError::Busy`] when another
    /// program streams from it, [`V4lError::NotACamera`] for a node that is no capture
    /// device, [`V4lError::UnsupportedFormat`] (listing what it offers) when it has no
    /// format facecast reads, [`V4lError::Format`] for a field order that makes no frame,
    /// and [`V4lError::Io`] for other failures.
    pub fn open(path: &Path) -> Result<V4lSource, SourceError> {
        Ok(Self::open_inner(path)?)
    }

    fn open_inner(path: &Path) -> Result<V4lSource, V4lError> {
        let device = open_device(path)?;
        let caps = query_caps(&device, path)?;
        if caps.node_caps & CAP_VIDEO_CAPTURE == 0 {
            return Err(V4lError::NotACamera {
                path: path.to_path_buf(),
                reason: format!(
                    "{} \"{}\" has no video capture on this node",
                    caps.driver, caps.card
                ),
            });
        }
        if caps.node_caps & CAP_STREAMING == 0 {
            return Err(V4lError::NotACamera {
                path: path.to_path_buf(),
                reason: format!(
                    "{} \"{}\" cannot stream (no mmap buffers)",
                    caps.driver, caps.card
                ),
            });
        }
        let offered = formats(&device, path)?;
        let fourccs: Vec<[u8; 4]> = offered.iter().map(|f| f.fourcc).collect();
        let Some(want) = choose_format(&fourccs) else {
            return Err(V4lError::UnsupportedFormat {
                path: path.to_path_buf(),
                offered: offered.iter().map(FormatInfo::label).collect(),
            });
        };
        let current = guarded(path, "VIDIOC_G_FMT", || device.format())?;
        let request = Format::new(current.width, current.height, FourCC::new(&want.fourcc()));
        let got = guarded(path, "VIDIOC_S_FMT", || device.set_format(&request))?;
        let format = PixelFormat::from_fourcc(got.fourcc.repr).map_err(|_| V4lError::UnsupportedFormat {
            path: path.to_path_buf(),
            offered: vec![format!(
                "{} (the driver's answer to a request for {})",
                fourcc_name(got.fourcc.repr),
                want.name()
            )],
        })?;
        let bad = |source| V4lError::Format {
            path: path.to_path_buf(),
            source,
        };
        let arrangement =
            Arrangement::from_v4l2_field(got.field_order as u32, video_standard(&device)).map_err(bad)?;
        let layout = BufferLayout::new(
            format,
            got.width as usize,
            got.height as usize,
            got.stride as usize,
        )
        .map_err(bad)?;
        // timeperframe; drivers that do not say are taken to run at 30 fps.
        let interval_us = guarded(path, "VIDIOC_G_PARM", || device.params())
            .ok()
            .map(|p| p.interval)
            .filter(|f| f.numerator > 0 && f.denominator > 0)
            .map_or(33_333, |f| {
                u64::from(f.numerator) * 1_000_000 / u64::from(f.denominator)
            });
        let assembler = FrameAssembler::new(layout, arrangement, interval_us).map_err(bad)?;
        let mut stream = guarded(path, "VIDIOC_REQBUFS", || {
            MmapStream::with_buffers(&device, Type::VideoCapture, BUFFERS)
        })?;
        // Queue every buffer but index 0 and start: the stream's `next` queues its
        // current index (0 at first) before dequeuing, so each read hands the previous
        // buffer back and a read that times out in our own poll changes nothing.
        for index in 1..BUFFERS as usize {
            match CaptureStream::queue(&mut stream, index) {
                Ok(()) => {}
                // The driver allocated fewer buffers.
                Err(e) if is_einval(&e) && index > 1 => break,
                Err(e) => return Err(classify(path, "VIDIOC_QBUF", e)),
            }
        }
        stream.start().map_err(|e| classify(path, "VIDIOC_STREAMON", e))?;
        Ok(V4lSource {
            path: path.to_path_buf(),
            stream,
            device,
            format,
            arrangement,
            assembler,
            interval_us,
            stall_timeout: DEFAULT_STALL_TIMEOUT,
            vanished: false,
        })
    }

    /// How long a read waits for a frame before it reports a stall.
    pub fn set_stall_timeout(&mut self, timeout: Duration) {
        self.stall_timeout = timeout;
    }

    /// The negotiated pixel format.
    pub fn pixel_format(&self) -> PixelFormat {
        self.format
    }

    /// How the camera lays out its fields.
    pub fn arrangement(&self) -> Arrangement {
        self.arrangement
    }

    /// Buffers and fields dropped so far: flagged corrupt by the driver, of the wrong size,
    /// or alternate fields without a partner.
    pub fn dropped(&self) -> u64 {
        self.assembler.dropped()
    }

    fn stalled(&self) -> SourceError {
        SourceError::Stalled {
            device: self.path.clone(),
            waited: self.stall_timeout,
        }
    }

    fn failed(&mut self, op: &'static str, e: io::Error) -> SourceError {
        match read_failure(&e) {
            ReadFailure::Vanished => {
                self.vanished = true;
                SourceError::Vanished(self.path.clone())
            }
            ReadFailure::Other => SourceError::Camera(classify(&self.path, op, e)),
        }
    }
}

impl Source for V4lSource {
    fn next_frame(&mut self) -> Result<Option<GrayFrame>, SourceError> {
        let mut bad_in_a_row = 0;
        loop {
            if self.vanished {
                return Err(SourceError::Vanished(self.path.clone()));
            }
            let handle = self.device.handle();
            // SAFETY: `handle` owns the fd and outlives the borrow.
            let fd = unsafe { BorrowedFd::borrow_raw(handle.fd()) };
            match wait_readable(fd, self.stall_timeout) {
                Ok(Wait::TimedOut) => return Err(self.stalled()),
                Ok(Wait::Ready) => {}
                Err(e) => return Err(self.failed("poll", e)),
            }
            let (bytes, meta) = match self.stream.next() {
                Ok((b, m)) => (b, *m),
                Err(e) => return Err(self.failed("VIDIOC_DQBUF", e)),
            };
            // time_t is i32 on some targets; the conversion is a no-op on 64-bit Linux.
            #[allow(clippy::useless_conversion)]
            let meta = BufferMeta {
                bytesused: meta.bytesused,
                flags: u32::from(meta.flags),
                field: meta.field,
                sequence: meta.sequence,
                timestamp_us: convert::timeval_us(
                    i64::from(meta.timestamp.sec),
                    i64::from(meta.timestamp.usec),
                ),
            };
            let result = self.assembler.push(bytes, &meta);
            match result {
                Ok(Some(frame)) => return Ok(Some(frame)),
                Ok(None) => bad_in_a_row = 0,
                Err(e) => {
                    bad_in_a_row += 1;
                    if bad_in_a_row >= BAD_BUFFERS_IN_A_ROW {
                        return Err(SourceError::Camera(V4lError::Format {
                            path: self.path.clone(),
                            source: e,
                        }));
                    }
                }
            }
        }
    }

    /// The driver's `timeperframe`, taken as the period of whole frames (two fields)
    /// for every field order, as its name says.
    fn fps(&self) -> f64 {
        1e6 / self.interval_us.max(1) as f64
    }

    fn size(&self) -> (usize, usize) {
        self.assembler.frame_size()
    }
}
