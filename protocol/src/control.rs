//! Control messages: the reliable side of a session, on one bidirectional QUIC stream.
//!
//! Each message is a 4-byte big-endian length followed by that many bytes of bincode 2
//! (fixed-width integers, big-endian). The length is checked against
//! [`MAX_CONTROL_LEN`] before any buffer is grown for the body, so a peer cannot make
//! the receiver allocate more than that per message. Decoding is sans-IO: feed bytes as
//! they come to a [`ControlDecoder`] and take messages out.

use serde::{Deserialize, Serialize};

use crate::calibration::Calibration;
use crate::camera::Pinhole;

/// The version of the whole protocol: control messages and the frame packet.
/// A peer with another version is refused with [`RefuseReason::VersionMismatch`].
pub const PROTOCOL_VERSION: u16 = 2;

/// The largest control message body, in bytes. The largest legitimate message (a
/// Calibration, about 280 bytes, or a Hello with the longest token and avatar name) is
/// far below it.
pub const MAX_CONTROL_LEN: usize = 4096;

/// The highest frame rate a Hello may announce.
pub const MAX_FPS: f32 = 240.0;

/// The longest call token or avatar name accepted, in bytes.
pub const MAX_TEXT_LEN: usize = 256;

/// Length of the frame-length prefix.
const PREFIX: usize = 4;

/// A message on the control stream.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Control {
    /// The first message of each side that will send frames.
    Hello(Hello),
    /// The answer to an accepted Hello.
    Welcome(Welcome),
    /// The answer to a refused Hello; the sender closes after it.
    Refuse(Refuse),
    /// The neutral layout frames of its epoch are coded against. Sent before the first
    /// frame of each epoch.
    Calibration(Calibration),
    /// The end of a call.
    Bye(Bye),
    /// A clock probe: `t_us` is the sender's clock when it was sent (NTP-style offset
    /// estimation; RFC 5905 section 8).
    Ping {
        /// Matches the Pong to its Ping.
        id: u32,
        /// The pinger's clock at transmission, microseconds.
        t_us: u64,
    },
    /// The answer to a Ping.
    Pong {
        /// The Ping's id.
        id: u32,
        /// The Ping's `t_us`, echoed.
        origin_us: u64,
        /// The ponger's clock when the Ping arrived.
        receive_us: u64,
        /// The ponger's clock when the Pong left.
        transmit_us: u64,
    },
}

/// What a frame sender says about itself. Its `Debug` output shows whether a call
/// token is present, never the token, so logging a Hello cannot leak it.
#[derive(Clone, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    /// Must equal [`PROTOCOL_VERSION`].
    pub version: u16,
    /// Frames per second the sender will send.
    pub fps: f32,
    /// Camera frame size, pixels.
    pub frame_width: u16,
    /// Camera frame size, pixels.
    pub frame_height: u16,
    /// The call token, when the receiver requires one.
    pub call_token: Option<String>,
    /// The avatar the sender would like to be shown as.
    pub avatar: Option<String>,
    /// The sender's camera, when it knows it: its calibrations are then metric and the
    /// receiver inverts this pinhole rather than weak perspective (see [`Pinhole`]). A
    /// Hello whose camera fails [`Pinhole::validate`] is invalid.
    pub camera: Option<Pinhole>,
}

impl std::fmt::Debug for Hello {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Hello")
            .field("version", &self.version)
            .field("fps", &self.fps)
            .field("frame_width", &self.frame_width)
            .field("frame_height", &self.frame_height)
            .field("call_token", &self.call_token.as_ref().map(|_| "<redacted>"))
            .field("avatar", &self.avatar)
            .finish()
    }
}

impl Hello {
    /// A Hello of this protocol version with no token, no avatar wish and no camera.
    pub fn new(fps: f32, frame_width: u16, frame_height: u16) -> Hello {
        Hello {
            version: PROTOCOL_VERSION,
            fps,
            frame_width,
            frame_height,
            call_token: None,
            avatar: None,
            camera: None,
        }
    }
}

