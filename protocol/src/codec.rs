//! The 64-byte frame packet.
//!
//! [`encode`] cannot fail; [`decode`] checks everything and returns a [`DecodeError`].
//! The layout is written out bit by bit in `docs/protocol.md`; in short:
//!
//! | bits | field |
//! |---|---|
//! | 0–3 | version (1) |
//! | 4, 5 | flags: face present, tracker reset |
//! | 6, 7 | reserved, zero |
//! | 8–15 | calibration epoch |
//! | 16–31 | sequence number, low 16 bits |
//! | 32–51 | capture time, whole ms modulo 2²⁰ |
//! | 52–82 | roll (11), pitch (10), yaw (10), 0.125° steps |
//! | 83–110 | translation x, y (14 each), 1/8 px steps from −320 px |
//! | 111–120 | face size, log₂ px in 1/200 steps from 16 px |
//! | 121–156 | gaze, per eye yaw and pitch (9 each), 0.25° steps |
//! | 157–170 | eye open per eye (7 each), 1/64 steps |
//! | 171–192 | per-point validity |
//! | 193–477 | point residuals, 285 bits |
//! | 478–495 | reserved, zero |
//! | 496–511 | CRC-16/CCITT-FALSE of bytes 0–61 |
//!
//! Raw pixel coordinates of 22 points would not fit. Each point is instead coded as
//! its residual from where the calibrated neutral face projects under the packet's own
//! pose, translation and scale ([`Calibration::project`]), in units of 1/192 of the
//! face size. The encoder predicts from the *dequantized* header, exactly as the
//! decoder will, so header quantization never adds to the point error: the point
//! error is at most half a residual step, 0.26 % of the face size.
//!
//! Bits are packed most significant first; every field is unsigned except the
//! residuals, which are two's complement.

use crate::calibration::{Calibration, Epoch};
use crate::params::FrameParams;
use crate::points::NUM_POINTS;
use crate::pose::Pose;

/// Every frame packet is exactly this long.
pub const PACKET_LEN: usize = 64;

/// The packet format version carried in the first four bits.
pub const PACKET_VERSION: u8 = 1;

/// Residual step as a fraction of the face size (`scale × ipd`).
pub const RESIDUAL_STEP: f32 = 1.0 / 192.0;

/// Bits of the x and y residual of each point. Brows and eye corners move little
/// relative to the rigid prediction; mouth corners, pupils (gaze) and the lower lip
/// (the jaw) move most. With [`RESIDUAL_STEP`], `b` bits cover
/// `[-2^(b-1), 2^(b-1) - 1]` steps: 6 bits ±16.7 %, 7 bits ±33 %, 8 bits ±66 % of the
/// face size. A residual outside its range saturates and the point is marked invalid.
pub const RESIDUAL_BITS: [(u32, u32); NUM_POINTS] = [
    (6, 7), // right_brow_outer
    (6, 7), // right_brow_middle
    (6, 7), // right_brow_inner
    (6, 7), // left_brow_inner
    (6, 7), // left_brow_middle
    (6, 7), // left_brow_outer
    (6, 6), // right_eye_outer
    (6, 6), // right_eye_inner
    (6, 6), // left_eye_inner
    (6, 6), // left_eye_outer
    (7, 6), // right_pupil
    (7, 6), // left_pupil
    (6, 6), // right_nostril
    (6, 6), // left_nostril
    (7, 7), // mouth_right_corner
    (6, 7), // upper_lip_right
    (6, 7), // upper_lip_center
    (6, 7), // upper_lip_left
    (7, 7), // mouth_left_corner
    (6, 8), // lower_lip_left
    (6, 8), // lower_lip_center
    (6, 8), // lower_lip_right
];

