//! Camera buffers to [`GrayFrame`]s: pixel formats, field layouts and field instants, as
//! pure functions over byte slices, so they are tested without a camera (and without the
//! `v4l` feature).
//!
//! The target is the frame layout of BRIEF.md ("Conventions"): even rows are the field
//! captured first (lit by the on-axis LED ring, bright pupils), odd rows the field
//! captured second (off-axis ring, dark pupils), and the frame's instant is the second
//! field's. The paper's camera syncs its inner ring to the first field of the interlaced
//! image (Wei et al., §2.1, Fig. 2), which is why temporal order, not the parity of a
//! field in the sensor, decides which rows a field lands on.
//!
//! Field layouts are the V4L2 ones (`enum v4l2_field`, Linux UAPI, "Field Order" in the
//! V4L2 specification):
//!
//! | V4L2 field | buffer | [`Arrangement`] |
//! |---|---|---|
//! | `NONE` | one progressive frame | [`Arrangement::Progressive`] (rows kept) |
//! | `INTERLACED` | both fields woven; order from the video standard: bottom first in M/NTSC, top first in all others | [`Arrangement::Woven`] |
//! | `INTERLACED_TB` / `_BT` | both fields woven, top / bottom first | [`Arrangement::Woven`] |
//! | `SEQ_TB` / `SEQ_BT` | the older field's lines, then the newer's | [`Arrangement::Sequential`] |
//! | `ALTERNATE` | one field per buffer, parity in the buffer's `field` | [`Arrangement::Alternate`], paired by [`FieldPairer`] |

use facecast_protocol::GrayFrame;

/// What is wrong with a buffer or a format description.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ConvertError {
    /// A pixel format other than GREY, Y16 and YUYV.
    #[error("pixel format `{0}` is not supported: facecast reads GREY (Y8), Y16 and YUYV")]
    UnknownFourcc(String),
    /// A V4L2 field order that cannot make a two-field frame.
    #[error(
        "field order {0} is not supported: facecast needs both fields of each frame (interlaced, sequential, alternate) or progressive frames"
    )]
    UnsupportedField(String),
    /// A buffer of the wrong length for its format.
    #[error("buffer of {got} bytes does not fit a {width}x{height} {format} image ({expected} bytes)")]
    WrongSize {
        /// The format's name.
        format: &'static str,
        /// Width in pixels.
        width: usize,
        /// Lines in the buffer.
        height: usize,
        /// Bytes the layout needs (rows times the line stride).
        expected: usize,
        /// The buffer's length.
        got: usize,
    },
    /// Two fields need an even number of lines.
    #[error("a frame of two fields needs an even height, got {0} lines")]
    OddHeight(usize),
    /// A line stride shorter than a row of pixels, a YUYV row of odd width or an empty image.
    #[error("bad image geometry: {0}")]
    Geometry(String),
    /// The destination buffer does not hold the frame.
    #[error("destination of {got} bytes for a frame of {expected}")]
    Destination {
        /// `width × frame height`.
        expected: usize,
        /// Its length.
        got: usize,
    },
}

/// The pixel formats facecast reads (V4L2 "Luma-Only Formats" and "Packed YUV Formats").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PixelFormat {
    /// `GREY`: 8-bit luma, one byte per pixel.
    Grey,
    /// `Y16`: 16-bit luma, little-endian; scaled to 8 bits with rounding.
    Y16,
    /// `YUYV`: 4:2:2 packed `Y0 U Y1 V`; the luma is taken.
    Yuyv,
}

impl PixelFormat {
    /// The order facecast asks a camera for them: native 8-bit grey first, then 16-bit
    /// grey (one shift per pixel), then YUYV (half its bytes are chroma an IR camera does
    /// not have).
    pub const PREFERENCE: [PixelFormat; 3] = [PixelFormat::Grey, PixelFormat::Y16, PixelFormat::Yuyv];

