//! A real QUIC session through the impairment relay on 127.0.0.1: it still handshakes
//! and carries frames at 20 % loss each way, and the relay's counters agree with what
//! each end's quinn counted on the wire.

mod common;

use std::collections::BTreeSet;
use std::sync::Arc;
use std::time::Duration;

use common::acceptor;
use facecast_protocol::control::Hello;
use facecast_session::{AdmissionPolicy, Impairment, Relay, ServerTrust, connect};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_session_at_20_percent_loss_handshakes_carries_frames_and_the_counts_agree() {
    let (acc, id, addr) = acceptor(AdmissionPolicy::open());
    let acc = Arc::new(acc);
    let up = Impairment {
        loss: 0.2,
        delay_ms: 5.0,
        jitter_ms: 3.0,
        seed: 11,
        ..Impairment::default()
    };
    let relay = Relay::start(addr, up, up.reverse()).await.unwrap();
    let server = {
        let acc = acc.clone();
        tokio::spawn(async move {
            let pending = acc.accept().await.expect("acceptor open").handshake().await?;
            pending.welcome("female").await
        })
    };
    let t0 = std::time::Instant::now();
    let sender = tokio::time::timeout(
        Duration::from_secs(20),
        connect(
            relay.local_addr(),
            ServerTrust::Pin(id.fingerprint()),
            Hello::new(30.0, 640, 480),
        ),
    )
    .await
    .expect("the handshake completes through 20 % loss")
    .unwrap();
    let receiver = Arc::new(server.await.unwrap().unwrap());
    eprintln!("handshake through the relay: {:?}", t0.elapsed());

    const N: u32 = 200;
    let reading = {
        let r = receiver.clone();
        tokio::spawn(async move {
            let mut got = Vec::new();
            while let Ok(Ok(f)) = tokio::time::timeout(Duration::from_millis(800), r.recv_frame()).await {
                got.push(u32::from_be_bytes(f[..4].try_into().unwrap()));
            }
            got
        })
    };
    for k in 0..N {
        let mut f = [0u8; 64];
        f[..4].copy_from_slice(&k.to_be_bytes());
        sender.send_frame(&f).unwrap();
        tokio::time::sleep(Duration::from_millis(8)).await;
    }
    let got = reading.await.unwrap();
    let distinct: BTreeSet<u32> = got.iter().copied().collect();
    assert_eq!(distinct.len(), got.len(), "QUIC delivers no datagram twice");
    assert!(distinct.iter().all(|&k| k < N));
    // About 80 % arrive (the seeded draws give the same figure every run).
    let share = got.len() as f64 / N as f64;
    assert!((0.7..0.9).contains(&share), "{} of {N} arrived", got.len());

    // quinn put every frame it was handed into a packet (none was held back by
    // congestion control and dropped from its send buffer).
    let q = sender.connection_stats();
    assert_eq!(q.frame_tx.datagram, N as u64, "{q:?}");
    assert!(q.path.lost_packets > 0, "quinn noticed the loss: {q:?}");

    // Heal the link (so the close is not lost and waited out), close, let the last
    // packets land; then the counts of both ends and the relay agree.
    relay
        .set_impairment(Impairment::default(), Impairment::default())
        .unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;
    sender.close("done");
    let _ = tokio::time::timeout(Duration::from_secs(5), receiver.closed()).await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let (s, r, c) = (sender.stats(), receiver.stats(), relay.counters());
    assert_eq!(c.up.received, s.tx.udp_datagrams, "{c:?} {s:?}");
    // What reaches an endpoint after its connection has closed (the peer's last
    // CONNECTION_CLOSE) is in no connection's count: allow a datagram or two.
    let near = |a: u64, b: u64| a >= b && a <= b + 2;
    assert!(near(c.up.forwarded, r.rx.udp_datagrams), "{c:?} {r:?}");
    assert_eq!(c.down.received, r.tx.udp_datagrams, "{c:?} {r:?}");
    assert!(near(c.down.forwarded, s.rx.udp_datagrams), "{c:?} {s:?}");
    assert_eq!(c.up.forwarded + c.up.dropped, c.up.received);
    assert!(c.up.dropped > 0 && c.down.dropped > 0, "{c:?}");
    assert!(t0.elapsed() < Duration::from_secs(8), "{:?}", t0.elapsed());
}
