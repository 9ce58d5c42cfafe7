//! Writes the pictures of `docs/images/`: the two fields of a frame, their difference,
//! and one frame of every shipped script.
//!
//! `cargo run --release -p facecast-sim --example pictures -- docs/images`

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use facecast_sim::script::Script;
use facecast_sim::simulator::Simulator;

/// The moment shown of each script, seconds: where it does what it is for.
const MOMENTS: &[(&str, f64)] = &[
    ("default", 14.5),
    ("neutral", 2.0),
    ("expressions", 4.2),
    ("head_motion", 2.5),
    ("gaze", 2.2),
    ("glasses", 4.0),
    ("occlusion", 3.2),
    ("leave_frame", 1.9),
    ("fast_motion", 1.65),
    ("noise_low_light", 5.0),
];

fn write_png(
    path: &Path,
    width: usize,
    height: usize,
    data: &[u8],
) -> Result<(), Box<dyn std::error::Error>> {
    let file = BufWriter::new(File::create(path)?);
    let mut enc = png::Encoder::new(file, width as u32, height as u32);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header()?;
    w.write_image_data(data)?;
    Ok(())
}

/// One field, each row shown twice so the picture keeps the frame's proportions.
fn field(data: &[u8], width: usize, height: usize, parity: usize) -> Vec<u8> {
    let mut out = Vec::with_capacity(width * height);
    for y in 0..height {
        let src = 2 * (y / 2) + parity;
        let src = src.min(height - 1);
        out.extend_from_slice(&data[src * width..(src + 1) * width]);
    }
    out
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "docs/images".into()));
    std::fs::create_dir_all(&dir)?;
    let scripts = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts");

    // The two fields of a neutral frame and their difference.
    let neutral = Script::parse(&std::fs::read_to_string(scripts.join("neutral.toml"))?)?;
    let mut sim = Simulator::new(neutral)?;
    let f = sim.render(30).frame;
    let (w, h) = (f.width, f.height);
    let even = field(&f.data, w, h, 0);
    let odd = field(&f.data, w, h, 1);
    write_png(&dir.join("field_even_bright_pupil.png"), w, h, &even)?;
    write_png(&dir.join("field_odd_dark_pupil.png"), w, h, &odd)?;
    let diff: Vec<u8> = even
        .iter()
        .zip(&odd)
        .map(|(&a, &b)| (a as i16 - b as i16).clamp(0, 255) as u8)
        .collect();
    write_png(&dir.join("field_difference.png"), w, h, &diff)?;
    write_png(&dir.join("frame_interlaced.png"), w, h, &f.data)?;
    println!("wrote the fields of neutral.toml frame 30");

    let mut names: Vec<PathBuf> = std::fs::read_dir(&scripts)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    names.sort();
    for path in names {
        let script = Script::parse(&std::fs::read_to_string(&path)?)?;
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let t = MOMENTS
            .iter()
            .find(|(n, _)| *n == stem)
            .map(|m| m.1)
            .unwrap_or(script.duration_s * 0.5);
        let n = (t * script.fps).floor() as u64;
        let mut sim = Simulator::new(script)?;
        let f = sim.render(n).frame;
        write_png(
            &dir.join(format!("script_{stem}.png")),
            f.width,
            f.height,
            &f.data,
        )?;
        println!("wrote {stem} frame {n}");
    }
    Ok(())
}
