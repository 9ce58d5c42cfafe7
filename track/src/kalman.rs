//! A constant-velocity Kalman filter for one image point: the paper's equations 2 and 3
//! with state `S = (P, V)`, `Φ = [[1, dt], [0, 1]]` per axis and `H = [1, 0]`.
//!
//! Both axes share one covariance: their noise models are equal and they are always
//! measured together, so the two 2×2 covariances would stay identical.

use glam::Vec2;

/// Noise levels of the state and measurement models.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KalmanConfig {
    /// Standard deviation of the unmodelled acceleration (`W_t`), pixels per second².
    pub accel_std: f32,
    /// Standard deviation of a measurement (`U_t`), pixels.
    pub meas_std: f32,
}

/// The state of one point's filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kalman {
    /// Position estimate, pixels.
    pub pos: Vec2,
    /// Velocity estimate, pixels per second.
    pub vel: Vec2,
    /// Covariance `[[pp, pv], [pv, vv]]` per axis.
    cov: [f32; 3],
    cfg: KalmanConfig,
}

impl Kalman {
    /// A filter at rest at `pos`, its velocity unknown.
    pub fn new(pos: Vec2, cfg: KalmanConfig) -> Kalman {
        Kalman {
            pos,
            vel: Vec2::ZERO,
            cov: [cfg.meas_std * cfg.meas_std, 0.0, 400.0 * 400.0],
            cfg,
        }
    }

    /// Equation 2: advance by `dt` seconds, plus a known displacement `control` (the head
    /// motion the pupils show) that the velocity does not explain.
    pub fn predict(&mut self, dt: f32, control: Vec2) {
        let dt = dt.clamp(0.0, 1.0);
        self.pos += self.vel * dt + control;
        let [pp, pv, vv] = self.cov;
        let q = self.cfg.accel_std * self.cfg.accel_std;
        let npp = pp + 2.0 * dt * pv + dt * dt * vv + q * dt.powi(4) / 4.0;
        let npv = pv + dt * vv + q * dt.powi(3) / 2.0;
        let nvv = vv + q * dt * dt;
        self.cov = [npp, npv, nvv];
    }

    /// Standard deviation of the predicted position, pixels.
    pub fn pos_std(&self) -> f32 {
        self.cov[0].sqrt()
    }

    /// Equation 3: fold in a measured position with the configured measurement noise
    /// scaled by `noise_scale` (≥ 1 for less trusted measurements).
    pub fn update(&mut self, z: Vec2, noise_scale: f32) {
        let r = (self.cfg.meas_std * noise_scale).powi(2);
        let [pp, pv, vv] = self.cov;
        let s = pp + r;
        let k0 = pp / s;
        let k1 = pv / s;
        let innov = z - self.pos;
        self.pos += k0 * innov;
        self.vel += k1 * innov;
        self.cov = [(1.0 - k0) * pp, (1.0 - k0) * pv, vv - k1 * pv];
    }

    /// Forget the velocity (after a jump or a re-detection).
    pub fn reset_to(&mut self, pos: Vec2) {
        *self = Kalman::new(pos, self.cfg);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CFG: KalmanConfig = KalmanConfig {
        accel_std: 500.0,
        meas_std: 0.5,
    };

    #[test]
    fn learns_a_constant_velocity_and_predicts_it() {
        let mut k = Kalman::new(Vec2::new(10.0, 20.0), CFG);
        let v = Vec2::new(60.0, -30.0);
        let dt = 1.0 / 30.0;
        for i in 1..30 {
            k.predict(dt, Vec2::ZERO);
            k.update(Vec2::new(10.0, 20.0) + v * dt * i as f32, 1.0);
        }
        assert!(k.vel.distance(v) < 2.0, "{}", k.vel);
        k.predict(dt, Vec2::ZERO);
        let expect = Vec2::new(10.0, 20.0) + v * dt * 30.0;
        assert!(k.pos.distance(expect) < 0.2, "{} vs {expect}", k.pos);
    }

    #[test]
    fn control_moves_the_prediction_and_noise_smooths() {
        let mut k = Kalman::new(Vec2::ZERO, CFG);
        k.predict(1.0 / 30.0, Vec2::new(5.0, 0.0));
        assert_eq!(k.pos, Vec2::new(5.0, 0.0));
        // Alternating measurement noise of ±1 px is averaged down.
        let mut k = Kalman::new(
            Vec2::ZERO,
            KalmanConfig {
                accel_std: 10.0,
                meas_std: 1.0,
            },
        );
        for i in 0..60 {
            k.predict(1.0 / 30.0, Vec2::ZERO);
            k.update(Vec2::splat(if i % 2 == 0 { 1.0 } else { -1.0 }), 1.0);
        }
        assert!(k.pos.length() < 0.5, "{}", k.pos);
        assert!(k.pos_std() < 1.0);
    }
}
