//! One frame of avatar animation (issue 5, "Speed"; BRIEF.md: under 50 µs per frame
//! for about 3000 vertices on one core): adaptation, lids, eyeballs, the inference
//! table and the head pose, for the built-in avatars; and the concealment stage that
//! precedes it.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use facecast_face::Head;
use facecast_protocol::{Calibration, FrameParams, NUM_POINTS, PointId, Pose};
use facecast_receiver::Animator;
use facecast_receiver::builtin::from_head;
use facecast_receiver::conceal::{ConcealConfig, Concealer, FaceState};
use glam::{Vec2, Vec3};

fn expressive_state() -> FaceState {
    let mut s = FaceState::neutral(Vec2::new(320.0, 240.0), 1.7);
    s.deltas[PointId::LowerLipCenter.index()] = Vec3::new(0.0, 9.0, 1.0);
    s.deltas[PointId::MouthLeftCorner.index()] = Vec3::new(3.0, -2.0, 0.0);
    s.deltas[PointId::LeftBrowMiddle.index()] = Vec3::new(0.0, -4.0, 0.0);
    s.pose_deg = [4.0, -8.0, 17.0];
    s.eye_open = [0.4, 0.9];
    s.gaze_deg = [[10.0, -4.0]; 2];
    s
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("animate_frame");
    g.throughput(Throughput::Elements(1));
    for name in ["male", "female"] {
        let head = if name == "male" {
            Head::male()
        } else {
            Head::female()
        };
        let avatar = from_head(&head, name).unwrap();
        let calib = Calibration::new(1, head.feature_layout());
        let mut anim = Animator::new(avatar, &calib);
        let state = expressive_state();
        let id = format!("{name}_{}_vertices", head.vertex_count());
        g.bench_function(id, |b| {
            b.iter(|| black_box(anim.animate(black_box(&state)).posed[0]))
        });
    }
    g.finish();

    let calib = Calibration::generic();
    let mut p = FrameParams::no_face(0, 0, 0);
    p.face = true;
    p.pose = Pose {
        roll_deg: 3.0,
        pitch_deg: -5.0,
        yaw_deg: 12.0,
    };
    p.translation = [320.0, 240.0];
    p.scale = 1.7;
    p.points = calib.project(p.pose, p.translation, p.scale);
    p.valid = [true; NUM_POINTS];
    p.eye_open = [1.0; 2];
    let t0 = Instant::now();
    let mut conceal = Concealer::new(ConcealConfig::default());
    let mut n = 0u64;
    let mut g = c.benchmark_group("conceal");
    g.throughput(Throughput::Elements(1));
    g.bench_function("push_and_state", |b| {
        b.iter(|| {
            n += 1;
            p.sequence = n;
            p.capture_time_us = n * 33_333;
            let now = t0 + Duration::from_micros(p.capture_time_us);
            conceal.push(black_box(&p), &calib, now);
            black_box(conceal.state_at(now).deltas[0])
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
