//! Small scalar helpers for the generator: smooth steps and a monotone spline.

/// Hermite smooth step from 0 at `e0` to 1 at `e1` (either order).
pub(crate) fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Linear interpolation.
pub(crate) fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a + (b - a) * t
}

/// Gaussian bump `exp(−(d/σ)²)`.
pub(crate) fn bump(d: f32, sigma: f32) -> f32 {
    (-(d / sigma) * (d / sigma)).exp()
}

/// Piecewise cubic Hermite interpolation through `(x, y)` knots sorted by `x`, with
/// Fritsch–Carlson tangents so that the curve never overshoots between knots; clamped
/// outside the knots.
pub(crate) fn spline(knots: &[(f32, f32)], x: f32) -> f32 {
    let n = knots.len();
    if x <= knots[0].0 {
        return knots[0].1;
    }
    if x >= knots[n - 1].0 {
        return knots[n - 1].1;
    }
    let k = knots.windows(2).position(|w| x <= w[1].0).unwrap_or(n - 2);
    let slope = |i: usize| (knots[i + 1].1 - knots[i].1) / (knots[i + 1].0 - knots[i].0);
    let tangent = |i: usize| -> f32 {
        if i == 0 {
            slope(0)
        } else if i == n - 1 {
            slope(n - 2)
        } else {
            let (a, b) = (slope(i - 1), slope(i));
            if a * b <= 0.0 {
                0.0
            } else {
                2.0 / (1.0 / a + 1.0 / b)
            }
        }
    };
    let (x0, y0) = knots[k];
    let (x1, y1) = knots[k + 1];
    let h = x1 - x0;
    let t = (x - x0) / h;
    let (t2, t3) = (t * t, t * t * t);
    let (m0, m1) = (tangent(k) * h, tangent(k + 1) * h);
    (2.0 * t3 - 3.0 * t2 + 1.0) * y0 + (t3 - 2.0 * t2 + t) * m0 + (-2.0 * t3 + 3.0 * t2) * y1 + (t3 - t2) * m1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spline_passes_through_knots_and_is_monotone() {
        let k = [(0.0, 0.0), (1.0, 2.0), (2.0, 2.5), (4.0, 10.0)];
        for &(x, y) in &k {
            assert!((spline(&k, x) - y).abs() < 1e-5);
        }
        let mut prev = -1.0;
        for i in 0..=400 {
            let v = spline(&k, i as f32 / 100.0);
            assert!(v >= prev - 1e-5, "not monotone at {i}");
            prev = v;
        }
    }
}
