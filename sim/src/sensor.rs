//! The sensor: optics blur, gain, noise and 8-bit quantisation of one field.
//!
//! The lens blurs slightly ([1 2 1]/4 across a row, [1 6 1]/8 between the rows of the
//! same field, which were exposed at the same instant); the signal is
//! `black + gain · radiance` plus Gaussian read noise, clipped to 0..=255 (a glare spot
//! saturates).

use crate::noise::{GaussTable, Rng};

/// Grey level of a black scene.
pub const BLACK_LEVEL: f32 = 4.0;

/// Grey levels per unit radiance at full illumination (a white surface facing the
/// camera at the reference distance would read `BLACK_LEVEL + GAIN`, saturated).
pub const GAIN: f32 = 300.0;

/// Expose one field: `radiance` holds `rows × width` values; the result goes to the
/// frame rows `parity, parity + 2, …` of `frame` (`width` bytes each).
///
/// # Panics
/// When the buffers do not match `width`, `rows` and the frame's size.
#[allow(clippy::too_many_arguments)]
pub fn expose_field(
    radiance: &[f32],
    tmp: &mut Vec<f32>,
    width: usize,
    rows: usize,
    parity: usize,
    gain: f32,
    sigma: f32,
    rng: &mut Rng,
    gauss: &GaussTable,
    frame: &mut [u8],
) {
    assert_eq!(radiance.len(), width * rows);
    assert!(frame.len() >= width * (2 * rows + parity - 1));
    tmp.resize(width * rows, 0.0);
    // Vertical blur within the field.
    for r in 0..rows {
        let up = r.saturating_sub(1) * width;
        let dn = (r + 1).min(rows - 1) * width;
        let me = r * width;
        let (a, b, c) = (
            &radiance[up..up + width],
            &radiance[me..me + width],
            &radiance[dn..dn + width],
        );
        for (((t, &a), &b), &c) in tmp[me..me + width].iter_mut().zip(a).zip(b).zip(c) {
            *t = (a + 6.0 * b + c) * 0.125;
        }
    }
    let g = gain * 0.25;
    let mut row = vec![0.0f32; width];
    for r in 0..rows {
        let src = &tmp[r * width..(r + 1) * width];
        // Horizontal blur, edges replicated; `row` holds the signal in grey levels.
        for x in 0..width {
            let l = src[x.saturating_sub(1)];
            let rr = src[(x + 1).min(width - 1)];
            row[x] = BLACK_LEVEL + g * (l + 2.0 * src[x] + rr);
        }
        let out = &mut frame[(2 * r + parity) * width..(2 * r + parity + 1) * width];
        // Noise, four samples per 64-bit draw. `as u8` saturates: below 0 gives 0,
        // above 255 gives 255.
        let mut outs = out.chunks_exact_mut(4);
        let mut ins = row.chunks_exact(4);
        for (o, i) in (&mut outs).zip(&mut ins) {
            let bits = rng.next_u64();
            for k in 0..4 {
                o[k] = (i[k] + sigma * gauss.sample((bits >> (16 * k)) as u16) + 0.5) as u8;
            }
        }
        let bits = rng.next_u64();
        for (k, (o, i)) in outs.into_remainder().iter_mut().zip(ins.remainder()).enumerate() {
            *o = (i + sigma * gauss.sample((bits >> (16 * k)) as u16) + 0.5) as u8;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_has_the_asked_sigma_and_flat_fields_keep_their_level() {
        let (w, rows) = (64, 32);
        let radiance = vec![0.3f32; w * rows];
        let mut frame = vec![0u8; w * rows * 2];
        let mut tmp = Vec::new();
        let gauss = GaussTable::new();
        for parity in 0..2 {
            expose_field(
                &radiance,
                &mut tmp,
                w,
                rows,
                parity,
                GAIN,
                3.0,
                &mut Rng::new(1),
                &gauss,
                &mut frame,
            );
        }
        let vals: Vec<f32> = frame.iter().map(|&v| v as f32).collect();
        let mean = vals.iter().sum::<f32>() / vals.len() as f32;
        let var = vals.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / vals.len() as f32;
        assert!((mean - (BLACK_LEVEL + 0.3 * GAIN)).abs() < 0.3, "{mean}");
        assert!((var.sqrt() - 3.0).abs() < 0.3, "{}", var.sqrt());
    }

    #[test]
    fn saturates_and_blurs_a_point() {
        let (w, rows) = (9, 5);
        let mut radiance = vec![0.0f32; w * rows];
        radiance[2 * w + 4] = 8.0;
        let mut frame = vec![0u8; w * rows * 2];
        expose_field(
            &radiance,
            &mut Vec::new(),
            w,
            rows,
            1,
            GAIN,
            0.0,
            &mut Rng::new(1),
            &GaussTable::new(),
            &mut frame,
        );
        assert_eq!(frame[5 * w + 4], 255);
        assert!(frame[5 * w + 5] > 200 && frame[5 * w + 6] == BLACK_LEVEL as u8);
        assert!(frame[3 * w + 4] > 100 && frame[w + 4] == BLACK_LEVEL as u8);
        // The other field's rows are untouched.
        assert!(frame.chunks(w).step_by(2).all(|r| r.iter().all(|&v| v == 0)));
    }
}
