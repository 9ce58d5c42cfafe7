//! Splitting an interlaced frame into its two fields, the bright-minus-dark difference
//! (paper section 2.1) and the dark field's image pyramid that the Gabor jets read.
//!
//! Even rows are the field lit by the on-axis ring (bright pupils, captured first), odd
//! rows the off-axis field (dark pupils, an ordinary grey image at the frame's instant).
//! Because the two fields are nearly the same picture, their difference keeps little
//! but the pupils' retro-reflection.

use facecast_protocol::GrayFrame;

use crate::error::TrackError;

/// The two fields of one frame and their difference, `width × height/2` each.
///
/// Field row `r` holds frame row `2r` (bright) and `2r + 1` (dark). Buffers are reused
/// from frame to frame.
#[derive(Clone, Debug, Default)]
pub struct Fields {
    /// Width in pixels.
    pub width: usize,
    /// Rows per field (half the frame height).
    pub rows: usize,
    /// The even (bright-pupil) field.
    pub bright: Vec<u8>,
    /// The odd (dark-pupil) field.
    pub dark: Vec<u8>,
    /// `max(bright − dark, 0)` per pixel, the dark field taken at the bright row.
    pub diff: Vec<u8>,
}

/// Overall statistics of a frame, for rejecting frames that carry no image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FieldStats {
    /// Mean grey level of the dark field.
    pub dark_mean: f32,
    /// Standard deviation of the dark field.
    pub dark_std: f32,
    /// Mean of the difference image.
    pub diff_mean: f32,
    /// Standard deviation of the difference image.
    pub diff_std: f32,
}

impl Fields {
    /// Split `frame` into its fields and compute their difference, reusing the buffers.
    ///
    /// # Errors
    /// [`TrackError::FrameSize`] when the frame has an odd height, fewer than 8 rows or
    /// columns, or a buffer that does not match its size.
    pub fn split(&mut self, frame: &GrayFrame) -> Result<(), TrackError> {
        let (w, h) = (frame.width, frame.height);
        if h % 2 != 0 || w < 8 || h < 8 || frame.data.len() != w * h {
            return Err(TrackError::FrameSize {
                width: w,
                height: h,
                len: frame.data.len(),
            });
        }
        let rows = h / 2;
        self.width = w;
        self.rows = rows;
        self.bright.resize(w * rows, 0);
        self.dark.resize(w * rows, 0);
        self.diff.resize(w * rows, 0);
        for r in 0..rows {
            let b = &frame.data[2 * r * w..(2 * r + 1) * w];
            let d = &frame.data[(2 * r + 1) * w..(2 * r + 2) * w];
            let o = r * w..(r + 1) * w;
            self.bright[o.clone()].copy_from_slice(b);
            self.dark[o.clone()].copy_from_slice(d);
            // The dark field interpolated to the bright row's height (frame rows 2r − 1
            // and 2r + 1), so that edges cancel instead of leaving one-row streaks.
            let above = if r > 0 {
                &frame.data[(2 * r - 1) * w..2 * r * w]
            } else {
                d
            };
            for (((out, &bv), &dv), &av) in self.diff[o].iter_mut().zip(b).zip(d).zip(above) {
                let dark = (dv as u16 + av as u16).div_ceil(2) as u8;
                *out = bv.saturating_sub(dark);
            }
        }
        Ok(())
    }

    /// Mean and spread of the dark field and of the difference.
    pub fn stats(&self) -> FieldStats {
        let (dm, ds) = mean_std(&self.dark);
        let (fm, fs) = mean_std(&self.diff);
        FieldStats {
            dark_mean: dm,
            dark_std: ds,
            diff_mean: fm,
            diff_std: fs,
        }
    }

    /// Mean and standard deviation of the dark field alone (what a tracking frame
    /// needs: whether there is a picture, and how bright it is).
    pub fn dark_stats(&self) -> (f32, f32) {
        mean_std(&self.dark)
    }

    /// The difference at field pixel `(x, r)`, 0 outside.
    pub fn diff_at(&self, x: isize, r: isize) -> u8 {
        if x < 0 || r < 0 || x as usize >= self.width || r as usize >= self.rows {
            0
        } else {
            self.diff[r as usize * self.width + x as usize]
        }
    }

    /// The dark field at field pixel `(x, r)`, clamped to the edge.
    pub fn dark_at(&self, x: isize, r: isize) -> u8 {
        let x = x.clamp(0, self.width as isize - 1) as usize;
        let r = r.clamp(0, self.rows as isize - 1) as usize;
        self.dark[r * self.width + x]
    }
}

fn mean_std(v: &[u8]) -> (f32, f32) {
    if v.is_empty() {
        return (0.0, 0.0);
    }
    let mut hist = [0u64; 256];
    for &x in v {
        hist[x as usize] += 1;
    }
    let n = v.len() as f64;
    let (mut s, mut s2) = (0.0f64, 0.0f64);
    for (i, &c) in hist.iter().enumerate() {
        let f = i as f64;
        s += c as f64 * f;
        s2 += c as f64 * f * f;
    }
    let m = s / n;
    ((m) as f32, ((s2 / n - m * m).max(0.0)).sqrt() as f32)
}

/// One level of the dark field's pyramid, as `f32`, with the map to frame coordinates.
///
/// Pixel `(i, j)` is centred at frame point `(origin_x + step·i, origin_y + step·j)`.
#[derive(Clone, Debug, Default)]
pub struct Level {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Frame pixels per level pixel.
    pub step: f32,
    /// Frame x of pixel column 0.
    pub origin_x: f32,
    /// Frame y of pixel row 0.
    pub origin_y: f32,
    /// Row-major grey levels.
    pub data: Vec<f32>,
}

