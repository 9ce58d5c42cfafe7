//! Bitrate accounting: payload (64-byte frames) and on-the-wire bits per second, each
//! direction. The wire figure is quinn's UDP payload bytes plus the UDP and IP headers
//! of each UDP datagram (8 + 20 bytes over IPv4, 8 + 40 over IPv6; RFC 768, 791, 8200);
//! link-layer framing is not counted. kbps means 1000 bits per second.

use std::time::Duration;

use facecast_protocol::PACKET_LEN;

/// UDP (8) plus IPv4 (20) header bytes per UDP datagram.
pub const UDP_IPV4_HEADER: u32 = 28;
/// UDP (8) plus IPv6 (40) header bytes per UDP datagram.
pub const UDP_IPV6_HEADER: u32 = 48;

/// Counts for one direction of a session.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DirectionStats {
    /// Frame datagrams: one per frame sent, whether it carries one 64-byte packet or,
    /// with redundancy, two (`facecast_protocol::datagram`).
    pub frames: u64,
    /// Of those, datagrams that also carried the previous frame's packet.
    pub redundant: u64,
    /// UDP datagrams (QUIC packets, coalesced ones counted once).
    pub udp_datagrams: u64,
    /// UDP payload bytes: QUIC headers, frames and AEAD tags.
    pub udp_bytes: u64,
    /// ACK frames among them.
    pub acks: u64,
}

impl DirectionStats {
    /// Frame payload bytes: 64 per packet, so a redundant datagram counts 128.
    pub fn payload_bytes(&self) -> u64 {
        (self.frames + self.redundant) * PACKET_LEN as u64
    }

    /// Bytes on the wire: UDP payload plus `header` bytes of UDP/IP per datagram.
    pub fn wire_bytes(&self, header: u32) -> u64 {
        self.udp_bytes + self.udp_datagrams * u64::from(header)
    }

    fn minus(&self, earlier: &DirectionStats) -> DirectionStats {
        DirectionStats {
            frames: self.frames.saturating_sub(earlier.frames),
            redundant: self.redundant.saturating_sub(earlier.redundant),
            udp_datagrams: self.udp_datagrams.saturating_sub(earlier.udp_datagrams),
            udp_bytes: self.udp_bytes.saturating_sub(earlier.udp_bytes),
            acks: self.acks.saturating_sub(earlier.acks),
        }
    }
}

/// A snapshot of a session's counters since it was established (handshake included),
/// or, from [`SessionStats::since`], over an interval.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SessionStats {
    /// Time covered.
    pub elapsed: Duration,
    /// UDP/IP header bytes per datagram on this path ([`UDP_IPV4_HEADER`] or
    /// [`UDP_IPV6_HEADER`]).
    pub header_bytes: u32,
    /// What this side sent.
    pub tx: DirectionStats,
    /// What this side received.
    pub rx: DirectionStats,
    /// Datagrams received that were not frame datagrams (64 or 128 bytes), dropped.
    pub rx_malformed: u64,
    /// Datagrams received over the peer's rate limit, dropped unread
    /// ([`crate::RateLimit::for_frames`]).
    pub rx_rate_limited: u64,
    /// Smoothed round-trip time (RFC 9002 §5.3).
    pub rtt: Duration,
    /// Packets this side declared lost.
    pub lost_packets: u64,
}

/// Bit rates in kbit/s (1000 bits per second), each direction.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Bitrate {
    /// Frame payload sent.
    pub payload_kbps_tx: f64,
    /// Everything sent, UDP/IP headers included.
    pub wire_kbps_tx: f64,
    /// Frame payload received.
    pub payload_kbps_rx: f64,
    /// Everything received, UDP/IP headers included.
    pub wire_kbps_rx: f64,
}

impl SessionStats {
    /// The counts between `earlier` and `self` (two snapshots of one session), so a
    /// rate can leave out the handshake and start-up.
    pub fn since(&self, earlier: &SessionStats) -> SessionStats {
        SessionStats {
            elapsed: self.elapsed.saturating_sub(earlier.elapsed),
            header_bytes: self.header_bytes,
            tx: self.tx.minus(&earlier.tx),
            rx: self.rx.minus(&earlier.rx),
            rx_malformed: self.rx_malformed.saturating_sub(earlier.rx_malformed),
            rx_rate_limited: self.rx_rate_limited.saturating_sub(earlier.rx_rate_limited),
            rtt: self.rtt,
            lost_packets: self.lost_packets.saturating_sub(earlier.lost_packets),
        }
    }

    /// The rates over [`SessionStats::elapsed`]; all zero when no time has passed.
    pub fn bitrate(&self) -> Bitrate {
        let secs = self.elapsed.as_secs_f64();
        if secs <= 0.0 {
            return Bitrate::default();
        }
        let kbps = |bytes: u64| bytes as f64 * 8.0 / secs / 1000.0;
        Bitrate {
            payload_kbps_tx: kbps(self.tx.payload_bytes()),
            wire_kbps_tx: kbps(self.tx.wire_bytes(self.header_bytes)),
            payload_kbps_rx: kbps(self.rx.payload_bytes()),
            wire_kbps_rx: kbps(self.rx.wire_bytes(self.header_bytes)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thirty_frames_a_second_is_15_36_kbps_of_payload() {
        let s = SessionStats {
            elapsed: Duration::from_secs(10),
            header_bytes: UDP_IPV4_HEADER,
            tx: DirectionStats {
                frames: 300,
                redundant: 0,
                udp_datagrams: 300,
                udp_bytes: 300 * 90,
                acks: 0,
            },
            ..SessionStats::default()
        };
        let b = s.bitrate();
        assert!((b.payload_kbps_tx - 15.36).abs() < 1e-9);
        // (90 + 28) bytes * 8 bits * 30 per second.
        assert!((b.wire_kbps_tx - 28.32).abs() < 1e-9);
        assert_eq!(b.payload_kbps_rx, 0.0);
        let half = SessionStats {
            elapsed: Duration::from_secs(5),
            tx: DirectionStats { frames: 150, ..s.tx },
            ..s
        };
        assert_eq!(s.since(&half).tx.frames, 150);
        assert_eq!(SessionStats::default().bitrate(), Bitrate::default());
    }

    #[test]
    fn redundant_datagrams_double_the_payload() {
        let s = SessionStats {
            elapsed: Duration::from_secs(10),
            tx: DirectionStats {
                frames: 300,
                redundant: 300,
                ..DirectionStats::default()
            },
            ..SessionStats::default()
        };
        assert!((s.bitrate().payload_kbps_tx - 30.72).abs() < 1e-9);
    }
}
