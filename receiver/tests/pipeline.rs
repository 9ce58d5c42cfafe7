//! A whole stream through a lossy link into the receiver, on simulated time (STYLE.md
//! 12): the face model performs, its feature points are projected and encoded into
//! 64-byte packets, the link loses, duplicates, reorders and corrupts them, bursts of
//! wild values and invalid points are injected, the first datagrams overtake the
//! calibration, and the receiver's pipeline animates the male avatar at 30 Hz.

use std::time::{Duration, Instant};

use facecast_face::{Expression, Head};
use facecast_protocol::{Calibration, FrameParams, NUM_POINTS, PointId, Pose, encode};
use facecast_receiver::animate::ViewTransform;
use facecast_receiver::builtin::from_head;
use facecast_receiver::conceal::{ConcealConfig, Status};
use facecast_receiver::{Pipeline, PipelineStats};
use glam::Vec3;

const FPS: f64 = 30.0;
const LATENCY: Duration = Duration::from_millis(40);

/// The performance at frame `n`: a jaw opening over 100 ms at 2 s, a blink at 3 s, a
/// smile from 5 s, a head turning all along.
fn performance(n: u64) -> (Expression, Pose) {
    let t = n as f32 / FPS as f32;
    let ramp = |t0: f32, len: f32| ((t - t0) / len).clamp(0.0, 1.0);
    let smooth = |f: f32| f * f * (3.0 - 2.0 * f);
    let jaw = smooth(ramp(2.0, 0.1)) * (1.0 - smooth(ramp(2.8, 0.3)));
    let blink = smooth(ramp(3.0, 0.08)) * (1.0 - smooth(ramp(3.15, 0.1)));
    let e = Expression {
        jaw_open: 0.8 * jaw,
        smile: smooth(ramp(5.0, 0.5)),
        blink: [blink; 2],
        ..Expression::NEUTRAL
    };
    let pose = Pose {
        roll_deg: 5.0 * (t * 0.9).sin(),
        pitch_deg: 8.0 * (t * 1.1).sin(),
        yaw_deg: 20.0 * (t * 0.6).sin(),
    };
    (e, pose)
}

fn frame(head: &Head, calib: &Calibration, n: u64) -> FrameParams {
    let (e, pose) = performance(n);
    let moved = head.deformed(&e);
    let front = head.feature_positions(&moved);
    let mut p = FrameParams::no_face(n, (n as f64 * 1e6 / FPS) as u64, calib.epoch);
    p.face = true;
    p.pose = pose;
    p.translation = [320.0, 240.0];
    p.scale = 1.75;
    let view = ViewTransform::new(pose, p.translation, p.scale, calib);
    p.points = front.map(|v| view.to_image(v).to_array());
    p.valid = [true; NUM_POINTS];
    p.eye_open = head.eye_open(&moved).unwrap_or([1.0; 2]);
    p
}

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// What the link does to the stream.
#[derive(Clone, Copy)]
struct Faults {
    lossy: bool,
    wild: bool,
}

/// A datagram and when it arrives.
struct Arrival {
    at: Instant,
    bytes: [u8; 64],
}

fn link(head: &Head, calib: &Calibration, frames: u64, faults: Faults, t0: Instant) -> Vec<Arrival> {
    let mut rng = Lcg(42);
    let mut out = Vec::new();
    let fps_px = 1.75 * calib.ipd;
    for n in 0..frames {
        let mut p = frame(head, calib, n);
        let wild_burst = faults.wild && (n % 45) >= 30 && (n % 45) < 34 && !(55..=75).contains(&n);
        if wild_burst {
            for i in 0..NUM_POINTS {
                let r = rng.next();
                if r < 0.3 {
                    p.points[i][0] += (rng.next() - 0.5) * fps_px;
                    p.points[i][1] += (rng.next() - 0.5) * fps_px;
                } else if r < 0.45 {
                    p.points[i] = [rng.next() * 640.0, rng.next() * 480.0];
                    p.valid[i] = false;
                }
            }
            if rng.next() < 0.5 {
                p.pose.yaw_deg += 50.0 * (rng.next() - 0.5);
            }
        }
        let mut bytes = encode(&p, calib);
        let mut at = t0 + Duration::from_micros(p.capture_time_us) + LATENCY;
        if faults.lossy {
            // Random loss of 8 %, a burst of 8 around 4.2 s (away from the jaw test).
            if rng.next() < 0.08 || (126..134).contains(&n) {
                continue;
            }
            if rng.next() < 0.05 {
                at += Duration::from_millis(45); // arrives after the next one
            }
            if rng.next() < 0.03 {
                bytes[10] ^= 0x21;
            }
            if rng.next() < 0.05 {
                out.push(Arrival {
                    at: at + Duration::from_millis(5),
                    bytes,
                });
            }
        }
        out.push(Arrival { at, bytes });
    }
    out.sort_by_key(|a| a.at);
    out
}

struct Run {
    /// Front-view vertex positions per render tick.
    front: Vec<Vec<Vec3>>,
    stats: PipelineStats,
    end_status: Status,
    end_front: Vec<Vec3>,
    end_rotation: glam::Mat3,
}

