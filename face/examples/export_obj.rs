//! Write a head as OBJ plus its landmark file, to look at it in any mesh viewer.
//!
//! `cargo run --release -p facecast-face --example export_obj -- male /tmp/male.obj`
//! writes `/tmp/male.obj` and `/tmp/male.landmarks.json`. The subject is `male`,
//! `female` or a random seed (a number).

use anyhow::Context;
use facecast_face::Head;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let (Some(which), Some(out)) = (args.get(1), args.get(2)) else {
        anyhow::bail!("usage: export_obj male|female|SEED OUT.obj");
    };
    let head = match which.as_str() {
        "male" => Head::male(),
        "female" => Head::female(),
        s => Head::random(
            s.parse()
                .context("the subject is male, female or a numeric seed")?,
        ),
    };
    let mut f =
        std::io::BufWriter::new(std::fs::File::create(out).with_context(|| format!("creating {out}"))?);
    head.write_obj(head.positions(), &mut f)
        .with_context(|| format!("writing {out}"))?;
    let marks = std::path::Path::new(out).with_extension("landmarks.json");
    std::fs::write(&marks, head.landmarks_json()).with_context(|| format!("writing {}", marks.display()))?;
    println!(
        "{out}: {} vertices, {} triangles, ipd {:.1} mm; landmarks in {}",
        head.vertex_count(),
        head.triangles().len(),
        head.ipd(),
        marks.display()
    );
    Ok(())
}
