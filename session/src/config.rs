//! QUIC and TLS configuration: ALPN, timeouts, and the overhead choices of
//! `docs/session.md` (connection-ID lengths, ACK frequency, no path-MTU probes, small
//! datagram buffers).

use std::sync::Arc;
use std::time::Duration;

use quinn::crypto::rustls::{QuicClientConfig, QuicServerConfig};
use quinn::{
    AckFrequencyConfig, ConnectionId, ConnectionIdGenerator, EndpointConfig, TransportConfig, VarInt,
};

use crate::error::{Error, Result};
use crate::identity::{CERT_NAME, Identity};
use crate::trust::{AnyClientCert, FingerprintVerifier, Seen};

/// The ALPN protocol id (RFC 7301); QUIC requires one (RFC 9001 section 8.1). A peer
/// offering anything else fails the TLS handshake with `no_application_protocol`.
pub const ALPN: &[u8] = b"facecast/1";

/// Application error codes sent in CONNECTION_CLOSE (RFC 9000 section 20.2).
pub mod codes {
    /// The call ended normally.
    pub const NORMAL: u32 = 0;
    /// The accepting side refused the caller (the reason went on the control stream).
    pub const REFUSED: u32 = 1;
    /// The peer broke the session protocol.
    pub const PROTOCOL: u32 = 2;
}

/// Time allowed for the handshake and the Hello/Welcome exchange.
pub const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(10);
/// A connection with no packet from the peer for this long is dead (RFC 9000 §10.1).
pub const IDLE_TIMEOUT: Duration = Duration::from_secs(20);
/// A PING goes out after this long without sending anything, so a silent call (no
/// face, paused sender) neither idles out nor loses its NAT binding.
pub const KEEP_ALIVE: Duration = Duration::from_secs(4);

/// Bytes of datagrams quinn queues for the application per connection, each counted
/// with its bookkeeping (RFC 9221 leaves the buffer to the implementation; quinn drops
/// the oldest beyond it). Also the `max_datagram_frame_size` transport parameter.
pub const DATAGRAM_RECEIVE_BUFFER: usize = 16 * 1024;
/// Flow-control window of the control stream, bytes (RFC 9000 §4): four of the largest
/// control messages.
pub const STREAM_RECEIVE_WINDOW: u32 = 16 * 1024;
/// Flow-control window of a whole connection, bytes.
pub const CONNECTION_RECEIVE_WINDOW: u32 = 32 * 1024;
/// Stream bytes sent but not yet acknowledged, per connection.
pub const SEND_WINDOW: u32 = 64 * 1024;
/// Connection attempts quinn holds before the daemon has accepted or refused them
/// (quinn's default is 65 536), and the bytes it buffers for each and for all.
pub const MAX_INCOMING: usize = 64;
const INCOMING_BUFFER: u64 = 64 * 1024;
const INCOMING_BUFFER_TOTAL: u64 = 1024 * 1024;

/// Limit the connection attempts a server endpoint holds ([`MAX_INCOMING`]).
pub(crate) fn limit_incoming(server: &mut quinn::ServerConfig) {
    server
        .max_incoming(MAX_INCOMING)
        .incoming_buffer_size(INCOMING_BUFFER)
        .incoming_buffer_size_total(INCOMING_BUFFER_TOTAL);
}