/// An accepted Hello.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Welcome {
    /// The receiver's protocol version.
    pub version: u16,
    /// The avatar the receiver will show.
    pub avatar: String,
}

/// A refused Hello.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Refuse {
    /// Why.
    pub reason: RefuseReason,
}

/// Why a Hello was refused.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, thiserror::Error)]
#[non_exhaustive]
pub enum RefuseReason {
    /// The protocol versions differ.
    #[error(
        "protocol version mismatch: the receiver speaks version {receiver}, the sender {sender}; run the same facecast release on both ends"
    )]
    VersionMismatch {
        /// The receiver's version.
        receiver: u16,
        /// The sender's version.
        sender: u16,
    },
    /// The receiver requires a call token and none or a wrong one came.
    #[error("call token missing or wrong; ask the receiver for its token and pass it with --token")]
    BadToken,
    /// The receiver is already in a call.
    #[error("the receiver is busy with another call; try again when it has ended")]
    Busy,
    /// The Hello's fields are out of range.
    #[error("invalid Hello: {0}")]
    Invalid(String),
    /// The receiver admits only callers whose client certificate it has pinned, and
    /// the caller presented none or another one.
    #[error(
        "the receiver admits only pinned client certificates; call with your identity and have the receiver pin its fingerprint"
    )]
    ClientNotPinned,
}

/// The end of a call.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bye {
    /// Why the call ends, for the log.
    pub reason: String,
    /// How many frames this side sent, so the other can count its losses.
    pub frames_sent: u64,
}

/// What can be wrong with control-stream bytes.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ControlError {
    /// The length prefix announces a message over the limit.
    #[error("control message of {len} bytes announced; the limit is {MAX_CONTROL_LEN}")]
    TooLong {
        /// The announced length.
        len: usize,
    },
    /// The body is not a control message.
    #[error("malformed control message: {0}")]
    Malformed(String),
    /// The message decoded but its content is out of range.
    #[error("invalid control message: {0}")]
    Invalid(&'static str),
    /// The stream ended inside a message.
    #[error("control stream ended inside a message ({pending} bytes pending)")]
    Truncated {
        /// Bytes received of the unfinished message.
        pending: usize,
    },
}

fn config() -> impl bincode::config::Config {
    bincode::config::standard()
        .with_fixed_int_encoding()
        .with_big_endian()
        .with_limit::<MAX_CONTROL_LEN>()
}