fn run(faults: Faults, frames: u64) -> Run {
    let head = Head::male();
    let calib = Calibration::new(1, head.feature_layout());
    let t0 = Instant::now();
    let arrivals = link(&head, &calib, frames, faults, t0);
    let mut pipe = Pipeline::new(from_head(&head, "male").unwrap(), ConcealConfig::default());
    let mut k = 0;
    let mut front = Vec::new();
    // The calibration arrives after the first 5 datagrams.
    let calib_at = arrivals[4].at + Duration::from_millis(1);
    let mut calibrated = false;
    for tick in 0..frames {
        let now = t0 + Duration::from_secs_f64(tick as f64 / FPS) + LATENCY + Duration::from_millis(10);
        while k < arrivals.len() && arrivals[k].at <= now {
            if !calibrated && arrivals[k].at > calib_at {
                pipe.push_calibration(calib.clone(), calib_at).unwrap();
                calibrated = true;
            }
            pipe.push_datagram(&arrivals[k].bytes, arrivals[k].at);
            k += 1;
        }
        front.push(pipe.frame_at(now).front.to_vec());
    }
    let last = arrivals.last().unwrap().at;
    let f = pipe.frame_at(last + Duration::from_millis(1500));
    let (end_front, end_rotation) = (f.front.to_vec(), f.rotation);
    Run {
        front,
        stats: pipe.stats(),
        end_status: pipe.status(),
        end_front,
        end_rotation,
    }
}

fn max_step(frames: &[Vec<Vec3>]) -> (f32, usize) {
    frames
        .windows(2)
        .enumerate()
        .map(|(i, w)| {
            (
                w[0].iter()
                    .zip(&w[1])
                    .map(|(a, b)| a.distance(*b))
                    .fold(0.0, f32::max),
                i + 1,
            )
        })
        .fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a })
}

#[test]
fn faults_never_make_the_avatar_jump_yet_it_follows_the_jaw_and_resets() {
    let frames = 240;
    let clean = run(
        Faults {
            lossy: false,
            wild: false,
        },
        frames,
    );
    let faulty = run(
        Faults {
            lossy: true,
            wild: true,
        },
        frames,
    );
    let head = Head::male();
    let ipd = head.ipd();
    let cfg = ConcealConfig::default();
    let (clean_step, _) = max_step(&clean.front);
    let (faulty_step, at) = max_step(&faulty.front);
    // One frame's worth of the rate limit at the longest interval it allows.
    let bound = cfg.max_speed_iod * ipd * cfg.max_dt;
    println!(
        "largest per-frame vertex motion: clean {clean_step:.2} mm, with faults {faulty_step:.2} mm (tick {at}), bound {bound:.2} mm"
    );
    println!("stats with faults: {:?}", faulty.stats);
    assert!(
        faulty_step <= bound,
        "a fault made the avatar jump {faulty_step} mm at tick {at}"
    );
    assert!(
        faulty_step <= 1.5 * clean_step,
        "faults moved the avatar faster than the performance did"
    );
    // After the jaw and the blink (from 3.3 s) the performance is slow — a smile and
    // head motion — while the link still loses a burst and wild values keep coming;
    // there the faults must not move the avatar much faster than the performance does.
    let calm = |r: &Run| max_step(&r.front[100..]).0;
    let (clean_calm, faulty_calm) = (calm(&clean), calm(&faulty));
    println!("from 3.3 s on: clean {clean_calm:.2} mm, with faults {faulty_calm:.2} mm");
    // What may get through is a wild value below the outlier floor, which no check can
    // tell from motion: at most the floor's one frame more than the performance.
    let floor = cfg.outlier_floor_iod * ipd / FPS as f32;
    assert!(
        faulty_calm <= clean_calm + 1.1 * floor,
        "{faulty_calm} vs {clean_calm} (floor {floor})"
    );

    // The wild bursts and loss are concealed, not ignored: every counter saw them.
    let st = faulty.stats;
    assert!(
        st.order.lost > 0 && st.order.duplicates > 0 && st.order.malformed > 0,
        "{st:?}"
    );
    assert!(
        st.monitor.outlier_points > 0 && st.monitor.invalid_points > 0,
        "{st:?}"
    );

    // The jaw opens over 100 ms from 2.0 s (frame 60): the lower lip's vertex follows
    // within two frames in both runs.
    let lip = head.feature_vertex(PointId::LowerLipCenter) as usize;
    let neutral_y = head.positions()[lip].y;
    let truth = |n: u64| {
        let (e, _) = performance(n);
        head.feature_positions(&head.deformed(&e))[PointId::LowerLipCenter.index()].y - neutral_y
    };
    for (name, r) in [("clean", &clean), ("faulty", &faulty)] {
        for n in 58..75u64 {
            let shown = r.front[n as usize][lip].y - neutral_y;
            let target = truth(n.saturating_sub(2));
            assert!(
                shown >= target - 0.5,
                "{name}: frame {n}: jaw {shown:.2} mm, truth two frames before {target:.2}"
            );
        }
        let open = r.front[66][lip].y - neutral_y;
        assert!(open > 0.9 * truth(64), "{name}: the jaw opened to {open:.2}");
    }

    // 1.5 s after the last packet the avatar is neutral and waits.
    assert_eq!(faulty.end_status, Status::Waiting);
    for (a, b) in faulty.end_front.iter().zip(head.positions()) {
        assert!(a.abs_diff_eq(*b, 1e-3), "not neutral: {a} vs {b}");
    }
    assert!(
        faulty.end_rotation.abs_diff_eq(glam::Mat3::IDENTITY, 1e-6),
        "frontal again"
    );
}
