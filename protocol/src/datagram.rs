//! The frame datagram: one 64-byte packet, or with redundancy two of them.
//!
//! A sender in redundancy mode (`facecast-sender send --redundancy`) puts in each QUIC
//! datagram (RFC 9221) the packet of the current frame followed by the packet of the
//! frame just before it, so that a single lost datagram costs no frame: the next one
//! carries its packet again. Each packet stays exactly [`PACKET_LEN`] bytes with its own
//! header and checksum; the datagram says which layout it is by its length alone:
//!
//! | length | content |
//! |---|---|
//! | 64 | the current frame's packet |
//! | 128 | the current frame's packet, then the previous frame's packet |
//!
//! Any other length is rejected. In a 128-byte datagram both halves must pass
//! [`codec::peek`] (version, checksum, reserved bits), belong to one calibration epoch,
//! and the second's sequence number must be the first's minus one (modulo 2¹⁶);
//! otherwise the whole datagram is rejected, so a receiver never has to guess which
//! half to trust. Nothing in the Hello announces the mode: a receiver of this protocol
//! version accepts both layouts from any caller (`docs/protocol.md`, "Redundancy").

use crate::codec::{self, DecodeError, Header, PACKET_LEN};

/// Length of a datagram that carries the previous frame's packet too.
pub const REDUNDANT_LEN: usize = 2 * PACKET_LEN;

/// Why a datagram was rejected.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DatagramError {
    /// Neither 64 nor 128 bytes.
    #[error(
        "frame datagram of {len} bytes; a datagram is one {PACKET_LEN}-byte packet, or two ({REDUNDANT_LEN} bytes) with redundancy"
    )]
    WrongLength {
        /// The length received.
        len: usize,
    },
    /// One of the packets does not pass [`codec::peek`].
    #[error("the {which} packet of the datagram: {source}")]
    Packet {
        /// "current" or "previous".
        which: &'static str,
        /// What is wrong with it.
        source: DecodeError,
    },
    /// The previous packet is not the frame just before the current one in its epoch.
    #[error(
        "a redundant datagram's second packet must be the frame before the first (epoch {epoch}, sequence {expected}); it is epoch {got_epoch}, sequence {got}"
    )]
    NotPrevious {
        /// The current packet's epoch.
        epoch: u8,
        /// The sequence number expected (current − 1, modulo 2¹⁶).
        expected: u16,
        /// The second packet's epoch.
        got_epoch: u8,
        /// The second packet's sequence number.
        got: u16,
    },
}

/// A frame datagram whose layout its length has told ([`FrameDatagram::from_bytes`]);
/// its packets are checked by [`FrameDatagram::check`] and decoded against their
/// calibration by the receiver.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct FrameDatagram {
    bytes: [u8; REDUNDANT_LEN],
    redundant: bool,
}

impl std::fmt::Debug for FrameDatagram {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrameDatagram")
            .field("len", &self.len())
            .field("current", &codec::peek(self.current()).ok())
            .finish_non_exhaustive()
    }
}

impl FrameDatagram {
    /// A datagram of one packet.
    pub fn single(current: &[u8; PACKET_LEN]) -> FrameDatagram {
        let mut bytes = [0; REDUNDANT_LEN];
        bytes[..PACKET_LEN].copy_from_slice(current);
        FrameDatagram {
            bytes,
            redundant: false,
        }
    }

    /// A datagram of the current packet followed by the previous frame's. Not checked:
    /// the sender pairs only consecutive frames of one epoch; [`FrameDatagram::parse`]
    /// checks on the receiving side.
    pub fn pair(current: &[u8; PACKET_LEN], previous: &[u8; PACKET_LEN]) -> FrameDatagram {
        let mut bytes = [0; REDUNDANT_LEN];
        bytes[..PACKET_LEN].copy_from_slice(current);
        bytes[PACKET_LEN..].copy_from_slice(previous);
        FrameDatagram {
            bytes,
            redundant: true,
        }
    }

    /// Received bytes by their length (see the module docs); the content is not looked
    /// at, so that a damaged packet reaches the receiver's counters.
    ///
    /// # Errors
    /// [`DatagramError::WrongLength`] for a length other than 64 or 128.
    pub fn from_bytes(bytes: &[u8]) -> Result<FrameDatagram, DatagramError> {
        let redundant = match bytes.len() {
            PACKET_LEN => false,
            REDUNDANT_LEN => true,
            len => return Err(DatagramError::WrongLength { len }),
        };
        let mut d = [0; REDUNDANT_LEN];
        d[..bytes.len()].copy_from_slice(bytes);
        Ok(FrameDatagram { bytes: d, redundant })
    }

