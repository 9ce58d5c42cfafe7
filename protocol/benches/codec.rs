//! Encode and decode of one 64-byte frame packet.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use facecast_protocol::codec::{Reference, sample_frame};
use facecast_protocol::{Calibration, decode, encode};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let calib = Calibration::generic();
    let p = sample_frame(&calib);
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
