//! Encode and decode of one 64-byte frame packet.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use facecast_protocol::codec::Reference;
use facecast_protocol::{Calibration, FrameParams, NUM_POINTS, Pose, decode, encode};
use std::hint::black_box;

fn frame(calib: &Calibration) -> FrameParams {
    let mut p = FrameParams::no_face(1, 33_333, calib.epoch);
    p.face = true;
    p.pose = Pose {
        roll_deg: 4.0,
        pitch_deg: -7.0,
        yaw_deg: 12.0,
    };
    p.translation = [320.0, 220.0];
    p.scale = 110.0 / calib.ipd;
    p.points = calib.project(p.pose, p.translation, p.scale);
    p.points[20][1] += 9.0;
    p.valid = [true; NUM_POINTS];
    p.eye_open = [0.9, 1.0];
    p
}

fn bench(c: &mut Criterion) {
    let calib = Calibration::generic();
    let p = frame(&calib);
    let bytes = encode(&p, &calib);
    let mut g = c.benchmark_group("packet");
    g.throughput(Throughput::Elements(1));
    g.bench_function("encode", |b| b.iter(|| encode(black_box(&p), black_box(&calib))));
    g.bench_function("decode", |b| {
        b.iter(|| decode(black_box(&bytes), black_box(&calib), Reference::default()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
