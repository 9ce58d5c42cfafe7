//! The few drawing primitives the project's own plots need (`facecast sweep`,
//! `facecast soak`): a canvas over the sender's [`RgbImage`] with lines, dots and a
//! 3×5 bitmap font, written as PNG. No plotting crate: the plots are two panels of
//! lines each.

use std::path::Path;

use anyhow::Context;
use facecast_sender::overlay::RgbImage;

/// A 3×5 bitmap font for the plot's labels: each glyph is five rows of three bits.
fn glyph(c: char) -> [u8; 5] {
    match c.to_ascii_uppercase() {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 2, 2],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        '%' => [5, 1, 2, 4, 5],
        '-' => [0, 0, 7, 0, 0],
        '/' => [1, 1, 2, 4, 4],
        '(' => [1, 2, 2, 2, 1],
        ')' => [4, 2, 2, 2, 4],
        'A' => [2, 5, 7, 5, 5],
        'B' => [6, 5, 6, 5, 6],
        'C' => [7, 4, 4, 4, 7],
        'D' => [6, 5, 5, 5, 6],
        'E' => [7, 4, 6, 4, 7],
        'F' => [7, 4, 6, 4, 4],
        'I' => [7, 2, 2, 2, 7],
        'K' => [5, 5, 6, 5, 5],
        'M' => [5, 7, 7, 5, 5],
        'N' => [6, 5, 5, 5, 5],
        'O' => [7, 5, 5, 5, 7],
        'P' => [7, 5, 7, 4, 4],
        'R' => [6, 5, 6, 5, 5],
        'S' => [7, 4, 7, 1, 7],
        'T' => [7, 2, 2, 2, 2],
        'U' => [5, 5, 5, 5, 7],
        'W' => [5, 5, 7, 7, 5],
        'Y' => [5, 5, 2, 2, 2],
        _ => [0; 5],
    }
}

/// A small canvas over [`RgbImage`]: pixels, lines, dots, text.
pub struct Canvas(RgbImage);

impl Canvas {
    /// A `w × h` canvas filled with `bg`.
    pub fn new(w: usize, h: usize, bg: [u8; 3]) -> Canvas {
        Canvas(RgbImage::new(w, h, bg))
    }

    /// One pixel; outside the canvas nothing.
    pub fn set(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.0.width && (y as usize) < self.0.height {
            let w = self.0.width;
            self.0.pixels[y as usize * w + x as usize] = c;
        }
    }

    /// A line by Bresenham's algorithm, `thick` pixels wide.
    pub fn line(&mut self, (x0, y0): (i64, i64), (x1, y1): (i64, i64), c: [u8; 3], thick: i64) {
        let (dx, dy) = ((x1 - x0).abs(), -(y1 - y0).abs());
        let (sx, sy) = (if x0 < x1 { 1 } else { -1 }, if y0 < y1 { 1 } else { -1 });
        let (mut x, mut y, mut err) = (x0, y0, dx + dy);
        loop {
            for t in 0..thick {
                self.set(x, y + t, c);
            }
            if x == x1 && y == y1 {
                break;
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }

    /// Lines through `pts` in order.
    pub fn polyline(&mut self, pts: &[(i64, i64)], c: [u8; 3], thick: i64) {
        for w in pts.windows(2) {
            self.line(w[0], w[1], c, thick);
        }
    }

    /// A dot of radius `r`, filled or a ring.
    pub fn dot(&mut self, cx: i64, cy: i64, r: i64, c: [u8; 3], filled: bool) {
        for y in -r..=r {
            for x in -r..=r {
                let d = x * x + y * y;
                if d <= r * r && (filled || d >= (r - 1) * (r - 1)) {
                    self.set(cx + x, cy + y, c);
                }
            }
        }
    }

    /// Text at `(x, y)` (top left), glyphs scaled by `s` (4·`s` pixels a character).
    pub fn text(&mut self, x: i64, y: i64, s: i64, text: &str, c: [u8; 3]) {
        for (k, ch) in text.chars().enumerate() {
            let g = glyph(ch);
            for (row, bits) in g.iter().enumerate() {
                for col in 0..3 {
                    if bits & (4 >> col) != 0 {
                        for dy in 0..s {
                            for dx in 0..s {
                                self.set(x + (k as i64 * 4 + col) * s + dx, y + row as i64 * s + dy, c);
                            }
                        }
                    }
                }
            }
        }
    }

    /// Write as PNG.
    ///
    /// # Errors
    /// The file cannot be created or written.
    pub fn write_png(&self, path: &Path) -> anyhow::Result<()> {
        let file = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
        self.0
            .write_png(std::io::BufWriter::new(file))
            .with_context(|| format!("writing {}", path.display()))
    }
}

/// The smallest of 1, 2, 5 × 10ᵏ at least `v`: the top of a plot's axis.
pub fn nice_ceiling(v: f64) -> f64 {
    let p = 10f64.powf(v.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|&c| c >= v)
        .unwrap_or(10.0 * p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_ceilings() {
        assert_eq!(nice_ceiling(3.0), 5.0);
        assert_eq!(nice_ceiling(87.0), 100.0);
        assert_eq!(nice_ceiling(2.2), 5.0);
        assert_eq!(nice_ceiling(130.0), 200.0);
        assert_eq!(nice_ceiling(1.0), 1.0);
    }

    #[test]
    fn lines_and_text_land_on_the_canvas_and_nothing_outside_panics() {
        let mut c = Canvas::new(20, 10, [255; 3]);
        c.line((-5, 2), (30, 2), [0; 3], 1);
        c.text(0, 0, 1, "1", [9; 3]);
        c.dot(100, 100, 3, [1; 3], true);
        assert_eq!(c.0.pixels[2 * 20 + 10], [0; 3]);
        // '1' is [2, 6, 2, 2, 7]: the middle column of the top row.
        assert_eq!(c.0.pixels[1], [9; 3]);
    }
}
