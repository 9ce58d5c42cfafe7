//! An established call: frames as unreliable datagrams (RFC 9221) either way, control
//! messages on the one reliable bidirectional stream, and the counters behind
//! [`SessionStats`].

use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use bytes::Bytes;
use facecast_protocol::PACKET_LEN;
use facecast_protocol::control::{
    Control, ControlDecoder, HELLO_VERSION_PREFIX, Hello, Welcome, hello_version,
};
use facecast_protocol::datagram::FrameDatagram;
use tokio::sync::Mutex;

use crate::config::codes;
use crate::error::{Error, Result};
use crate::identity::Fingerprint;
use crate::limit::RateLimit;
use crate::stats::{DirectionStats, SessionStats, UDP_IPV4_HEADER, UDP_IPV6_HEADER};
use crate::trust::TrustOutcome;

/// The receiving half of the control stream with its incremental decoder.
pub(crate) struct ControlReader {
    recv: quinn::RecvStream,
    decoder: ControlDecoder,
    buf: Vec<u8>,
    /// The stream's first bytes, kept so that an undecodable first message can still
    /// be recognised as a Hello of another version.
    head: Vec<u8>,
}

impl ControlReader {
    pub(crate) fn new(recv: quinn::RecvStream) -> ControlReader {
        ControlReader {
            recv,
            decoder: ControlDecoder::new(),
            buf: vec![0; 2048],
            head: Vec::with_capacity(HELLO_VERSION_PREFIX),
        }
    }

    /// The next message; `None` when the peer finished the stream. Cancel-safe: bytes
    /// already read stay in the decoder.
    pub(crate) async fn next(&mut self) -> Result<Option<Control>> {
        loop {
            if let Some(m) = self.decoder.next_message()? {
                return Ok(Some(m));
            }
            match self.recv.read(&mut self.buf).await {
                Ok(Some(n)) => {
                    let keep = (HELLO_VERSION_PREFIX - self.head.len()).min(n);
                    self.head.extend_from_slice(&self.buf[..keep]);
                    self.decoder.feed(&self.buf[..n])?
                }
                Ok(None) => {
                    self.decoder.finish()?;
                    return Ok(None);
                }
                Err(quinn::ReadError::ConnectionLost(e)) => return Err(Error::from_connection(e)),
                Err(e) => return Err(Error::Protocol(format!("control stream: {e}"))),
            }
        }
    }
}

impl std::fmt::Debug for ControlReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ControlReader")
            .field("stream", &self.recv.id())
            .finish_non_exhaustive()
    }
}

impl ControlReader {
    /// The version of the Hello the stream began with, if its first bytes are one
    /// (see [`facecast_protocol::control::hello_version`]).
    pub(crate) fn first_hello_version(&self) -> Option<u16> {
        hello_version(&self.head)
    }
}

/// Write one control message to the stream.
pub(crate) async fn write_control(send: &mut quinn::SendStream, msg: &Control) -> Result<()> {
    let bytes = msg.to_frame()?;
    send.write_all(&bytes).await.map_err(|e| match e {
        quinn::WriteError::ConnectionLost(e) => Error::from_connection(e),
        other => Error::Protocol(format!("control stream: {other}")),
    })
}

/// The UDP/IP header size of the path to `addr` (an IPv4-mapped IPv6 address travels
/// as IPv4).
pub(crate) fn header_bytes(addr: SocketAddr) -> u32 {
    match addr {
        SocketAddr::V4(_) => UDP_IPV4_HEADER,
        SocketAddr::V6(a) if a.ip().to_ipv4_mapped().is_some() => UDP_IPV4_HEADER,
        SocketAddr::V6(_) => UDP_IPV6_HEADER,
    }
}

/// The parts a session is made of, handed over by the acceptor or the connector.
pub(crate) struct Parts {
    pub(crate) conn: quinn::Connection,
    pub(crate) endpoint: Option<quinn::Endpoint>,
    pub(crate) send: quinn::SendStream,
    pub(crate) reader: ControlReader,
    pub(crate) hello: Hello,
    pub(crate) welcome: Welcome,
    pub(crate) peer_fingerprint: Option<Fingerprint>,
    pub(crate) trust: Option<TrustOutcome>,
    /// The frame rate the peer's datagrams are limited to ([`RateLimit::for_frames`]):
    /// the caller's Hello on the accepting side, the protocol's maximum on the
    /// connecting side.
    pub(crate) peer_fps: f32,
}

/// Datagrams dropped in a row by the rate limit before [`Session::recv_frame`] yields
/// to the other tasks, so a flood cannot starve them.
const DROPS_BEFORE_YIELD: u32 = 256;

