//! The handshake's ordering rules, driven by a hand-made quinn client over real QUIC on
//! 127.0.0.1: Hello must come first, and no datagram counts before the Welcome.

mod common;

use std::sync::Arc;
use std::time::Duration;

use bytes::Bytes;
use common::{accept_one, acceptor};
use facecast_protocol::control::{Control, ControlDecoder, Hello};
use facecast_session::{AdmissionPolicy, Error, Fingerprint, client_tls, codes};

/// A raw QUIC connection that trusts `fp`, outside the session API.
async fn raw_connect(addr: std::net::SocketAddr, fp: Fingerprint) -> (quinn::Endpoint, quinn::Connection) {
    let tls = client_tls(Some(fp), None).unwrap();
    let quic = quinn::crypto::rustls::QuicClientConfig::try_from(tls).unwrap();
    let endpoint = quinn::Endpoint::client("127.0.0.1:0".parse().unwrap()).unwrap();
    let conn = endpoint
        .connect_with(quinn::ClientConfig::new(Arc::new(quic)), addr, "facecast")
        .unwrap()
        .await
        .unwrap();
    (endpoint, conn)
}

#[tokio::test]
async fn the_first_control_message_must_be_hello() {
    let (acc, id, addr) = acceptor(AdmissionPolicy::open());
    let acc = Arc::new(acc);
    let server = accept_one(&acc);
    let (_ep, conn) = raw_connect(addr, id.fingerprint()).await;
    let (mut send, _recv) = conn.open_bi().await.unwrap();
    let ping = Control::Ping { id: 1, t_us: 0 }.to_frame().unwrap();
    send.write_all(&ping).await.unwrap();
    let err = server.await.unwrap().unwrap_err();
    assert!(matches!(err, Error::Protocol(_)), "{err}");
    assert!(err.to_string().contains("Hello"), "{err}");
    match conn.closed().await {
        quinn::ConnectionError::ApplicationClosed(c) => {
            assert_eq!(c.error_code, codes::PROTOCOL.into())
        }
        other => panic!("expected an application close, got {other}"),
    }
}

#[tokio::test]
async fn garbage_on_the_control_stream_is_refused() {
    let (acc, id, addr) = acceptor(AdmissionPolicy::open());
    let acc = Arc::new(acc);
    let server = accept_one(&acc);
    let (_ep, conn) = raw_connect(addr, id.fingerprint()).await;
    let (mut send, _recv) = conn.open_bi().await.unwrap();
    // A length prefix far over the limit: refused before any body is buffered.
    send.write_all(&[0xff, 0xff, 0xff, 0xff, 1, 2, 3]).await.unwrap();
    let err = server.await.unwrap().unwrap_err();
    assert!(matches!(err, Error::Control(_)), "{err}");
}

#[tokio::test]
async fn datagrams_sent_before_the_welcome_are_dropped() {
    let (acc, id, addr) = acceptor(AdmissionPolicy::open());
    let acc = Arc::new(acc);
    let server = tokio::spawn({
        let acc = acc.clone();
        async move {
            let pending = acc.accept().await.unwrap().handshake().await.unwrap();
            // Let the caller's early datagrams arrive while the daemon decides.
            tokio::time::sleep(Duration::from_millis(300)).await;
            let session = pending.welcome("male").await.unwrap();
            let frame = session.recv_frame().await.unwrap();
            (frame, session.stats())
        }
    });
    let (_ep, conn) = raw_connect(addr, id.fingerprint()).await;
    let (mut send, mut recv) = conn.open_bi().await.unwrap();
    send.write_all(&Control::Hello(Hello::new(30.0, 640, 480)).to_frame().unwrap())
        .await
        .unwrap();
    for _ in 0..5 {
        conn.send_datagram(Bytes::from_static(&[0xee; 64])).unwrap();
    }
    // Wait for the Welcome, then send the one frame that counts.
    let mut dec = ControlDecoder::new();
    let mut buf = [0u8; 512];
    let welcome = loop {
        if let Some(m) = dec.next_message().unwrap() {
            break m;
        }
        let n = recv.read(&mut buf).await.unwrap().unwrap();
        dec.feed(&buf[..n]).unwrap();
    };
    assert!(matches!(welcome, Control::Welcome(_)), "{welcome:?}");
    conn.send_datagram(Bytes::from_static(&[0x11; 64])).unwrap();
    let (frame, stats) = server.await.unwrap();
    assert_eq!(frame, [0x11; 64]);
    assert_eq!(stats.rx.frames, 1);
}

