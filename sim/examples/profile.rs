//! Renders frames in a loop for profiling: `cargo run --release -p facecast-sim --example profile -- [SCRIPT] [FRAMES]`.
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let text = match args.get(1) {
        Some(p) => std::fs::read_to_string(p).expect("read script"),
        None => facecast_sim::script::DEFAULT_SCRIPT.to_string(),
    };
    let frames: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(300);
    let script = facecast_sim::script::Script::parse(&text).expect("script");
    let count = script.frame_count();
    let mut sim = facecast_sim::simulator::Simulator::new(script).expect("subject");
    let mut f = facecast_protocol::GrayFrame::new(640, 480);
    let t = std::time::Instant::now();
    for n in 0..frames {
        sim.render_into((n * 7) % count, &mut f);
    }
    let s = t.elapsed().as_secs_f64();
    println!(
        "{frames} frames in {s:.3} s: {:.2} ms/frame, {:.0} fps",
        1e3 * s / frames as f64,
        frames as f64 / s
    );
}
