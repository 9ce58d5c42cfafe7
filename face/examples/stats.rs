//! Print a head's measured figures: counts, inter-pupil distance, face width, lid
//! clearance over the eyeballs, and the deformation time per frame.
//!
//! `cargo run --release -p facecast-face --example stats -- [male|female|SEED]`

use std::time::Instant;

use facecast_face::{Expression, Head, SurfaceKind};

fn main() -> anyhow::Result<()> {
    let which = std::env::args().nth(1).unwrap_or_else(|| "male".into());
    let head = match which.as_str() {
        "male" => Head::male(),
        "female" => Head::female(),
        s => Head::random(s.parse()?),
    };
    let p = head.positions();
    let skin = head
        .surfaces()
        .iter()
        .find(|s| s.kind == SurfaceKind::Skin)
        .cloned();
    let skin = skin.ok_or_else(|| anyhow::anyhow!("no skin"))?;
    let width = skin
        .vertices
        .clone()
        .map(|v| p[v as usize])
        .filter(|q| (0.0..30.0).contains(&q.y) && q.z < 40.0)
        .map(|q| q.x.abs())
        .fold(0.0f32, f32::max)
        * 2.0;
    let (ymin, ymax) = skin
        .vertices
        .clone()
        .map(|v| p[v as usize].y)
        .fold((f32::MAX, f32::MIN), |(a, b), y| (a.min(y), b.max(y)));
    println!(
        "{which}: {} vertices ({} skin), {} triangles; ipd {:.1} mm; face width {:.1} mm; crown-to-neck {:.0} mm",
        head.vertex_count(),
        skin.vertices.len(),
        head.triangles().len(),
        head.ipd(),
        width,
        ymax - ymin
    );
    // Clearance of skin triangles (centroid and edge midpoints) over the eyeballs,
    // open and shut.
    for blink in [0.0, 0.5, 1.0] {
        let q = head.deformed(&Expression {
            blink: [blink; 2],
            ..Expression::NEUTRAL
        });
        let mut worst = f32::MAX;
        for t in &head.triangles()[skin.triangles.start as usize..skin.triangles.end as usize] {
            let [a, b, c] = t.map(|i| q[i as usize]);
            for s in [(a + b + c) / 3.0, (a + b) / 2.0, (b + c) / 2.0, (a + c) / 2.0] {
                for e in head.eyeballs() {
                    worst = worst.min((s - e.center).length() - e.radius);
                }
            }
        }
        println!(
            "blink {blink}: skin clearance over the eyeballs {worst:.2} mm, eye open {:?}",
            head.eye_open(&q)
        );
    }
    let e = Expression {
        jaw_open: 0.4,
        smile: 0.3,
        brow_raise: 0.2,
        blink: [0.3, 0.3],
        gaze_deg: [[10.0, 5.0]; 2],
        ..Expression::NEUTRAL
    };
    let mut out = vec![glam::Vec3::ZERO; head.vertex_count()];
    let n = 2000;
    let t0 = Instant::now();
    for _ in 0..n {
        head.deform(&e, &mut out);
        std::hint::black_box(&out);
    }
    println!(
        "deform (all channels active): {:.1} µs per call",
        t0.elapsed().as_secs_f64() * 1e6 / n as f64
    );
    let t0 = Instant::now();
    let params = head.params().cloned().unwrap_or_default();
    std::hint::black_box(Head::generate(&params));
    println!("generate: {:.2} ms", t0.elapsed().as_secs_f64() * 1e3);
    Ok(())
}
