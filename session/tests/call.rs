//! A whole call over real QUIC on 127.0.0.1: pinned handshake, Calibration on the
//! control stream, 300 frames at 30 fps as datagrams, each decoded within budget, and
//! the bitrate both ways checked against arithmetic.

mod common;

use std::sync::Arc;
use std::time::Duration;

use common::{acceptor, decode_and_check, synthetic_frame};
use facecast_protocol::codec::Reference;
use facecast_protocol::control::{Bye, Control, Hello};
use facecast_protocol::{Calibration, PACKET_LEN, encode};
use facecast_session::{AdmissionPolicy, ServerTrust, SessionStats, TrustOutcome, connect};
use tokio::time::MissedTickBehavior;

const FRAMES: u64 = 300;
const FPS: f64 = 30.0;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pinned_call_with_calibration_and_300_frames_at_30_fps() {
    let (acc, id, addr) = acceptor(AdmissionPolicy::open());
    let acc = Arc::new(acc);
    let calib = Calibration::generic();

    // Receiver: welcome, read Calibration, then frames until Bye.
    let receiver = {
        let acc = acc.clone();
        let calib = calib.clone();
        tokio::spawn(async move {
            let pending = acc.accept().await.unwrap().handshake().await.unwrap();
            assert_eq!(pending.hello().fps, 30.0);
            let session = pending.welcome("female").await.unwrap();
            let Some(Control::Calibration(c)) = session.recv_control().await.unwrap() else {
                panic!("expected Calibration first");
            };
            assert_eq!(c, calib);
            let mut got = Vec::new();
            let mut first: Option<SessionStats> = None;
            let mut last = None;
            let mut reference = Reference::default();
            loop {
                tokio::select! {
                    f = session.recv_frame() => {
                        let f = f.unwrap();
                        let i = facecast_protocol::codec::peek(&f).unwrap().sequence as u64;
                        let sent = synthetic_frame(i, &c);
                        let d = decode_and_check(&f, &sent, &c, reference);
                        reference = Reference::of(&d);
                        if first.is_none() { first = Some(session.stats()); }
                        last = Some(session.stats());
                        got.push(d.sequence);
                    }
                    m = session.recv_control() => match m.unwrap() {
                        Some(Control::Bye(b)) => { assert_eq!(b.frames_sent, FRAMES); break; }
                        other => panic!("unexpected control message {other:?}"),
                    }
                }
            }
            let whole = session.stats();
            (got, last.unwrap().since(&first.unwrap()), whole)
        })
    };

    let session = connect(
        addr,
        ServerTrust::Pin(id.fingerprint()),
        Hello::new(30.0, 640, 480),
    )
    .await
    .unwrap();
    assert_eq!(session.trust(), Some(&TrustOutcome::Pinned));
    assert_eq!(session.peer_fingerprint(), Some(id.fingerprint()));
    assert_eq!(session.welcome().avatar, "female");
    session
        .send_control(&Control::Calibration(calib.clone()))
        .await
        .unwrap();

    let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / FPS));
    tick.set_missed_tick_behavior(MissedTickBehavior::Burst);
    let mut first = None;
    for i in 0..FRAMES {
        tick.tick().await;
        let packet: [u8; PACKET_LEN] = encode(&synthetic_frame(i, &calib), &calib);
        session.send_frame(&packet).unwrap();
        if i == 0 {
            first = Some(session.stats());
        }
    }
    let sent = session.stats().since(&first.unwrap());
    // Let the last frames land before the Bye overtakes them on another path.
    tokio::time::sleep(Duration::from_millis(200)).await;
    session
        .send_control(&Control::Bye(Bye {
            reason: "done".into(),
            frames_sent: FRAMES,
        }))
        .await
        .unwrap();
    let (got, received, receiver_whole) = receiver.await.unwrap();
    let sender_whole = session.stats();
    session.close("test over");

    // Loopback loses nothing, but a datagram may in principle be dropped; every one
    // that came decoded within budget above, in order.
    assert!(
        got.len() as u64 >= FRAMES - 3,
        "only {} of {FRAMES} frames arrived",
        got.len()
    );
    assert!(
        got.windows(2).all(|w| w[0] < w[1]),
        "frames reordered on loopback"
    );

    // Payload: frames after the first, over the time from the first to the last, is
    // 64 B * 8 * 30 = 15.36 kbit/s when the sender keeps its schedule.
    let up = sent.bitrate();
    let down = received.bitrate();
    println!("sender:   {up:?} over {:?}, {:?}", sent.elapsed, sent.tx);
    println!(
        "receiver: {down:?} over {:?}, {:?}",
        received.elapsed, received.rx
    );
    assert_eq!(sent.tx.frames, FRAMES - 1);
    assert!((up.payload_kbps_tx - 15.36).abs() < 0.05 * 15.36, "{up:?}");
    assert!((down.payload_kbps_rx - 15.36).abs() < 0.05 * 15.36, "{down:?}");
    // Wire: each frame datagram carries at least 1 flag byte, a packet number byte,
    // the DATAGRAM frame type and length, the 16-byte AEAD tag, and 28 bytes of
    // UDP/IPv4 header beyond its 64 bytes (RFC 9000 §17.3, RFC 9221 §4).
    let per_frame =
        (sent.tx.wire_bytes(sent.header_bytes) - sent.tx.payload_bytes()) as f64 / sent.tx.frames as f64;
    assert!(
        per_frame >= 1.0 + 1.0 + 2.0 + 16.0 + 28.0,
        "{per_frame} B overhead per frame"
    );
    assert!(per_frame < 150.0, "{per_frame} B overhead per frame");
    assert!(up.wire_kbps_tx > up.payload_kbps_tx);
    // The other way: ACKs only, well under the payload rate.
    assert!(
        down.wire_kbps_tx > 0.0 && down.wire_kbps_tx < up.wire_kbps_tx,
        "{down:?}"
    );
    // Two independent counters of the same bytes: what one side sent in the window
    // the other received (give or take a packet in flight at a snapshot).
    let ratio = received.rx.udp_bytes as f64 / sent.tx.udp_bytes as f64;
    assert!(
        (0.97..=1.03).contains(&ratio),
        "receiver saw {ratio} of the sender's bytes"
    );
    assert!(receiver_whole.rx.frames >= received.rx.frames);
    assert!(sender_whole.tx.udp_bytes >= sent.tx.udp_bytes);
}
