//! Shadowing Psi of annex B eq. 1 as a spatially correlated Gaussian field (random Fourier features).
//!
//! `Psi(x) = sigma sqrt(2 / N) sum_i cos(w_i . x + b_i)` with `w_i ~ N(0, (2 / d_c^2) I)` and
//! `b_i ~ U[0, 2 pi)` (Rahimi and Recht's random features). Its covariance is
//! `sigma^2 exp(-|d|^2 / d_c^2)`, the squared-exponential kernel of annex B eq. 4, so the
//! correlation at the decorrelation distance `d_c` is exactly `e^-1`. Over a large area one
//! realisation has spatial variance `sigma^2` exactly (each feature contributes `sigma^2 / N`) and
//! spatial correlation `(1 / N) sum_i cos(w_i . d)`, the Monte Carlo estimate of the kernel. The
//! field is smooth, so its gradient (the ground truth the DoA is scored against) is defined.

use crate::rng::{gaussian, uniform};

/// One realisation of the shadowing field.
#[derive(Debug, Clone)]
pub struct ShadowingField {
    w: Vec<[f64; 2]>,
    b: Vec<f64>,
    amp: f64,
}

impl ShadowingField {
    /// A field of standard deviation `std_db` and decorrelation distance `decorrelation_m`.
    pub fn new<R: rand::Rng>(
        std_db: f64,
        decorrelation_m: f64,
        features: usize,
        rng: &mut R,
    ) -> Self {
        let scale = std::f64::consts::SQRT_2 / decorrelation_m;
        let mut w = Vec::with_capacity(features);
        let mut b = Vec::with_capacity(features);
        for _ in 0..features {
            w.push([scale * gaussian(rng), scale * gaussian(rng)]);
            b.push(std::f64::consts::TAU * uniform(rng));
        }
        let amp = if features == 0 {
            0.0
        } else {
            std_db * (2.0 / features as f64).sqrt()
        };
        Self { w, b, amp }
    }

    /// Psi at `p`, dB.
    pub fn value(&self, p: [f64; 2]) -> f64 {
        let mut s = 0.0;
        for (w, b) in self.w.iter().zip(&self.b) {
            s += (w[0] * p[0] + w[1] * p[1] + b).cos();
        }
        self.amp * s
    }

    /// The gradient of Psi at `p`, dB/m.
    pub fn gradient(&self, p: [f64; 2]) -> [f64; 2] {
        let (mut gx, mut gy) = (0.0, 0.0);
        for (w, b) in self.w.iter().zip(&self.b) {
            let s = (w[0] * p[0] + w[1] * p[1] + b).sin();
            gx -= w[0] * s;
            gy -= w[1] * s;
        }
        [self.amp * gx, self.amp * gy]
    }
}
