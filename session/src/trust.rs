//! How each end decides to trust the other's certificate: by its SHA-256 fingerprint,
//! never by a certificate authority. The TLS 1.3 handshake signature is still verified
//! with the ring provider (RFC 8446 section 4.4.3), so a peer must hold the private key
//! of the certificate it presents.

use std::collections::BTreeMap;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use rustls::client::danger::{HandshakeSignatureValid, ServerCertVerified, ServerCertVerifier};
use rustls::crypto::{WebPkiSupportedAlgorithms, verify_tls12_signature, verify_tls13_signature};
use rustls::pki_types::{CertificateDer, ServerName, UnixTime};
use rustls::server::danger::{ClientCertVerified, ClientCertVerifier};
use rustls::{CertificateError, DigitallySignedStruct, DistinguishedName, SignatureScheme};

use crate::error::{Error, Result};
use crate::identity::Fingerprint;

/// How the connecting side trusts the accepting side.
#[derive(Clone, Debug)]
pub enum ServerTrust {
    /// Only the certificate with this fingerprint (`--pin`).
    Pin(Fingerprint),
    /// Trust on first use: the file maps `HOST:PORT` to a fingerprint. An unknown host is
    /// learned (and reported through [`TrustOutcome::Learned`] and a `warn` log line);
    /// a known host that presents another certificate is refused
    /// ([`Error::HostChanged`]).
    KnownHosts(PathBuf),
}

/// How the server's certificate came to be trusted, for the caller to report.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TrustOutcome {
    /// It matched the pin.
    Pinned,
    /// It matched the known-hosts entry.
    Known,
    /// The host was new; its fingerprint was added to the known-hosts file.
    Learned {
        /// The file it was written to.
        file: PathBuf,
        /// The fingerprint learned.
        fingerprint: Fingerprint,
    },
}

/// The signature algorithms of the ring provider, the only provider this crate uses.
pub(crate) fn algorithms() -> WebPkiSupportedAlgorithms {
    crate::config::ring().signature_verification_algorithms
}

/// What the server verifier saw, read back after a failed or finished handshake (rustls
/// errors cannot carry our typed reasons through quinn).
#[derive(Debug, Default)]
pub(crate) struct Seen {
    pub(crate) fingerprint: Option<Fingerprint>,
}

/// A `ServerCertVerifier` that accepts exactly one fingerprint, or any when `expected`
/// is `None` (the trust-on-first-use case; the caller then records what was seen).
#[derive(Debug)]
pub(crate) struct FingerprintVerifier {
    expected: Option<Fingerprint>,
    seen: Arc<Mutex<Seen>>,
    algs: WebPkiSupportedAlgorithms,
}

impl FingerprintVerifier {
    pub(crate) fn new(expected: Option<Fingerprint>) -> (FingerprintVerifier, Arc<Mutex<Seen>>) {
        let seen = Arc::new(Mutex::new(Seen::default()));
        let v = FingerprintVerifier {
            expected,
            seen: seen.clone(),
            algs: algorithms(),
        };
        (v, seen)
    }
}

impl ServerCertVerifier for FingerprintVerifier {
    fn verify_server_cert(
        &self,
        end_entity: &CertificateDer<'_>,
        _intermediates: &[CertificateDer<'_>],
        _server_name: &ServerName<'_>,
        _ocsp_response: &[u8],
        _now: UnixTime,
    ) -> Result<ServerCertVerified, rustls::Error> {
        let actual = Fingerprint::of(end_entity);
        if let Ok(mut seen) = self.seen.lock() {
            seen.fingerprint = Some(actual);
        }
        match self.expected {
            Some(expected) if expected != actual => Err(rustls::Error::InvalidCertificate(
                CertificateError::ApplicationVerificationFailure,
            )),
            _ => Ok(ServerCertVerified::assertion()),
        }
    }

    fn verify_tls12_signature(
        &self,
        message: &[u8],
        cert: &CertificateDer<'_>,
        dss: &DigitallySignedStruct,
    ) -> Result<HandshakeSignatureValid, rustls::Error> {
        verify_tls12_signature(message, cert, dss, &self.algs)
    }

    fn verify_tls13_signature(
        &self,
        message: &[u8],
        cert: &CertificateDer<'_>,
        dss: &DigitallySignedStruct,
    ) -> Result<HandshakeSignatureValid, rustls::Error> {
        verify_tls13_signature(message, cert, dss, &self.algs)
    }

    fn supported_verify_schemes(&self) -> Vec<SignatureScheme> {
        self.algs.supported_schemes()
    }
}

/// A `ClientCertVerifier` that asks for a client certificate but does not require one,
/// and checks only that the client holds its key (the TLS 1.3 signature). Whether the
/// certificate is admitted is the admission policy's job after the handshake, so that
/// a refused caller learns why on the control stream instead of from a bare TLS alert.
#[derive(Debug)]
pub(crate) struct AnyClientCert {
    algs: WebPkiSupportedAlgorithms,
}

impl AnyClientCert {
    pub(crate) fn new() -> AnyClientCert {
        AnyClientCert { algs: algorithms() }
    }
}

impl ClientCertVerifier for AnyClientCert {
    fn offer_client_auth(&self) -> bool {
        true
    }

