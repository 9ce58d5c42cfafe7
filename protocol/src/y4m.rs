//! YUV4MPEG2 (`.y4m`) reading and writing for grey interlaced frames.
//!
//! Y4M is the simplest container ffmpeg, mpv and most video tools open: one text header
//! line (`YUV4MPEG2 W640 H480 F30:1 It A1:1 Cmono`), then per frame a `FRAME` line and
//! the raw planes. The simulated camera writes it, the `file:` source reads it and the
//! receiver records into it. This module does no file opening: it works over any
//! [`std::io::Read`] or [`std::io::Write`] the caller gives it (sans-IO in the sense of
//! the architecture: the caller owns the file or pipe).
//!
//! Our frames are interlaced with the even (top) field captured first, so the writer
//! states `It` (top field first). Reading takes the luma plane of mono, 4:2:0, 4:2:2 and
//! 4:4:4 files; anything else (alpha, more than 8 bits per sample) is refused with an
//! error that names the colour space.
//!
//! ```
//! use facecast_protocol::GrayFrame;
//! use facecast_protocol::y4m::{Chroma, Y4mHeader, Y4mReader, Y4mWriter};
//!
//! let header = Y4mHeader { width: 4, height: 2, fps_num: 30, fps_den: 1, chroma: Chroma::Mono };
//! let mut w = Y4mWriter::new(Vec::new(), header)?;
//! w.write_frame(&GrayFrame::from_data(4, 2, vec![7; 8], 0).unwrap())?;
//! let bytes = w.finish()?;
//! let mut r = Y4mReader::new(bytes.as_slice())?;
//! assert_eq!(r.next_frame()?.unwrap().data, vec![7; 8]);
//! assert!(r.next_frame()?.is_none());
//! # Ok::<(), facecast_protocol::y4m::Y4mError>(())
//! ```

use std::io::{Read, Write};

use crate::frame::GrayFrame;

/// The largest width or height accepted, so a garbage header cannot ask for gigabytes.
pub const MAX_DIMENSION: usize = 16384;

/// How the chroma planes are laid out, which decides how many bytes follow each luma
/// plane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Chroma {
    /// `Cmono`: luma only.
    Mono,
    /// `C420jpeg`, `C420paldv`, `C420mpeg2`, `C420`: two quarter-size planes.
    C420,
    /// `C422`: two half-width planes.
    C422,
    /// `C444`: two full-size planes.
    C444,
}

impl Chroma {
    /// Bytes of chroma that follow a `width × height` luma plane.
    pub fn chroma_bytes(self, width: usize, height: usize) -> usize {
        let (cw, ch) = match self {
            Chroma::Mono => return 0,
            Chroma::C420 => (width.div_ceil(2), height.div_ceil(2)),
            Chroma::C422 => (width.div_ceil(2), height),
            Chroma::C444 => (width, height),
        };
        2 * cw * ch
    }

    /// The header tag written for this layout.
    pub fn tag(self) -> &'static str {
        match self {
            Chroma::Mono => "mono",
            Chroma::C420 => "420jpeg",
            Chroma::C422 => "422",
            Chroma::C444 => "444",
        }
    }

    fn parse(tag: &str) -> Result<Chroma, Y4mError> {
        Ok(match tag {
            "mono" => Chroma::Mono,
            "420" | "420jpeg" | "420paldv" | "420mpeg2" => Chroma::C420,
            "422" => Chroma::C422,
            "444" => Chroma::C444,
            other => return Err(Y4mError::UnsupportedColour(other.to_string())),
        })
    }
}

/// The stream parameters of a Y4M header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Y4mHeader {
    /// Frame width in pixels.
    pub width: usize,
    /// Frame height in pixels.
    pub height: usize,
    /// Frame rate numerator (frames per `fps_den` seconds).
    pub fps_num: u32,
    /// Frame rate denominator.
    pub fps_den: u32,
    /// Chroma layout.
    pub chroma: Chroma,
}

impl Y4mHeader {
    /// Frames per second as a float.
    pub fn fps(&self) -> f64 {
        self.fps_num as f64 / self.fps_den as f64
    }

    /// Bytes of one frame's planes (without the `FRAME` line).
    pub fn frame_bytes(&self) -> usize {
        self.width * self.height + self.chroma.chroma_bytes(self.width, self.height)
    }

    /// The header line, newline included.
    pub fn to_line(&self) -> String {
        format!(
            "YUV4MPEG2 W{} H{} F{}:{} It A1:1 C{}\n",
            self.width,
            self.height,
            self.fps_num,
            self.fps_den,
            self.chroma.tag()
        )
    }
}

