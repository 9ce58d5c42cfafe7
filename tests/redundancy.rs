//! The redundancy mode (each datagram also carries the previous frame's packet):
//! in-process against the simulator's truth (`facecast redundancy`'s arms), and end to
//! end over real QUIC on 127.0.0.1 between the real sender and receiver daemons.

use std::net::{Ipv4Addr, UdpSocket};
use std::path::PathBuf;

use facecast::eval::shipped;
use facecast::redundancy::{LossModel, compare, prepare};
use facecast_receiver::daemon::listen::{ListenArgs, listen};
use facecast_sender::daemon::{Capture, SendOptions, StatusOutput, run};
use facecast_sender::source::SourceSpec;
use facecast_session::{Identity, ServerTrust};

fn script(name: &str) -> facecast::eval::NamedScript {
    shipped()
        .unwrap()
        .into_iter()
        .find(|s| s.name == name)
        .expect("a shipped script")
}

#[test]
fn isolated_losses_are_all_recovered_and_cost_less_than_concealment() {
    let p = prepare(&script("expressions"), Some(300)).unwrap();
    let n = p.len();
    // 20 % Bernoulli losses, thinned so that no two consecutive datagrams are lost and
    // the last one arrives (nothing would follow it to carry its copy).
    let mut drops = LossModel::Bernoulli { loss: 0.2 }.drops(n, 11);
    for k in 1..n {
        if drops[k - 1] {
            drops[k] = false;
        }
    }
    drops[0] = false;
    drops[n - 1] = false;
    let dropped = drops.iter().filter(|&&d| d).count() as u64;
    assert!(dropped > 30, "{dropped} drops");
    let c = compare(&p, &drops).unwrap();
    assert_eq!(c.conceal.frames_lost, dropped);
    assert_eq!(c.conceal.frames_recovered, 0);
    assert_eq!(c.redundancy.frames_lost, 0, "{:?}", c.redundancy);
    assert_eq!(c.redundancy.frames_recovered, dropped);
    assert_eq!(c.redundancy.frames_received, n as u64);
    // What the link costs the avatar (distance from the lossless receiver). Played on
    // arrival, a recovered frame comes with its successor, when the display has already
    // held its predecessor in its place: the copies do no harm, and on this slow
    // performance no good either. Behind a one-frame playout buffer every frame is shown
    // as if nothing was lost.
    assert!(c.conceal.deviation_iod_mean > 0.0, "{c:?}");
    assert!(
        c.redundancy.deviation_iod_mean <= c.conceal.deviation_iod_mean,
        "{c:?}"
    );
    assert!(c.redundancy_playout.deviation_iod_mean < 1e-6, "{c:?}");
    assert!(
        c.redundancy.ap_error_iod_mean <= c.conceal.ap_error_iod_mean,
        "{c:?}"
    );
    assert!(
        c.redundancy_playout.ap_error_iod_mean < c.conceal.ap_error_iod_mean,
        "{c:?}"
    );
}

#[test]
fn under_twenty_percent_loss_redundancy_recovers_most_frames() {
    let p = prepare(&script("expressions"), Some(300)).unwrap();
    let drops = LossModel::Bernoulli { loss: 0.2 }.drops(p.len(), 3);
    let c = compare(&p, &drops).unwrap();
    let lost = c.conceal.frames_lost;
    assert!(lost > 30, "{c:?}");
    // A frame stays lost only when its datagram and the next are both lost (p² = 4 %).
    assert!(c.redundancy.frames_lost * 3 < lost, "{c:?}");
    assert_eq!(
        c.redundancy.frames_received + c.redundancy.frames_lost,
        c.redundancy.frames_sent
    );
    assert!(
        c.redundancy.deviation_iod_mean <= c.conceal.deviation_iod_mean,
        "{c:?}"
    );
    // Behind a playout buffer the recovered frames are shown in their own place.
    assert!(
        c.redundancy_playout.deviation_iod_mean < c.conceal.deviation_iod_mean / 2.0,
        "{c:?}"
    );
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("facecast-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn redundant_datagrams_cross_real_quic_and_are_counted() {
    const FRAMES: u64 = 60;
    let state = temp_dir("redundancy-e2e");
    let identity = Identity::load_or_create(&state).unwrap();
    let bind = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0))
        .unwrap()
        .local_addr()
        .unwrap();
    let args = ListenArgs {
        bind,
        avatar: Some("female".into()),
        headless: true,
        record: None,
        stats: None,
        state_dir: Some(state.clone()),
        token: None,
        size: (160, 120),
        once: true,
        quiet: true,
        same_clock: None,
        shown: None,
    };
    let mut send = SendOptions::new(bind.to_string(), ServerTrust::Pin(identity.fingerprint()));
    send.frames = Some(FRAMES);
    send.output = StatusOutput::Quiet;
    send.redundancy = true;
    let capture = Capture::from_spec(&SourceSpec::Sim(None), Some(30.0));
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let (report, stats) = rt.block_on(async {
        let receiver = tokio::spawn(listen(args));
        let report = run(send, capture, std::future::pending()).await.unwrap();
        (report, receiver.await.unwrap().unwrap().expect("a call"))
    });
    let _ = std::fs::remove_dir_all(&state);
    assert_eq!(report.frames_sent, FRAMES);
    // Every datagram carried its predecessor's packet but the first of each epoch (the
    // generic one, then the tracker's calibration): a copy never crosses epochs.
    assert!(report.calibrations_sent >= 1, "{report:?}");
    assert_eq!(
        report.tx.redundant,
        FRAMES - report.calibrations_sent,
        "{report:?}"
    );
    assert_eq!(report.tx.payload_bytes(), (FRAMES + report.tx.redundant) * 64);
    assert_eq!(stats.frames_sent, Some(FRAMES));
    assert_eq!(stats.datagrams_redundant, report.tx.redundant, "{stats:?}");
    assert_eq!(stats.frames_malformed, 0, "{stats:?}");
    // On loopback nothing is lost, so no copy is used and none is counted twice.
    assert_eq!(stats.frames_received + stats.frames_lost, FRAMES, "{stats:?}");
    assert!(stats.frames_received >= FRAMES - 2, "{stats:?}");
    // 128 bytes per datagram arrive as payload: twice the 64-byte rate.
    assert!(stats.payload_kbps_up > 0.0, "{stats:?}");
}