/// A uniformly quantized field: `value = min + step × code`, `code ∈ 0..=max_code`.
#[derive(Clone, Copy, Debug)]
pub struct Field {
    /// Name used in errors.
    pub name: &'static str,
    /// Width on the wire.
    pub bits: u32,
    /// The value of code 0.
    pub min: f32,
    /// The value between two codes.
    pub step: f32,
    /// The largest valid code; larger codes are a decode error.
    pub max_code: u32,
}

impl Field {
    const fn new(name: &'static str, bits: u32, min: f32, step: f32, max_code: u32) -> Field {
        Field {
            name,
            bits,
            min,
            step,
            max_code,
        }
    }

    /// The largest value the field can hold.
    pub fn max(&self) -> f32 {
        self.min + self.step * self.max_code as f32
    }

    /// The nearest code, saturating at the ends; non-finite values give the code
    /// nearest zero.
    pub fn quantize(&self, v: f32) -> u32 {
        let v = if v.is_finite() { v } else { 0.0 };
        let c = ((v - self.min) / self.step).round();
        c.clamp(0.0, self.max_code as f32) as u32
    }

    /// The value of a code.
    pub fn dequantize(&self, code: u32) -> f32 {
        self.min + self.step * code as f32
    }
}

/// Roll: ±90° in 0.125° steps.
pub const ROLL: Field = Field::new("roll", 11, -90.0, 0.125, 1440);
/// Pitch: ±60° in 0.125° steps.
pub const PITCH: Field = Field::new("pitch", 10, -60.0, 0.125, 960);
/// Yaw: ±60° in 0.125° steps.
pub const YAW: Field = Field::new("yaw", 10, -60.0, 0.125, 960);
/// Translation x or y: −320 to 1599.875 px in 1/8 px steps (frames up to 1280×720 with
/// a face partly outside).
pub const TRANSLATION: Field = Field::new("translation", 14, -320.0, 0.125, 15359);
/// log₂ of the face size in pixels: 16 to 512 px in steps of 1/200 (0.35 %).
pub const LOG2_FACE: Field = Field::new("face size", 10, 4.0, 0.005, 1000);
/// Gaze yaw or pitch: ±40° in 0.25° steps.
pub const GAZE: Field = Field::new("gaze", 9, -40.0, 0.25, 320);
/// Eye-open ratio: 0 to 1.5 in 1/64 steps.
pub const EYE_OPEN: Field = Field::new("eye open", 7, 0.0, 1.0 / 64.0, 96);

const SEQ_BITS: u32 = 16;
const TIME_BITS: u32 = 20;
const RESERVED_TAIL_BITS: u32 = 18;
const CRC_OFFSET: usize = PACKET_LEN - 2;

/// Why a packet was rejected.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DecodeError {
    /// Not 64 bytes.
    #[error("frame packet of {len} bytes; every packet is exactly {PACKET_LEN}")]
    WrongLength {
        /// The length received.
        len: usize,
    },
    /// A version this build does not speak.
    #[error("frame packet version {version}; this build decodes version {PACKET_VERSION}")]
    UnsupportedVersion {
        /// The version received.
        version: u8,
    },
    /// The checksum does not match: the bytes were damaged.
    #[error("frame packet checksum mismatch (stored {stored:#06x}, computed {computed:#06x})")]
    Checksum {
        /// The CRC in the packet.
        stored: u16,
        /// The CRC of its bytes.
        computed: u16,
    },
    /// A reserved bit is set.
    #[error("frame packet has reserved bits set")]
    ReservedBits,
    /// A field's code is past its range.
    #[error("frame packet field `{field}` has code {code}, past its maximum {max}")]
    OutOfRange {
        /// The field.
        field: &'static str,
        /// The code received.
        code: u32,
        /// The largest valid code.
        max: u32,
    },
    /// The tracker-reset flag without a face, or a no-face packet with a body.
    #[error("frame packet without a face carries face data")]
    NoFaceWithBody,
    /// The packet belongs to another calibration epoch than the one given.
    #[error("frame packet of calibration epoch {packet}, but the calibration given is epoch {calibration}")]
    EpochMismatch {
        /// The packet's epoch.
        packet: Epoch,
        /// The calibration's epoch.
        calibration: Epoch,
    },
}

