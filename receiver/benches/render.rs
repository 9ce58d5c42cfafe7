//! Headless render time per frame: the male avatar animated, drawn and read back, at
//! two sizes, with and without 4× MSAA (`cargo bench -p facecast-receiver --bench render`).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use facecast_receiver::Animator;
use facecast_receiver::render::showcase::{Look, source, state};
use facecast_receiver::render::{Gpu, Headless, load_avatar};

fn bench(c: &mut Criterion) {
    let loaded = load_avatar("male").expect("the built-in avatar");
    let mut anim = Animator::new(loaded.avatar.clone(), &source(&loaded.head));
    let states: Vec<_> = Look::ALL.iter().map(|&l| state(&loaded.head, l)).collect();
    let mut g = c.benchmark_group("render_frame");
    g.sample_size(10);
    g.throughput(Throughput::Elements(1));
    let gpu = Gpu::headless().expect("a device");
    for ((w, h), samples) in [((320u32, 240u32), 1u32), ((640, 480), 1), ((640, 480), 4)] {
        let mut headless =
            Headless::on(gpu.clone(), loaded.mesh.clone(), loaded.framing, w, h, samples).expect("a target");
        let mut k = 0;
        g.bench_function(format!("{w}x{h}_msaa{samples}"), |b| {
            b.iter(|| {
                k += 1;
                let s = &states[k % states.len()];
                headless.render(anim.animate(s).posed).expect("render")
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
