//! A call goes both ways: frames from each end cross at the same time, over real QUIC
//! on 127.0.0.1, and each end decodes the other's within budget.

mod common;

use std::sync::Arc;
use std::time::Duration;

use common::{acceptor, decode_and_check, synthetic_frame};
use facecast_protocol::codec::Reference;
use facecast_protocol::control::{Control, Hello};
use facecast_protocol::{Calibration, encode};
use facecast_session::{AdmissionPolicy, ServerTrust, Session, connect};

const FRAMES: u64 = 90;

/// Send FRAMES frames at 30 fps while receiving the peer's; returns the sequence
/// numbers received.
async fn talk(session: Arc<Session>, mine: Calibration) -> Vec<u64> {
    let sender = {
        let session = session.clone();
        let mine = mine.clone();
        tokio::spawn(async move {
            session
                .send_control(&Control::Calibration(mine.clone()))
                .await
                .unwrap();
            let mut tick = tokio::time::interval(Duration::from_millis(33));
            for i in 0..FRAMES {
                tick.tick().await;
                session
                    .send_frame(&encode(&synthetic_frame(i, &mine), &mine))
                    .unwrap();
            }
        })
    };
    let Some(Control::Calibration(theirs)) = session.recv_control().await.unwrap() else {
        panic!("expected the peer's Calibration");
    };
    let mut got = Vec::new();
    let mut reference = Reference::default();
    while (got.len() as u64) < FRAMES {
        let f = match tokio::time::timeout(Duration::from_secs(2), session.recv_frame()).await {
            Ok(f) => f.unwrap(),
            Err(_) => break, // a lost datagram: the assertion below names the count
        };
        let seq = facecast_protocol::codec::peek(&f).unwrap().sequence as u64;
        let d = decode_and_check(&f, &synthetic_frame(seq, &theirs), &theirs, reference);
        reference = Reference::of(&d);
        got.push(d.sequence);
    }
    sender.await.unwrap();
    got
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn frames_cross_both_ways_at_once() {
    let (acc, id, addr) = acceptor(AdmissionPolicy::open());
    // Two different subjects, so a frame decoded against the wrong calibration would
    // fail its budget check.
    let mut theirs = Calibration::generic();
    theirs.epoch = 7;
    for p in theirs.points.iter_mut() {
        p[0] *= 1.1;
        p[1] *= 0.95;
    }
    let theirs = Calibration::new(7, theirs.points);
    let acceptor_side = tokio::spawn({
        let theirs = theirs.clone();
        async move {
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
            // Keep this end's session alive until the test ends: dropping it as soon
            // as its own count is complete would close the connection under the other
            // end's last frames.
            let s = Arc::new(s);
            (talk(s.clone(), theirs).await, s)
        }
    });
    let s = connect(
        addr,
        ServerTrust::Pin(id.fingerprint()),
        Hello::new(30.0, 640, 480),
    )
    .await
    .unwrap();
    let s = Arc::new(s);
    let at_connector = talk(s.clone(), Calibration::generic()).await;
    let (at_acceptor, _acceptor_session) = acceptor_side.await.unwrap();
    for got in [&at_connector, &at_acceptor] {
        assert!(got.len() as u64 >= FRAMES - 2, "{} of {FRAMES} frames", got.len());
        assert!(got.windows(2).all(|w| w[0] < w[1]));
    }
    let stats = s.stats();
    assert_eq!(stats.tx.frames, FRAMES);
    assert_eq!(stats.rx.frames, at_connector.len() as u64);
}
