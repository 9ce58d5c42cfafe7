//! The accepting side (the receiver daemon): a QUIC server endpoint with the local
//! identity, the Hello check, and the Welcome or Refuse answer.
//!
//! The handshake of a call: TLS 1.3 with ALPN `facecast/1`; the connector opens the one
//! bidirectional stream and sends Hello; the acceptor checks version, client
//! certificate and token ([`AdmissionPolicy`]) and answers Welcome or Refuse. Before
//! the Welcome no datagram is read, and any that arrived early are dropped.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use facecast_protocol::control::{Control, Hello, PROTOCOL_VERSION, Refuse, RefuseReason, Welcome};
use rustls::pki_types::CertificateDer;

use crate::admission::AdmissionPolicy;
use crate::config::{ALPN, HANDSHAKE_TIMEOUT, Tuning, codes, server_crypto};
use crate::error::{Error, Result};
use crate::identity::{Fingerprint, Identity};
use crate::session::{ControlReader, Parts, Session, write_control};

/// How long a refused caller gets to read the Refuse before the connection is closed.
const REFUSE_LINGER: Duration = Duration::from_secs(2);

/// A bound QUIC server endpoint that accepts calls.
#[derive(Debug)]
pub struct Acceptor {
    endpoint: quinn::Endpoint,
    policy: Arc<AdmissionPolicy>,
    fingerprint: Fingerprint,
}

impl Acceptor {
    /// Bind `addr` (port 0 picks a free port) with facecast's [`Tuning`].
    ///
    /// # Errors
    /// [`Error::Io`] when the socket cannot be bound or no tokio runtime is running,
    /// [`Error::Config`] when TLS refuses the identity.
    pub fn bind(addr: SocketAddr, identity: &Identity, policy: AdmissionPolicy) -> Result<Acceptor> {
        Acceptor::bind_with(addr, identity, policy, &Tuning::default())
    }

    /// [`Acceptor::bind`] with other transport tuning (measurements).
    ///
    /// # Errors
    /// As [`Acceptor::bind`].
    pub fn bind_with(
        addr: SocketAddr,
        identity: &Identity,
        policy: AdmissionPolicy,
        tuning: &Tuning,
    ) -> Result<Acceptor> {
        let mut server = quinn::ServerConfig::with_crypto(Arc::new(server_crypto(identity)?));
        server.transport_config(Arc::new(tuning.transport(1)));
        crate::config::limit_incoming(&mut server);
        let runtime =
            quinn::default_runtime().ok_or_else(|| std::io::Error::other("no tokio runtime is running"))?;
        let socket = std::net::UdpSocket::bind(addr)?;
        let endpoint = quinn::Endpoint::new(
            tuning.endpoint(tuning.acceptor_cid_len),
            Some(server),
            socket,
            runtime,
        )?;
        Ok(Acceptor {
            endpoint,
            policy: Arc::new(policy),
            fingerprint: identity.fingerprint(),
        })
    }

    /// The bound address.
    ///
    /// # Errors
    /// [`Error::Io`] if the socket cannot tell.
    pub fn local_addr(&self) -> Result<SocketAddr> {
        Ok(self.endpoint.local_addr()?)
    }

    /// The fingerprint callers pin.
    pub fn fingerprint(&self) -> Fingerprint {
        self.fingerprint
    }

    /// The next caller, before any handshake; `None` once the acceptor is closed.
    /// Handshake each on its own task ([`Incoming::handshake`]) so a slow caller does
    /// not hold up the others.
    pub async fn accept(&self) -> Option<Incoming> {
        let inner = self.endpoint.accept().await?;
        Some(Incoming {
            inner,
            policy: self.policy.clone(),
        })
    }

    /// Close every connection and stop accepting.
    pub fn close(&self) {
        self.endpoint
            .close(codes::NORMAL.into(), b"receiver shutting down");
    }
}

/// A caller that has sent its first packet.
#[derive(Debug)]
pub struct Incoming {
    inner: quinn::Incoming,
    policy: Arc<AdmissionPolicy>,
}

