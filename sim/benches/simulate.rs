//! Criterion bench of the simulated camera: one interlaced 640×480 frame (two fields,
//! truth included) of the built-in performance, on one core.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use facecast_protocol::GrayFrame;
use facecast_sim::script::Script;
use facecast_sim::simulator::Simulator;

fn bench_frame(c: &mut Criterion) {
    let mut group = c.benchmark_group("simulate");
    for (name, text) in [
        ("default_640x480", facecast_sim::script::DEFAULT_SCRIPT),
        ("glasses_640x480", include_str!("../scripts/glasses.toml")),
    ] {
        let script = Script::parse(text).expect("shipped script parses");
        let count = script.frame_count();
        let mut sim = Simulator::new(script).expect("shipped subject builds");
        let mut frame = GrayFrame::new(640, 480);
        let mut n = 0;
        group.throughput(Throughput::Elements(1));
        group.bench_function(name, |b| {
            b.iter(|| {
                n = (n + 7) % count;
                sim.render_into(n, &mut frame)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_frame);
criterion_main!(benches);
