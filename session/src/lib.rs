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
#![warn(missing_docs)]

mod acceptor;
mod admission;
mod config;
mod connector;
mod error;
mod identity;
mod session;
mod stats;
mod trust;

pub use acceptor::{Acceptor, Incoming, Pending};
pub use admission::AdmissionPolicy;
pub use config::{ALPN, HANDSHAKE_TIMEOUT, IDLE_TIMEOUT, KEEP_ALIVE, Tuning, client_tls, codes};
pub use connector::{Connector, connect};
pub use error::{Error, Result};
pub use identity::{CERT_FILE, CERT_NAME, Fingerprint, Identity, KEY_FILE, default_state_dir};
pub use session::Session;
pub use stats::{Bitrate, DirectionStats, SessionStats, UDP_IPV4_HEADER, UDP_IPV6_HEADER};
pub use trust::{ServerTrust, TrustOutcome};