    /// The format of a V4L2 fourcc (`GREY`, `Y16 `, `YUYV`; `Y8  ` and `Y800` are the
    /// same 8-bit grey under other names).
    ///
    /// # Errors
    /// [`ConvertError::UnknownFourcc`] for any other code.
    pub fn from_fourcc(fourcc: [u8; 4]) -> Result<PixelFormat, ConvertError> {
        match &fourcc {
            b"GREY" | b"Y8  " | b"Y800" => Ok(PixelFormat::Grey),
            b"Y16 " => Ok(PixelFormat::Y16),
            b"YUYV" => Ok(PixelFormat::Yuyv),
            _ => Err(ConvertError::UnknownFourcc(fourcc_name(fourcc))),
        }
    }

    /// The V4L2 fourcc facecast asks for.
    pub fn fourcc(self) -> [u8; 4] {
        match self {
            PixelFormat::Grey => *b"GREY",
            PixelFormat::Y16 => *b"Y16 ",
            PixelFormat::Yuyv => *b"YUYV",
        }
    }

    /// Bytes per pixel in a row.
    pub fn bytes_per_pixel(self) -> usize {
        match self {
            PixelFormat::Grey => 1,
            PixelFormat::Y16 | PixelFormat::Yuyv => 2,
        }
    }

    /// A short name for messages.
    pub fn name(self) -> &'static str {
        match self {
            PixelFormat::Grey => "GREY",
            PixelFormat::Y16 => "Y16",
            PixelFormat::Yuyv => "YUYV",
        }
    }
}

/// A fourcc as text, with non-printable bytes escaped, for messages and listings.
pub fn fourcc_name(fourcc: [u8; 4]) -> String {
    let s: String = fourcc
        .iter()
        .flat_map(|b| std::ascii::escape_default(*b).map(char::from))
        .collect();
    s.trim_end().to_string()
}

/// Which lines of a woven frame a field holds: top = lines 0, 2, …; bottom = 1, 3, ….
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Parity {
    /// The field of the even sensor lines.
    Top,
    /// The field of the odd sensor lines.
    Bottom,
}

/// How a camera lays the two fields of a frame out in its buffers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arrangement {
    /// Progressive frames (`NONE`): rows are kept as they are.
    Progressive,
    /// Both fields woven line by line; `first` is the field captured first.
    Woven {
        /// The temporally first field.
        first: Parity,
    },
    /// The older field's lines, then the newer's (`SEQ_TB`, `SEQ_BT`: "fields are always
    /// stored in temporal order, the older one first in memory").
    Sequential,
    /// One field per buffer (`ALTERNATE`); a frame starts with a field of parity `first`.
    Alternate {
        /// The parity of the temporally first field of a frame.
        first: Parity,
    },
}

/// `V4L2_FIELD_*` values (Linux UAPI `videodev2.h`).
pub mod field {
    /// The driver chooses (only in requests).
    pub const ANY: u32 = 0;
    /// Progressive.
    pub const NONE: u32 = 1;
    /// Top field only.
    pub const TOP: u32 = 2;
    /// Bottom field only.
    pub const BOTTOM: u32 = 3;
    /// Woven, order from the video standard.
    pub const INTERLACED: u32 = 4;
    /// Top field's lines, then the bottom's.
    pub const SEQ_TB: u32 = 5;
    /// Bottom field's lines, then the top's.
    pub const SEQ_BT: u32 = 6;
    /// One field per buffer.
    pub const ALTERNATE: u32 = 7;
    /// Woven, top field first.
    pub const INTERLACED_TB: u32 = 8;
    /// Woven, bottom field first.
    pub const INTERLACED_BT: u32 = 9;
}

/// `V4L2_STD_NTSC`: NTSC-M, NTSC-M-JP and NTSC-M-KR, the standards whose bottom field is
/// first (V4L2 `V4L2_FIELD_INTERLACED`: "In M/NTSC the bottom field is the temporally first
/// field. In all other standards the top field is first.").
pub const V4L2_STD_NTSC: u64 = 0x0000_1000 | 0x0000_2000 | 0x0000_8000;

