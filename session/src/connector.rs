//! The connecting side (the sender daemon): trust the server by pin or known-hosts
//! entry, send Hello, wait for Welcome.

use std::net::{Ipv4Addr, Ipv6Addr, SocketAddr};

use facecast_protocol::control::{Control, Hello, RefuseReason};

use crate::config::{HANDSHAKE_TIMEOUT, SERVER_NAME, Tuning, client_config, client_tls_seen, codes};
use crate::error::{Error, Result};
use crate::identity::Identity;
use crate::session::{ControlReader, Parts, Session, write_control};
use crate::trust::{KnownHosts, ServerTrust, TrustOutcome};

/// Call `addr`, trusting it through `trust`, and present `hello`.
///
/// # Errors
/// See [`Connector::connect`].
pub async fn connect(addr: SocketAddr, trust: ServerTrust, hello: Hello) -> Result<Session> {
    Connector::new(trust).connect(addr, hello).await
}

/// Options for calling out: how to trust the server, an optional client identity (for
/// receivers that admit pinned client certificates only), transport tuning.
#[derive(Clone, Debug)]
pub struct Connector {
    trust: ServerTrust,
    identity: Option<Identity>,
    tuning: Tuning,
}

impl Connector {
    /// A connector that trusts the server through `trust`, with no client certificate.
    pub fn new(trust: ServerTrust) -> Connector {
        Connector {
            trust,
            identity: None,
            tuning: Tuning::default(),
        }
    }

    /// Present this client certificate.
    pub fn identity(mut self, identity: Identity) -> Connector {
        self.identity = Some(identity);
        self
    }

    /// Use other transport tuning (measurements).
    pub fn tuning(mut self, tuning: Tuning) -> Connector {
        self.tuning = tuning;
        self
    }

    /// Resolve `target` (`HOST:PORT`, as `--connect` takes it) and call its first
    /// address. The known-hosts entry is keyed by `target` as written, so a receiver
    /// keeps its entry when its address changes.
    ///
    /// # Errors
    /// [`Error::Resolve`] when `target` does not resolve, else as
    /// [`Connector::connect`].
    pub async fn connect_to(&self, target: &str, hello: Hello) -> Result<Session> {
        let resolve = |reason: String| Error::Resolve {
            target: target.to_string(),
            reason,
        };
        let addr = tokio::net::lookup_host(target)
            .await
            .map_err(|e| resolve(e.to_string()))?
            .next()
            .ok_or_else(|| resolve("no address".into()))?;
        tokio::time::timeout(
            HANDSHAKE_TIMEOUT,
            self.connect_inner(addr, target.to_string(), hello),
        )
        .await
        .unwrap_or(Err(Error::Timeout(
            "waiting for the receiver's handshake and Welcome",
        )))
    }

    /// Run the TLS handshake, send `hello` on a new control stream and wait for the
    /// answer. The known-hosts entry is keyed by `addr` (`IP:PORT`).
    ///
    /// # Errors
    /// [`Error::WrongPin`] or [`Error::HostChanged`] when the server's certificate is
    /// not the trusted one; [`Error::VersionMismatch`] or [`Error::Refused`] with the
    /// acceptor's reason; [`Error::Timeout`] when nothing answers within
    /// [`HANDSHAKE_TIMEOUT`]; [`Error::KnownHosts`], [`Error::Io`], [`Error::Connection`].
    pub async fn connect(&self, addr: SocketAddr, hello: Hello) -> Result<Session> {
        tokio::time::timeout(
            HANDSHAKE_TIMEOUT,
            self.connect_inner(addr, addr.to_string(), hello),
        )
        .await
        .unwrap_or(Err(Error::Timeout(
            "waiting for the receiver's handshake and Welcome",
        )))
    }

