//! Every way a call is refused, over real QUIC on 127.0.0.1, each seen as a clear
//! error on both sides.

mod common;

use std::sync::Arc;

use common::{accept_one, acceptor};
use facecast_protocol::control::{Hello, RefuseReason};
use facecast_session::{
    ALPN, AdmissionPolicy, Connector, Error, Fingerprint, Identity, ServerTrust, client_tls, connect,
};

fn hello() -> Hello {
    Hello::new(30.0, 640, 480)
}

fn with_token(token: &str) -> Hello {
    Hello {
        call_token: Some(token.into()),
        ..hello()
    }
}

#[tokio::test]
async fn wrong_pin_is_refused_by_the_caller() {
    let (acc, id, addr) = acceptor(AdmissionPolicy::open());
    let acc = Arc::new(acc);
    let server = accept_one(&acc);
    let wrong = Fingerprint::of(b"not the receiver's certificate");
    let err = connect(addr, ServerTrust::Pin(wrong), hello()).await.unwrap_err();
    match &err {
        Error::WrongPin { expected, actual } => {
            assert_eq!(*expected, wrong);
            assert_eq!(*actual, id.fingerprint());
        }
        other => panic!("expected WrongPin, got {other}"),
    }
    assert!(err.to_string().contains(&id.fingerprint().to_string()));
    println!("caller: {err}");
    // The receiver sees the TLS alert the caller sent.
    let server_err = server.await.unwrap().unwrap_err();
    println!("caller: {err}\nreceiver: {server_err}");
    assert!(matches!(server_err, Error::Connection(_)), "{server_err}");
}

#[tokio::test]
async fn wrong_alpn_fails_the_tls_handshake() {
    let (acc, id, addr) = acceptor(AdmissionPolicy::open());
    let acc = Arc::new(acc);
    let server = accept_one(&acc);
    let mut tls = client_tls(Some(id.fingerprint()), None).unwrap();
    assert_eq!(tls.alpn_protocols, vec![ALPN.to_vec()]);
    tls.alpn_protocols = vec![b"h3".to_vec()];
    let quic = quinn::crypto::rustls::QuicClientConfig::try_from(tls).unwrap();
    let endpoint = quinn::Endpoint::client("127.0.0.1:0".parse().unwrap()).unwrap();
    let err = endpoint
        .connect_with(quinn::ClientConfig::new(Arc::new(quic)), addr, "facecast")
        .unwrap()
        .await
        .unwrap_err();
    // TLS alert 120, no_application_protocol (RFC 7301 §3.2), as a QUIC crypto error.
    assert!(
        err.to_string().contains("120") || err.to_string().to_lowercase().contains("protocol"),
        "{err}"
    );
    let server_err = server.await.unwrap().unwrap_err();
    println!("caller: {err}\nreceiver: {server_err}");
    assert!(matches!(server_err, Error::Connection(_)), "{server_err}");
}

#[tokio::test]
async fn missing_or_wrong_token_is_refused_with_the_reason() {
    let (acc, id, addr) = acceptor(AdmissionPolicy::open().with_token("open sesame"));
    let acc = Arc::new(acc);
    let pin = ServerTrust::Pin(id.fingerprint());
    for h in [hello(), with_token("open sesam")] {
        let server = accept_one(&acc);
        let err = connect(addr, pin.clone(), h).await.unwrap_err();
        assert!(matches!(err, Error::Refused(RefuseReason::BadToken)), "{err}");
        assert!(err.to_string().contains("token"), "{err}");
        let server_err = server.await.unwrap().unwrap_err();
        assert!(
            matches!(server_err, Error::Refused(RefuseReason::BadToken)),
            "{server_err}"
        );
    }
}

#[tokio::test]
async fn token_check_passes_then_welcome() {
    let (acc, id, addr) = acceptor(AdmissionPolicy::open().with_token("t"));
    let acc = Arc::new(acc);
    let server = tokio::spawn({
        let acc = acc.clone();
        async move {
            let p = acc.accept().await.unwrap().handshake().await.unwrap();
            p.welcome("male").await.unwrap()
        }
    });
    let session = connect(addr, ServerTrust::Pin(id.fingerprint()), with_token("t"))
        .await
        .unwrap();
    assert_eq!(session.welcome().avatar, "male");
    let server_session = server.await.unwrap();
    assert_eq!(server_session.hello().call_token.as_deref(), Some("t"));
    assert_eq!(server_session.peer_fingerprint(), None);
}

#[tokio::test]
async fn client_certificate_must_be_pinned_when_required() {
    let allowed = Identity::generate().unwrap();
    let stranger = Identity::generate().unwrap();
    let (acc, id, addr) = acceptor(AdmissionPolicy::open().with_client_pins([allowed.fingerprint()]));
    let acc = Arc::new(acc);
    let pin = ServerTrust::Pin(id.fingerprint());
    for caller in [None, Some(stranger)] {
        let server = accept_one(&acc);
        let mut c = Connector::new(pin.clone());
        if let Some(who) = caller {
            c = c.identity(who);
        }
        let err = c.connect(addr, hello()).await.unwrap_err();
        assert!(
            matches!(err, Error::Refused(RefuseReason::ClientNotPinned)),
            "{err}"
        );
        let server_err = server.await.unwrap().unwrap_err();
        assert!(
            matches!(server_err, Error::Refused(RefuseReason::ClientNotPinned)),
            "{server_err}"
        );
    }
    let server = tokio::spawn({
        let acc = acc.clone();
        async move {
            let p = acc.accept().await.unwrap().handshake().await.unwrap();
            let fp = p.client_fingerprint();
            (fp, p.welcome("male").await.unwrap())
        }
    });
    let session = Connector::new(pin)
        .identity(allowed.clone())
        .connect(addr, hello())
        .await
        .unwrap();
    let (fp, _server_session) = server.await.unwrap();
    assert_eq!(fp, Some(allowed.fingerprint()));
    assert_eq!(session.peer_fingerprint(), Some(id.fingerprint()));
}