/// The fields of a packet that can be read without a calibration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Header {
    /// Packet format version.
    pub version: u8,
    /// Face present.
    pub face: bool,
    /// Tracker reset.
    pub reset: bool,
    /// Calibration epoch.
    pub epoch: Epoch,
    /// Low 16 bits of the sequence number.
    pub sequence: u16,
    /// Capture time in ms modulo 2²⁰.
    pub time_ms: u32,
}

/// What the decoder extends the wrapped sequence number and capture time against:
/// the values of the latest frame decoded before (or the receiver's best estimate).
/// Each is extended to the value nearest its reference, so both survive wrap-around
/// as long as fewer than 2¹⁵ frames (18 minutes at 30 fps) and 2¹⁹ ms (8.7 minutes)
/// pass between reference and packet.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Reference {
    /// The extended sequence number of a recent frame.
    pub sequence: u64,
    /// The capture time of a recent frame, microseconds.
    pub capture_time_us: u64,
}

impl Reference {
    /// The reference a decoded frame gives for the next one.
    pub fn of(params: &FrameParams) -> Reference {
        Reference {
            sequence: params.sequence,
            capture_time_us: params.capture_time_us,
        }
    }
}

/// The value congruent to `wire` modulo 2^`bits` nearest to `reference`, never negative
/// and never past `u64::MAX`. Ties (exactly half the modulus away) resolve forward.
pub fn extend(reference: u64, wire: u64, bits: u32) -> u64 {
    extend_within(reference, wire, bits, u64::MAX)
}

/// [`extend`] with the result at most `max`, which must be at least `reference` and
/// `2^bits − 1`. Only candidates in `0..=max` are considered, so the result is always
/// congruent to `wire`: clamping the nearest candidate instead would change its low
/// bits (found by the `packet` fuzz target).
fn extend_within(reference: u64, wire: u64, bits: u32, max: u64) -> u64 {
    let m = 1i128 << bits;
    let r = reference as i128;
    let base = r - r.rem_euclid(m) + (wire as i128 & (m - 1));
    // `base` is in range unless it passes `max`; then `base - m` is, since
    // `base - m < r - r mod m + 1 <= r + 1`, and `base - m >= 0` as `max >= m - 1`.
    [base - m, base, base + m]
        .into_iter()
        .filter(|&c| (0..=max as i128).contains(&c))
        .min_by_key(|&c| ((c - r).abs(), c < r))
        .map_or(reference.min(max), |c| c as u64)
}

struct BitWriter {
    buf: [u8; PACKET_LEN],
    pos: usize,
}

impl BitWriter {
    fn put(&mut self, v: u32, n: u32) {
        debug_assert!(n == 32 || v >> n == 0, "{v} does not fit {n} bits");
        for i in (0..n).rev() {
            if (v >> i) & 1 == 1 {
                self.buf[self.pos / 8] |= 0x80 >> (self.pos % 8);
            }
            self.pos += 1;
        }
    }

    fn put_signed(&mut self, v: i32, n: u32) {
        self.put((v as u32) & ((1u32 << n) - 1), n);
    }
}

struct BitReader<'a> {
    buf: &'a [u8; PACKET_LEN],
    pos: usize,
}

impl BitReader<'_> {
    fn get(&mut self, n: u32) -> u32 {
        let mut v = 0;
        for _ in 0..n {
            let bit = (self.buf[self.pos / 8] >> (7 - self.pos % 8)) & 1;
            v = (v << 1) | bit as u32;
            self.pos += 1;
        }
        v
    }

    fn get_signed(&mut self, n: u32) -> i32 {
        let v = self.get(n);
        ((v << (32 - n)) as i32) >> (32 - n)
    }

    fn field(&mut self, f: &Field) -> Result<f32, DecodeError> {
        let code = self.get(f.bits);
        if code > f.max_code {
            return Err(DecodeError::OutOfRange {
                field: f.name,
                code,
                max: f.max_code,
            });
        }
        Ok(f.dequantize(code))
    }
}

