//! A peer's long-lived identity: a self-signed certificate made once with rcgen and
//! kept in a state directory, and its SHA-256 fingerprint, which is what the other end
//! pins (there is no certificate authority in a facecast call).

use std::fmt;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use rustls::pki_types::{CertificateDer, PrivateKeyDer, PrivatePkcs8KeyDer};
use sha2::{Digest, Sha256};

use crate::error::{Error, Result};

/// The certificate file in the state directory (DER, X.509).
pub const CERT_FILE: &str = "identity.cert.der";
/// The private key file in the state directory (DER, PKCS#8), readable by its owner only.
pub const KEY_FILE: &str = "identity.key.der";
/// The name the self-signed certificate is made for. Peers never check it (trust comes
/// from the fingerprint), but TLS needs a server name to send.
pub const CERT_NAME: &str = "facecast";

/// The SHA-256 digest of a DER certificate.
///
/// Written as `sha256:` followed by 64 lowercase hex digits; that string is what the
/// receiver prints at start and what `--pin` takes. [`Fingerprint::parse`] also
/// accepts upper case and colon-separated byte pairs (`AB:CD:...`, as `openssl x509
/// -fingerprint -sha256` prints), with or without the `sha256:` prefix.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct Fingerprint(pub [u8; 32]);

impl Fingerprint {
    /// The fingerprint of a DER-encoded certificate.
    pub fn of(cert_der: &[u8]) -> Fingerprint {
        Fingerprint(Sha256::digest(cert_der).into())
    }

    /// Parse the printed form.
    ///
    /// # Errors
    /// [`Error::BadFingerprint`] for anything but 32 hex-coded bytes.
    pub fn parse(s: &str) -> Result<Fingerprint> {
        let bad = || Error::BadFingerprint(s.to_string());
        let t = s.trim();
        let t = t
            .strip_prefix("sha256:")
            .or_else(|| t.strip_prefix("SHA256:"))
            .unwrap_or(t);
        let hex: Vec<u8> = t.bytes().filter(|&b| b != b':').collect();
        if hex.len() != 64 {
            return Err(bad());
        }
        let mut out = [0u8; 32];
        for (i, pair) in hex.chunks_exact(2).enumerate() {
            let hi = (pair[0] as char).to_digit(16).ok_or_else(bad)?;
            let lo = (pair[1] as char).to_digit(16).ok_or_else(bad)?;
            out[i] = (hi * 16 + lo) as u8;
        }
        Ok(Fingerprint(out))
    }
}

impl FromStr for Fingerprint {
    type Err = Error;
    fn from_str(s: &str) -> Result<Fingerprint> {
        Fingerprint::parse(s)
    }
}

impl fmt::Display for Fingerprint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("sha256:")?;
        for b in self.0 {
            write!(f, "{b:02x}")?;
        }
        Ok(())
    }
}

impl fmt::Debug for Fingerprint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

/// A certificate and its private key.
///
/// The receiver needs one (it is the TLS server); a caller needs one only when the
/// receiver admits pinned client certificates only.
#[derive(Debug)]
pub struct Identity {
    cert: CertificateDer<'static>,
    key: PrivatePkcs8KeyDer<'static>,
    fingerprint: Fingerprint,
}

impl Clone for Identity {
    fn clone(&self) -> Identity {
        Identity {
            cert: self.cert.clone(),
            key: self.key.clone_key(),
            fingerprint: self.fingerprint,
        }
    }
}

impl Identity {
    /// A fresh identity that lives only in memory (tests, one-off calls).
    ///
    /// # Errors
    /// [`Error::Identity`] if rcgen cannot make the key (it does not in practice).
    pub fn generate() -> Result<Identity> {
        let made =
            rcgen::generate_simple_self_signed(vec![CERT_NAME.to_string()]).map_err(|e| Error::Identity {
                dir: PathBuf::new(),
                reason: format!("could not make a certificate: {e}"),
            })?;
        let key = PrivatePkcs8KeyDer::from(made.signing_key.serialize_der());
        Ok(Identity::from_parts(made.cert.der().clone(), key))
    }

    fn from_parts(cert: CertificateDer<'static>, key: PrivatePkcs8KeyDer<'static>) -> Identity {
        let fingerprint = Fingerprint::of(&cert);
        Identity {
            cert,
            key,
            fingerprint,
        }
    }

    /// The identity kept in `dir`, made and saved there on first use.
    ///
    /// An existing but unreadable or damaged identity is an error, never silently
    /// replaced: a new certificate would change the fingerprint every caller pinned.
    ///
    /// # Errors
    /// [`Error::Identity`] naming the directory and what was wrong.
    pub fn load_or_create(dir: &Path) -> Result<Identity> {
        let err = |reason: String| Error::Identity {
            dir: dir.to_path_buf(),
            reason,
        };
        let cert_path = dir.join(CERT_FILE);
        let key_path = dir.join(KEY_FILE);
        match (cert_path.exists(), key_path.exists()) {
            (true, true) => {
                let cert = fs::read(&cert_path).map_err(|e| err(format!("reading {CERT_FILE}: {e}")))?;
                let key = fs::read(&key_path).map_err(|e| err(format!("reading {KEY_FILE}: {e}")))?;
                let id = Identity::from_parts(CertificateDer::from(cert), PrivatePkcs8KeyDer::from(key));
                id.check().map_err(|e| err(format!("{e}; move the two identity files away to make a new identity (callers must then re-pin)")))?;
                Ok(id)
            }
            (false, false) => {
                fs::create_dir_all(dir).map_err(|e| err(format!("cannot create the directory: {e}")))?;
                let id = Identity::generate().map_err(|e| err(e.to_string()))?;
                write_file(&cert_path, &id.cert, false)
                    .map_err(|e| err(format!("writing {CERT_FILE}: {e}")))?;
                write_file(&key_path, id.key.secret_pkcs8_der(), true)
                    .map_err(|e| err(format!("writing {KEY_FILE}: {e}")))?;
                tracing::info!(dir = %dir.display(), fingerprint = %id.fingerprint, "made a new identity");
                Ok(id)
            }
            _ => Err(err(format!(
                "only one of {CERT_FILE} and {KEY_FILE} exists; restore the other or remove both to make a new identity"
            ))),
        }
    }