/// An established call, the same on both ends: either may send frames and control
/// messages at any time.
///
/// All methods take `&self`, so one task can `select!` over [`Session::recv_frame`] and
/// [`Session::recv_control`] (both cancel-safe) while another sends.
pub struct Session {
    conn: quinn::Connection,
    /// The connecting side owns its endpoint; it lives as long as the session.
    endpoint: Option<quinn::Endpoint>,
    send: Mutex<quinn::SendStream>,
    reader: Mutex<ControlReader>,
    hello: Hello,
    welcome: Welcome,
    peer_fingerprint: Option<Fingerprint>,
    trust: Option<TrustOutcome>,
    started: Instant,
    frames_tx: AtomicU64,
    frames_rx: AtomicU64,
    redundant_tx: AtomicU64,
    redundant_rx: AtomicU64,
    malformed_rx: AtomicU64,
    rate_limited_rx: AtomicU64,
    /// The peer's datagram rate limit; a std mutex, held for a few instructions only.
    limit: std::sync::Mutex<RateLimit>,
}

impl std::fmt::Debug for Session {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Session")
            .field("remote", &self.conn.remote_address())
            .field("hello", &self.hello)
            .field("welcome", &self.welcome)
            .finish_non_exhaustive()
    }
}

impl Session {
    pub(crate) fn new(p: Parts) -> Session {
        Session {
            conn: p.conn,
            endpoint: p.endpoint,
            send: Mutex::new(p.send),
            reader: Mutex::new(p.reader),
            hello: p.hello,
            welcome: p.welcome,
            peer_fingerprint: p.peer_fingerprint,
            trust: p.trust,
            started: Instant::now(),
            frames_tx: AtomicU64::new(0),
            frames_rx: AtomicU64::new(0),
            redundant_tx: AtomicU64::new(0),
            redundant_rx: AtomicU64::new(0),
            malformed_rx: AtomicU64::new(0),
            rate_limited_rx: AtomicU64::new(0),
            limit: std::sync::Mutex::new(RateLimit::for_frames(p.peer_fps)),
        }
    }

    /// Send one 64-byte frame packet as a QUIC datagram. It is never retransmitted; if
    /// congestion control holds frames back, the oldest queued ones are dropped first.
    ///
    /// # Errors
    /// [`Error::Closed`] or [`Error::Connection`] when the connection is gone.
    pub fn send_frame(&self, frame: &[u8; PACKET_LEN]) -> Result<()> {
        self.send_datagram(&FrameDatagram::single(frame))
    }

    /// Send one frame datagram: a single packet, or with redundancy the current packet
    /// and the previous frame's (`facecast_protocol::datagram`). Counted as one frame;
    /// a redundant one also in [`DirectionStats::redundant`].
    ///
    /// # Errors
    /// As [`Session::send_frame`].
    pub fn send_datagram(&self, datagram: &FrameDatagram) -> Result<()> {
        self.conn
            .send_datagram(Bytes::copy_from_slice(datagram.as_bytes()))
            .map_err(|e| match e {
                quinn::SendDatagramError::ConnectionLost(e) => Error::from_connection(e),
                other => Error::Protocol(format!("cannot send a datagram: {other}")),
            })?;
        self.frames_tx.fetch_add(1, Ordering::Relaxed);
        if datagram.is_redundant() {
            self.redundant_tx.fetch_add(1, Ordering::Relaxed);
        }
        Ok(())
    }

    /// The next frame packet from the peer: the current packet of the next frame
    /// datagram. A redundant datagram's copy of the previous frame is dropped here; a
    /// receiver that uses it reads [`Session::recv_datagram`]. Cancel-safe.
    ///
    /// # Errors
    /// As [`Session::recv_datagram`].
    pub async fn recv_frame(&self) -> Result<[u8; PACKET_LEN]> {
        Ok(*self.recv_datagram().await?.current())
    }

    /// The next frame datagram from the peer, 64 bytes or (redundancy) 128 bytes.
    /// Datagrams over the peer's rate limit ([`RateLimit::for_frames`] of its announced
    /// frame rate) are counted ([`SessionStats::rx_rate_limited`]) and dropped before
    /// anything else is looked at; datagrams of any other length are counted
    /// ([`SessionStats::rx_malformed`]) and dropped; the packets' content is the
    /// receiver's to check ([`FrameDatagram::check`]), so that its counters see damaged
    /// ones. Cancel-safe.
    ///
    /// # Errors
    /// [`Error::Closed`], [`Error::Timeout`] or [`Error::Connection`] when the
    /// connection ends.
    pub async fn recv_datagram(&self) -> Result<FrameDatagram> {
        let mut dropped = 0u32;
        loop {
            let d = self.conn.read_datagram().await.map_err(Error::from_connection)?;
            let allowed = self
                .limit
                .lock()
                .map(|mut l| l.allow(Instant::now()))
                .unwrap_or(true);
            if !allowed {
                self.rate_limited_rx.fetch_add(1, Ordering::Relaxed);
                dropped += 1;
                if dropped % DROPS_BEFORE_YIELD == 0 {
                    tokio::task::yield_now().await;
                }
                continue;
            }
            match FrameDatagram::from_bytes(&d) {
                Ok(frame) => {
                    self.frames_rx.fetch_add(1, Ordering::Relaxed);
                    if frame.is_redundant() {
                        self.redundant_rx.fetch_add(1, Ordering::Relaxed);
                    }
                    return Ok(frame);
                }
                Err(e) => {
                    self.malformed_rx.fetch_add(1, Ordering::Relaxed);
                    tracing::debug!(
                        len = d.len(),
                        "dropped a datagram that is not a frame datagram: {e}"
                    );
                }
            }
        }
    }

