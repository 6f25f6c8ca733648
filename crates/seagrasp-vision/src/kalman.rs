//! The tracker's constant-velocity Kalman filter on boxes.
//!
//! State `x = [u, v, w, h, u̇, v̇, ẇ, ḣ]` (centre, size, and their rates in pixels per frame),
//! measurement `z = [u, v, w, h]`. Noise scales with the box, as in DeepSORT: position and
//! size standard deviations are `σ_p · s` and velocities `σ_v · s`, where `s` is the mean of
//! width and height.

use crate::types::BoxPx;
use nalgebra::{SMatrix, SVector};

/// 8-vector.
pub type State = SVector<f64, 8>;
/// 8 × 8 matrix.
pub type Cov = SMatrix<f64, 8, 8>;

/// Noise parameters of [`BoxKalman`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KalmanNoise {
    /// Process noise of position and size per frame, as a fraction of the box scale.
    pub position: f64,
    /// Process noise of the rates per frame, as a fraction of the box scale.
    pub velocity: f64,
    /// Measurement noise, as a fraction of the box scale.
    pub measurement: f64,
}

impl Default for KalmanNoise {
    fn default() -> Self {
        // DeepSORT's 1/20 and 1/160.
        Self {
            position: 1.0 / 20.0,
            velocity: 1.0 / 160.0,
            measurement: 1.0 / 20.0,
        }
    }
}

/// A box's Kalman filter.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxKalman {
    /// State mean.
    pub x: State,
    /// State covariance.
    pub p: Cov,
    noise: KalmanNoise,
}

fn scale_of(x: &State) -> f64 {
    (0.5 * (x[2].abs() + x[3].abs())).max(1.0)
}

impl BoxKalman {
    /// A filter initialised at `bbox` with zero velocity (and a velocity uncertainty ten times
    /// the process noise).
    pub fn new(bbox: &BoxPx, noise: KalmanNoise) -> Self {
        let x = State::from_column_slice(&[
            bbox.u_px, bbox.v_px, bbox.w_px, bbox.h_px, 0.0, 0.0, 0.0, 0.0,
        ]);
        let s = scale_of(&x);
        let mut p = Cov::zeros();
        for i in 0..4 {
            p[(i, i)] = (2.0 * noise.measurement * s).powi(2);
            p[(i + 4, i + 4)] = (10.0 * noise.velocity * s).powi(2);
        }
        Self { x, p, noise }
    }

    /// The box of the current mean.
    pub fn bbox(&self) -> BoxPx {
        BoxPx::new(self.x[0], self.x[1], self.x[2].max(0.0), self.x[3].max(0.0))
    }

    /// The box one frame ahead under constant velocity (the state is not changed).
    pub fn predicted_bbox(&self) -> BoxPx {
        BoxPx::new(
            self.x[0] + self.x[4],
            self.x[1] + self.x[5],
            (self.x[2] + self.x[6]).max(0.0),
            (self.x[3] + self.x[7]).max(0.0),
        )
    }

    /// Time update: one frame of constant velocity.
    pub fn predict(&mut self) {
        let mut f = Cov::identity();
        for i in 0..4 {
            f[(i, i + 4)] = 1.0;
        }
        // A shrinking box stops shrinking at zero size.
        if self.x[2] + self.x[6] <= 0.0 {
            self.x[6] = 0.0;
        }
        if self.x[3] + self.x[7] <= 0.0 {
            self.x[7] = 0.0;
        }
        let s = scale_of(&self.x);
        let mut q = Cov::zeros();
        for i in 0..4 {
            q[(i, i)] = (self.noise.position * s).powi(2);
            q[(i + 4, i + 4)] = (self.noise.velocity * s).powi(2);
        }
        self.x = f * self.x;
        self.p = f * self.p * f.transpose() + q;
    }

    /// Measurement update with a detected box. Returns `false` (and leaves the filter
    /// unchanged) if the innovation covariance is singular or the box is not finite.
    pub fn update(&mut self, bbox: &BoxPx) -> bool {
        if !bbox.is_valid() {
            return false;
        }
        let z = SVector::<f64, 4>::new(bbox.u_px, bbox.v_px, bbox.w_px, bbox.h_px);
        let mut hm = SMatrix::<f64, 4, 8>::zeros();
        for i in 0..4 {
            hm[(i, i)] = 1.0;
        }
        let s = scale_of(&self.x);
        let r = SMatrix::<f64, 4, 4>::identity() * (self.noise.measurement * s).powi(2);
        let innovation = z - hm * self.x;
        let sm = hm * self.p * hm.transpose() + r;
        let Some(chol) = sm.cholesky() else {
            return false;
        };
        // K = P Hᵀ S⁻¹, via the Cholesky factor.
        let pht = self.p * hm.transpose();
        let k = chol.solve(&pht.transpose()).transpose();
        self.x += k * innovation;
        let i_kh = Cov::identity() - k * hm;
        // Joseph form keeps P symmetric positive definite.
        self.p = i_kh * self.p * i_kh.transpose() + k * r * k.transpose();
        true
    }