    /// [`FrameDatagram::from_bytes`], then [`FrameDatagram::check`].
    ///
    /// # Errors
    /// As those two.
    pub fn parse(bytes: &[u8]) -> Result<FrameDatagram, DatagramError> {
        let d = FrameDatagram::from_bytes(bytes)?;
        d.check()?;
        Ok(d)
    }

    /// The headers of the current and (redundancy) the previous packet, once both pass
    /// [`codec::peek`] and the previous one is the frame before the current one in the
    /// same epoch.
    ///
    /// # Errors
    /// [`DatagramError::Packet`] or [`DatagramError::NotPrevious`].
    pub fn check(&self) -> Result<(Header, Option<Header>), DatagramError> {
        let peek = |b: &[u8], which| codec::peek(b).map_err(|source| DatagramError::Packet { which, source });
        let cur = peek(self.current(), "current")?;
        let prev = match self.previous() {
            Some(p) => {
                let prev = peek(p, "previous")?;
                check_previous(&cur, &prev)?;
                Some(prev)
            }
            None => None,
        };
        Ok((cur, prev))
    }

    /// The current frame's packet.
    pub fn current(&self) -> &[u8; PACKET_LEN] {
        self.bytes[..PACKET_LEN].try_into().expect("64 of 128 bytes")
    }

    /// The previous frame's packet, in a redundant datagram.
    pub fn previous(&self) -> Option<&[u8; PACKET_LEN]> {
        self.redundant
            .then(|| self.bytes[PACKET_LEN..].try_into().expect("64 of 128 bytes"))
    }

    /// Whether the datagram carries the previous frame's packet.
    pub fn is_redundant(&self) -> bool {
        self.redundant
    }

    /// Its length on the wire: 64 or 128 bytes.
    pub fn len(&self) -> usize {
        if self.redundant { REDUNDANT_LEN } else { PACKET_LEN }
    }

    /// Never empty; for clippy's `len_without_is_empty`.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The bytes to send.
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes[..self.len()]
    }
}

fn check_previous(cur: &Header, prev: &Header) -> Result<(), DatagramError> {
    let expected = cur.sequence.wrapping_sub(1);
    if prev.epoch != cur.epoch || prev.sequence != expected {
        return Err(DatagramError::NotPrevious {
            epoch: cur.epoch,
            expected,
            got_epoch: prev.epoch,
            got: prev.sequence,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::sample_frame;
    use crate::{Calibration, encode};

    fn packet(seq: u64, epoch: u8) -> [u8; PACKET_LEN] {
        let mut c = Calibration::generic();
        c.epoch = epoch;
        let mut p = sample_frame(&c);
        p.sequence = seq;
        p.epoch = epoch;
        encode(&p, &c)
    }

    #[test]
    fn the_length_tells_the_layout() {
        let (a, b) = (packet(7, 0), packet(6, 0));
        let one = FrameDatagram::parse(&a).unwrap();
        assert_eq!((one.len(), one.previous()), (64, None));
        assert_eq!(one.as_bytes(), &a[..]);
        let pair = FrameDatagram::pair(&a, &b);
        let got = FrameDatagram::parse(pair.as_bytes()).unwrap();
        assert_eq!(got, pair);
        assert_eq!((got.len(), got.current(), got.previous()), (128, &a, Some(&b)));
        for len in [0, 1, 63, 65, 127, 129, 192, 1200] {
            assert_eq!(
                FrameDatagram::parse(&vec![0x10; len]),
                Err(DatagramError::WrongLength { len })
            );
        }
    }

    #[test]
    fn a_pair_must_be_two_consecutive_frames_of_one_epoch() {
        let pair = |a: [u8; 64], b: [u8; 64]| FrameDatagram::parse(FrameDatagram::pair(&a, &b).as_bytes());
        assert!(pair(packet(0, 3), packet(65_535, 3)).is_ok(), "the wrap");
        assert!(matches!(
            pair(packet(7, 0), packet(5, 0)),
            Err(DatagramError::NotPrevious {
                expected: 6,
                got: 5,
                ..
            })
        ));
        assert!(matches!(
            pair(packet(7, 0), packet(7, 0)),
            Err(DatagramError::NotPrevious { .. })
        ));
        assert!(matches!(
            pair(packet(7, 1), packet(6, 0)),
            Err(DatagramError::NotPrevious { got_epoch: 0, .. })
        ));
        let mut bad = packet(6, 0);
        bad[30] ^= 1;
        assert!(matches!(
            pair(packet(7, 0), bad),
            Err(DatagramError::Packet {
                which: "previous",
                ..
            })
        ));
    }
}