    /// Send a control message on the reliable stream.
    ///
    /// # Errors
    /// [`Error::Control`] for a message that cannot be coded (too long), else as
    /// [`Session::recv_frame`].
    pub async fn send_control(&self, msg: &Control) -> Result<()> {
        let mut send = self.send.lock().await;
        write_control(&mut send, msg).await
    }

    /// The next control message; `None` when the peer finished the control stream.
    /// Cancel-safe.
    ///
    /// # Errors
    /// [`Error::Control`] for bytes that are not a valid message (the stream is then
    /// unusable: close the session), else as [`Session::recv_frame`].
    pub async fn recv_control(&self) -> Result<Option<Control>> {
        self.reader.lock().await.next().await
    }

    /// The caller's Hello (on both ends).
    pub fn hello(&self) -> &Hello {
        &self.hello
    }

    /// The acceptor's Welcome (on both ends).
    pub fn welcome(&self) -> &Welcome {
        &self.welcome
    }

    /// The fingerprint of the peer's certificate: always known to the connecting side;
    /// on the accepting side, when the caller presented a client certificate.
    pub fn peer_fingerprint(&self) -> Option<Fingerprint> {
        self.peer_fingerprint
    }

    /// On the connecting side, how the server came to be trusted (report
    /// [`TrustOutcome::Learned`] to the user).
    pub fn trust(&self) -> Option<&TrustOutcome> {
        self.trust.as_ref()
    }

    /// The peer's address.
    pub fn remote_address(&self) -> SocketAddr {
        self.conn.remote_address()
    }

    /// The counters since the session was established; UDP counts include the handshake.
    pub fn stats(&self) -> SessionStats {
        let q = self.conn.stats();
        SessionStats {
            elapsed: self.started.elapsed(),
            header_bytes: header_bytes(self.conn.remote_address()),
            tx: DirectionStats {
                frames: self.frames_tx.load(Ordering::Relaxed),
                redundant: self.redundant_tx.load(Ordering::Relaxed),
                udp_datagrams: q.udp_tx.datagrams,
                udp_bytes: q.udp_tx.bytes,
                acks: q.frame_tx.acks,
            },
            rx: DirectionStats {
                frames: self.frames_rx.load(Ordering::Relaxed),
                redundant: self.redundant_rx.load(Ordering::Relaxed),
                udp_datagrams: q.udp_rx.datagrams,
                udp_bytes: q.udp_rx.bytes,
                acks: q.frame_rx.acks,
            },
            rx_malformed: self.malformed_rx.load(Ordering::Relaxed),
            rx_rate_limited: self.rate_limited_rx.load(Ordering::Relaxed),
            rtt: q.path.rtt,
            lost_packets: q.path.lost_packets,
        }
    }

    /// quinn's full counters (frames by type, path, congestion), for diagnostics.
    pub fn connection_stats(&self) -> quinn::ConnectionStats {
        self.conn.stats()
    }

    /// Close the connection with code [`codes::NORMAL`] and `reason` (send a
    /// [`Control::Bye`] first for the peer's accounting). Frames and control messages
    /// not yet sent are abandoned.
    pub fn close(&self, reason: &str) {
        self.conn.close(codes::NORMAL.into(), reason.as_bytes());
    }

    /// Close the connection because the peer broke the protocol (bad control bytes, a
    /// message that makes no sense in the call): code [`codes::PROTOCOL`] with
    /// `reason` (cut to 256 bytes), which the peer sees as [`Error::Closed`].
    pub fn close_protocol_violation(&self, reason: &str) {
        let mut end = reason.len().min(256);
        while !reason.is_char_boundary(end) {
            end -= 1;
        }
        tracing::warn!(addr = %self.conn.remote_address(), "closing the call: {reason}");
        self.conn.close(codes::PROTOCOL.into(), &reason.as_bytes()[..end]);
    }

    /// Wait until the connection has closed (by either side), and for the connecting
    /// side until its endpoint has sent the close. Returns why it closed.
    pub async fn closed(&self) -> Error {
        let e = Error::from_connection(self.conn.closed().await);
        if let Some(ep) = &self.endpoint {
            ep.wait_idle().await;
        }
        e
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_size_follows_the_address_family() {
        let v4: SocketAddr = "192.0.2.1:4433".parse().unwrap();
        let v6: SocketAddr = "[2001:db8::1]:4433".parse().unwrap();
        let mapped: SocketAddr = "[::ffff:192.0.2.1]:4433".parse().unwrap();
        assert_eq!(header_bytes(v4), 28);
        assert_eq!(header_bytes(v6), 48);
        assert_eq!(header_bytes(mapped), 28);
    }
}
