//! The one error type of the session crate.

use std::path::PathBuf;

use facecast_protocol::control::{ControlError, RefuseReason};

use crate::identity::Fingerprint;

/// Everything that can go wrong in a session, in terms a user can act on.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The server's certificate is not the pinned one.
    #[error(
        "the receiver's certificate fingerprint is {actual}, not the pinned {expected}; check the --pin value against the fingerprint the receiver prints at start"
    )]
    WrongPin {
        /// The pin.
        expected: Fingerprint,
        /// What the server presented.
        actual: Fingerprint,
    },
    /// The known-hosts file has another fingerprint for this host: the server's identity
    /// changed, or someone is in the middle.
    #[error(
        "the receiver at {host} presented {actual}, but {file} records {known} for it; if the receiver really made a new identity, delete that line"
    )]
    HostChanged {
        /// The host key (address) of the entry.
        host: String,
        /// The recorded fingerprint.
        known: Fingerprint,
        /// What the server presented.
        actual: Fingerprint,
        /// The known-hosts file.
        file: PathBuf,
    },
    /// A known-hosts file could not be read, parsed or written.
    #[error("known-hosts file {file}: {reason}")]
    KnownHosts {
        /// The file.
        file: PathBuf,
        /// What was wrong.
        reason: String,
    },
    /// A fingerprint string is not `sha256:` followed by 64 hex digits.
    #[error(
        "not a certificate fingerprint: {0:?}; expected sha256: followed by 64 hex digits, as the receiver prints it"
    )]
    BadFingerprint(String),
    /// The identity in the state directory could not be read or made.
    #[error("identity in {dir}: {reason}")]
    Identity {
        /// The state directory.
        dir: PathBuf,
        /// What was wrong.
        reason: String,
    },
    /// A `HOST:PORT` did not resolve to an address.
    #[error("cannot resolve {target:?}: {reason}; give HOST:PORT, e.g. 192.0.2.7:4433")]
    Resolve {
        /// What was given.
        target: String,
        /// Why it failed.
        reason: String,
    },
    /// The peer speaks another protocol version.
    #[error(
        "protocol version mismatch: this side speaks version {local}, the peer {peer}; run the same facecast release on both ends"
    )]
    VersionMismatch {
        /// This side's version.
        local: u16,
        /// The peer's version.
        peer: u16,
    },
    /// The accepting side refused the call (the reason came back on the control stream),
    /// or this side refused the peer (the reason was logged and sent).
    #[error("call refused: {0}")]
    Refused(RefuseReason),
    /// The peer broke the session protocol (wrong first message, bad control bytes,
    /// another stream than the control stream).
    #[error("peer broke the session protocol: {0}")]
    Protocol(String),
    /// A control message could not be coded.
    #[error(transparent)]
    Control(#[from] ControlError),
    /// No answer within the time allowed.
    #[error("timed out {0}; is the peer running and reachable over UDP?")]
    Timeout(&'static str),
    /// The connection was closed by the peer or by this side.
    #[error("connection closed ({code}): {reason}")]
    Closed {
        /// The application error code of [`crate::codes`].
        code: u64,
        /// The reason text sent with the close.
        reason: String,
    },
    /// The QUIC connection failed (TLS alert such as a wrong ALPN, lost path, reset).
    #[error("QUIC connection failed: {0}")]
    Connection(#[from] quinn::ConnectionError),
    /// The QUIC or TLS configuration was refused.
    #[error("QUIC/TLS configuration: {0}")]
    Config(String),
    /// A socket could not be opened or used.
    #[error("network I/O: {0}")]
    Io(#[from] std::io::Error),
}

impl Error {
    /// Turn a quinn connection error into the most useful variant.
    pub(crate) fn from_connection(e: quinn::ConnectionError) -> Error {
        match e {
            quinn::ConnectionError::ApplicationClosed(close) => Error::Closed {
                code: close.error_code.into_inner(),
                // The peer's text: control characters (terminal escapes) replaced, as
                // it ends up in log lines.
                reason: String::from_utf8_lossy(&close.reason)
                    .chars()
                    .map(|c| if c.is_control() { '\u{fffd}' } else { c })
                    .collect(),
            },
            quinn::ConnectionError::TimedOut => Error::Timeout("waiting for the peer (idle timeout)"),
            other => Error::Connection(other),
        }
    }
}

/// The session crate's result.
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_peers_close_reason_cannot_carry_terminal_escapes() {
        let close = quinn::ApplicationClose {
            error_code: 2u32.into(),
            reason: bytes::Bytes::from_static(b"bye\x1b[2J\x1b]0;owned\x07 now\n"),
        };
        match Error::from_connection(quinn::ConnectionError::ApplicationClosed(close)) {
            Error::Closed { code, reason } => {
                assert_eq!(code, 2);
                assert!(!reason.chars().any(char::is_control), "{reason:?}");
                assert!(reason.starts_with("bye") && reason.contains("now"), "{reason:?}");
            }
            other => panic!("{other}"),
        }
    }
}