/// What can go wrong reading or writing Y4M.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Y4mError {
    /// The underlying reader or writer failed.
    #[error("y4m I/O: {0}")]
    Io(#[from] std::io::Error),
    /// The stream does not start with `YUV4MPEG2 `.
    #[error(
        "not a Y4M stream (it must start with \"YUV4MPEG2 \"); convert it with `ffmpeg -i IN -pix_fmt gray OUT.y4m`"
    )]
    NotY4m,
    /// The header line is malformed.
    #[error("bad Y4M header: {0}")]
    BadHeader(String),
    /// The colour space is not one whose luma we can take.
    #[error(
        "unsupported Y4M colour space `C{0}`: use mono, 420, 422 or 444 at 8 bits (`ffmpeg -i IN -pix_fmt gray OUT.y4m`)"
    )]
    UnsupportedColour(String),
    /// A frame header is not `FRAME`.
    #[error("frame {frame}: expected a `FRAME` line")]
    BadFrameHeader {
        /// 0-based index of the frame.
        frame: u64,
    },
    /// The stream ends inside a frame.
    #[error("frame {frame} is truncated: {got} of {expected} bytes; the file was cut short")]
    Truncated {
        /// 0-based index of the frame.
        frame: u64,
        /// Bytes a frame needs.
        expected: usize,
        /// Bytes present.
        got: usize,
    },
    /// A frame handed to the writer has a different size from the stream.
    #[error("frame of {got_w}x{got_h} written to a {width}x{height} stream")]
    WrongSize {
        /// Stream width.
        width: usize,
        /// Stream height.
        height: usize,
        /// Frame width.
        got_w: usize,
        /// Frame height.
        got_h: usize,
    },
}