impl Control {
    /// The message's kind, for logs and close reasons: never a peer's text fields (a
    /// Hello's call token, for one).
    pub fn kind(&self) -> &'static str {
        match self {
            Control::Hello(_) => "Hello",
            Control::Welcome(_) => "Welcome",
            Control::Refuse(_) => "Refuse",
            Control::Calibration(_) => "Calibration",
            Control::Bye(_) => "Bye",
            Control::Ping { .. } => "Ping",
            Control::Pong { .. } => "Pong",
        }
    }

    /// The message with its length prefix, ready for the stream.
    ///
    /// # Errors
    /// [`ControlError::TooLong`] when the message would exceed [`MAX_CONTROL_LEN`] (a
    /// token or avatar name over [`MAX_TEXT_LEN`] is refused the same way by
    /// [`Control::validate`]).
    pub fn to_frame(&self) -> Result<Vec<u8>, ControlError> {
        self.validate()?;
        let body = bincode::serde::encode_to_vec(self, config())
            .map_err(|e| ControlError::Malformed(e.to_string()))?;
        if body.len() > MAX_CONTROL_LEN {
            return Err(ControlError::TooLong { len: body.len() });
        }
        let mut out = Vec::with_capacity(PREFIX + body.len());
        out.extend_from_slice(&(body.len() as u32).to_be_bytes());
        out.extend_from_slice(&body);
        Ok(out)
    }

    /// Decode one message body (without its prefix).
    ///
    /// # Errors
    /// [`ControlError::Malformed`] for bytes that are not exactly one message,
    /// [`ControlError::Invalid`] for one whose fields are out of range.
    pub fn from_body(body: &[u8]) -> Result<Control, ControlError> {
        if body.len() > MAX_CONTROL_LEN {
            return Err(ControlError::TooLong { len: body.len() });
        }
        let (msg, used): (Control, usize) = bincode::serde::decode_from_slice(body, config())
            .map_err(|e| ControlError::Malformed(e.to_string()))?;
        if used != body.len() {
            return Err(ControlError::Malformed(format!(
                "{} trailing bytes",
                body.len() - used
            )));
        }
        msg.validate()?;
        Ok(msg)
    }

    /// Check the fields a peer controls.
    ///
    /// # Errors
    /// [`ControlError::Invalid`] naming the first bad field.
    pub fn validate(&self) -> Result<(), ControlError> {
        let text = |s: &Option<String>| s.as_ref().is_none_or(|s| s.len() <= MAX_TEXT_LEN);
        match self {
            Control::Hello(h) => {
                if !(h.fps.is_finite() && h.fps > 0.0 && h.fps <= MAX_FPS) {
                    return Err(ControlError::Invalid("Hello.fps must be in (0, 240]"));
                }
                if h.frame_width == 0 || h.frame_height == 0 {
                    return Err(ControlError::Invalid("Hello frame size must not be zero"));
                }
                if !text(&h.call_token) || !text(&h.avatar) {
                    return Err(ControlError::Invalid("Hello token or avatar name too long"));
                }
                if let Some(c) = &h.camera {
                    c.validate().map_err(ControlError::Invalid)?;
                }
            }
            Control::Welcome(w) if w.avatar.len() > MAX_TEXT_LEN => {
                return Err(ControlError::Invalid("Welcome avatar name too long"));
            }
            Control::Refuse(Refuse {
                reason: RefuseReason::Invalid(s),
            }) if s.len() > MAX_TEXT_LEN => {
                return Err(ControlError::Invalid("Refuse reason too long"));
            }
            Control::Calibration(c) => c.validate().map_err(ControlError::Invalid)?,
            Control::Bye(b) if b.reason.len() > MAX_TEXT_LEN => {
                return Err(ControlError::Invalid("Bye reason too long"));
            }
            _ => {}
        }
        Ok(())
    }
}

/// Bytes of a Hello frame whose layout is the same in every protocol version: the
/// length prefix (4), the variant index 0 of [`Control::Hello`] (4) and
/// [`Hello::version`] (2). Whatever a later version changes, it keeps these, so that a
/// receiver can name a version mismatch even when it cannot decode the rest.
pub const HELLO_VERSION_PREFIX: usize = PREFIX + 4 + 2;

/// The protocol version of a Hello frame from its first [`HELLO_VERSION_PREFIX`] bytes,
/// or `None` if `frame` is shorter or is not a Hello.
pub fn hello_version(frame: &[u8]) -> Option<u16> {
    let head = frame.get(..HELLO_VERSION_PREFIX)?;
    if head[PREFIX..PREFIX + 4] != [0, 0, 0, 0] {
        return None;
    }
    Some(u16::from_be_bytes([head[PREFIX + 4], head[PREFIX + 5]]))
}

/// Incremental decoder for the control stream.
///
/// Holds at most one unfinished message: [`ControlDecoder::feed`] takes bytes,
/// [`ControlDecoder::next_message`] returns complete messages in order.
#[derive(Debug, Default)]
pub struct ControlDecoder {
    buf: Vec<u8>,
}

impl ControlDecoder {
    /// An empty decoder.
    pub fn new() -> ControlDecoder {
        ControlDecoder::default()
    }

