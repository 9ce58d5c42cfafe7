//! The pictures of `docs/images/`: both built-in avatars at every showcase look,
//! through the real animation and the headless renderer, and the render time per frame.
//!
//! `cargo run --release -p facecast-receiver --example avatar_pictures -- docs/images`

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use facecast_receiver::Animator;
use facecast_receiver::builtin::BUILTIN;
use facecast_receiver::render::showcase::{Look, source, state};
use facecast_receiver::render::{Headless, load_avatar, render_frame_s};

fn main() -> anyhow::Result<()> {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "docs/images".into()));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    for name in BUILTIN {
        let loaded = load_avatar(name)?;
        let mut anim = Animator::new(loaded.avatar.clone(), &source(&loaded.head));
        let mut headless = Headless::new(loaded.mesh.clone(), loaded.framing, 480, 540)?;
        for look in Look::ALL {
            let t0 = Instant::now();
            let img = headless.render(anim.animate(&state(&loaded.head, look)).posed)?;
            let path = dir.join(format!("avatar_{name}_{}.png", look.name()));
            img.write_png(&path)?;
            println!("{} ({:.1} ms)", path.display(), t0.elapsed().as_secs_f64() * 1e3);
        }
        if name == BUILTIN[0] {
            println!("adapter: {}", headless.gpu().describe());
        }
    }
    for samples in [1, 4] {
        let s = render_frame_s(640, 480, 60, Some(samples))?;
        println!(
            "render_frame_s (640x480, {samples}x MSAA, draw + read-back): {:.2} ms",
            s * 1e3
        );
    }
    Ok(())
}