    /// Check that the key is usable and belongs with the certificate.
    fn check(&self) -> std::result::Result<(), String> {
        let provider = crate::config::ring();
        let key = provider
            .key_provider
            .load_private_key(PrivateKeyDer::Pkcs8(self.key.clone_key()))
            .map_err(|e| format!("the private key is not usable: {e}"))?;
        rustls::sign::CertifiedKey::new(vec![self.cert.clone()], key)
            .keys_match()
            .map_err(|e| format!("the key does not belong to the certificate: {e}"))
    }

    /// The certificate's fingerprint, in the form `--pin` takes.
    pub fn fingerprint(&self) -> Fingerprint {
        self.fingerprint
    }

    /// The certificate, DER.
    pub fn cert(&self) -> &CertificateDer<'static> {
        &self.cert
    }

    /// The private key, for rustls.
    pub(crate) fn key(&self) -> PrivateKeyDer<'static> {
        PrivateKeyDer::Pkcs8(self.key.clone_key())
    }
}

/// Write a file atomically (temporary file, then rename), owner-only when `secret`.
fn write_file(path: &Path, bytes: &[u8], secret: bool) -> std::io::Result<()> {
    let tmp = path.with_extension("tmp");
    let mut opts = fs::OpenOptions::new();
    opts.write(true).create(true).truncate(true);
    #[cfg(unix)]
    if secret {
        use std::os::unix::fs::OpenOptionsExt;
        opts.mode(0o600);
    }
    #[cfg(not(unix))]
    let _ = secret;
    let mut f = opts.open(&tmp)?;
    f.write_all(bytes)?;
    f.sync_all()?;
    fs::rename(&tmp, path)
}

/// The default state directory: `$XDG_STATE_HOME/facecast`, else
/// `$HOME/.local/state/facecast` (the XDG Base Directory default for state data).
///
/// # Errors
/// [`Error::Identity`] when neither variable is set; pass a directory explicitly then.
pub fn default_state_dir() -> Result<PathBuf> {
    let nonempty = |v: &str| std::env::var_os(v).filter(|s| !s.is_empty()).map(PathBuf::from);
    if let Some(state) = nonempty("XDG_STATE_HOME") {
        return Ok(state.join("facecast"));
    }
    if let Some(home) = nonempty("HOME") {
        return Ok(home.join(".local").join("state").join("facecast"));
    }
    Err(Error::Identity {
        dir: PathBuf::new(),
        reason: "neither XDG_STATE_HOME nor HOME is set; pass --state-dir".into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fingerprint_prints_and_parses() {
        let fp = Fingerprint::of(b"some certificate");
        let s = fp.to_string();
        assert!(s.starts_with("sha256:") && s.len() == 7 + 64, "{s}");
        assert_eq!(Fingerprint::parse(&s).unwrap(), fp);
        let openssl: Vec<String> = fp.0.iter().map(|b| format!("{b:02X}")).collect();
        assert_eq!(Fingerprint::parse(&openssl.join(":")).unwrap(), fp);
        for bad in [
            "",
            "sha256:",
            "sha256:xyz",
            &s[..s.len() - 1],
            &format!("{s}00"),
            "sha256:ééééé",
        ] {
            assert!(Fingerprint::parse(bad).is_err(), "{bad:?} parsed");
        }
    }

    #[test]
    fn identity_is_made_once_and_kept() {
        let dir = std::env::temp_dir().join(format!("facecast-id-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        let a = Identity::load_or_create(&dir).unwrap();
        let b = Identity::load_or_create(&dir).unwrap();
        assert_eq!(a.fingerprint(), b.fingerprint());
        assert_eq!(
            a.fingerprint(),
            Fingerprint::of(&fs::read(dir.join(CERT_FILE)).unwrap())
        );
        // A damaged key is an error, not a silent new identity.
        fs::write(dir.join(KEY_FILE), b"garbage").unwrap();
        assert!(matches!(
            Identity::load_or_create(&dir),
            Err(Error::Identity { .. })
        ));
        // So is a damaged certificate next to a good key.
        let good_key = Identity::generate().unwrap();
        fs::write(dir.join(KEY_FILE), good_key.key.secret_pkcs8_der()).unwrap();
        fs::write(dir.join(CERT_FILE), b"not a certificate").unwrap();
        assert!(matches!(
            Identity::load_or_create(&dir),
            Err(Error::Identity { .. })
        ));
        fs::remove_file(dir.join(KEY_FILE)).unwrap();
        assert!(matches!(
            Identity::load_or_create(&dir),
            Err(Error::Identity { .. })
        ));
        fs::remove_dir_all(&dir).unwrap();
    }
}