    /// Append bytes from the stream.
    ///
    /// # Errors
    /// [`ControlError::TooLong`] as soon as the pending message's length prefix is
    /// complete and over the limit, before any of its body is stored. A later
    /// message's prefix in the same chunk is checked by
    /// [`ControlDecoder::next_message`], so the decoder holds at most one chunk beyond
    /// the message it assembles.
    pub fn feed(&mut self, mut data: &[u8]) -> Result<(), ControlError> {
        if self.buf.len() < PREFIX {
            let take = (PREFIX - self.buf.len()).min(data.len());
            self.buf.extend_from_slice(&data[..take]);
            data = &data[take..];
            self.check_prefix()?;
        }
        self.buf.extend_from_slice(data);
        Ok(())
    }

    fn check_prefix(&self) -> Result<(), ControlError> {
        if self.buf.len() >= PREFIX {
            let len = u32::from_be_bytes(self.buf[..PREFIX].try_into().expect("4 bytes")) as usize;
            if len > MAX_CONTROL_LEN {
                return Err(ControlError::TooLong { len });
            }
        }
        Ok(())
    }

    /// The next complete message, or `None` when more bytes are needed.
    ///
    /// # Errors
    /// As [`Control::from_body`]; the bad message is consumed, so the caller can close
    /// the stream with the reason.
    pub fn next_message(&mut self) -> Result<Option<Control>, ControlError> {
        self.check_prefix()?;
        if self.buf.len() < PREFIX {
            return Ok(None);
        }
        let len = u32::from_be_bytes(self.buf[..PREFIX].try_into().expect("4 bytes")) as usize;
        if self.buf.len() < PREFIX + len {
            return Ok(None);
        }
        let result = Control::from_body(&self.buf[PREFIX..PREFIX + len]);
        self.buf.drain(..PREFIX + len);
        result.map(Some)
    }

    /// Bytes held: the unfinished message and, right after [`ControlDecoder::feed`],
    /// the rest of the chunk fed. Once [`ControlDecoder::next_message`] has returned
    /// `None` this is below 4 + [`MAX_CONTROL_LEN`], whatever a peer sent.
    pub fn buffered(&self) -> usize {
        self.buf.len()
    }