/// The parity of the first field under a video standard: bottom for M/NTSC, top for all
/// other standards and for cameras without one (`None`, as most USB cameras).
pub fn standard_first_field(std_id: Option<u64>) -> Parity {
    match std_id {
        Some(id) if id & V4L2_STD_NTSC != 0 && id & !V4L2_STD_NTSC == 0 => Parity::Bottom,
        _ => Parity::Top,
    }
}

/// A field name for messages.
pub fn field_name(field: u32) -> String {
    match field {
        field::ANY => "ANY".into(),
        field::NONE => "NONE (progressive)".into(),
        field::TOP => "TOP (top field only)".into(),
        field::BOTTOM => "BOTTOM (bottom field only)".into(),
        field::INTERLACED => "INTERLACED".into(),
        field::SEQ_TB => "SEQ_TB".into(),
        field::SEQ_BT => "SEQ_BT".into(),
        field::ALTERNATE => "ALTERNATE".into(),
        field::INTERLACED_TB => "INTERLACED_TB".into(),
        field::INTERLACED_BT => "INTERLACED_BT".into(),
        other => format!("#{other}"),
    }
}

impl Arrangement {
    /// The arrangement of a negotiated V4L2 `field`, with the device's video standard for
    /// plain `INTERLACED` and `ALTERNATE` (`None` when it has none).
    ///
    /// # Errors
    /// [`ConvertError::UnsupportedField`] for `TOP` or `BOTTOM` only (one field can make no
    /// frame), `ANY` (a request, never a negotiated value) and unknown values.
    pub fn from_v4l2_field(value: u32, std_id: Option<u64>) -> Result<Arrangement, ConvertError> {
        match value {
            field::NONE => Ok(Arrangement::Progressive),
            field::INTERLACED => Ok(Arrangement::Woven {
                first: standard_first_field(std_id),
            }),
            field::INTERLACED_TB => Ok(Arrangement::Woven { first: Parity::Top }),
            field::INTERLACED_BT => Ok(Arrangement::Woven {
                first: Parity::Bottom,
            }),
            field::SEQ_TB | field::SEQ_BT => Ok(Arrangement::Sequential),
            field::ALTERNATE => Ok(Arrangement::Alternate {
                first: standard_first_field(std_id),
            }),
            other => Err(ConvertError::UnsupportedField(field_name(other))),
        }
    }

    /// Lines of the frame made from buffers of `buffer_height` lines: twice as many for
    /// alternate fields (V4L2: with `ALTERNATE`, the format's height is the field's).
    pub fn frame_height(self, buffer_height: usize) -> usize {
        match self {
            Arrangement::Alternate { .. } => 2 * buffer_height,
            _ => buffer_height,
        }
    }
}

/// The geometry of one camera buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BufferLayout {
    /// Pixel format.
    pub format: PixelFormat,
    /// Width in pixels.
    pub width: usize,
    /// Lines in one buffer (a field's lines for alternate fields).
    pub height: usize,
    /// Bytes from one line to the next (V4L2 `bytesperline`; rows may be padded).
    pub bytes_per_line: usize,
}

impl BufferLayout {
    /// A layout; `bytes_per_line == 0` means packed rows, as V4L2 allows.
    ///
    /// # Errors
    /// [`ConvertError::Geometry`] for an empty image, a stride shorter than a row, or a
    /// YUYV image of odd width (a YUYV macropixel holds two pixels).
    pub fn new(
        format: PixelFormat,
        width: usize,
        height: usize,
        bytes_per_line: usize,
    ) -> Result<BufferLayout, ConvertError> {
        if width == 0 || height == 0 {
            return Err(ConvertError::Geometry(format!("empty {width}x{height} image")));
        }
        if format == PixelFormat::Yuyv && width % 2 != 0 {
            return Err(ConvertError::Geometry(format!(
                "YUYV needs an even width, got {width}"
            )));
        }
        let row = width
            .checked_mul(format.bytes_per_pixel())
            .ok_or_else(|| ConvertError::Geometry(format!("width {width} overflows")))?;
        let bytes_per_line = if bytes_per_line == 0 { row } else { bytes_per_line };
        if bytes_per_line < row {
            return Err(ConvertError::Geometry(format!(
                "line stride of {bytes_per_line} bytes is shorter than a {width}-pixel {} row ({row} bytes)",
                format.name()
            )));
        }
        bytes_per_line
            .checked_mul(height)
            .ok_or_else(|| ConvertError::Geometry(format!("{height} lines overflow")))?;
        Ok(BufferLayout {
            format,
            width,
            height,
            bytes_per_line,
        })
    }