impl Incoming {
    /// The caller's address.
    pub fn remote_address(&self) -> SocketAddr {
        self.inner.remote_address()
    }

    /// Refuse the caller without a handshake (QUIC CONNECTION_REFUSED, RFC 9000 §20.1),
    /// for a daemon with too many callers in set-up already. Costs one small packet.
    pub fn refuse(self) {
        tracing::warn!(addr = %self.remote_address(), "connection refused: too many callers in set-up");
        self.inner.refuse();
    }

    /// Run the TLS handshake, read the Hello and apply the admission policy. A caller
    /// that fails is refused: the reason is logged, sent back as [`Control::Refuse`],
    /// and the connection closed with [`codes::REFUSED`].
    ///
    /// # Errors
    /// [`Error::VersionMismatch`], [`Error::Refused`] with the reason sent, or the
    /// handshake failure ([`Error::Connection`] for a TLS alert such as a wrong ALPN or
    /// a caller that rejected our certificate, [`Error::Timeout`], [`Error::Protocol`]).
    pub async fn handshake(self) -> Result<Pending> {
        let addr = self.remote_address();
        let deadline = tokio::time::Instant::now() + HANDSHAKE_TIMEOUT;
        let result = self.handshake_inner(deadline).await;
        if let Err(e) = &result {
            tracing::warn!(%addr, "call not set up: {e}");
        }
        result
    }

    /// The handshake with every wait on the peer bounded by `deadline`: a caller that
    /// stalls the TLS handshake is dropped, one that completes it but sends no Hello is
    /// closed with [`codes::PROTOCOL`] and says why.
    async fn handshake_inner(self, deadline: tokio::time::Instant) -> Result<Pending> {
        let connecting = self.inner.accept().map_err(Error::from_connection)?;
        let conn = tokio::time::timeout_at(deadline, connecting)
            .await
            .map_err(|_| Error::Timeout("waiting for the caller's TLS handshake"))?
            .map_err(Error::from_connection)?;
        let alpn = conn
            .handshake_data()
            .and_then(|d| d.downcast::<quinn::crypto::rustls::HandshakeData>().ok())
            .and_then(|d| d.protocol);
        if alpn.as_deref() != Some(ALPN) {
            conn.close(codes::PROTOCOL.into(), b"ALPN facecast/1 required");
            return Err(Error::Protocol(
                "the caller did not negotiate ALPN facecast/1".into(),
            ));
        }
        let client = conn
            .peer_identity()
            .and_then(|i| i.downcast::<Vec<CertificateDer<'static>>>().ok())
            .and_then(|certs| certs.first().map(|c| Fingerprint::of(c)));
        let first = tokio::time::timeout_at(deadline, async {
            let (send, recv) = conn.accept_bi().await.map_err(Error::from_connection)?;
            let mut reader = ControlReader::new(recv);
            let first = reader.next().await;
            Ok::<_, Error>((send, reader, first))
        })
        .await;
        let (send, reader, first) = match first {
            Ok(r) => r?,
            Err(_) => {
                conn.close(codes::PROTOCOL.into(), b"no Hello within the handshake timeout");
                return Err(Error::Timeout("waiting for the caller's Hello"));
            }
        };
        let mut pending = match first {
            Ok(Some(Control::Hello(hello))) => Pending {
                conn,
                send,
                reader,
                hello,
                client,
            },
            Ok(Some(other)) => {
                let why = format!("the first control message must be Hello, not {}", other.kind());
                conn.close(codes::PROTOCOL.into(), why.as_bytes());
                return Err(Error::Protocol(why));
            }
            Ok(None) => {
                conn.close(codes::PROTOCOL.into(), b"control stream ended before Hello");
                return Err(Error::Protocol("control stream ended before Hello".into()));
            }
            Err(e) => {
                // A Hello of another version may not decode at all; its fixed prefix
                // still says which version it is.
                if let Some(sender) = reader.first_hello_version().filter(|&v| v != PROTOCOL_VERSION) {
                    let reason = RefuseReason::VersionMismatch {
                        receiver: PROTOCOL_VERSION,
                        sender,
                    };
                    let err = refusal_error(&reason);
                    let mut send = send;
                    send_refuse(&conn, &mut send, reason).await;
                    return Err(err);
                }
                conn.close(codes::PROTOCOL.into(), e.to_string().as_bytes());
                return Err(e);
            }
        };
        if let Err(reason) = self.policy.check(&pending.hello, pending.client) {
            let err = refusal_error(&reason);
            send_refuse(&pending.conn, &mut pending.send, reason).await;
            return Err(err);
        }
        tracing::info!(addr = %pending.conn.remote_address(), hello = ?pending.hello, "caller admitted");
        Ok(pending)
    }
}

/// The error the refusing side reports for `reason`.
fn refusal_error(reason: &RefuseReason) -> Error {
    match reason {
        RefuseReason::VersionMismatch { receiver, sender } => Error::VersionMismatch {
            local: *receiver,
            peer: *sender,
        },
        other => Error::Refused(other.clone()),
    }
}

/// A caller that passed the admission checks and waits for the daemon's decision:
/// [`Pending::welcome`] or [`Pending::refuse`] (for example [`RefuseReason::Busy`] when
/// a call is already running).
#[derive(Debug)]
pub struct Pending {
    conn: quinn::Connection,
    send: quinn::SendStream,
    reader: ControlReader,
    hello: Hello,
    client: Option<Fingerprint>,
}

impl Pending {
    /// The caller's Hello.
    pub fn hello(&self) -> &Hello {
        &self.hello
    }

