//! facecast's QUIC session, shared by the sender and receiver daemons.
//!
//! A call is symmetric once set up: either end sends 64-byte frame packets as
//! unreliable QUIC datagrams (RFC 9221) and control messages
//! ([`facecast_protocol::control`]) on one reliable bidirectional stream. Setting it up
//! is not: the [`Acceptor`] (receiver) holds a self-signed [`Identity`] whose
//! [`Fingerprint`] the caller pins; the caller ([`connect`], [`Connector`]) opens the
//! control stream and sends Hello; the acceptor checks it against its
//! [`AdmissionPolicy`] and answers Welcome or Refuse.
//!
//! This crate is the only place where tokio, quinn and rustls live; the protocol crate
//! stays I/O-free. TLS is rustls 0.23 on the ring provider only. The handshake, the
//! trust model, and the overhead choices (with what they save) are in
//! `docs/session.md`.
//!
//! It is not a daemon: it reads no command line, keeps no call state beyond one
//! connection, and decides nothing about busy receivers ([`Pending::refuse`] lets the
//! daemon do that).
//!
//! # Example
//!
//! A call on loopback: the receiver accepts, the sender pins its fingerprint, one
//! frame crosses.
//!
//! ```
//! use facecast_protocol::control::Hello;
//! use facecast_session::{Acceptor, AdmissionPolicy, Identity, ServerTrust, connect};
//!
//! # #[tokio::main(flavor = "current_thread")]
//! # async fn main() -> Result<(), facecast_session::Error> {
//! let identity = Identity::generate()?; // a daemon uses Identity::load_or_create(dir)
//! let acceptor = Acceptor::bind("127.0.0.1:0".parse().unwrap(), &identity, AdmissionPolicy::open())?;
//! let addr = acceptor.local_addr()?;
//! let pin = ServerTrust::Pin(acceptor.fingerprint()); // what `--pin` parses into
//! let receiver = tokio::spawn(async move {
//!     let pending = acceptor.accept().await.expect("open").handshake().await?;
//!     let session = pending.welcome("female").await?;
//!     session.recv_frame().await
//! });
//! let sender = connect(addr, pin, Hello::new(30.0, 640, 480)).await?;
//! sender.send_frame(&[7u8; 64])?;
//! assert_eq!(receiver.await.unwrap()?, [7u8; 64]);
//! # Ok(())
//! # }
//! ```
#![warn(missing_docs)]

mod acceptor;
mod admission;
mod config;
mod connector;
mod error;
mod identity;
mod limit;
pub mod relay;
mod session;
mod stats;
mod trust;

pub use acceptor::{Acceptor, Incoming, Pending};
pub use admission::AdmissionPolicy;
pub use config::{
    ALPN, CONNECTION_RECEIVE_WINDOW, DATAGRAM_RECEIVE_BUFFER, HANDSHAKE_TIMEOUT, IDLE_TIMEOUT, KEEP_ALIVE,
    MAX_INCOMING, MIN_CONGESTION_WINDOW, SEND_WINDOW, STREAM_RECEIVE_WINDOW, Tuning, client_tls, codes,
};
pub use connector::{Connector, connect};
pub use error::{Error, Result};
pub use identity::{CERT_FILE, CERT_NAME, Fingerprint, Identity, KEY_FILE, default_state_dir};
pub use limit::{DATAGRAM_BURST_S, DATAGRAM_HEADROOM, MAX_FPS, RateLimit};
pub use relay::{Impairment, Relay, RelayCounters};
pub use session::Session;
pub use stats::{Bitrate, DirectionStats, SessionStats, UDP_IPV4_HEADER, UDP_IPV6_HEADER};
pub use trust::{ServerTrust, TrustOutcome};
