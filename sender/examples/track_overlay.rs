//! Tracking overlays like the paper's Figure 3: the 22 points (diamonds; hollow when
//! inferred), the head orientation arrow on the nose and the gaze arrows at the pupils,
//! drawn over simulated frames, in colour, into `docs/images/track_*.png`.
//!
//! `cargo run --release -p facecast-sender --example track_overlay`

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use facecast_protocol::pose::rotation;
use facecast_protocol::{FrameParams, Pose};
use facecast_sender::source::Source;
use facecast_sender::source::sim::SimSource;
use facecast_track::{Tracker, TrackerConfig};
use glam::{Vec2, Vec3};

/// Scripts and the second at which to draw them.
const SHOTS: &[(&str, f64)] = &[
    ("default", 3.0),
    ("expressions", 4.2),
    ("head_motion", 2.5),
    ("gaze", 3.0),
    ("glasses", 4.0),
];

struct Rgb {
    w: usize,
    h: usize,
    px: Vec<[u8; 3]>,
}

impl Rgb {
    fn put(&mut self, x: i32, y: i32, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            self.px[y as usize * self.w + x as usize] = c;
        }
    }
    fn line(&mut self, a: Vec2, b: Vec2, c: [u8; 3]) {
        let n = (b - a).length().ceil().max(1.0) as i32;
        for k in 0..=n {
            let p = a + (b - a) * (k as f32 / n as f32);
            self.put(p.x.round() as i32, p.y.round() as i32, c);
        }
    }
    fn arrow(&mut self, a: Vec2, b: Vec2, c: [u8; 3]) {
        self.line(a, b, c);
        let d = (b - a).normalize_or_zero() * 6.0;
        self.line(b, b - d + d.perp() * 0.6, c);
        self.line(b, b - d - d.perp() * 0.6, c);
    }
    fn diamond(&mut self, p: Vec2, r: i32, c: [u8; 3], filled: bool) {
        for dy in -r..=r {
            for dx in -r..=r {
                let m = dx.abs() + dy.abs();
                if m == r || (filled && m < r) {
                    self.put(p.x.round() as i32 + dx, p.y.round() as i32 + dy, c);
                }
            }
        }
    }
}

fn draw(frame: &facecast_protocol::GrayFrame, p: &FrameParams) -> Rgb {
    let mut img = Rgb {
        w: frame.width,
        h: frame.height,
        px: frame.data.iter().map(|&v| [v, v, v]).collect(),
    };
    if !p.face {
        return img;
    }
    let pt = |i: usize| Vec2::from(p.points[i]);
    let ipd = pt(10).distance(pt(11)).max(10.0);
    // Head orientation: the face normal (toward the camera, −z) from the nose.
    let r = rotation(p.pose);
    let normal = r * Vec3::new(0.0, 0.0, -1.0);
    let nose = (pt(12) + pt(13)) / 2.0;
    img.arrow(nose, nose + normal.truncate() * ipd * 0.8, [255, 60, 60]);
    for e in 0..2 {
        let g = p.gaze_deg[e];
        let dir =
            r * rotation(Pose {
                roll_deg: 0.0,
                pitch_deg: g[1],
                yaw_deg: g[0],
            }) * Vec3::new(0.0, 0.0, -1.0);
        img.arrow(
            pt(10 + e),
            pt(10 + e) + dir.truncate() * ipd * 0.5,
            [60, 220, 255],
        );
    }
    for i in 0..22 {
        img.diamond(pt(i), 3, [255, 230, 0], p.valid[i]);
    }
    img
}

fn write_png(path: &Path, img: &Rgb) -> Result<(), Box<dyn std::error::Error>> {
    let file = BufWriter::new(File::create(path)?);
    let mut enc = png::Encoder::new(file, img.w as u32, img.h as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header()?;
    w.write_image_data(&img.px.concat())?;
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    for &(name, at) in SHOTS {
        let script = root.join(format!("sim/scripts/{name}.toml"));
        let mut src = SimSource::open(Some(&script), None)?;
        let mut tracker = Tracker::new(TrackerConfig::default());
        let last = (at * src.fps()).round() as u64;
        let mut n = 0;
        while let Some(frame) = src.next_frame()? {
            let out = tracker.track(&frame)?;
            if n == last {
                let path = root.join(format!("docs/images/track_{name}.png"));
                write_png(&path, &draw(&frame, &out.params))?;
                eprintln!("wrote {}", path.display());
                break;
            }
            n += 1;
        }
    }
    Ok(())
}