    fn client_auth_mandatory(&self) -> bool {
        false
    }

    fn root_hint_subjects(&self) -> &[DistinguishedName] {
        &[]
    }

    fn verify_client_cert(
        &self,
        _end_entity: &CertificateDer<'_>,
        _intermediates: &[CertificateDer<'_>],
        _now: UnixTime,
    ) -> Result<ClientCertVerified, rustls::Error> {
        Ok(ClientCertVerified::assertion())
    }

    fn verify_tls12_signature(
        &self,
        message: &[u8],
        cert: &CertificateDer<'_>,
        dss: &DigitallySignedStruct,
    ) -> Result<HandshakeSignatureValid, rustls::Error> {
        verify_tls12_signature(message, cert, dss, &self.algs)
    }

    fn verify_tls13_signature(
        &self,
        message: &[u8],
        cert: &CertificateDer<'_>,
        dss: &DigitallySignedStruct,
    ) -> Result<HandshakeSignatureValid, rustls::Error> {
        verify_tls13_signature(message, cert, dss, &self.algs)
    }

    fn supported_verify_schemes(&self) -> Vec<SignatureScheme> {
        self.algs.supported_schemes()
    }
}

/// A known-hosts file: one `HOST:PORT FINGERPRINT` pair per line, `#` comments and blank
/// lines ignored. A missing file is an empty one.
#[derive(Debug, Default)]
pub(crate) struct KnownHosts {
    entries: BTreeMap<String, Fingerprint>,
}

impl KnownHosts {
    pub(crate) fn load(file: &Path) -> Result<KnownHosts> {
        let text = match fs::read_to_string(file) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(KnownHosts::default()),
            Err(e) => {
                return Err(Error::KnownHosts {
                    file: file.to_path_buf(),
                    reason: format!("cannot read it: {e}"),
                });
            }
        };
        let mut entries = BTreeMap::new();
        for (n, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let bad = |why: &str| Error::KnownHosts {
                file: file.to_path_buf(),
                reason: format!("line {}: {why}; expected `HOST:PORT sha256:HEX`", n + 1),
            };
            let mut words = line.split_whitespace();
            let (Some(host), Some(fp), None) = (words.next(), words.next(), words.next()) else {
                return Err(bad("not two fields"));
            };
            let fp = Fingerprint::parse(fp).map_err(|_| bad("not a fingerprint"))?;
            entries.insert(host.to_string(), fp);
        }
        Ok(KnownHosts { entries })
    }

    pub(crate) fn get(&self, host: &str) -> Option<Fingerprint> {
        self.entries.get(host).copied()
    }

    /// Append one entry to the file (creating it and its directory).
    pub(crate) fn append(file: &Path, host: &str, fp: Fingerprint) -> Result<()> {
        let err = |e: std::io::Error| Error::KnownHosts {
            file: file.to_path_buf(),
            reason: format!("cannot write it: {e}"),
        };
        if let Some(dir) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
            fs::create_dir_all(dir).map_err(err)?;
        }
        let mut f = fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(file)
            .map_err(err)?;
        writeln!(f, "{host} {fp}").map_err(err)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_hosts_round_trip_and_errors() {
        let file = std::env::temp_dir().join(format!("facecast-kh-{}/known_hosts", std::process::id()));
        let _ = fs::remove_file(&file);
        assert!(KnownHosts::load(&file).unwrap().get("127.0.0.1:1").is_none());
        let fp = Fingerprint::of(b"x");
        KnownHosts::append(&file, "127.0.0.1:1", fp).unwrap();
        assert_eq!(KnownHosts::load(&file).unwrap().get("127.0.0.1:1"), Some(fp));
        fs::write(&file, "# c\n\n127.0.0.1:1 nonsense\n").unwrap();
        let e = KnownHosts::load(&file).unwrap_err().to_string();
        assert!(e.contains("line 3"), "{e}");
        fs::remove_dir_all(file.parent().unwrap()).unwrap();
    }
}