/// CRC-16/CCITT-FALSE (polynomial 0x1021, initial value 0xFFFF, no reflection).
///
/// QUIC's AEAD already protects packets in flight; the checksum is for packet files
/// and anything else that carries packets without it.
pub fn crc16(data: &[u8]) -> u16 {
    let mut crc = 0xFFFFu16;
    for &b in data {
        crc ^= (b as u16) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x1021
            } else {
                crc << 1
            };
        }
    }
    crc
}

/// The header fields as the decoder will see them, with the dequantized values the
/// points are predicted from.
struct Quantized {
    pose: Pose,
    translation: [f32; 2],
    face_px: f32,
}

fn header_valid(p: &FrameParams, calib: &Calibration) -> bool {
    let finite = p
        .pose
        .to_array()
        .iter()
        .chain(&p.translation)
        .all(|v| v.is_finite());
    finite && p.scale.is_finite() && p.scale > 0.0 && calib.ipd > 0.0
}

/// Encode one frame against the calibration of its epoch.
///
/// Out-of-range values saturate: a point whose residual does not fit is sent at the
/// end of its range and marked invalid; angles, translation, size, gaze and eye-open
/// clamp to their fields. A frame whose pose, translation or scale is not finite, or
/// whose scale is not positive, is sent as "no face". `params.epoch` is written as
/// given; the caller pairs it with the right calibration.
pub fn encode(params: &FrameParams, calib: &Calibration) -> [u8; PACKET_LEN] {
    let mut w = BitWriter {
        buf: [0; PACKET_LEN],
        pos: 0,
    };
    let face = params.face && header_valid(params, calib);
    w.put(PACKET_VERSION as u32, 4);
    w.put(face as u32, 1);
    w.put((face && params.reset) as u32, 1);
    w.put(0, 2);
    w.put(params.epoch as u32, 8);
    w.put((params.sequence & 0xFFFF) as u32, SEQ_BITS);
    w.put(
        ((params.capture_time_us / 1000) & ((1 << TIME_BITS) - 1)) as u32,
        TIME_BITS,
    );
    if face {
        let mut codes = [0u32; 3];
        for (c, (f, v)) in codes.iter_mut().zip([
            (ROLL, params.pose.roll_deg),
            (PITCH, params.pose.pitch_deg),
            (YAW, params.pose.yaw_deg),
        ]) {
            *c = f.quantize(v);
            w.put(*c, f.bits);
        }
        let tx = TRANSLATION.quantize(params.translation[0]);
        let ty = TRANSLATION.quantize(params.translation[1]);
        w.put(tx, TRANSLATION.bits);
        w.put(ty, TRANSLATION.bits);
        let size = LOG2_FACE.quantize((params.scale * calib.ipd).log2());
        w.put(size, LOG2_FACE.bits);
        for eye in params.gaze_deg {
            for v in eye {
                w.put(GAZE.quantize(v), GAZE.bits);
            }
        }
        for v in params.eye_open {
            w.put(EYE_OPEN.quantize(v), EYE_OPEN.bits);
        }
        let q = Quantized {
            pose: Pose {
                roll_deg: ROLL.dequantize(codes[0]),
                pitch_deg: PITCH.dequantize(codes[1]),
                yaw_deg: YAW.dequantize(codes[2]),
            },
            translation: [TRANSLATION.dequantize(tx), TRANSLATION.dequantize(ty)],
            face_px: LOG2_FACE.dequantize(size).exp2(),
        };
        let predicted = calib.project(q.pose, q.translation, q.face_px / calib.ipd);
        let unit = q.face_px * RESIDUAL_STEP;
        let mut valid = params.valid;
        let mut residuals = [[0i32; 2]; NUM_POINTS];
        for i in 0..NUM_POINTS {
            let (bx, by) = RESIDUAL_BITS[i];
            for (axis, bits) in [(0, bx), (1, by)] {
                let lo = -(1i32 << (bits - 1));
                let hi = (1i32 << (bits - 1)) - 1;
                let r = (params.points[i][axis] - predicted[i][axis]) / unit;
                if !r.is_finite() {
                    valid[i] = false;
                    continue;
                }
                let k = r.round();
                if k < lo as f32 || k > hi as f32 {
                    valid[i] = false;
                }
                residuals[i][axis] = (k.clamp(lo as f32, hi as f32)) as i32;
            }
        }
        for v in valid {
            w.put(v as u32, 1);
        }
        for (i, r) in residuals.iter().enumerate() {
            let (bx, by) = RESIDUAL_BITS[i];
            w.put_signed(r[0], bx);
            w.put_signed(r[1], by);
        }
    }
    let crc = crc16(&w.buf[..CRC_OFFSET]);
    w.buf[CRC_OFFSET..].copy_from_slice(&crc.to_be_bytes());
    w.buf
}

