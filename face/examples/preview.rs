//! Render a quick orthographic preview of a head to PNG (front and side views, Lambert
//! shading times material albedo), to check by eye that it looks like a head.
//!
//! `cargo run --release -p facecast-face --example preview -- male /tmp/male.png [jaw smile blink ...]`
//!
//! Expressions: jaw smile stretch pucker raise frown blink halfblink wink right up.
//! Environment: `VIEW=1` renders back and top views instead, `ZOOM=1` doubles the scale.

use std::io::Write;

use facecast_face::{Expression, Head, Material, vertex_normals};
use glam::{Mat3, Vec3};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).map(String::as_str).unwrap_or("male");
    let out = args.get(2).map(String::as_str).unwrap_or("/tmp/head.png");
    let head = match which {
        "male" => Head::male(),
        "female" => Head::female(),
        s => Head::random(
            s.parse()
                .map_err(|_| anyhow::anyhow!("subject is male, female or a seed"))?,
        ),
    };
    let mut e = Expression::default();
    for a in args.iter().skip(3) {
        match a.as_str() {
            "jaw" => e.jaw_open = 1.0,
            "smile" => e.smile = 1.0,
            "stretch" => e.lip_stretch = 1.0,
            "pucker" => e.pucker = 1.0,
            "raise" => e.brow_raise = 1.0,
            "frown" => e.brow_frown = 1.0,
            "blink" => e.blink = [1.0, 1.0],
            "halfblink" => e.blink = [0.5, 0.5],
            "wink" => e.blink = [0.0, 1.0],
            "right" => e.gaze_deg = [[25.0, 0.0]; 2],
            "up" => e.gaze_deg = [[0.0, 20.0]; 2],
            other => anyhow::bail!("unknown expression {other}"),
        }
    }
    let pos = head.deformed(&e);
    let normals = vertex_normals(&pos, head.triangles());
    let (w, h) = (1200usize, 600usize);
    let mut img = vec![30u8; w * h];
    let back = std::env::var("VIEW").is_ok();
    let views = if back {
        [
            Mat3::from_rotation_y(-150f32.to_radians()),
            Mat3::from_rotation_x(50f32.to_radians()),
        ]
    } else {
        [Mat3::IDENTITY, Mat3::from_rotation_y(-60f32.to_radians())]
    };
    for (k, r) in views.iter().enumerate() {
        let mut depth = vec![f32::INFINITY; w / 2 * h];
        let zoom = std::env::var("ZOOM").is_ok();
        let scale = if zoom { 4.0 } else { 2.0 };
        let cx = (w / 4) as f32;
        let cy = if zoom { 200.0 } else { 260.0 };
        let proj = |p: Vec3| {
            let q = *r * p;
            Vec3::new(cx + q.x * scale, cy + q.y * scale, q.z)
        };
        for (t, tri) in head.triangles().iter().enumerate() {
            let [a, b, c] = tri.map(|i| proj(pos[i as usize]));
            let n = (*r * (normals[tri[0] as usize] + normals[tri[1] as usize] + normals[tri[2] as usize]))
                .normalize_or_zero();
            let area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
            if area.abs() < 1e-9 {
                continue;
            }
            let m = head.triangle_materials()[t];
            let albedo = match m {
                Material::Pupil => 0.02,
                _ => head.reflectance().of(m),
            };
            let shade = (albedo * (0.15 + 0.85 * (-n.z).max(0.0))).min(1.0);
            let (x0, x1) = (
                a.x.min(b.x).min(c.x).floor().max(0.0) as usize,
                a.x.max(b.x).max(c.x).ceil().min((w / 2 - 1) as f32) as usize,
            );
            let (y0, y1) = (
                a.y.min(b.y).min(c.y).floor().max(0.0) as usize,
                a.y.max(b.y).max(c.y).ceil().min((h - 1) as f32) as usize,
            );
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
                    let w0 = ((b.x - px) * (c.y - py) - (b.y - py) * (c.x - px)) / area;
                    let w1 = ((c.x - px) * (a.y - py) - (c.y - py) * (a.x - px)) / area;
                    let w2 = 1.0 - w0 - w1;
                    if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                        continue;
                    }
                    let z = w0 * a.z + w1 * b.z + w2 * c.z;
                    let di = y * (w / 2) + x;
                    if z < depth[di] {
                        depth[di] = z;
                        img[y * w + k * (w / 2) + x] = (shade * 255.0) as u8;
                    }
                }
            }
        }
    }
    write_png(out, w, h, &img)?;
    println!(
        "wrote {out} ({} vertices, {} triangles)",
        head.vertex_count(),
        head.triangles().len()
    );
    Ok(())
}

/// A minimal grey PNG writer (stored deflate blocks), to avoid a dependency.
fn write_png(path: &str, w: usize, h: usize, px: &[u8]) -> anyhow::Result<()> {
    fn crc(data: &[u8]) -> u32 {
        let mut c = 0xFFFF_FFFFu32;
        for &b in data {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }
    let mut raw = Vec::with_capacity((w + 1) * h);
    for row in px.chunks(w) {
        raw.push(0);
        raw.extend_from_slice(row);
    }
    let mut z = vec![0x78, 0x01];
    let chunks: Vec<&[u8]> = raw.chunks(65535).collect();
    for (i, c) in chunks.iter().enumerate() {
        z.push(u8::from(i == chunks.len() - 1));
        z.extend_from_slice(&(c.len() as u16).to_le_bytes());
        z.extend_from_slice(&(!(c.len() as u16)).to_le_bytes());
        z.extend_from_slice(c);
    }
    let (mut s1, mut s2) = (1u32, 0u32);
    for &b in &raw {
        s1 = (s1 + b as u32) % 65521;
        s2 = (s2 + s1) % 65521;
    }
    z.extend_from_slice(&((s2 << 16) | s1).to_be_bytes());
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    f.write_all(b"\x89PNG\r\n\x1a\n")?;
    let mut chunk = |ty: &[u8], data: &[u8]| -> std::io::Result<()> {
        f.write_all(&(data.len() as u32).to_be_bytes())?;
        let mut td = ty.to_vec();
        td.extend_from_slice(data);
        f.write_all(&td)?;
        f.write_all(&crc(&td).to_be_bytes())
    };
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&(w as u32).to_be_bytes());
    ihdr.extend_from_slice(&(h as u32).to_be_bytes());
    ihdr.extend_from_slice(&[8, 0, 0, 0, 0]);
    chunk(b"IHDR", &ihdr)?;
    chunk(b"IDAT", &z)?;
    chunk(b"IEND", &[])?;
    Ok(())
}