#[tokio::test]
async fn datagrams_of_the_wrong_length_are_counted_and_dropped() {
    let (acc, id, addr) = acceptor(AdmissionPolicy::open());
    let acc = Arc::new(acc);
    let server = tokio::spawn({
        let acc = acc.clone();
        async move {
            let session = acc
                .accept()
                .await
                .unwrap()
                .handshake()
                .await
                .unwrap()
                .welcome("male")
                .await
                .unwrap();
            let frame = session.recv_frame().await.unwrap();
            (frame, session.stats())
        }
    });
    let (_ep, conn) = raw_connect(addr, id.fingerprint()).await;
    let (mut send, mut recv) = conn.open_bi().await.unwrap();
    send.write_all(&Control::Hello(Hello::new(30.0, 640, 480)).to_frame().unwrap())
        .await
        .unwrap();
    let mut buf = [0u8; 512];
    let _welcome = recv.read(&mut buf).await.unwrap().unwrap();
    // Garbage from the network: too short, too long, empty; then one real frame.
    for bad in [&[1u8; 10][..], &[2u8; 100][..], &[][..]] {
        conn.send_datagram(Bytes::copy_from_slice(bad)).unwrap();
    }
    conn.send_datagram(Bytes::from_static(&[0x22; 64])).unwrap();
    let (frame, stats) = server.await.unwrap();
    assert_eq!(frame, [0x22; 64]);
    assert_eq!(stats.rx.frames, 1);
    assert_eq!(stats.rx_malformed, 3);
}

#[tokio::test]
async fn a_close_reaches_the_peer_with_its_reason() {
    let (acc, id, addr) = acceptor(AdmissionPolicy::open());
    let acc = Arc::new(acc);
    let server = tokio::spawn({
        let acc = acc.clone();
        async move {
            let session = acc
                .accept()
                .await
                .unwrap()
                .handshake()
                .await
                .unwrap()
                .welcome("male")
                .await
                .unwrap();
            session.recv_frame().await.unwrap_err()
        }
    });
    let session = facecast_session::connect(
        addr,
        facecast_session::ServerTrust::Pin(id.fingerprint()),
        Hello::new(30.0, 640, 480),
    )
    .await
    .unwrap();
    session.close("call over");
    match server.await.unwrap() {
        Error::Closed { code, reason } => {
            assert_eq!(code, u64::from(codes::NORMAL));
            assert_eq!(reason, "call over");
        }
        other => panic!("expected Closed, got {other}"),
    }
    assert!(matches!(
        session.closed().await,
        Error::Connection(quinn::ConnectionError::LocallyClosed)
    ));
    assert!(session.send_frame(&[0; 64]).is_err());
}

#[tokio::test]
async fn a_future_hello_that_does_not_decode_is_still_a_version_mismatch() {
    use facecast_protocol::control::{PROTOCOL_VERSION, RefuseReason};
    let (acc, id, addr) = acceptor(AdmissionPolicy::open());
    let acc = Arc::new(acc);
    let server = accept_one(&acc);
    let (_ep, conn) = raw_connect(addr, id.fingerprint()).await;
    let (mut send, mut recv) = conn.open_bi().await.unwrap();
    // Variant 0 (Hello), a later version, then fields this version cannot read.
    let future = PROTOCOL_VERSION + 1;
    let mut body = vec![0, 0, 0, 0];
    body.extend_from_slice(&future.to_be_bytes());
    body.extend_from_slice(&[0xab; 3]);
    let mut frame = (body.len() as u32).to_be_bytes().to_vec();
    frame.extend_from_slice(&body);
    send.write_all(&frame).await.unwrap();
    match server.await.unwrap().unwrap_err() {
        Error::VersionMismatch { local, peer } => assert_eq!((local, peer), (PROTOCOL_VERSION, future)),
        other => panic!("expected VersionMismatch, got {other}"),
    }
    let mut dec = ControlDecoder::new();
    let mut buf = [0u8; 512];
    let answer = loop {
        if let Some(m) = dec.next_message().unwrap() {
            break m;
        }
        let n = recv.read(&mut buf).await.unwrap().unwrap();
        dec.feed(&buf[..n]).unwrap();
    };
    match answer {
        Control::Refuse(r) => assert_eq!(
            r.reason,
            RefuseReason::VersionMismatch {
                receiver: PROTOCOL_VERSION,
                sender: future
            }
        ),
        other => panic!("expected Refuse, got {other:?}"),
    }
}