/// Read the header: length, checksum, version, reserved bits and flags are checked.
///
/// # Errors
/// [`DecodeError::WrongLength`], [`DecodeError::Checksum`],
/// [`DecodeError::UnsupportedVersion`], [`DecodeError::ReservedBits`],
/// [`DecodeError::NoFaceWithBody`].
pub fn peek(bytes: &[u8]) -> Result<Header, DecodeError> {
    let buf: &[u8; PACKET_LEN] = bytes
        .try_into()
        .map_err(|_| DecodeError::WrongLength { len: bytes.len() })?;
    let version = buf[0] >> 4;
    if version != PACKET_VERSION {
        return Err(DecodeError::UnsupportedVersion { version });
    }
    let stored = u16::from_be_bytes([buf[CRC_OFFSET], buf[CRC_OFFSET + 1]]);
    let computed = crc16(&buf[..CRC_OFFSET]);
    if stored != computed {
        return Err(DecodeError::Checksum { stored, computed });
    }
    let mut r = BitReader { buf, pos: 4 };
    let face = r.get(1) == 1;
    let reset = r.get(1) == 1;
    if r.get(2) != 0 {
        return Err(DecodeError::ReservedBits);
    }
    let epoch = r.get(8) as u8;
    let sequence = r.get(SEQ_BITS) as u16;
    let time_ms = r.get(TIME_BITS);
    if !face {
        // Everything between the time and the checksum must be zero.
        let body_start = (r.pos / 8) + 1;
        let tail_bits = r.get((8 - r.pos % 8) as u32 % 8);
        if reset || tail_bits != 0 || buf[body_start..CRC_OFFSET].iter().any(|&b| b != 0) {
            return Err(DecodeError::NoFaceWithBody);
        }
    } else {
        let mut tail = BitReader {
            buf,
            pos: CRC_OFFSET * 8 - RESERVED_TAIL_BITS as usize,
        };
        if tail.get(RESERVED_TAIL_BITS) != 0 {
            return Err(DecodeError::ReservedBits);
        }
    }
    Ok(Header {
        version,
        face,
        reset,
        epoch,
        sequence,
        time_ms,
    })
}