    /// The full size of a buffer: `bytes_per_line × height`.
    pub fn size(&self) -> usize {
        self.bytes_per_line * self.height
    }

    /// Check a buffer's length: the full size, or the full size less the last line's
    /// padding (some drivers leave it out of `bytesused`).
    fn check(&self, buf: &[u8]) -> Result<(), ConvertError> {
        let row = self.width * self.format.bytes_per_pixel();
        let least = self.size() - (self.bytes_per_line - row);
        if buf.len() < least || buf.len() > self.size() {
            return Err(ConvertError::WrongSize {
                format: self.format.name(),
                width: self.width,
                height: self.height,
                expected: self.size(),
                got: buf.len(),
            });
        }
        Ok(())
    }

    /// Line `i` of a checked buffer, without its padding.
    fn line<'a>(&self, buf: &'a [u8], i: usize) -> &'a [u8] {
        let start = i * self.bytes_per_line;
        &buf[start..start + self.width * self.format.bytes_per_pixel()]
    }
}

/// One line of pixels to 8-bit grey.
///
/// Y16 is scaled as `round(v × 255 / 65535)`, so 0 → 0, 65535 → 255 and `257 × k` → `k`
/// exactly; YUYV keeps bytes 0 and 2 of each `Y0 U Y1 V` macropixel.
fn line_to_grey(format: PixelFormat, src: &[u8], dst: &mut [u8]) {
    match format {
        PixelFormat::Grey => dst.copy_from_slice(src),
        PixelFormat::Y16 => {
            for (d, s) in dst.iter_mut().zip(src.chunks_exact(2)) {
                let v = u32::from(u16::from_le_bytes([s[0], s[1]]));
                // At most 255 by construction: (65535 × 255 + 32767) / 65535 = 255.
                *d = ((v * 255 + 32767) / 65535) as u8;
            }
        }
        PixelFormat::Yuyv => {
            for (d, s) in dst.chunks_exact_mut(2).zip(src.chunks_exact(4)) {
                d[0] = s[0];
                d[1] = s[2];
            }
        }
    }
}

fn check_dst(width: usize, frame_height: usize, dst: &[u8]) -> Result<(), ConvertError> {
    let expected = width * frame_height;
    if dst.len() != expected {
        return Err(ConvertError::Destination {
            expected,
            got: dst.len(),
        });
    }
    Ok(())
}