#[tokio::test]
async fn version_mismatch_is_clear_on_both_sides() {
    let (acc, id, addr) = acceptor(AdmissionPolicy::open().with_token("t"));
    let acc = Arc::new(acc);
    let server = accept_one(&acc);
    // A future caller: another version (and, being of another version, no token check).
    let future = Hello {
        version: facecast_protocol::control::PROTOCOL_VERSION + 1,
        ..hello()
    };
    let err = connect(addr, ServerTrust::Pin(id.fingerprint()), future)
        .await
        .unwrap_err();
    let v = facecast_protocol::control::PROTOCOL_VERSION;
    match err {
        Error::VersionMismatch { local, peer } => assert_eq!((local, peer), (v + 1, v)),
        other => panic!("expected VersionMismatch, got {other}"),
    }
    match server.await.unwrap().unwrap_err() {
        e @ Error::VersionMismatch { .. } => {
            assert!(e.to_string().contains("version"), "{e}");
            let Error::VersionMismatch { local, peer } = e else {
                unreachable!()
            };
            assert_eq!((local, peer), (v, v + 1));
        }
        other => panic!("expected VersionMismatch, got {other}"),
    }
}

#[tokio::test]
async fn a_second_caller_can_be_refused_as_busy() {
    let (acc, id, addr) = acceptor(AdmissionPolicy::open());
    let acc = Arc::new(acc);
    let pin = ServerTrust::Pin(id.fingerprint());
    let first = tokio::spawn({
        let acc = acc.clone();
        async move {
            acc.accept()
                .await
                .unwrap()
                .handshake()
                .await
                .unwrap()
                .welcome("male")
                .await
                .unwrap()
        }
    });
    let call = connect(addr, pin.clone(), hello()).await.unwrap();
    let _in_call = first.await.unwrap();
    let second = tokio::spawn({
        let acc = acc.clone();
        async move {
            let p = acc.accept().await.unwrap().handshake().await.unwrap();
            p.refuse(RefuseReason::Busy).await;
        }
    });
    let err = connect(addr, pin, hello()).await.unwrap_err();
    assert!(matches!(err, Error::Refused(RefuseReason::Busy)), "{err}");
    second.await.unwrap();
    // The first call is untouched.
    call.send_frame(&[0u8; 64]).unwrap();
}

/// A server that presents the receiver's certificate (it is public: anyone who called
/// the receiver has it) without holding its private key signs the TLS 1.3
/// CertificateVerify with another key; the caller's pin verifier checks that signature
/// and refuses the impostor.
#[tokio::test]
async fn an_impostor_with_the_pinned_certificate_but_another_key_is_refused() {
    use rustls::pki_types::PrivateKeyDer;
    use rustls::server::{ClientHello, ResolvesServerCert};
    use rustls::sign::CertifiedKey;

    #[derive(Debug)]
    struct Impostor(Arc<CertifiedKey>);
    impl ResolvesServerCert for Impostor {
        fn resolve(&self, _: ClientHello<'_>) -> Option<Arc<CertifiedKey>> {
            Some(self.0.clone())
        }
    }

    let dir = std::env::temp_dir().join(format!("facecast-impostor-{}", std::process::id()));
    let real = Identity::load_or_create(&dir.join("real")).unwrap();
    let other = Identity::load_or_create(&dir.join("other")).unwrap();
    assert_ne!(other.fingerprint(), real.fingerprint());
    let other_key = std::fs::read(dir.join("other").join(facecast_session::KEY_FILE)).unwrap();
    #[allow(deprecated)]
    let provider = Arc::new(rustls::crypto::ring::default_provider());
    let signer = provider
        .key_provider
        .load_private_key(PrivateKeyDer::Pkcs8(other_key.into()))
        .unwrap();
    // The real certificate, the other key: what someone who copied the certificate has.
    let key = Arc::new(CertifiedKey::new(vec![real.cert().clone()], signer));
    let mut tls = rustls::ServerConfig::builder_with_provider(provider)
        .with_protocol_versions(&[&rustls::version::TLS13])
        .unwrap()
        .with_no_client_auth()
        .with_cert_resolver(Arc::new(Impostor(key)));
    tls.alpn_protocols = vec![ALPN.to_vec()];
    let quic = quinn::crypto::rustls::QuicServerConfig::try_from(tls).unwrap();
    let server = quinn::Endpoint::server(
        quinn::ServerConfig::with_crypto(Arc::new(quic)),
        "127.0.0.1:0".parse().unwrap(),
    )
    .unwrap();
    let addr = server.local_addr().unwrap();
    let accepting = tokio::spawn(async move {
        let inc = server.accept().await.unwrap();
        inc.await.map(|_| ())
    });
    let err = connect(addr, ServerTrust::Pin(real.fingerprint()), hello())
        .await
        .unwrap_err();
    println!("caller: {err}");
    // The fingerprint matched; the signature did not: a TLS failure, not a WrongPin.
    assert!(matches!(err, Error::Connection(_)), "{err}");
    assert!(accepting.await.unwrap().is_err());
    let _ = std::fs::remove_dir_all(&dir);
}