    /// The caller's client-certificate fingerprint, when it presented one.
    pub fn client_fingerprint(&self) -> Option<Fingerprint> {
        self.client
    }

    /// The caller's address.
    pub fn remote_address(&self) -> SocketAddr {
        self.conn.remote_address()
    }

    /// Accept the call, telling the caller which avatar will show it.
    ///
    /// # Errors
    /// [`Error::Control`] for an avatar name over the protocol's limit, or the
    /// connection's failure.
    pub async fn welcome(mut self, avatar: &str) -> Result<Session> {
        // No datagram sent before the caller read our Welcome is legitimate: drop what
        // is already queued (RFC 9221 leaves unprocessed datagrams to the application).
        let mut early = 0u32;
        loop {
            tokio::select! {
                biased;
                d = self.conn.read_datagram() => match d {
                    Ok(_) => early += 1,
                    Err(e) => return Err(Error::from_connection(e)),
                },
                () = std::future::ready(()) => break,
            }
        }
        if early > 0 {
            tracing::warn!(addr = %self.conn.remote_address(), early, "dropped datagrams sent before the Welcome");
        }
        let welcome = Welcome {
            version: PROTOCOL_VERSION,
            avatar: avatar.to_string(),
        };
        write_control(&mut self.send, &Control::Welcome(welcome.clone())).await?;
        let peer_fps = self.hello.fps;
        Ok(Session::new(Parts {
            peer_fps,
            conn: self.conn,
            endpoint: None,
            send: self.send,
            reader: self.reader,
            hello: self.hello,
            welcome,
            peer_fingerprint: self.client,
            trust: None,
        }))
    }

    /// Refuse the call: log the reason, send it back, close with [`codes::REFUSED`].
    pub async fn refuse(mut self, reason: RefuseReason) {
        tracing::warn!(addr = %self.conn.remote_address(), "caller refused: {reason}");
        send_refuse(&self.conn, &mut self.send, reason).await;
    }
}

/// Send Refuse, give the caller a moment to read it and close first, then close with
/// [`codes::REFUSED`] and the reason text.
async fn send_refuse(conn: &quinn::Connection, send: &mut quinn::SendStream, reason: RefuseReason) {
    let text = reason.to_string();
    let msg = Control::Refuse(Refuse { reason });
    if write_control(send, &msg).await.is_ok() {
        let _ = send.finish();
        let _ = tokio::time::timeout(REFUSE_LINGER, conn.closed()).await;
    }
    let mut text = text.into_bytes();
    text.truncate(256);
    conn.close(codes::REFUSED.into(), &text);
}
