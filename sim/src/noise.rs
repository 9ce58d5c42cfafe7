//! Deterministic random numbers for the sensor: a SplitMix64 generator and a Gaussian
//! table.
//!
//! Every frame seeds its own generator from the performance seed and the frame index,
//! so a frame renders the same whatever order frames are asked in, and the same seed
//! gives byte-identical video. The Gaussian comes from a 4096-entry inverse-CDF table
//! (four samples per 64-bit draw), cheap enough for 300 000 pixels a frame.

/// SplitMix64 (Steele, Lea, Flood 2014): tiny, fast, and good enough for sensor noise.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }

    /// A generator for one stream (`stream`) of a seed, e.g. one frame.
    pub fn for_stream(seed: u64, stream: u64) -> Rng {
        let mut r = Rng::new(seed);
        r.0 ^= stream.wrapping_mul(0xD1B5_4A32_D192_ED03);
        r.next_u64();
        r
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.uniform()
    }
}

const GAUSS_SIZE: usize = 4096;

/// Standard normal quantiles at `(i + 0.5) / 4096`, so the low 12 bits of a draw index
/// a sample (±3.5σ at the ends; 16 KiB, so the table stays in the L1 cache).
#[derive(Clone, Debug)]
pub struct GaussTable(Vec<f32>);

impl Default for GaussTable {
    fn default() -> Self {
        GaussTable::new()
    }
}

impl GaussTable {
    /// Build the table.
    pub fn new() -> GaussTable {
        GaussTable(
            (0..GAUSS_SIZE)
                .map(|i| inverse_normal_cdf((i as f64 + 0.5) / GAUSS_SIZE as f64) as f32)
                .collect(),
        )
    }

    /// The sample for a 16-bit draw.
    #[inline]
    pub fn sample(&self, bits: u16) -> f32 {
        self.0[bits as usize & (GAUSS_SIZE - 1)]
    }
}

/// The standard normal quantile function (Acklam's rational approximation, relative
/// error below 1.2e-9; the coefficients are quoted as published).
#[allow(clippy::excessive_precision)]
pub fn inverse_normal_cdf(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383577518672690e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let p = p.clamp(1e-300, 1.0 - 1e-16);
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_table_has_unit_variance() {
        let t = GaussTable::new();
        let mut r = Rng::new(3);
        let n = 200_000;
        let (mut s, mut s2) = (0.0f64, 0.0f64);
        for _ in 0..n {
            let x = t.sample(r.next_u64() as u16) as f64;
            s += x;
            s2 += x * x;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "{mean}");
        assert!((var - 1.0).abs() < 0.02, "{var}");
        assert!((inverse_normal_cdf(0.975) - 1.959964).abs() < 1e-5);
    }

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(Rng::for_stream(1, 2), |r, _: u64| Some(r.next_u64()))
            .collect();
        let b: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(Rng::for_stream(1, 2), |r, _: u64| Some(r.next_u64()))
            .collect();
        let c: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(Rng::for_stream(1, 3), |r, _: u64| Some(r.next_u64()))
            .collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
        let u = Rng::new(9).uniform();
        assert!((0.0..1.0).contains(&u));
    }
}
