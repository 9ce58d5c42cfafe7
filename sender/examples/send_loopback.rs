//! Measure `facecast-sender send` on 127.0.0.1: the real daemon (simulated camera,
//! tracker, encoder, QUIC) against an in-process acceptor that counts what arrives.
//!
//! `cargo run --release -p facecast-sender --example send_loopback -- [FPS] [SECONDS]`
//! (defaults 30 and 20). Prints the sender's report and the receiver's count.

use facecast_protocol::control::Control;
use facecast_sender::daemon::{self, Capture, SendOptions, StatusOutput};
use facecast_sender::source::SourceSpec;
use facecast_session::{Acceptor, AdmissionPolicy, Identity, ServerTrust};

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let fps: f64 = args.next().map_or(Ok(30.0), |a| a.parse())?;
    let seconds: f64 = args.next().map_or(Ok(20.0), |a| a.parse())?;
    let identity = Identity::generate()?;
    let acceptor = Acceptor::bind("127.0.0.1:0".parse()?, &identity, AdmissionPolicy::open())?;
    let addr = acceptor.local_addr()?;
    let receiver = tokio::spawn(async move {
        let session = acceptor
            .accept()
            .await?
            .handshake()
            .await
            .ok()?
            .welcome("female")
            .await
            .ok()?;
        let (mut frames, mut bye) = (0u64, None);
        loop {
            tokio::select! {
                f = session.recv_frame() => if f.is_ok() { frames += 1 } else { break },
                m = session.recv_control() => match m {
                    Ok(Some(Control::Bye(b))) => { bye = Some(b.frames_sent); break }
                    Ok(Some(_)) => {}
                    _ => break,
                }
            }
        }
        Some((frames, bye, session.stats()))
    });
    let mut opts = SendOptions::new(addr.to_string(), ServerTrust::Pin(identity.fingerprint()));
    opts.frames = Some((fps * seconds).round() as u64);
    opts.output = StatusOutput::Log;
    let report = daemon::run(
        opts,
        Capture::from_spec(&SourceSpec::Sim(None), Some(fps)),
        std::future::pending(),
    )
    .await?;
    let (payload, wire) = report.kbps();
    let (got, bye, rx) = receiver
        .await?
        .ok_or_else(|| anyhow::anyhow!("the receiver failed"))?;
    let down = rx.bitrate();
    println!(
        "fps {fps}: sent {} frames ({} with a face, {} calibrations), received {got} (Bye said {bye:?}); \
         sender payload {payload:.2} kbit/s, wire {wire:.2} kbit/s; receiver's ACKs back {:.2} kbit/s wire",
        report.frames_sent, report.frames_with_face, report.calibrations_sent, down.wire_kbps_tx
    );
    Ok(())
}
