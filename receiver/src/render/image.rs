//! Rendered pictures: an RGBA image, PNG in and out, a colour Y4M writer, and the
//! image comparison the golden tests use.

use std::io::Write;
use std::path::Path;

use facecast_protocol::y4m::{Chroma, Y4mHeader};

use super::RenderError;

/// An 8-bit sRGB RGBA picture, rows top to bottom.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RgbaImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width × height × 4` bytes.
    pub data: Vec<u8>,
}

impl RgbaImage {
    /// The pixel at `(x, y)`, if inside.
    pub fn get(&self, x: u32, y: u32) -> Option<[u8; 4]> {
        (x < self.width && y < self.height).then(|| {
            let i = ((y * self.width + x) * 4) as usize;
            [self.data[i], self.data[i + 1], self.data[i + 2], self.data[i + 3]]
        })
    }

    /// Write as an 8-bit RGBA PNG.
    ///
    /// # Errors
    /// [`RenderError::Io`] when the file cannot be written.
    pub fn write_png(&self, path: &Path) -> Result<(), RenderError> {
        let io = |e: std::io::Error| RenderError::Io(format!("{}: {e}", path.display()));
        let file = std::fs::File::create(path).map_err(io)?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), self.width, self.height);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let png_err = |e: png::EncodingError| RenderError::Io(format!("{}: {e}", path.display()));
        let mut w = enc.write_header().map_err(png_err)?;
        w.write_image_data(&self.data).map_err(png_err)?;
        w.finish().map_err(png_err)?;
        Ok(())
    }

    /// Read an 8-bit RGB or RGBA PNG.
    ///
    /// # Errors
    /// [`RenderError::Io`] when the file cannot be read or is another kind of PNG.
    pub fn read_png(path: &Path) -> Result<RgbaImage, RenderError> {
        let err = |e: String| RenderError::Io(format!("{}: {e}", path.display()));
        let file = std::fs::File::open(path).map_err(|e| err(e.to_string()))?;
        let mut dec = png::Decoder::new(std::io::BufReader::new(file))
            .read_info()
            .map_err(|e| err(e.to_string()))?;
        let mut buf = vec![0; dec.output_buffer_size().ok_or_else(|| err("too large".into()))?];
        let info = dec.next_frame(&mut buf).map_err(|e| err(e.to_string()))?;
        if info.bit_depth != png::BitDepth::Eight {
            return Err(err(format!("{:?} bits per sample; 8 expected", info.bit_depth)));
        }
        let px = (info.width * info.height) as usize;
        let data = match info.color_type {
            png::ColorType::Rgba => buf[..px * 4].to_vec(),
            png::ColorType::Rgb => buf[..px * 3]
                .chunks(3)
                .flat_map(|c| [c[0], c[1], c[2], 255])
                .collect(),
            other => return Err(err(format!("{other:?} PNG; RGB or RGBA expected"))),
        };
        Ok(RgbaImage {
            width: info.width,
            height: info.height,
            data,
        })
    }

    /// BT.601 full-range luma of each pixel (JFIF), rows top to bottom.
    pub fn luma(&self) -> Vec<u8> {
        self.data
            .chunks(4)
            .map(|p| (0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32).round() as u8)
            .collect()
    }
}

/// How far two pictures are apart.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Difference {
    /// The largest channel difference of any pixel, 0–255.
    pub max: u8,
    /// Mean absolute channel difference over all pixels and RGB channels.
    pub mean: f64,
    /// The fraction of pixels whose largest channel difference exceeds the tolerance.
    pub fraction_off: f64,
}