/// Decode one packet against the calibration of its epoch, extending its sequence
/// number and capture time against `reference` (see [`Reference`]).
///
/// # Errors
/// Every error of [`peek`]; [`DecodeError::EpochMismatch`] when `calib` is of another
/// epoch; [`DecodeError::OutOfRange`] for a field code past its range.
pub fn decode(bytes: &[u8], calib: &Calibration, reference: Reference) -> Result<FrameParams, DecodeError> {
    let h = peek(bytes)?;
    if h.face && h.epoch != calib.epoch {
        return Err(DecodeError::EpochMismatch {
            packet: h.epoch,
            calibration: calib.epoch,
        });
    }
    let sequence = extend(reference.sequence, h.sequence as u64, SEQ_BITS);
    // Bounded so that the time in microseconds cannot overflow.
    let time_ms = extend_within(
        reference.capture_time_us / 1000,
        h.time_ms as u64,
        TIME_BITS,
        u64::MAX / 1000,
    );
    let mut p = FrameParams::no_face(sequence, time_ms * 1000, h.epoch);
    if !h.face {
        return Ok(p);
    }
    let buf: &[u8; PACKET_LEN] = bytes.try_into().expect("length checked by peek");
    let mut r = BitReader { buf, pos: 52 };
    p.face = true;
    p.reset = h.reset;
    p.pose = Pose {
        roll_deg: r.field(&ROLL)?,
        pitch_deg: r.field(&PITCH)?,
        yaw_deg: r.field(&YAW)?,
    };
    p.translation = [r.field(&TRANSLATION)?, r.field(&TRANSLATION)?];
    let face_px = r.field(&LOG2_FACE)?.exp2();
    p.scale = face_px / calib.ipd;
    for eye in &mut p.gaze_deg {
        for v in eye.iter_mut() {
            *v = r.field(&GAZE)?;
        }
    }
    for v in &mut p.eye_open {
        *v = r.field(&EYE_OPEN)?;
    }
    for v in &mut p.valid {
        *v = r.get(1) == 1;
    }
    let predicted = calib.project(p.pose, p.translation, p.scale);
    let unit = face_px * RESIDUAL_STEP;
    for i in 0..NUM_POINTS {
        let (bx, by) = RESIDUAL_BITS[i];
        let rx = r.get_signed(bx) as f32;
        let ry = r.get_signed(by) as f32;
        p.points[i] = [predicted[i][0] + rx * unit, predicted[i][1] + ry * unit];
    }
    debug_assert_eq!(r.pos, CRC_OFFSET * 8 - RESERVED_TAIL_BITS as usize);
    Ok(p)
}

/// A representative face frame against `calib`: a 110 px face turned a little, the jaw
/// slightly open, one eye a little shut. For benches and examples, so that every
/// figure of the codec's speed is taken on the same frame.
pub fn sample_frame(calib: &Calibration) -> FrameParams {
    let mut p = FrameParams::no_face(1, 33_333, calib.epoch);
    p.face = true;
    p.pose = Pose {
        roll_deg: 4.0,
        pitch_deg: -7.0,
        yaw_deg: 12.0,
    };
    p.translation = [320.0, 220.0];
    p.scale = 110.0 / calib.ipd;
    p.points = calib.project(p.pose, p.translation, p.scale);
    p.points[20][1] += 0.08 * 110.0;
    p.valid = [true; NUM_POINTS];
    p.eye_open = [0.9, 1.0];
    p
}