    /// Multiplies the rates (the velocity half of the state) by `factor`, and their variance
    /// by its square.
    pub fn scale_rates(&mut self, factor: f64) {
        for i in 4..8 {
            self.x[i] *= factor;
            for j in 0..8 {
                self.p[(i, j)] *= factor;
                self.p[(j, i)] *= factor;
            }
        }
    }

    /// Applies a linear change of image coordinates to the state: `centre ↦ new_centre`,
    /// sizes multiplied by `(sw, sh)`, velocities of the centre through the 2 × 2 Jacobian `a`
    /// and of the sizes by `(sw, sh)`; the covariance follows.
    pub fn transform(&mut self, new_bbox: &BoxPx, a: [[f64; 2]; 2], sw: f64, sh: f64) {
        let mut j = Cov::zeros();
        for off in [0usize, 4] {
            j[(off, off)] = a[0][0];
            j[(off, off + 1)] = a[0][1];
            j[(off + 1, off)] = a[1][0];
            j[(off + 1, off + 1)] = a[1][1];
            j[(off + 2, off + 2)] = sw;
            j[(off + 3, off + 3)] = sh;
        }
        let vel = SVector::<f64, 4>::new(self.x[4], self.x[5], self.x[6], self.x[7]);
        self.x[0] = new_bbox.u_px;
        self.x[1] = new_bbox.v_px;
        self.x[2] = new_bbox.w_px;
        self.x[3] = new_bbox.h_px;
        self.x[4] = a[0][0] * vel[0] + a[0][1] * vel[1];
        self.x[5] = a[1][0] * vel[0] + a[1][1] * vel[1];
        self.x[6] = sw * vel[2];
        self.x[7] = sh * vel[3];
        self.p = j * self.p * j.transpose();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn converges_to_a_constant_velocity() {
        let mut kf = BoxKalman::new(&BoxPx::new(100.0, 50.0, 40.0, 20.0), KalmanNoise::default());
        for k in 1..40 {
            kf.predict();
            let z = BoxPx::new(100.0 + 3.0 * f64::from(k), 50.0 - f64::from(k), 40.0, 20.0);
            assert!(kf.update(&z));
        }
        assert!((kf.x[4] - 3.0).abs() < 0.05, "u̇ = {}", kf.x[4]);
        assert!((kf.x[5] + 1.0).abs() < 0.05, "v̇ = {}", kf.x[5]);
        let p = kf.predicted_bbox();
        assert!((p.u_px - (100.0 + 3.0 * 40.0)).abs() < 0.5);
        assert!((p.v_px - (50.0 - 40.0)).abs() < 0.5);
        // Covariance stays symmetric.
        assert!((kf.p - kf.p.transpose()).norm() < 1e-9);
    }

    /// Scaling the rates by f is the linear map diag(1, f) of the state: the mean's rates
    /// times f, their variances times f², their covariance with the positions times f.
    #[test]
    fn scale_rates_is_the_linear_map_of_the_state() {
        let mut kf = BoxKalman::new(&BoxPx::new(100.0, 50.0, 40.0, 20.0), KalmanNoise::default());
        for k in 1..10 {
            kf.predict();
            kf.update(&BoxPx::new(100.0 + 3.0 * f64::from(k), 50.0, 40.0, 20.0));
        }
        let before = kf.clone();
        kf.scale_rates(0.5);
        let mut a = Cov::identity();
        for i in 4..8 {
            a[(i, i)] = 0.5;
        }
        assert!((kf.x - a * before.x).norm() < 1e-12);
        assert!((kf.p - a * before.p * a.transpose()).norm() < 1e-9);
    }

    #[test]
    fn rejects_invalid_measurements() {
        let mut kf = BoxKalman::new(&BoxPx::new(0.0, 0.0, 10.0, 10.0), KalmanNoise::default());
        let before = kf.clone();
        assert!(!kf.update(&BoxPx::new(f64::NAN, 0.0, 1.0, 1.0)));
        assert_eq!(kf, before);
    }
}