/// Compare two pictures of the same size: a per-pixel tolerance plus the fraction of
/// pixels beyond it (edges rasterised one pixel apart by two GPUs stay within a small
/// fraction; a wrong expression or colour does not). Also returns the difference
/// picture: each pixel's largest channel difference, amplified 4×, as grey, and red
/// where beyond the tolerance. `None` when the sizes differ.
pub fn compare(actual: &RgbaImage, expected: &RgbaImage, tolerance: u8) -> Option<(Difference, RgbaImage)> {
    if actual.width != expected.width || actual.height != expected.height {
        return None;
    }
    let mut max = 0u8;
    let mut sum = 0u64;
    let mut off = 0usize;
    let mut pic = Vec::with_capacity(actual.data.len());
    for (a, e) in actual.data.chunks(4).zip(expected.data.chunks(4)) {
        let d = (0..3).map(|c| a[c].abs_diff(e[c])).collect::<Vec<_>>();
        let m = d.iter().copied().max().unwrap_or(0);
        sum += d.iter().map(|&v| v as u64).sum::<u64>();
        max = max.max(m);
        if m > tolerance {
            off += 1;
            pic.extend_from_slice(&[255, 0, 0, 255]);
        } else {
            let g = m.saturating_mul(4);
            pic.extend_from_slice(&[g, g, g, 255]);
        }
    }
    let px = (actual.width as usize * actual.height as usize).max(1);
    Some((
        Difference {
            max,
            mean: sum as f64 / (3 * px) as f64,
            fraction_off: off as f64 / px as f64,
        },
        RgbaImage {
            width: actual.width,
            height: actual.height,
            data: pic,
        },
    ))
}

/// Writes colour pictures as Y4M 4:2:0 (`C420jpeg`: BT.601 full-range, chroma averaged
/// over 2×2 pixels), the form every video tool plays. The header line is
/// [`facecast_protocol::y4m::Y4mHeader`]'s.
#[derive(Debug)]
pub struct ColorY4mWriter<W> {
    inner: W,
    header: Y4mHeader,
    planes: Vec<u8>,
}

impl<W: Write> ColorY4mWriter<W> {
    /// Write the header of a `width × height` stream at `fps_num / fps_den` frames a
    /// second.
    ///
    /// # Errors
    /// [`RenderError::Size`] for an empty frame, [`RenderError::Io`] when writing
    /// fails.
    pub fn new(
        mut inner: W,
        width: u32,
        height: u32,
        fps_num: u32,
        fps_den: u32,
    ) -> Result<Self, RenderError> {
        if width == 0 || height == 0 || fps_num == 0 || fps_den == 0 {
            return Err(RenderError::Size { width, height });
        }
        let header = Y4mHeader {
            width: width as usize,
            height: height as usize,
            fps_num,
            fps_den,
            chroma: Chroma::C420,
        };
        inner
            .write_all(header.to_line().as_bytes())
            .map_err(|e| RenderError::Io(e.to_string()))?;
        Ok(ColorY4mWriter {
            inner,
            header,
            planes: Vec::new(),
        })
    }