/// Transport knobs that change overhead. [`Tuning::default`] is what facecast uses;
/// [`Tuning::quinn_defaults`] is quinn's out-of-the-box behaviour, kept so the bitrate
/// example can measure what the choices save.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Tuning {
    /// Length of the connection IDs the accepting side issues: every packet *to* it
    /// carries one. 4 bytes still route by CID, so a caller behind a NAT that rebinds
    /// keeps its call (RFC 9000 §9); 0 would route by address only.
    pub acceptor_cid_len: usize,
    /// Length of the connection IDs the connecting side issues. Its endpoint holds one
    /// connection, so zero-length CIDs cost nothing (RFC 9000 §5.1).
    pub connector_cid_len: usize,
    /// Ask the peer to acknowledge less often (draft-ietf-quic-ack-frequency, which
    /// quinn implements on both ends): at most one ACK per this many ack-eliciting
    /// packets, else when the delay below runs out. `None`: RFC 9000's every second
    /// packet.
    pub ack_eliciting_threshold: Option<u32>,
    /// The ACK delay asked for with ACK frequency. quinn caps it at the larger of the
    /// path RTT and 25 ms, so on loopback it stays 25 ms.
    pub max_ack_delay: Duration,
    /// Probe for a larger path MTU (RFC 8899). Frames are 64 bytes, so the probes (up
    /// to 1452 bytes each) are pure cost.
    pub mtu_discovery: bool,
    /// Keep the congestion window at least this many bytes (see `FloorFactory`'s
    /// reasons in this module); `None`: quinn's Cubic as it is, down to 2400 bytes.
    pub min_congestion_window: Option<u64>,
}

/// The floor [`Tuning::default`] puts under the congestion window: quinn's initial
/// window, 10 datagrams of 1200 bytes (RFC 9002 §7.2).
pub const MIN_CONGESTION_WINDOW: u64 = 12_000;

impl Default for Tuning {
    fn default() -> Tuning {
        Tuning {
            acceptor_cid_len: 4,
            connector_cid_len: 0,
            ack_eliciting_threshold: Some(32),
            max_ack_delay: Duration::from_millis(200),
            mtu_discovery: false,
            min_congestion_window: Some(MIN_CONGESTION_WINDOW),
        }
    }
}

impl Tuning {
    /// quinn's defaults: 8-byte connection IDs both ways, an ACK every second packet,
    /// path-MTU discovery on.
    pub fn quinn_defaults() -> Tuning {
        Tuning {
            acceptor_cid_len: 8,
            connector_cid_len: 8,
            ack_eliciting_threshold: None,
            max_ack_delay: Duration::from_millis(25),
            mtu_discovery: true,
            min_congestion_window: None,
        }
    }

    /// The transport configuration both ends use.
    pub(crate) fn transport(&self, may_open_bidi: u32) -> TransportConfig {
        let mut t = TransportConfig::default();
        t.max_idle_timeout(Some(IDLE_TIMEOUT.try_into().expect("20 s fits a VarInt")))
            .keep_alive_interval(Some(KEEP_ALIVE))
            // One control stream, opened by the connector; no unidirectional streams.
            .max_concurrent_bidi_streams(VarInt::from_u32(may_open_bidi))
            .max_concurrent_uni_streams(VarInt::from_u32(0))
            // 16 KiB counted with quinn's per-datagram overhead (about 170 frames,
            // 5.7 s at 30 fps), then the oldest are dropped: a receiver that far behind
            // wants the newest frames, not a backlog. It also bounds what a flood of
            // datagrams (even empty ones) can queue per connection.
            .datagram_receive_buffer_size(Some(DATAGRAM_RECEIVE_BUFFER))
            // Frames that congestion control holds back go stale fast; keep about 0.7 s
            // (quinn counts 32 bytes of bookkeeping per datagram: 21 frames).
            .datagram_send_buffer_size(32 * 64)
            // The control stream carries messages of at most 4 KiB; quinn's defaults
            // (1.25 MB a stream, unlimited a connection, 10 MB unacknowledged sends) are
            // memory a peer could make this side hold without reading or acknowledging.
            .stream_receive_window(VarInt::from_u32(STREAM_RECEIVE_WINDOW))
            .receive_window(VarInt::from_u32(CONNECTION_RECEIVE_WINDOW))
            .send_window(u64::from(SEND_WINDOW));
        if !self.mtu_discovery {
            t.mtu_discovery_config(None);
        }
        if let Some(floor) = self.min_congestion_window {
            t.congestion_controller_factory(Arc::new(FloorFactory { floor }));
        }
        if let Some(threshold) = self.ack_eliciting_threshold {
            let mut ack = AckFrequencyConfig::default();
            ack.ack_eliciting_threshold(VarInt::from_u32(threshold))
                .max_ack_delay(Some(self.max_ack_delay));
            t.ack_frequency_config(Some(ack));
        }
        t
    }