    /// Call when the stream has ended: an error if it ended inside a message.
    ///
    /// # Errors
    /// [`ControlError::Truncated`] when bytes of an unfinished message are pending.
    pub fn finish(&self) -> Result<(), ControlError> {
        match self.buf.len() {
            0 => Ok(()),
            pending => Err(ControlError::Truncated { pending }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all_kinds() -> Vec<Control> {
        vec![
            Control::Hello(Hello {
                call_token: Some("s3cret".into()),
                avatar: Some("female".into()),
                camera: Some(Pinhole::centred(1050.0, 640, 480)),
                ..Hello::new(30.0, 640, 480)
            }),
            Control::Welcome(Welcome {
                version: PROTOCOL_VERSION,
                avatar: "male".into(),
            }),
            Control::Refuse(Refuse {
                reason: RefuseReason::VersionMismatch {
                    receiver: 1,
                    sender: 2,
                },
            }),
            Control::Calibration(Calibration::generic()),
            Control::Bye(Bye {
                reason: "done".into(),
                frames_sent: 300,
            }),
            Control::Ping { id: 7, t_us: 1 << 40 },
            Control::Pong {
                id: 7,
                origin_us: 1,
                receive_us: 2,
                transmit_us: 3,
            },
        ]
    }

    #[test]
    fn every_message_round_trips_byte_by_byte() {
        let stream: Vec<u8> = all_kinds().iter().flat_map(|m| m.to_frame().unwrap()).collect();
        let mut dec = ControlDecoder::new();
        let mut got = Vec::new();
        for b in stream {
            dec.feed(&[b]).unwrap();
            while let Some(m) = dec.next_message().unwrap() {
                got.push(m);
            }
        }
        dec.finish().unwrap();
        assert_eq!(got, all_kinds());
    }

    #[test]
    fn hello_version_reads_the_fixed_prefix() {
        let hello = Control::Hello(Hello {
            version: 0x1234,
            ..Hello::new(30.0, 640, 480)
        });
        let frame = hello.to_frame().unwrap();
        assert_eq!(hello_version(&frame), Some(0x1234));
        assert_eq!(hello_version(&frame[..HELLO_VERSION_PREFIX - 1]), None);
        let bye = Control::Bye(Bye {
            reason: "x".into(),
            frames_sent: 0,
        });
        assert_eq!(hello_version(&bye.to_frame().unwrap()), None);
    }

    #[test]
    fn golden_bye_bytes() {
        // Variant index 4 as u32, string as u64 length + bytes, u64 frames: all big-endian.
        let bytes = Control::Bye(Bye {
            reason: "ok".into(),
            frames_sent: 2,
        })
        .to_frame()
        .unwrap();
        let expect: &[u8] = &[
            0, 0, 0, 22, // prefix
            0, 0, 0, 4, // variant
            0, 0, 0, 0, 0, 0, 0, 2, b'o', b'k', // reason
            0, 0, 0, 0, 0, 0, 0, 2, // frames_sent
        ];
        assert_eq!(bytes, expect);
    }

    #[test]
    fn oversized_prefix_is_refused_before_the_body() {
        let mut dec = ControlDecoder::new();
        let err = dec.feed(&u32::MAX.to_be_bytes()).unwrap_err();
        assert_eq!(
            err,
            ControlError::TooLong {
                len: u32::MAX as usize
            }
        );
    }

    #[test]
    fn bad_bodies_are_errors() {
        // Unknown variant.
        assert!(matches!(
            Control::from_body(&[0, 0, 0, 99]),
            Err(ControlError::Malformed(_))
        ));
        // String length far beyond the body.
        assert!(Control::from_body(&[0, 0, 0, 4, 0xff, 0xff, 0xff, 0xff, 0, 0, 0, 0]).is_err());
        // Trailing bytes.
        let mut ok = Control::Ping { id: 1, t_us: 2 }.to_frame().unwrap();
        ok.push(0);
        assert!(matches!(
            Control::from_body(&ok[4..]),
            Err(ControlError::Malformed(_))
        ));
        // A calibration whose ipd disagrees with its points.
        let mut c = Calibration::generic();
        c.ipd = 10.0;
        let body = bincode::serde::encode_to_vec(Control::Calibration(c), config()).unwrap();
        assert!(matches!(Control::from_body(&body), Err(ControlError::Invalid(_))));
        // Truncated stream.
        let mut dec = ControlDecoder::new();
        dec.feed(&Control::Ping { id: 1, t_us: 2 }.to_frame().unwrap()[..7])
            .unwrap();
        assert_eq!(dec.next_message().unwrap(), None);
        assert_eq!(dec.finish(), Err(ControlError::Truncated { pending: 7 }));
    }

    #[test]
    fn long_texts_are_refused() {
        let h = Hello {
            call_token: Some("x".repeat(MAX_TEXT_LEN + 1)),
            ..Hello::new(30.0, 640, 480)
        };
        assert!(matches!(
            Control::Hello(h).to_frame(),
            Err(ControlError::Invalid(_))
        ));
    }

    #[test]
    fn a_hello_with_a_camera_no_lens_has_is_invalid() {
        for focal_px in [f32::NAN, 0.0, -1050.0, f32::INFINITY] {
            let h = Hello {
                camera: Some(Pinhole {
                    focal_px,
                    principal: [319.5, 239.5],
                }),
                ..Hello::new(30.0, 640, 480)
            };
            assert!(
                matches!(Control::Hello(h).to_frame(), Err(ControlError::Invalid(_))),
                "{focal_px}"
            );
        }
        let good = Hello {
            camera: Some(Pinhole::centred(1050.0, 640, 480)),
            ..Hello::new(30.0, 640, 480)
        };
        assert!(Control::Hello(good).to_frame().is_ok());
    }

    proptest::proptest! {
        #[test]
        fn random_bytes_never_panic(data in proptest::collection::vec(proptest::num::u8::ANY, 0..600)) {
            let mut dec = ControlDecoder::new();
            if dec.feed(&data).is_ok() {
                while let Ok(Some(_)) = dec.next_message() {}
            }
        }
    }
}