/// Convert one buffer holding a whole frame into `dst` (`width × height` bytes) in the
/// layout of BRIEF.md: the first field's lines on even rows, the second's on odd rows.
///
/// # Errors
/// [`ConvertError::WrongSize`] for a buffer that does not fit `layout`,
/// [`ConvertError::OddHeight`] for a two-field arrangement of odd height,
/// [`ConvertError::Destination`] for a `dst` of the wrong size, and
/// [`ConvertError::UnsupportedField`] for [`Arrangement::Alternate`], whose buffers hold one
/// field each (use [`convert_field`] or [`FieldPairer`]).
pub fn convert_frame(
    buf: &[u8],
    layout: &BufferLayout,
    arrangement: Arrangement,
    dst: &mut [u8],
) -> Result<(), ConvertError> {
    if let Arrangement::Alternate { .. } = arrangement {
        return Err(ConvertError::UnsupportedField(
            "ALTERNATE (one field per buffer) given as a whole frame".into(),
        ));
    }
    layout.check(buf)?;
    check_dst(layout.width, layout.height, dst)?;
    let h = layout.height;
    if arrangement != Arrangement::Progressive && h % 2 != 0 {
        return Err(ConvertError::OddHeight(h));
    }
    // The frame row each buffer line goes to.
    let target = |i: usize| -> usize {
        match arrangement {
            Arrangement::Woven {
                first: Parity::Bottom,
            } => i ^ 1,
            Arrangement::Sequential if i < h / 2 => 2 * i,
            Arrangement::Sequential => 2 * (i - h / 2) + 1,
            // Progressive, top first; Alternate was rejected above.
            _ => i,
        }
    };
    let w = layout.width;
    for i in 0..h {
        let row = target(i);
        line_to_grey(
            layout.format,
            layout.line(buf, i),
            &mut dst[row * w..(row + 1) * w],
        );
    }
    Ok(())
}

/// Which of a frame's two fields a buffer holds, by time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldSlot {
    /// The field captured first: even rows.
    First,
    /// The field captured second: odd rows.
    Second,
}

/// Convert one field buffer (`layout.height` lines) into its rows of a frame `dst` of
/// `width × 2·height` bytes: even rows for [`FieldSlot::First`], odd for
/// [`FieldSlot::Second`]; the other rows are left as they are.
///
/// # Errors
/// [`ConvertError::WrongSize`] and [`ConvertError::Destination`] as [`convert_frame`].
pub fn convert_field(
    buf: &[u8],
    layout: &BufferLayout,
    slot: FieldSlot,
    dst: &mut [u8],
) -> Result<(), ConvertError> {
    layout.check(buf)?;
    check_dst(layout.width, 2 * layout.height, dst)?;
    let w = layout.width;
    let offset = match slot {
        FieldSlot::First => 0,
        FieldSlot::Second => 1,
    };
    for i in 0..layout.height {
        let row = 2 * i + offset;
        line_to_grey(
            layout.format,
            layout.line(buf, i),
            &mut dst[row * w..(row + 1) * w],
        );
    }
    Ok(())
}

/// What a V4L2 buffer timestamp marks (`V4L2_BUF_FLAG_TSTAMP_SRC_*`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimestampSource {
    /// `TSTAMP_SRC_EOF` (the default): when the last byte of the buffer was captured.
    EndOfFrame,
    /// `TSTAMP_SRC_SOE`: when the exposure of the buffer's first line started.
    StartOfExposure,
}

impl TimestampSource {
    /// The source named by a buffer's flags (`V4L2_BUF_FLAG_TSTAMP_SRC_MASK` = 0x70000,
    /// `SOE` = 0x10000).
    pub fn from_flags(flags: u32) -> TimestampSource {
        if flags & 0x0007_0000 == 0x0001_0000 {
            TimestampSource::StartOfExposure
        } else {
            TimestampSource::EndOfFrame
        }
    }
}

/// The second field's instant, in microseconds, of a buffer holding both fields.
///
/// A field's instant is when its capture starts, half a frame interval apart (1/60 s at
/// 30 fps, BRIEF.md). A start-of-exposure stamp marks the first field's start, so the
/// second starts half an interval later; an end-of-frame stamp marks the second field's
/// end, half an interval after its start. Saturates at 0 for stamps near the clock's
/// origin.
pub fn frame_instant_us(timestamp_us: u64, source: TimestampSource, frame_interval_us: u64) -> u64 {
    let field = frame_interval_us / 2;
    match source {
        TimestampSource::StartOfExposure => timestamp_us.saturating_add(field),
        TimestampSource::EndOfFrame => timestamp_us.saturating_sub(field),
    }
}