    /// The endpoint configuration, with connection IDs of `cid_len` bytes.
    pub(crate) fn endpoint(&self, cid_len: usize) -> EndpointConfig {
        let mut e = EndpointConfig::default();
        e.cid_generator(move || Box::new(RandomCid(cid_len)));
        e
    }
}

/// Random connection IDs of a fixed length from the ring CSPRNG (RFC 9000 §5.1: they
/// must not be linkable, which random ones are not).
struct RandomCid(usize);

impl ConnectionIdGenerator for RandomCid {
    fn generate_cid(&mut self) -> ConnectionId {
        let mut bytes = [0u8; 20];
        let rng = ring().secure_random;
        // ring's system RNG does not fail on supported platforms; a failure would leave
        // zeros, which only weakens unlinkability, never correctness.
        let _ = rng.fill(&mut bytes[..self.0]);
        ConnectionId::new(&bytes[..self.0])
    }

    fn cid_len(&self) -> usize {
        self.0
    }

    fn cid_lifetime(&self) -> Option<Duration> {
        None
    }
}

/// The ring crypto provider, the only one this crate uses.
///
/// rustls 0.23.4x deprecates it for lacking post-quantum key exchange; aws-lc-rs has
/// that, but enabling it next to ring leaves rustls without a single default provider
/// and panics at start, and it needs a C toolchain and cmake. Classical X25519 with
/// pinned certificates is what facecast ships; this is the one place that says so.
#[allow(deprecated)]
pub(crate) fn ring() -> rustls::crypto::CryptoProvider {
    rustls::crypto::ring::default_provider()
}

fn provider() -> Arc<rustls::crypto::CryptoProvider> {
    Arc::new(ring())
}

fn config_err(e: impl std::fmt::Display) -> Error {
    Error::Config(e.to_string())
}

/// The server's TLS 1.3 configuration: its identity, ALPN [`ALPN`], client
/// certificates requested but left to the admission policy.
pub(crate) fn server_crypto(identity: &Identity) -> Result<QuicServerConfig> {
    let mut tls = rustls::ServerConfig::builder_with_provider(provider())
        .with_protocol_versions(&[&rustls::version::TLS13])
        .map_err(config_err)?
        .with_client_cert_verifier(Arc::new(AnyClientCert::new()))
        .with_single_cert(vec![identity.cert().clone()], identity.key())
        .map_err(config_err)?;
    tls.alpn_protocols = vec![ALPN.to_vec()];
    QuicServerConfig::try_from(tls).map_err(config_err)
}

/// The client's TLS 1.3 configuration: trusts the server certificate with fingerprint
/// `expected` only (any when `None`, for trust on first use), presents `identity` when
/// given, offers ALPN [`ALPN`]. Public so that a caller building its own quinn endpoint
/// (tests, tools) verifies the same way; [`crate::connect`] is the normal way in.
///
/// # Errors
/// [`Error::Config`] if rustls refuses the identity.
pub fn client_tls(
    expected: Option<crate::Fingerprint>,
    identity: Option<&Identity>,
) -> Result<rustls::ClientConfig> {
    client_tls_seen(expected, identity).map(|(tls, _)| tls)
}

/// [`client_tls`], plus the slot where the verifier leaves the fingerprint it saw.
pub(crate) fn client_tls_seen(
    expected: Option<crate::Fingerprint>,
    identity: Option<&Identity>,
) -> Result<(rustls::ClientConfig, Arc<std::sync::Mutex<Seen>>)> {
    let (verifier, seen) = FingerprintVerifier::new(expected);
    let builder = rustls::ClientConfig::builder_with_provider(provider())
        .with_protocol_versions(&[&rustls::version::TLS13])
        .map_err(config_err)?
        .dangerous()
        .with_custom_certificate_verifier(Arc::new(verifier));
    let mut tls = match identity {
        Some(id) => builder
            .with_client_auth_cert(vec![id.cert().clone()], id.key())
            .map_err(config_err)?,
        None => builder.with_no_client_auth(),
    };
    tls.alpn_protocols = vec![ALPN.to_vec()];
    Ok((tls, seen))
}