    /// Append one picture.
    ///
    /// # Errors
    /// [`RenderError::Size`] when the picture is not the stream's size,
    /// [`RenderError::Io`] when writing fails.
    pub fn write(&mut self, img: &RgbaImage) -> Result<(), RenderError> {
        let (w, h) = (self.header.width, self.header.height);
        if img.width as usize != w || img.height as usize != h || img.data.len() != w * h * 4 {
            return Err(RenderError::Size {
                width: img.width,
                height: img.height,
            });
        }
        let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
        self.planes.clear();
        self.planes.extend(img.luma());
        let px = |x: usize, y: usize| {
            let i = (y.min(h - 1) * w + x.min(w - 1)) * 4;
            [img.data[i] as f32, img.data[i + 1] as f32, img.data[i + 2] as f32]
        };
        let mut cb = Vec::with_capacity(cw * ch);
        let mut cr = Vec::with_capacity(cw * ch);
        for cy in 0..ch {
            for cx in 0..cw {
                let mut s = [0.0f32; 3];
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let p = px(2 * cx + dx, 2 * cy + dy);
                    for k in 0..3 {
                        s[k] += p[k] / 4.0;
                    }
                }
                let [r, g, b] = s;
                cb.push(
                    (128.0 - 0.168736 * r - 0.331264 * g + 0.5 * b)
                        .round()
                        .clamp(0.0, 255.0) as u8,
                );
                cr.push(
                    (128.0 + 0.5 * r - 0.418688 * g - 0.081312 * b)
                        .round()
                        .clamp(0.0, 255.0) as u8,
                );
            }
        }
        let io = |e: std::io::Error| RenderError::Io(e.to_string());
        self.inner.write_all(b"FRAME\n").map_err(io)?;
        self.inner.write_all(&self.planes).map_err(io)?;
        self.inner.write_all(&cb).map_err(io)?;
        self.inner.write_all(&cr).map_err(io)?;
        Ok(())
    }

    /// Flush what is written so far, so the file is a valid stream at any time.
    ///
    /// # Errors
    /// [`RenderError::Io`] when flushing fails.
    pub fn flush(&mut self) -> Result<(), RenderError> {
        self.inner.flush().map_err(|e| RenderError::Io(e.to_string()))
    }

    /// Flush and hand back the writer.
    ///
    /// # Errors
    /// [`RenderError::Io`] when flushing fails.
    pub fn finish(mut self) -> Result<W, RenderError> {
        self.flush()?;
        Ok(self.inner)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use facecast_protocol::y4m::Y4mReader;

    fn img(w: u32, h: u32, rgba: [u8; 4]) -> RgbaImage {
        RgbaImage {
            width: w,
            height: h,
            data: rgba.repeat((w * h) as usize),
        }
    }

    #[test]
    fn compare_counts_pixels_beyond_the_tolerance() {
        let a = img(4, 2, [100, 100, 100, 255]);
        let mut b = a.clone();
        b.data[0] = 110; // within 12
        b.data[4] = 140; // beyond
        let (d, pic) = compare(&a, &b, 12).unwrap();
        assert_eq!(d.max, 40);
        assert!((d.fraction_off - 1.0 / 8.0).abs() < 1e-12);
        assert_eq!(pic.get(1, 0), Some([255, 0, 0, 255]));
        assert_eq!(pic.get(0, 0), Some([40, 40, 40, 255]));
        assert!(compare(&a, &img(2, 2, [0; 4]), 1).is_none());
    }

    #[test]
    fn png_round_trip() {
        let dir = std::env::temp_dir().join(format!("facecast-png-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut a = img(3, 2, [10, 20, 30, 255]);
        a.data[5] = 200;
        let p = dir.join("a.png");
        a.write_png(&p).unwrap();
        assert_eq!(RgbaImage::read_png(&p).unwrap(), a);
        assert!(RgbaImage::read_png(&dir.join("missing.png")).is_err());
    }

    #[test]
    fn y4m_frames_read_back_with_the_protocol_reader() {
        let mut w = ColorY4mWriter::new(Vec::new(), 5, 3, 30, 1).unwrap();
        let grey = img(5, 3, [128, 128, 128, 255]);
        let red = img(5, 3, [255, 0, 0, 255]);
        w.write(&grey).unwrap();
        w.write(&red).unwrap();
        assert!(w.write(&img(4, 3, [0; 4])).is_err());
        let bytes = w.finish().unwrap();
        // 5×3 luma + 2 × 3×2 chroma per frame.
        let header = "YUV4MPEG2 W5 H3 F30:1 It A1:1 C420jpeg\n".len();
        assert_eq!(bytes.len(), header + 2 * (6 + 15 + 12));
        // Red's Cr is high, its Cb low.
        let f2 = header + 6 + 15 + 12 + 6 + 15;
        assert!(bytes[f2] < 100 && bytes[f2 + 6] > 200);
        let mut r = Y4mReader::new(&bytes[..]).unwrap();
        assert_eq!(r.next_frame().unwrap().unwrap().data, vec![128; 15]);
        assert_eq!(r.next_frame().unwrap().unwrap().data, vec![76; 15]);
        assert!(r.next_frame().unwrap().is_none());
    }
}