/// A field buffer's own instant (its capture start), in microseconds: its stamp for
/// start of exposure, one field period (half a frame interval) before it for end of
/// frame.
pub fn field_instant_us(timestamp_us: u64, source: TimestampSource, frame_interval_us: u64) -> u64 {
    match source {
        TimestampSource::StartOfExposure => timestamp_us,
        TimestampSource::EndOfFrame => timestamp_us.saturating_sub(frame_interval_us / 2),
    }
}

/// A V4L2 `struct timeval` stamp in microseconds (negative parts, which no driver
/// produces, count as 0).
pub fn timeval_us(sec: i64, usec: i64) -> u64 {
    u64::try_from(sec)
        .unwrap_or(0)
        .saturating_mul(1_000_000)
        .saturating_add(u64::try_from(usec).unwrap_or(0))
}

/// Pairs alternate field buffers (`V4L2_FIELD_ALTERNATE`) into frames.
///
/// A frame is a field of the first parity followed by the next field, of the other
/// parity, with the following sequence number (V4L2 counts fields in `sequence` with
/// alternate fields). A field that cannot be paired — a second field without its first,
/// a first field followed by another first or by a gap in the sequence — is dropped and
/// counted, so one lost buffer costs one frame and never swaps the fields.
#[derive(Clone, Debug)]
pub struct FieldPairer {
    layout: BufferLayout,
    first: Parity,
    /// The frame being built, with the first field in it, and that field's sequence number.
    pending: Option<(Vec<u8>, u32)>,
    dropped: u64,
}

impl FieldPairer {
    /// A pairer for field buffers of `layout`, frames starting with a field of `first`.
    pub fn new(layout: BufferLayout, first: Parity) -> FieldPairer {
        FieldPairer {
            layout,
            first,
            pending: None,
            dropped: 0,
        }
    }

    /// Offer one field buffer with its parity, sequence number and instant; returns a
    /// frame when this field completes one, its instant the second field's.
    ///
    /// # Errors
    /// [`ConvertError::WrongSize`] for a buffer that does not fit the layout (the field is
    /// not counted as dropped, the pending one is kept).
    pub fn push(
        &mut self,
        buf: &[u8],
        parity: Parity,
        sequence: u32,
        instant_us: u64,
    ) -> Result<Option<GrayFrame>, ConvertError> {
        self.layout.check(buf)?;
        let (w, h) = (self.layout.width, 2 * self.layout.height);
        if parity == self.first {
            if self.pending.is_some() {
                self.dropped += 1;
            }
            let mut frame = self
                .pending
                .take()
                .map(|(f, _)| f)
                .unwrap_or_else(|| vec![0; w * h]);
            convert_field(buf, &self.layout, FieldSlot::First, &mut frame)?;
            self.pending = Some((frame, sequence));
            return Ok(None);
        }
        match self.pending.take() {
            Some((mut frame, seq)) if seq.wrapping_add(1) == sequence => {
                convert_field(buf, &self.layout, FieldSlot::Second, &mut frame)?;
                Ok(Some(GrayFrame {
                    width: w,
                    height: h,
                    data: frame,
                    capture_time_us: instant_us,
                }))
            }
            Some(_) => {
                // The first field and a second field that is not its partner.
                self.dropped += 2;
                Ok(None)
            }
            None => {
                self.dropped += 1;
                Ok(None)
            }
        }
    }

    /// Fields dropped so far because they could not be paired.
    pub fn dropped_fields(&self) -> u64 {
        self.dropped
    }
}

/// `V4L2_BUF_FLAG_ERROR`: the driver says the buffer's data may be corrupt.
pub const BUF_FLAG_ERROR: u32 = 0x0000_0040;

/// The fields of a dequeued `struct v4l2_buffer` that make a frame of it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct BufferMeta {
    /// Bytes of data in the buffer (0: the whole buffer, as some drivers report).
    pub bytesused: u32,
    /// `V4L2_BUF_FLAG_*`.
    pub flags: u32,
    /// The buffer's field (`TOP` or `BOTTOM` for alternate fields).
    pub field: u32,
    /// The driver's count of frames (of fields, for alternate fields).
    pub sequence: u32,
    /// The buffer's timestamp in microseconds.
    pub timestamp_us: u64,
}