/// Wrap a client TLS configuration for quinn with the transport settings.
pub(crate) fn client_config(tls: rustls::ClientConfig, tuning: &Tuning) -> Result<quinn::ClientConfig> {
    let quic = QuicClientConfig::try_from(tls).map_err(config_err)?;
    let mut c = quinn::ClientConfig::new(Arc::new(quic));
    c.transport_config(Arc::new(tuning.transport(0)));
    Ok(c)
}

/// The server name sent in the TLS ClientHello. Nobody checks it: trust is the pin.
pub(crate) const SERVER_NAME: &str = CERT_NAME;

/// A congestion controller that never shrinks its window below `floor` bytes: quinn's
/// own (Cubic, RFC 9438) decides everything else.
///
/// Why: a call sends one 64-byte frame per video frame, about 30 small packets a
/// second, far below any link's capacity and never more when packets are lost. On a
/// lossy path Cubic's window falls to its minimum of two full-size datagrams
/// (RFC 9002 §7.2, 2400 bytes), and quinn holds a packet back while the bytes in
/// flight plus one full-size datagram would reach the window, so with a long RTT and
/// lost packets (and ACKs) counting as in flight until detected, frames wait in quinn's
/// send buffer: late frames, some dropped when the buffer fills (measured in
/// `docs/robustness.md`, "Congestion control"). The floor is the initial window
/// (RFC 9002 §7.2: what any new connection may send in its first RTT), so the call
/// never puts more in flight than a fresh connection would, and a frame is never
/// queued behind congestion control for less. RFC 9221 §5.4 leaves the treatment of
/// DATAGRAM frames under congestion control to the application.
#[derive(Debug)]
pub(crate) struct FloorFactory {
    pub(crate) floor: u64,
}

impl quinn::congestion::ControllerFactory for FloorFactory {
    fn build(
        self: Arc<Self>,
        now: std::time::Instant,
        current_mtu: u16,
    ) -> Box<dyn quinn::congestion::Controller> {
        let inner = Arc::new(quinn::congestion::CubicConfig::default()).build(now, current_mtu);
        Box::new(Floor {
            inner,
            floor: self.floor,
        })
    }
}

struct Floor {
    inner: Box<dyn quinn::congestion::Controller>,
    floor: u64,
}

impl quinn::congestion::Controller for Floor {
    fn on_sent(&mut self, now: std::time::Instant, bytes: u64, last_packet_number: u64) {
        self.inner.on_sent(now, bytes, last_packet_number)
    }

    fn on_ack(
        &mut self,
        now: std::time::Instant,
        sent: std::time::Instant,
        bytes: u64,
        app_limited: bool,
        rtt: &quinn_proto::RttEstimator,
    ) {
        self.inner.on_ack(now, sent, bytes, app_limited, rtt)
    }

    fn on_end_acks(
        &mut self,
        now: std::time::Instant,
        in_flight: u64,
        app_limited: bool,
        largest_packet_num_acked: Option<u64>,
    ) {
        self.inner
            .on_end_acks(now, in_flight, app_limited, largest_packet_num_acked)
    }

    fn on_congestion_event(
        &mut self,
        now: std::time::Instant,
        sent: std::time::Instant,
        is_persistent_congestion: bool,
        lost_bytes: u64,
    ) {
        self.inner
            .on_congestion_event(now, sent, is_persistent_congestion, lost_bytes)
    }

    fn on_mtu_update(&mut self, new_mtu: u16) {
        self.inner.on_mtu_update(new_mtu)
    }

    fn window(&self) -> u64 {
        self.inner.window().max(self.floor)
    }

    fn clone_box(&self) -> Box<dyn quinn::congestion::Controller> {
        Box::new(Floor {
            inner: self.inner.clone_box(),
            floor: self.floor,
        })
    }

    fn initial_window(&self) -> u64 {
        self.inner.initial_window().max(self.floor)
    }

    fn into_any(self: Box<Self>) -> Box<dyn std::any::Any> {
        self
    }
}