/// Split a packet file (packets back to back) into packets.
///
/// # Errors
/// [`DecodeError::WrongLength`] with the length of the incomplete last packet when the
/// file's length is not a multiple of 64 bytes; the complete packets before it are
/// still returned through `Ok` of the iterator's items.
pub fn packets(file: &[u8]) -> impl Iterator<Item = Result<&[u8], DecodeError>> {
    file.chunks(PACKET_LEN).map(|c| {
        if c.len() == PACKET_LEN {
            Ok(c)
        } else {
            Err(DecodeError::WrongLength { len: c.len() })
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_adds_up_to_64_bytes() {
        let header = 4 + 2 + 2 + 8 + SEQ_BITS + TIME_BITS;
        let fields = ROLL.bits
            + PITCH.bits
            + YAW.bits
            + 2 * TRANSLATION.bits
            + LOG2_FACE.bits
            + 4 * GAZE.bits
            + 2 * EYE_OPEN.bits;
        let residuals: u32 = RESIDUAL_BITS.iter().map(|(x, y)| x + y).sum();
        assert_eq!(header, 52);
        assert_eq!(header + fields + NUM_POINTS as u32 + residuals, 478);
        assert_eq!(478 + RESERVED_TAIL_BITS + 16, PACKET_LEN as u32 * 8);
    }

    #[test]
    fn fields_fit_their_bits() {
        for f in [ROLL, PITCH, YAW, TRANSLATION, LOG2_FACE, GAZE, EYE_OPEN] {
            assert!(f.max_code < 1 << f.bits, "{}", f.name);
            assert!(f.max_code >= (1 << (f.bits - 1)), "{} wastes a bit", f.name);
        }
        assert_eq!(ROLL.max(), 90.0);
        assert_eq!(YAW.max(), 60.0);
        assert_eq!(GAZE.max(), 40.0);
        assert_eq!(EYE_OPEN.max(), 1.5);
        assert!((LOG2_FACE.max().exp2() - 512.0).abs() < 1e-3);
    }

    #[test]
    fn crc_check_value() {
        assert_eq!(crc16(b"123456789"), 0x29B1);
    }

    #[test]
    fn extend_picks_the_nearest() {
        assert_eq!(extend(0, 5, 16), 5);
        assert_eq!(extend(65_530, 3, 16), 65_539);
        assert_eq!(extend(65_539, 65_530, 16), 65_530);
        assert_eq!(extend(10, 65_535, 16), 65_535, "never negative");
        assert_eq!(extend(1 << 40, 0, 16), 1 << 40);
        assert_eq!(extend(u64::MAX - 2, 0xFFFF, 16), u64::MAX);
        for r in [0u64, 1, 32_767, 32_768, 65_535, 65_536, 1_000_000] {
            for d in [0i64, 1, -1, 100, -100, 32_767, -32_767] {
                let v = r as i64 + d;
                if v < 0 {
                    continue;
                }
                assert_eq!(extend(r, v as u64 & 0xFFFF, 16), v as u64, "r={r} d={d}");
            }
        }
    }

    /// Regression (fuzz target `packet`): near `u64::MAX` the nearest candidate was
    /// clamped to `u64::MAX`, which changed its low bits.
    #[test]
    fn extend_keeps_the_wire_bits_at_the_top_of_the_range() {
        assert_eq!(extend(u64::MAX, 0, 16), u64::MAX - 0xFFFF);
        assert_eq!(extend(u64::MAX - 0xA3, 0, 16), u64::MAX - 0xFFFF);
        for r in [u64::MAX, u64::MAX - 1, u64::MAX - 0x8000, u64::MAX - 0xFFFF] {
            for wire in [0u64, 1, 0x7FFF, 0x8000, 0xFFFE, 0xFFFF] {
                assert_eq!(extend(r, wire, 16) & 0xFFFF, wire, "r={r:#x} wire={wire:#x}");
            }
        }
        assert_eq!(extend(1000, 15, 4), 1007);
        assert_eq!(extend_within(1000, 15, 4, 1000), 991, "1007 would pass the bound");
    }

    /// Regression (fuzz target `packet`): a reference time near `u64::MAX` µs made the
    /// extended time in ms overflow when multiplied back to µs.
    #[test]
    fn decode_against_a_reference_at_the_end_of_time_does_not_overflow() {
        let calib = Calibration::generic();
        let packet = encode(&FrameParams::no_face(0, 0, 0), &calib);
        let reference = Reference {
            sequence: u64::MAX - 0xA3,
            capture_time_us: u64::MAX,
        };
        let p = decode(&packet, &calib, reference).unwrap();
        assert_eq!(p.sequence, u64::MAX - 0xFFFF);
        assert_eq!((p.capture_time_us / 1000) % (1 << TIME_BITS), 0);
        assert!(p.capture_time_us / 1000 <= u64::MAX / 1000);
    }
}
