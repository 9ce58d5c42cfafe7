//! The call over a bad link, with the real sender daemon and the real receiver daemon
//! in this process and the impairment relay between them on 127.0.0.1: a 3-second
//! outage ends in the neutral pose and the call recovers when frames return; the
//! receiver's stats account for every frame.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use facecast_receiver::conceal::Status;
use facecast_receiver::daemon::listen::{ListenArgs, listen};
use facecast_receiver::daemon::shown::{Shown, ShownTap};
use facecast_sender::daemon::{Capture, SendOptions, StatusOutput, run};
use facecast_sender::source::SourceSpec;
use facecast_session::{Identity, Impairment, Relay, ServerTrust};

const OUTAGE: Duration = Duration::from_secs(3);

fn neutral(s: &Shown) -> bool {
    s.state.deltas.iter().all(|d| d.length() < 1e-6) && s.state.pose_deg.iter().all(|a| a.abs() < 1e-4)
}

fn moving(s: &Shown) -> bool {
    s.state.deltas.iter().any(|d| d.length() > 1e-3 * s.source_ipd)
}

#[test]
fn a_three_second_outage_eases_to_neutral_then_the_call_recovers() {
    let dir = std::env::temp_dir().join(format!("facecast-outage-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let identity = Identity::load_or_create(&dir.join("state")).unwrap();
    let bind = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap();
    let shown: Arc<Mutex<Vec<Shown>>> = Arc::default();
    let args = ListenArgs {
        bind,
        avatar: Some("male".into()),
        headless: true,
        record: None,
        stats: None,
        state_dir: Some(dir.join("state")),
        token: None,
        size: (96, 72),
        once: true,
        quiet: true,
        same_clock: None,
        shown: Some({
            let shown = shown.clone();
            ShownTap::new(move |s| shown.lock().unwrap().push(*s))
        }),
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    // 2 s of call, the outage, then 3 s more.
    const FRAMES: u64 = 240;
    let (stats, sent, outage_at, back_at) = rt.block_on(async {
        let receiver = tokio::spawn(listen(args));
        let relay = Relay::start(bind, Impairment::default(), Impairment::default())
            .await
            .unwrap();
        let mut opts = SendOptions::new(
            relay.local_addr().to_string(),
            ServerTrust::Pin(identity.fingerprint()),
        );
        opts.frames = Some(FRAMES);
        opts.output = StatusOutput::Quiet;
        let capture = Capture::from_spec(&SourceSpec::Sim(None), None);
        let sender = tokio::spawn(run(opts, capture, std::future::pending()));
        // The outage begins once the avatar is animated.
        let deadline = Instant::now() + Duration::from_secs(60);
        while !shown.lock().unwrap().iter().filter(|s| s.delivered).any(moving) {
            assert!(Instant::now() < deadline, "the avatar never moved");
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
        relay.set_blackout(true);
        let outage_at = Instant::now();
        tokio::time::sleep(OUTAGE).await;
        relay.set_blackout(false);
        let back_at = Instant::now();
        let sent = tokio::time::timeout(Duration::from_secs(60), sender)
            .await
            .expect("the sender finishes")
            .unwrap()
            .unwrap();
        let stats = tokio::time::timeout(Duration::from_secs(30), receiver)
            .await
            .expect("the receiver finishes")
            .unwrap()
            .unwrap()
            .expect("a call");
        (stats, sent, outage_at, back_at)
    });
    let shown = shown.lock().unwrap().clone();
    let _ = std::fs::remove_dir_all(&dir);

    // During the outage the receiver went on rendering the concealment and reached the
    // neutral pose (after its 1 s long-loss timeout and a 0.3 s ease).
    let during: Vec<&Shown> = shown
        .iter()
        .filter(|s| s.at >= outage_at && s.at < back_at)
        .collect();
    let first_neutral = during
        .iter()
        .find(|s| s.status == Status::Waiting && neutral(s))
        .expect("the neutral pose during the outage");
    let to_neutral = first_neutral.at - outage_at;
    assert!(
        (Duration::from_millis(1000)..Duration::from_millis(2500)).contains(&to_neutral),
        "neutral after {to_neutral:?}"
    );
    assert!(
        during.iter().any(|s| s.status == Status::Resetting),
        "the ease was shown"
    );
    // Then it recovered: frames delivered again and the avatar animated.
    let recovered = shown
        .iter()
        .find(|s| s.at >= back_at && s.delivered && s.status == Status::Live && moving(s))
        .expect("an animated frame after the outage");
    let to_recovery = recovered.at - back_at;
    assert!(
        to_recovery < Duration::from_secs(5),
        "recovered after {to_recovery:?}"
    );
    let after = shown.iter().filter(|s| s.at >= back_at && s.delivered).count();
    assert!(after > 40, "only {after} frames after the outage");
    eprintln!(
        "outage timeline: neutral {:.0} ms after the outage began; first animated frame {:.0} ms after it ended; {after} frames delivered after it",
        to_neutral.as_secs_f64() * 1e3,
        to_recovery.as_secs_f64() * 1e3
    );

    // Every frame is accounted for: the outage's frames count as lost.
    assert_eq!(sent.connections, 1, "the connection survived the outage");
    assert_eq!(stats.frames_sent, Some(sent.frames_sent));
    assert_eq!(
        stats.frames_received + stats.frames_lost,
        sent.frames_sent,
        "{stats:?}"
    );
    assert!(stats.frames_lost >= 80, "{stats:?}");
    assert!(stats.frames_concealed >= stats.frames_lost);
}