/// Turns the buffers of a negotiated stream into frames: whole-frame buffers one by one,
/// alternate fields in pairs, each frame stamped with its second field's instant.
#[derive(Clone, Debug)]
pub struct FrameAssembler {
    layout: BufferLayout,
    arrangement: Arrangement,
    pairer: Option<FieldPairer>,
    interval_us: u64,
    dropped: u64,
}

impl FrameAssembler {
    /// An assembler for buffers of `layout` laid out as `arrangement`, `interval_us`
    /// apart (the driver's `timeperframe`).
    ///
    /// # Errors
    /// [`ConvertError::OddHeight`] when two fields would make a frame of odd height.
    pub fn new(
        layout: BufferLayout,
        arrangement: Arrangement,
        interval_us: u64,
    ) -> Result<FrameAssembler, ConvertError> {
        let h = arrangement.frame_height(layout.height);
        if arrangement != Arrangement::Progressive && h % 2 != 0 {
            return Err(ConvertError::OddHeight(h));
        }
        let pairer = match arrangement {
            Arrangement::Alternate { first } => Some(FieldPairer::new(layout, first)),
            _ => None,
        };
        Ok(FrameAssembler {
            layout,
            arrangement,
            pairer,
            interval_us,
            dropped: 0,
        })
    }

    /// Frame `(width, height)`.
    pub fn frame_size(&self) -> (usize, usize) {
        (
            self.layout.width,
            self.arrangement.frame_height(self.layout.height),
        )
    }

    /// Offer one dequeued buffer (the whole mapping; `meta.bytesused` says how much of it
    /// holds data); returns a frame when the buffer completes one. Buffers the driver
    /// flags as corrupt are dropped and counted.
    ///
    /// # Errors
    /// [`ConvertError::WrongSize`] for a buffer that does not fit the layout and
    /// [`ConvertError::UnsupportedField`] for an alternate field that is neither top nor
    /// bottom; both are counted as dropped and the stream can go on.
    pub fn push(&mut self, buf: &[u8], meta: &BufferMeta) -> Result<Option<GrayFrame>, ConvertError> {
        if meta.flags & BUF_FLAG_ERROR != 0 {
            self.dropped += 1;
            return Ok(None);
        }
        let used = match meta.bytesused as usize {
            0 => buf.len(),
            n => n.min(buf.len()),
        };
        let data = &buf[..used];
        let source = TimestampSource::from_flags(meta.flags);
        let result = match &mut self.pairer {
            Some(pairer) => {
                let parity = match meta.field {
                    field::TOP => Ok(Parity::Top),
                    field::BOTTOM => Ok(Parity::Bottom),
                    other => Err(ConvertError::UnsupportedField(format!(
                        "{} on a buffer of an ALTERNATE stream",
                        field_name(other)
                    ))),
                };
                parity.and_then(|parity| {
                    let instant = field_instant_us(meta.timestamp_us, source, self.interval_us);
                    pairer.push(data, parity, meta.sequence, instant)
                })
            }
            None => {
                let (w, h) = (self.layout.width, self.layout.height);
                let mut frame = vec![0; w * h];
                convert_frame(data, &self.layout, self.arrangement, &mut frame).map(|()| {
                    Some(GrayFrame {
                        width: w,
                        height: h,
                        data: frame,
                        capture_time_us: frame_instant_us(meta.timestamp_us, source, self.interval_us),
                    })
                })
            }
        };
        if result.is_err() {
            self.dropped += 1;
        }
        result
    }

    /// Buffers and fields dropped so far: flagged corrupt, of the wrong size, or alternate
    /// fields without a partner.
    pub fn dropped(&self) -> u64 {
        self.dropped + self.pairer.as_ref().map_or(0, FieldPairer::dropped_fields)
    }
}

#[cfg(test)]
mod tests;