    async fn connect_inner(&self, addr: SocketAddr, host: String, hello: Hello) -> Result<Session> {
        let expected = match &self.trust {
            ServerTrust::Pin(fp) => Some(*fp),
            ServerTrust::KnownHosts(file) => KnownHosts::load(file)?.get(&host),
        };
        let (tls, seen) = client_tls_seen(expected, self.identity.as_ref())?;
        let config = client_config(tls, &self.tuning)?;
        let local: SocketAddr = match addr {
            SocketAddr::V4(_) => (Ipv4Addr::UNSPECIFIED, 0).into(),
            SocketAddr::V6(_) => (Ipv6Addr::UNSPECIFIED, 0).into(),
        };
        let runtime =
            quinn::default_runtime().ok_or_else(|| std::io::Error::other("no tokio runtime is running"))?;
        let endpoint = quinn::Endpoint::new(
            self.tuning.endpoint(self.tuning.connector_cid_len),
            None,
            std::net::UdpSocket::bind(local)?,
            runtime,
        )?;
        let connecting = endpoint
            .connect_with(config, addr, SERVER_NAME)
            .map_err(|e| Error::Config(format!("cannot connect to {addr}: {e}")))?;
        let actual = || seen.lock().ok().and_then(|s| s.fingerprint);
        let conn = match connecting.await {
            Ok(c) => c,
            Err(e) => {
                return Err(match (expected, actual()) {
                    (Some(expected), Some(actual)) if expected != actual => match &self.trust {
                        ServerTrust::Pin(_) => Error::WrongPin { expected, actual },
                        ServerTrust::KnownHosts(file) => Error::HostChanged {
                            host,
                            known: expected,
                            actual,
                            file: file.clone(),
                        },
                    },
                    _ => Error::from_connection(e),
                });
            }
        };
        let server_fp = actual().ok_or_else(|| Error::Protocol("the server sent no certificate".into()))?;
        let trust = match (&self.trust, expected) {
            (ServerTrust::Pin(_), _) => TrustOutcome::Pinned,
            (ServerTrust::KnownHosts(_), Some(_)) => TrustOutcome::Known,
            (ServerTrust::KnownHosts(file), None) => {
                KnownHosts::append(file, &host, server_fp)?;
                tracing::warn!(
                    %host, fingerprint = %server_fp, file = %file.display(),
                    "learned a new receiver (trust on first use); check this fingerprint with the receiver's owner"
                );
                TrustOutcome::Learned {
                    file: file.clone(),
                    fingerprint: server_fp,
                }
            }
        };

        let (mut send, recv) = conn.open_bi().await.map_err(Error::from_connection)?;
        write_control(&mut send, &Control::Hello(hello.clone())).await?;
        let mut reader = ControlReader::new(recv);
        let welcome = match reader.next().await? {
            Some(Control::Welcome(w)) => w,
            Some(Control::Refuse(r)) => {
                conn.close(codes::REFUSED.into(), b"refused");
                tracing::warn!(%addr, "the receiver refused the call: {}", r.reason);
                return Err(match r.reason {
                    RefuseReason::VersionMismatch { receiver, sender } => Error::VersionMismatch {
                        local: sender,
                        peer: receiver,
                    },
                    other => Error::Refused(other),
                });
            }
            Some(other) => {
                let why = format!("expected Welcome or Refuse, got {other:?}");
                conn.close(codes::PROTOCOL.into(), why.as_bytes());
                return Err(Error::Protocol(why));
            }
            None => {
                conn.close(codes::PROTOCOL.into(), b"no answer to Hello");
                return Err(Error::Protocol(
                    "the receiver ended the control stream without answering".into(),
                ));
            }
        };
        if welcome.version != hello.version {
            conn.close(codes::PROTOCOL.into(), b"version mismatch");
            return Err(Error::VersionMismatch {
                local: hello.version,
                peer: welcome.version,
            });
        }
        Ok(Session::new(Parts {
            conn,
            endpoint: Some(endpoint),
            send,
            reader,
            hello,
            welcome,
            peer_fingerprint: Some(server_fp),
            trust: Some(trust),
            peer_fps: crate::limit::MAX_FPS,
        }))
    }
}
