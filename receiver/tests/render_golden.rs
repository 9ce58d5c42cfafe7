//! Offscreen renders of both built-in avatars (neutral, mouth open, eyes shut, head
//! turned) against golden PNGs in `tests/data/` (STYLE.md 13). They run on whatever
//! adapter wgpu finds, Mesa's llvmpipe where there is no GPU, and never skip.
//!
//! The tolerance is one a software rasteriser and a real GPU both meet: a pixel is
//! "off" when a channel differs by more than [`TOLERANCE`], and at most
//! [`MAX_FRACTION_OFF`] of the pixels may be off (anti-aliased edges one pixel apart).
//! `REGENERATE=1 cargo test --release -p facecast-receiver --test render_golden`
//! rewrites the goldens; on a failure the actual picture and a difference picture
//! (red: off) are written beside the test's temporary directory and named in the
//! message.

use std::path::PathBuf;

use facecast_receiver::Animator;
use facecast_receiver::render::showcase::{Look, source, state};
use facecast_receiver::render::{Headless, RgbaImage, compare, load_avatar};

const TOLERANCE: u8 = 24;
const MAX_FRACTION_OFF: f64 = 0.003;
const SIZE: (u32, u32) = (240, 270);
const LOOKS: [Look; 4] = [Look::Neutral, Look::MouthOpen, Look::EyesShut, Look::Turned30];

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn renders(avatar: &str) -> Vec<(Look, RgbaImage)> {
    let loaded = load_avatar(avatar).unwrap();
    let mut anim = Animator::new(loaded.avatar.clone(), &source(&loaded.head));
    let mut headless = Headless::new(loaded.mesh.clone(), loaded.framing, SIZE.0, SIZE.1)
        .expect("a graphics adapter (Mesa llvmpipe where there is no GPU)");
    LOOKS
        .iter()
        .map(|&l| {
            (
                l,
                headless
                    .render(anim.animate(&state(&loaded.head, l)).posed)
                    .unwrap(),
            )
        })
        .collect()
}

fn check(avatar: &str) {
    let regenerate = std::env::var_os("REGENERATE").is_some_and(|v| v == "1");
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let mut failures = Vec::new();
    let all = renders(avatar);
    for (look, img) in &all {
        let name = format!("render_{avatar}_{}.png", look.name());
        let golden = data(&name);
        if regenerate {
            img.write_png(&golden).unwrap();
            continue;
        }
        let expected = RgbaImage::read_png(&golden)
            .unwrap_or_else(|e| panic!("{e}; run with REGENERATE=1 to create the goldens"));
        let (d, pic) = compare(img, &expected, TOLERANCE).expect("golden of the same size");
        if d.fraction_off > MAX_FRACTION_OFF {
            let actual = out.join(format!("{avatar}_{}-actual.png", look.name()));
            let diff = out.join(format!("{avatar}_{}-difference.png", look.name()));
            img.write_png(&actual).unwrap();
            pic.write_png(&diff).unwrap();
            failures.push(format!(
                "{name}: {:.2} % of pixels off by more than {TOLERANCE} (max {}, mean {:.2}); see {} and {}",
                d.fraction_off * 100.0,
                d.max,
                d.mean,
                actual.display(),
                diff.display()
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // The metric tells the looks apart: every look is off the neutral render by far
    // more than the tolerance allows, so a render stuck at neutral would fail.
    let neutral = &all[0].1;
    for (look, img) in &all[1..] {
        let (d, _) = compare(img, neutral, TOLERANCE).unwrap();
        println!(
            "{avatar} {look:?} vs neutral: {:.2} % of pixels off",
            d.fraction_off * 100.0
        );
        assert!(
            d.fraction_off > 2.0 * MAX_FRACTION_OFF,
            "{avatar} {look:?} is hardly different from neutral: {:.3} %",
            d.fraction_off * 100.0
        );
    }
}

#[test]
fn male_renders_match_the_goldens() {
    check("male");
}

#[test]
fn female_renders_match_the_goldens() {
    check("female");
}

#[test]
fn the_avatar_is_drawn_over_a_plain_background() {
    let all = renders("female");
    let img = &all[0].1;
    let corner = img.get(0, 0).unwrap();
    // The corners are the background, the middle is skin: warmer (more red than blue).
    for (x, y) in [(SIZE.0 - 1, 0), (0, SIZE.1 - 1), (SIZE.0 - 1, SIZE.1 - 1)] {
        assert_eq!(img.get(x, y).unwrap(), corner);
    }
    let cheek = img.get(SIZE.0 / 2 - 25, SIZE.1 / 2).unwrap();
    assert!(
        cheek[0] as i32 > cheek[2] as i32 + 30,
        "skin {cheek:?} vs background {corner:?}"
    );
    assert!(corner[2] > corner[0], "a cool background {corner:?}");
    // The pupils are the darkest part of the face: some near-black pixels near the eyes.
    let dark = (SIZE.1 / 3..SIZE.1 / 2)
        .flat_map(|y| (0..SIZE.0).map(move |x| (x, y)))
        .filter(|&(x, y)| img.get(x, y).unwrap()[..3].iter().all(|&c| c < 40))
        .count();
    assert!(dark >= 4, "{dark} pupil pixels");
    // Shut eyes hide them.
    let shut = &all[2].1;
    let dark_shut = (SIZE.1 / 3..SIZE.1 / 2)
        .flat_map(|y| (0..SIZE.0).map(move |x| (x, y)))
        .filter(|&(x, y)| shut.get(x, y).unwrap()[..3].iter().all(|&c| c < 40))
        .count();
    assert!(
        dark_shut < dark / 2,
        "{dark_shut} dark pixels with the eyes shut, {dark} open"
    );
}
