//! Who the accepting side lets in: the checks on a caller's Hello and client
//! certificate, in a fixed order (version, client certificate, call token).

use facecast_protocol::control::{Hello, PROTOCOL_VERSION, RefuseReason};

use crate::identity::Fingerprint;

/// What the accepting side requires of a caller. The default admits anyone who speaks
/// this protocol version.
#[derive(Clone, Debug, Default)]
pub struct AdmissionPolicy {
    /// When set, the caller's Hello must carry exactly this call token.
    pub call_token: Option<String>,
    /// When set, the caller must present a client certificate with one of these
    /// fingerprints.
    pub client_pins: Option<Vec<Fingerprint>>,
}

impl AdmissionPolicy {
    /// Admit anyone with the right protocol version.
    pub fn open() -> AdmissionPolicy {
        AdmissionPolicy::default()
    }

    /// Require this call token.
    pub fn with_token(mut self, token: impl Into<String>) -> AdmissionPolicy {
        self.call_token = Some(token.into());
        self
    }

    /// Require a client certificate with one of these fingerprints.
    pub fn with_client_pins(mut self, pins: impl IntoIterator<Item = Fingerprint>) -> AdmissionPolicy {
        self.client_pins = Some(pins.into_iter().collect());
        self
    }

    /// Check a caller. The version comes first: a Hello of another version may mean
    /// anything in its other fields.
    ///
    /// # Errors
    /// The [`RefuseReason`] to send back.
    pub fn check(&self, hello: &Hello, client: Option<Fingerprint>) -> Result<(), RefuseReason> {
        if hello.version != PROTOCOL_VERSION {
            return Err(RefuseReason::VersionMismatch {
                receiver: PROTOCOL_VERSION,
                sender: hello.version,
            });
        }
        if let Some(pins) = &self.client_pins {
            if !client.is_some_and(|fp| pins.contains(&fp)) {
                return Err(RefuseReason::ClientNotPinned);
            }
        }
        if let Some(token) = &self.call_token {
            let given = hello.call_token.as_deref().unwrap_or("");
            if !constant_time_eq(given.as_bytes(), token.as_bytes()) {
                return Err(RefuseReason::BadToken);
            }
        }
        Ok(())
    }
}

/// Byte equality whose time does not depend on where the first difference is, so a
/// caller cannot guess the token one byte at a time from response times.
fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_in_order() {
        let fp = Fingerprint::of(b"client");
        let policy = AdmissionPolicy::open().with_token("t0k").with_client_pins([fp]);
        let good = Hello {
            call_token: Some("t0k".into()),
            ..Hello::new(30.0, 640, 480)
        };
        assert_eq!(policy.check(&good, Some(fp)), Ok(()));
        let old = Hello {
            version: 9,
            ..good.clone()
        };
        assert!(matches!(
            policy.check(&old, None),
            Err(RefuseReason::VersionMismatch { sender: 9, .. })
        ));
        assert_eq!(policy.check(&good, None), Err(RefuseReason::ClientNotPinned));
        assert_eq!(
            policy.check(&good, Some(Fingerprint::of(b"other"))),
            Err(RefuseReason::ClientNotPinned)
        );
        let wrong = Hello {
            call_token: Some("t0K".into()),
            ..good.clone()
        };
        assert_eq!(policy.check(&wrong, Some(fp)), Err(RefuseReason::BadToken));
        let none = Hello {
            call_token: None,
            ..good
        };
        assert_eq!(policy.check(&none, Some(fp)), Err(RefuseReason::BadToken));
        assert_eq!(AdmissionPolicy::open().check(&none, None), Ok(()));
    }
}
