//! A test receiver built from `facecast_session` alone: it admits one caller, collects
//! every control message and frame until Bye or until told to hang up, and decodes
//! the frames afterwards against the calibrations of their epochs.

#![allow(dead_code)]

use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use facecast_protocol::codec::{Reference, peek};
use facecast_protocol::control::{Bye, Control, Hello};
use facecast_protocol::{Calibration, FrameParams, PACKET_LEN, decode};
use facecast_sender::daemon::{Capture, SendOptions, StatusOutput};
use facecast_sender::source::{SourceSpec, sim::SimSource};
use facecast_session::{Acceptor, AdmissionPolicy, Identity, ServerTrust};

/// What one call looked like from the receiving end.
#[derive(Debug, Default)]
pub struct Seen {
    pub hello: Option<Hello>,
    /// Control messages in arrival order.
    pub controls: Vec<Control>,
    /// Frames in arrival order.
    pub frames: Vec<[u8; PACKET_LEN]>,
    /// The `t_us` of the Ping sent after the first frame.
    pub ping_t_us: Option<u64>,
    /// The Pong's `(id, origin_us, receive_us, transmit_us)`.
    pub pong: Option<(u32, u64, u64, u64)>,
}

impl Seen {
    pub fn calibrations(&self) -> Vec<&Calibration> {
        self.controls
            .iter()
            .filter_map(|c| match c {
                Control::Calibration(c) => Some(c),
                _ => None,
            })
            .collect()
    }

    pub fn bye(&self) -> Option<&Bye> {
        self.controls.iter().find_map(|c| match c {
            Control::Bye(b) => Some(b),
            _ => None,
        })
    }

    /// Every frame decoded against the latest calibration of its epoch received on
    /// this call, extending sequence numbers against the previous frame.
    pub fn decoded(&self, mut reference: Reference) -> Vec<FrameParams> {
        let mut by_epoch: HashMap<u8, &Calibration> = HashMap::new();
        for c in self.calibrations() {
            by_epoch.insert(c.epoch, c);
        }
        self.frames
            .iter()
            .map(|f| {
                let epoch = peek(f).expect("a frame header").epoch;
                let calib = by_epoch
                    .get(&epoch)
                    .unwrap_or_else(|| panic!("a frame of epoch {epoch} came without its calibration"));
                let d = decode(f, calib, reference).expect("a decodable frame");
                reference = Reference::of(&d);
                d
            })
            .collect()
    }
}

/// Admit one caller on `acceptor` and record the call until Bye, the connection's end,
/// or `hang_up_after` frames (then the session is dropped without a word).
pub async fn receive_one(acceptor: &Acceptor, hang_up_after: Option<usize>) -> Seen {
    let pending = acceptor
        .accept()
        .await
        .expect("a caller")
        .handshake()
        .await
        .expect("an admitted caller");
    let mut seen = Seen {
        hello: Some(pending.hello().clone()),
        ..Seen::default()
    };
    let session = pending.welcome("female").await.expect("welcome sent");
    let started = std::time::Instant::now();
    loop {
        tokio::select! {
            f = session.recv_frame() => {
                let Ok(f) = f else { break };
                seen.frames.push(f);
                if seen.frames.len() == 1 {
                    let t_us = 1_000_000 + started.elapsed().as_micros() as u64;
                    session.send_control(&Control::Ping { id: 7, t_us }).await.expect("ping sent");
                    seen.ping_t_us = Some(t_us);
                }
                if hang_up_after.is_some_and(|n| seen.frames.len() >= n) {
                    break;
                }
            }
            m = session.recv_control() => match m {
                Ok(Some(Control::Pong { id, origin_us, receive_us, transmit_us })) => {
                    seen.pong = Some((id, origin_us, receive_us, transmit_us));
                }
                Ok(Some(Control::Bye(b))) => {
                    seen.controls.push(Control::Bye(b));
                    // Frames already in flight may still come; the sender lingered before Bye.
                    while let Ok(Ok(f)) = tokio::time::timeout(Duration::from_millis(50), session.recv_frame()).await {
                        seen.frames.push(f);
                    }
                    break;
                }
                Ok(Some(other)) => seen.controls.push(other),
                _ => break,
            }
        }
    }
    seen
}

/// An acceptor on 127.0.0.1 (port 0: any free port).
pub fn bind(identity: &Identity, port: u16) -> Acceptor {
    let addr: SocketAddr = ([127, 0, 0, 1], port).into();
    Acceptor::bind(addr, identity, AdmissionPolicy::open()).expect("bound")
}

/// Bind the same port again once the previous endpoint has let it go.
pub async fn rebind(identity: &Identity, port: u16) -> Acceptor {
    for _ in 0..100 {
        let addr: SocketAddr = ([127, 0, 0, 1], port).into();
        if let Ok(a) = Acceptor::bind(addr, identity, AdmissionPolicy::open()) {
            return a;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    panic!("port {port} stayed busy");
}

/// Options for calling `addr` with its pin, quietly.
pub fn options(addr: SocketAddr, acceptor: &Acceptor, frames: u64) -> SendOptions {
    let mut o = SendOptions::new(addr.to_string(), ServerTrust::Pin(acceptor.fingerprint()));
    o.frames = Some(frames);
    o.output = StatusOutput::Log;
    o
}

/// The built-in performance, recording what the tracker produced for each frame.
pub fn sim_capture(
    fps: Option<f64>,
) -> (
    Capture<facecast_sender::daemon::AnySource>,
    Arc<Mutex<Vec<FrameParams>>>,
) {
    let tracked = Arc::new(Mutex::new(Vec::new()));
    let t = tracked.clone();
    let cap = Capture::from_spec(&SourceSpec::Sim(None), fps).with_tap(move |_, _, out| {
        t.lock().unwrap().push(out.params.clone());
    });
    (cap, tracked)
}

/// The simulator as a source of its own type (for taps that want its truth).
pub fn sim_source() -> SimSource {
    SimSource::open(None, None).expect("the built-in performance")
}