impl Level {
    /// The level pixel nearest to a frame point, and the frame point of that pixel.
    pub fn nearest(&self, x: f32, y: f32) -> (isize, isize) {
        (
            ((x - self.origin_x) / self.step).round() as isize,
            ((y - self.origin_y) / self.step).round() as isize,
        )
    }

    /// Frame coordinates of a level pixel.
    pub fn to_frame(&self, i: isize, j: isize) -> (f32, f32) {
        (
            self.origin_x + self.step * i as f32,
            self.origin_y + self.step * j as f32,
        )
    }
}

/// The dark field as an isotropic pyramid: level 1 is the odd field with horizontal
/// pixel pairs averaged (320×240 for a 640×480 frame, 2 frame pixels per pixel in both
/// directions), each further level halves it again by 2×2 means.
///
/// Level 0 (full resolution) does not exist for the dark field: it has only every other
/// row. The Gabor bands read the level whose pixel suits their wavelength.
#[derive(Clone, Debug, Default)]
pub struct Pyramid {
    /// Levels 1, 2, 3 … at indices 0, 1, 2 ….
    pub levels: Vec<Level>,
}

impl Pyramid {
    /// Number of levels built.
    pub const LEVELS: usize = 3;

    /// Rebuild from the dark field, reusing buffers.
    pub fn build(&mut self, fields: &Fields) {
        self.levels.resize_with(Self::LEVELS, Level::default);
        let w1 = fields.width / 2;
        let h1 = fields.rows;
        {
            let l = &mut self.levels[0];
            l.width = w1;
            l.height = h1;
            l.step = 2.0;
            l.origin_x = 0.5;
            l.origin_y = 1.0;
            l.data.resize(w1 * h1, 0.0);
            for r in 0..h1 {
                let src = &fields.dark[r * fields.width..(r + 1) * fields.width];
                let dst = &mut l.data[r * w1..(r + 1) * w1];
                for (i, o) in dst.iter_mut().enumerate() {
                    *o = 0.5 * (src[2 * i] as f32 + src[2 * i + 1] as f32);
                }
            }
        }
        for k in 1..Self::LEVELS {
            let (head, tail) = self.levels.split_at_mut(k);
            let prev = &head[k - 1];
            let l = &mut tail[0];
            l.width = prev.width / 2;
            l.height = prev.height / 2;
            l.step = prev.step * 2.0;
            l.origin_x = prev.origin_x + prev.step / 2.0;
            l.origin_y = prev.origin_y + prev.step / 2.0;
            l.data.resize(l.width * l.height, 0.0);
            for j in 0..l.height {
                let a = &prev.data[2 * j * prev.width..];
                let b = &prev.data[(2 * j + 1) * prev.width..];
                for i in 0..l.width {
                    l.data[j * l.width + i] = 0.25 * (a[2 * i] + a[2 * i + 1] + b[2 * i] + b[2 * i + 1]);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(w: usize, h: usize, f: impl Fn(usize, usize) -> u8) -> GrayFrame {
        let data = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| f(x, y))
            .collect();
        GrayFrame::from_data(w, h, data, 0).unwrap()
    }

    #[test]
    fn fields_split_by_row_parity_and_difference_is_clamped() {
        let f = frame(8, 8, |x, y| if y % 2 == 0 { 100 + x as u8 } else { 110 });
        let mut fields = Fields::default();
        fields.split(&f).unwrap();
        assert_eq!(fields.rows, 4);
        assert_eq!(fields.bright[3], 103);
        assert_eq!(fields.dark[3], 110);
        assert_eq!(fields.diff[0], 0, "bright < dark clamps to 0");
        assert_eq!(fields.diff[7], 0);
        let f = frame(8, 8, |_, y| if y % 2 == 0 { 200 } else { 50 });
        fields.split(&f).unwrap();
        assert!(fields.diff.iter().all(|&d| d == 150));
    }

    #[test]
    fn bad_sizes_are_errors() {
        let mut fields = Fields::default();
        let odd = GrayFrame::new(16, 9);
        assert!(matches!(fields.split(&odd), Err(TrackError::FrameSize { .. })));
        let mut bad = GrayFrame::new(16, 8);
        bad.data.pop();
        assert!(fields.split(&bad).is_err());
        assert!(fields.split(&GrayFrame::new(4, 4)).is_err());
    }

    #[test]
    fn pyramid_levels_map_to_frame_coordinates() {
        // A horizontal ramp in x: every level's pixel value equals the frame x it sits at.
        let f = frame(64, 48, |x, _| x as u8);
        let mut fields = Fields::default();
        fields.split(&f).unwrap();
        let mut p = Pyramid::default();
        p.build(&fields);
        for l in &p.levels {
            for i in 0..l.width {
                let (fx, _) = l.to_frame(i as isize, 0);
                assert!((l.data[i] - fx).abs() < 1e-4, "step {} i {i}", l.step);
            }
        }
        // A vertical ramp on the odd rows: each level's value equals its frame y.
        let f = frame(64, 48, |_, y| y as u8);
        fields.split(&f).unwrap();
        p.build(&fields);
        for l in &p.levels {
            for j in 0..l.height {
                let (_, fy) = l.to_frame(0, j as isize);
                assert!((l.data[j * l.width] - fy).abs() < 1e-4, "step {} j {j}", l.step);
            }
        }
        assert_eq!(p.levels[0].width, 32);
        assert_eq!(p.levels[2].width, 8);
    }
}