/// Reads one `\n`-terminated line of at most `max` bytes; `None` at a clean end.
fn read_line(r: &mut impl Read, max: usize) -> Result<Option<Vec<u8>>, std::io::Error> {
    let mut line = Vec::new();
    let mut byte = [0u8; 1];
    loop {
        match r.read(&mut byte) {
            Ok(0) => return Ok(if line.is_empty() { None } else { Some(line) }),
            Ok(_) => {
                if byte[0] == b'\n' {
                    return Ok(Some(line));
                }
                line.push(byte[0]);
                if line.len() > max {
                    return Ok(Some(line));
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
}

/// Reads as many bytes as fit into `buf`, returning how many arrived before the end.
fn read_full(r: &mut impl Read, buf: &mut [u8]) -> Result<usize, std::io::Error> {
    let mut got = 0;
    while got < buf.len() {
        match r.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

fn parse_header(line: &[u8]) -> Result<Y4mHeader, Y4mError> {
    let text = std::str::from_utf8(line).map_err(|_| Y4mError::NotY4m)?;
    let mut words = text.split(' ').filter(|w| !w.is_empty());
    if words.next() != Some("YUV4MPEG2") {
        return Err(Y4mError::NotY4m);
    }
    let (mut width, mut height, mut fps) = (None, None, (30, 1));
    let mut chroma = Chroma::C420;
    for w in words {
        let (tag, val) = w.split_at(1);
        let bad = |what: &str| Y4mError::BadHeader(format!("{what} `{w}`"));
        match tag {
            "W" => width = Some(val.parse::<usize>().map_err(|_| bad("width"))?),
            "H" => height = Some(val.parse::<usize>().map_err(|_| bad("height"))?),
            "F" => {
                let (n, d) = val.split_once(':').ok_or_else(|| bad("frame rate"))?;
                let n: u32 = n.parse().map_err(|_| bad("frame rate"))?;
                let d: u32 = d.parse().map_err(|_| bad("frame rate"))?;
                if n == 0 || d == 0 {
                    return Err(bad("frame rate"));
                }
                fps = (n, d);
            }
            "C" => chroma = Chroma::parse(val)?,
            // Interlacing, aspect ratio and extensions do not change the plane layout.
            _ => {}
        }
    }
    let width = width.ok_or_else(|| Y4mError::BadHeader("no width (W)".into()))?;
    let height = height.ok_or_else(|| Y4mError::BadHeader("no height (H)".into()))?;
    if width == 0 || height == 0 || width > MAX_DIMENSION || height > MAX_DIMENSION {
        return Err(Y4mError::BadHeader(format!(
            "size {width}x{height} outside 1..={MAX_DIMENSION}"
        )));
    }
    Ok(Y4mHeader {
        width,
        height,
        fps_num: fps.0,
        fps_den: fps.1,
        chroma,
    })
}

/// Reads grey frames (the luma plane) from a Y4M stream.
#[derive(Debug)]
pub struct Y4mReader<R> {
    inner: R,
    header: Y4mHeader,
    frame: u64,
    chroma_skip: Vec<u8>,
}

impl<R: Read> Y4mReader<R> {
    /// Parse the stream header.
    ///
    /// # Errors
    /// [`Y4mError::NotY4m`], [`Y4mError::BadHeader`] or [`Y4mError::UnsupportedColour`]
    /// for a header we cannot use, [`Y4mError::Io`] when reading fails.
    pub fn new(mut inner: R) -> Result<Self, Y4mError> {
        let line = read_line(&mut inner, 1024)?.ok_or(Y4mError::NotY4m)?;
        let header = parse_header(&line)?;
        let chroma_skip = vec![0; header.chroma.chroma_bytes(header.width, header.height)];
        Ok(Y4mReader {
            inner,
            header,
            frame: 0,
            chroma_skip,
        })
    }

    /// The stream parameters.
    pub fn header(&self) -> &Y4mHeader {
        &self.header
    }

    /// The next frame's luma, or `None` at the end of the stream. The frame's
    /// `capture_time_us` is its index over the stream's frame rate.
    ///
    /// # Errors
    /// [`Y4mError::BadFrameHeader`] when a frame does not start with `FRAME`,
    /// [`Y4mError::Truncated`] when the stream ends inside one.
    pub fn next_frame(&mut self) -> Result<Option<GrayFrame>, Y4mError> {
        let frame = self.frame;
        let Some(line) = read_line(&mut self.inner, 1024)? else {
            return Ok(None);
        };
        if !(line == b"FRAME" || line.starts_with(b"FRAME ")) {
            return Err(Y4mError::BadFrameHeader { frame });
        }
        let h = self.header;
        let expected = h.frame_bytes();
        let mut data = vec![0u8; h.width * h.height];
        let got = read_full(&mut self.inner, &mut data)?;
        let got = if got == data.len() {
            got + read_full(&mut self.inner, &mut self.chroma_skip)?
        } else {
            got
        };
        if got < expected {
            return Err(Y4mError::Truncated { frame, expected, got });
        }
        self.frame += 1;
        let capture_time_us = (frame as f64 * 1e6 * h.fps_den as f64 / h.fps_num as f64).round() as u64;
        // The buffer was made for exactly this size.
        Ok(Some(GrayFrame {
            width: h.width,
            height: h.height,
            data,
            capture_time_us,
        }))
    }
}

/// Writes grey frames as Y4M, mono or 4:2:0 with neutral (128) chroma.
#[derive(Debug)]
pub struct Y4mWriter<W> {
    inner: W,
    header: Y4mHeader,
    chroma: Vec<u8>,
}

impl<W: Write> Y4mWriter<W> {
    /// Write the stream header. `chroma` [`Chroma::Mono`] gives the smallest files;
    /// [`Chroma::C420`] suits tools that do not know `Cmono`. 4:2:2 and 4:4:4 are
    /// written too, with neutral chroma.
    ///
    /// # Errors
    /// [`Y4mError::BadHeader`] for a zero or oversized frame or frame rate,
    /// [`Y4mError::Io`] when writing fails.
    pub fn new(mut inner: W, header: Y4mHeader) -> Result<Self, Y4mError> {
        if header.width == 0
            || header.height == 0
            || header.width > MAX_DIMENSION
            || header.height > MAX_DIMENSION
            || header.fps_num == 0
            || header.fps_den == 0
        {
            return Err(Y4mError::BadHeader(format!("cannot write {header:?}")));
        }
        inner.write_all(header.to_line().as_bytes())?;
        let chroma = vec![128u8; header.chroma.chroma_bytes(header.width, header.height)];
        Ok(Y4mWriter {
            inner,
            header,
            chroma,
        })
    }

    /// Append one frame.
    ///
    /// # Errors
    /// [`Y4mError::WrongSize`] when the frame does not match the header.
    pub fn write_frame(&mut self, frame: &GrayFrame) -> Result<(), Y4mError> {
        let h = self.header;
        if frame.width != h.width || frame.height != h.height || frame.data.len() != h.width * h.height {
            return Err(Y4mError::WrongSize {
                width: h.width,
                height: h.height,
                got_w: frame.width,
                got_h: frame.height,
            });
        }
        self.inner.write_all(b"FRAME\n")?;
        self.inner.write_all(&frame.data)?;
        self.inner.write_all(&self.chroma)?;
        Ok(())
    }

    /// Flush and hand back the writer.
    ///
    /// # Errors
    /// [`Y4mError::Io`] when flushing fails.
    pub fn finish(mut self) -> Result<W, Y4mError> {
        self.inner.flush()?;
        Ok(self.inner)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(chroma: Chroma) -> Y4mHeader {
        Y4mHeader {
            width: 5,
            height: 3,
            fps_num: 30,
            fps_den: 1,
            chroma,
        }
    }

    fn frame(seed: u8) -> GrayFrame {
        let data = (0..15u8).map(|i| i.wrapping_mul(17).wrapping_add(seed)).collect();
        GrayFrame::from_data(5, 3, data, 0).unwrap()
    }

    #[test]
    fn round_trips_in_every_layout() {
        for chroma in [Chroma::Mono, Chroma::C420, Chroma::C422, Chroma::C444] {
            let mut w = Y4mWriter::new(Vec::new(), header(chroma)).unwrap();
            w.write_frame(&frame(1)).unwrap();
            w.write_frame(&frame(2)).unwrap();
            let bytes = w.finish().unwrap();
            let mut r = Y4mReader::new(bytes.as_slice()).unwrap();
            assert_eq!(r.header(), &header(chroma));
            let a = r.next_frame().unwrap().unwrap();
            let b = r.next_frame().unwrap().unwrap();
            assert_eq!(a.data, frame(1).data);
            assert_eq!(b.data, frame(2).data);
            assert_eq!(b.capture_time_us, 33_333);
            assert!(r.next_frame().unwrap().is_none());
        }
    }

    #[test]
    fn c420_has_neutral_chroma_of_the_right_size() {
        let mut w = Y4mWriter::new(Vec::new(), header(Chroma::C420)).unwrap();
        w.write_frame(&frame(0)).unwrap();
        let bytes = w.finish().unwrap();
        let head = "YUV4MPEG2 W5 H3 F30:1 It A1:1 C420jpeg\nFRAME\n";
        assert!(bytes.starts_with(head.as_bytes()));
        // 3x2 chroma samples per plane for a 5x3 image.
        assert_eq!(bytes.len(), head.len() + 15 + 12);
        assert!(bytes[head.len() + 15..].iter().all(|&b| b == 128));
    }

    #[test]
    fn truncated_frame_is_an_error() {
        let mut w = Y4mWriter::new(Vec::new(), header(Chroma::C420)).unwrap();
        w.write_frame(&frame(0)).unwrap();
        w.write_frame(&frame(0)).unwrap();
        let bytes = w.finish().unwrap();
        for cut in [bytes.len() - 1, bytes.len() - 20] {
            let mut r = Y4mReader::new(&bytes[..cut]).unwrap();
            assert!(r.next_frame().unwrap().is_some());
            let e = r.next_frame().unwrap_err();
            assert!(
                matches!(
                    e,
                    Y4mError::Truncated {
                        frame: 1,
                        expected: 27,
                        ..
                    }
                ),
                "{e}"
            );
        }
    }

    #[test]
    fn garbage_is_refused() {
        assert!(matches!(Y4mReader::new(&b""[..]), Err(Y4mError::NotY4m)));
        assert!(matches!(
            Y4mReader::new(&b"RIFF....WAVE"[..]),
            Err(Y4mError::NotY4m)
        ));
        assert!(matches!(
            Y4mReader::new(&b"YUV4MPEG2 W10 F30:1\n"[..]),
            Err(Y4mError::BadHeader(_))
        ));
        assert!(matches!(
            Y4mReader::new(&b"YUV4MPEG2 W10 H10 C420p10\n"[..]),
            Err(Y4mError::UnsupportedColour(_))
        ));
        assert!(matches!(
            Y4mReader::new(&b"YUV4MPEG2 W99999999 H10\n"[..]),
            Err(Y4mError::BadHeader(_))
        ));
        assert!(matches!(
            Y4mReader::new(&b"YUV4MPEG2 W2 H2 F0:1\n"[..]),
            Err(Y4mError::BadHeader(_))
        ));
        let mut r = Y4mReader::new(&b"YUV4MPEG2 W2 H2 Cmono\nFRAMX\n1234"[..]).unwrap();
        assert!(matches!(
            r.next_frame(),
            Err(Y4mError::BadFrameHeader { frame: 0 })
        ));
        // Frame parameters after FRAME are allowed.
        let mut r = Y4mReader::new(&b"YUV4MPEG2 W2 H2 Cmono\nFRAME Ixyz\n1234"[..]).unwrap();
        assert_eq!(r.next_frame().unwrap().unwrap().data, b"1234");
    }

    #[test]
    fn writer_checks_frame_size() {
        let mut w = Y4mWriter::new(Vec::new(), header(Chroma::Mono)).unwrap();
        let e = w.write_frame(&GrayFrame::new(4, 3)).unwrap_err();
        assert!(matches!(e, Y4mError::WrongSize { .. }));
    }
}
