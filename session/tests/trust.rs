//! Trust on first use through a known-hosts file, over real QUIC on 127.0.0.1.

mod common;

use std::sync::Arc;

use common::acceptor;
use facecast_protocol::control::Hello;
use facecast_session::{AdmissionPolicy, Error, Fingerprint, ServerTrust, TrustOutcome, connect};

#[tokio::test]
async fn known_hosts_learns_then_knows_then_refuses_a_change() {
    let dir = std::env::temp_dir().join(format!("facecast-trust-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let file = dir.join("known_hosts");
    let (acc, id, addr) = acceptor(AdmissionPolicy::open());
    let acc = Arc::new(acc);
    let serve = |n: usize| {
        let acc = acc.clone();
        tokio::spawn(async move {
            let mut kept = Vec::new();
            for _ in 0..n {
                let p = acc.accept().await.unwrap().handshake().await;
                if let Ok(p) = p {
                    kept.push(p.welcome("male").await.unwrap());
                }
            }
            kept
        })
    };
    let server = serve(2);
    let trust = ServerTrust::KnownHosts(file.clone());
    let first = connect(addr, trust.clone(), Hello::new(15.0, 640, 480))
        .await
        .unwrap();
    assert_eq!(
        first.trust(),
        Some(&TrustOutcome::Learned {
            file: file.clone(),
            fingerprint: id.fingerprint()
        })
    );
    let text = std::fs::read_to_string(&file).unwrap();
    assert_eq!(text.trim(), format!("{addr} {}", id.fingerprint()));
    let second = connect(addr, trust.clone(), Hello::new(15.0, 640, 480))
        .await
        .unwrap();
    assert_eq!(second.trust(), Some(&TrustOutcome::Known));
    server.await.unwrap();

    // The receiver at this address now shows another certificate (as far as the file
    // knows): refused, with both fingerprints named.
    let recorded = Fingerprint::of(b"the certificate we met first");
    std::fs::write(&file, format!("# facecast known hosts\n{addr} {recorded}\n")).unwrap();
    let server = serve(1);
    let err = connect(addr, trust, Hello::new(15.0, 640, 480))
        .await
        .unwrap_err();
    match &err {
        Error::HostChanged { known, actual, .. } => {
            assert_eq!(*known, recorded);
            assert_eq!(*actual, id.fingerprint());
        }
        other => panic!("expected HostChanged, got {other}"),
    }
    assert!(server.await.unwrap().is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[tokio::test]
async fn connect_to_keys_known_hosts_by_the_name_given() {
    let dir = std::env::temp_dir().join(format!("facecast-trust-name-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let file = dir.join("known_hosts");
    let (acc, id, addr) = acceptor(AdmissionPolicy::open());
    let server = tokio::spawn(async move {
        let s = acc
            .accept()
            .await
            .unwrap()
            .handshake()
            .await
            .unwrap()
            .welcome("male")
            .await
            .unwrap();
        (acc, s)
    });
    let target = format!("127.0.0.1:{}", addr.port());
    let session = facecast_session::Connector::new(ServerTrust::KnownHosts(file.clone()))
        .connect_to(&target, Hello::new(15.0, 640, 480))
        .await
        .unwrap();
    assert!(matches!(session.trust(), Some(TrustOutcome::Learned { .. })));
    let text = std::fs::read_to_string(&file).unwrap();
    assert_eq!(text.trim(), format!("{target} {}", id.fingerprint()));
    let _ = server.await.unwrap();
    let err = facecast_session::Connector::new(ServerTrust::KnownHosts(file))
        .connect_to("no port here", Hello::new(15.0, 640, 480))
        .await
        .unwrap_err();
    assert!(matches!(err, Error::Resolve { .. }), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
