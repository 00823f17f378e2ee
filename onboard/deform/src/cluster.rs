//! One cluster's shape matching (annex E §III-B, eqs. 6-11).
//!
//! Rest centroid t⁰ and offsets s_i (eq. 7); per step the current centroid t, r_i = p*_i − t,
//! A_r = Σ r_i s_iᵀ and its rotation R (eq. 8, [`crate::polar`]), the optimal linear A = A_r A_s
//! (eq. 8) or quadratic Ā = Ā_r Ā_s ∈ R^{3×9} on s̄ = [sx, sy, sz, sx², sy², sz², sx·sy, sy·sz,
//! sz·sx] (eq. 11), and the goals g_i = t + (1−β) R s_i + β A s_i (eq. 10; quadratic: β Ā s̄_i,
//! i.e. (1−β)[R 0 0] + βĀ applied to s̄_i). Unit weights m_i = 1 (a height grid's nodes stand
//! for equal areas).
//!
//! Everything of A that does not depend on the current positions is precomputed: since
//! A s̄_i = Σ_k r_k (s̄_kᵀ A_s s̄_i), the goals are t + (1−β) R s_i + β Σ_k w_ki r_k (+ the
//! regularisation term below) with fixed scalar weights w_ki; the solver
//! ([`crate::shape_matching`]) builds its linear system from the same weights.
//!
//! The literal s̄ ([`Mode::Quadratic`], the reference's) has no intercept for its quadratic
//! terms, which have a non-zero cluster mean: a cluster bent into an exact parabola is not kept at
//! β = 1 (its centre node's goal is off by the mean of the quadratic term, 0.33 mm on a 2 cm
//! cluster in the tests) and the goals' centroid leaves t. [`Mode::QuadraticCentred`] (our variant) takes those terms
//! about their mean, so the centroid stays the optimal translation and parabolas are kept
//! exactly. Measured consequence (tests/estimate.rs): the shift is what makes the literal
//! quadratic dent narrow as β grows; centred, the dent's shape barely depends on β (like
//! linear mode), so β is poorly observable. The default stays the reference's.
//!
//! Rank deficiency: a flat cluster has s_z = 0, so Σ s̄ s̄ᵀ is singular (rank 2 of 3 linear, 5 of
//! 9 quadratic), and a nearly flat one is ill-conditioned — a few tenths of a millimetre of GP
//! noise would otherwise switch on four more quadratic modes. Our choice: Tikhonov
//! regularisation *towards the rotation*, A = argmin Σ‖A s̄_i − r_i‖² + λ‖A − [R 0 0]‖², i.e.
//! A = (Ā_r + λ[R 0 0]) (Σ s̄ s̄ᵀ + λI)⁻¹: directions the cluster does not span fall back to
//! rigid behaviour (β has no effect there), well-spanned ones are fitted, and rigid motions stay
//! exact for every β. Offsets are scaled by the cluster's RMS radius ℓ before the features are
//! formed, so λ = κ·K is dimensionless for linear and quadratic terms alike (κ =
//! [`crate::SimConfig::regularisation`]).

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{DeformError, Result};
use crate::polar::polar_rotation;

/// Linear (eq. 10 with A) or quadratic (eq. 11, Ā ∈ R^{3×9}) shape matching.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    /// A ∈ R^{3×3}: shear and stretch.
    Linear,
    /// Ā ∈ R^{3×9} on the literal s̄ of eq. 11 (and Müller et al. 2005): also bending and
    /// twist; the reference's extension.
    Quadratic,
    /// Ā ∈ R^{3×9} on s̄ with its quadratic terms taken about their cluster mean (our variant,
    /// see the module docs).
    QuadraticCentred,
}

impl Mode {
    fn features(self) -> usize {
        match self {
            Mode::Linear => 3,
            Mode::Quadratic | Mode::QuadraticCentred => 9,
        }
    }
}

/// s̄ of eq. 11 for an offset u (its first `mode.features()` entries).
fn features(u: &Vector3<f64>, mode: Mode) -> DVector<f64> {
    let (x, y, z) = (u.x, u.y, u.z);
    match mode {
        Mode::Linear => DVector::from_row_slice(&[x, y, z]),
        Mode::Quadratic | Mode::QuadraticCentred => {
            DVector::from_row_slice(&[x, y, z, x * x, y * y, z * z, x * y, y * z, z * x])
        }
    }
}

/// The translation and rotation of one fit (eqs. 7-8).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    /// Current centroid t, m.
    pub t: Vector3<f64>,
    /// Rotation R of A_r = R S.
    pub r: Matrix3<f64>,
}

/// A cluster's precomputed rest state.
#[derive(Debug, Clone)]
pub struct ClusterModel {
    /// Rest offsets s_i = p⁰_i − t⁰, m.
    s: Vec<Vector3<f64>>,
    /// w_ki = s̄_kᵀ A_s s̄_i (scaled offsets), row-major `w[k · K + i]`.
    w: Vec<f64>,
    /// Σ_k w_ki.
    omega: Vec<f64>,
    /// λ ℓ (A_s s̄_i)_{0..3}: the regularisation's pull towards R (goal term R v_i).
    v: Vec<Vector3<f64>>,
}

impl ClusterModel {
    /// The model of a cluster with these rest positions; `regularisation` is κ (λ = κ·K).
    /// `Err` for fewer than 2 points, non-finite positions, coincident points or κ ≤ 0.
    pub fn new(rest: &[Vector3<f64>], mode: Mode, regularisation: f64) -> Result<Self> {
        let k = rest.len();
        if k < 2 {
            return Err(DeformError::TooFewPoints { got: k, need: 2 });
        }
        if !rest.iter().all(|p| p.iter().all(|v| v.is_finite())) {
            return Err(DeformError::NonFinite("cluster rest position".into()));
        }
        if !(regularisation.is_finite() && regularisation > 0.0) {
            return Err(DeformError::Config(format!(
                "regularisation {regularisation} must be positive"
            )));
        }
        let t0 = rest.iter().sum::<Vector3<f64>>() / k as f64;
        let s: Vec<Vector3<f64>> = rest.iter().map(|p| p - t0).collect();
        let scale = (s.iter().map(|v| v.norm_squared()).sum::<f64>() / k as f64).sqrt();
        if scale.is_nan() || scale <= 0.0 {
            return Err(DeformError::Config("cluster points coincide".into()));
        }
        let d = mode.features();
        let mut bars: Vec<DVector<f64>> = s.iter().map(|v| features(&(v / scale), mode)).collect();
        if mode == Mode::QuadraticCentred {
            // Only the quadratic terms have a non-zero mean (s is centred).
            let mean = bars.iter().sum::<DVector<f64>>() / k as f64;
            for b in &mut bars {
                *b -= &mean;
            }
        }
        let lambda = regularisation * k as f64;
        let mut m = DMatrix::<f64>::identity(d, d) * lambda;
        for b in &bars {
            m += b * b.transpose();
        }
        // Symmetric positive definite by construction (λ > 0).
        let a_s = m
            .cholesky()
            .ok_or_else(|| DeformError::Config("cluster moment matrix not invertible".into()))?
            .inverse();
        let a_s_bars: Vec<DVector<f64>> = bars.iter().map(|b| &a_s * b).collect();
        let mut w = vec![0.0; k * k];
        for (kk, bk) in bars.iter().enumerate() {
            for (i, ai) in a_s_bars.iter().enumerate() {
                w[kk * k + i] = bk.dot(ai);
            }
        }
        let omega = (0..k)
            .map(|i| (0..k).map(|kk| w[kk * k + i]).sum())
            .collect();
        let v = a_s_bars
            .iter()
            .map(|a| Vector3::new(a[0], a[1], a[2]) * (lambda * scale))
            .collect();
        Ok(Self { s, w, omega, v })
    }

    /// Number of points K.
    pub fn len(&self) -> usize {
        self.s.len()
    }

    /// Whether the cluster has no point (never, by construction).
    pub fn is_empty(&self) -> bool {
        self.s.is_empty()
    }

    /// Rest offsets s_i, m.
    pub fn offsets(&self) -> &[Vector3<f64>] {
        &self.s
    }

    /// w_ki (see the module docs).
    pub(crate) fn weight(&self, k: usize, i: usize) -> f64 {
        self.w[k * self.s.len() + i]
    }

    /// Σ_k w_ki.
    pub(crate) fn omega(&self, i: usize) -> f64 {
        self.omega[i]
    }

    /// The regularisation vector v_i (goal term β R v_i).
    pub(crate) fn reg(&self, i: usize) -> &Vector3<f64> {
        &self.v[i]
    }

    /// t and R for the current positions `p` (eqs. 7-8); R = I if A_r has no rotation (NaN).
    pub fn fit(&self, p: &[Vector3<f64>]) -> Fit {
        let t = p.iter().sum::<Vector3<f64>>() / p.len() as f64;
        let mut a_r = Matrix3::zeros();
        for (pk, sk) in p.iter().zip(&self.s) {
            a_r += (pk - t) * sk.transpose();
        }
        Fit {
            t,
            r: polar_rotation(&a_r).unwrap_or_else(Matrix3::identity),
        }
    }

    /// Goal positions g_i (eq. 10) for the current positions `p` and deformability β, written
    /// to `out` (`p.len() == out.len() == K`; beyond K, entries are ignored).
    pub fn goals_into(&self, p: &[Vector3<f64>], beta: f64, out: &mut [Vector3<f64>]) {
        let Fit { t, r } = self.fit(p);
        let k = self.s.len();
        for (i, g) in out.iter_mut().enumerate().take(k) {
            let mut fitted = r * self.v[i];
            for (kk, pk) in p.iter().enumerate().take(k) {
                fitted += (pk - t) * self.w[kk * k + i];
            }
            *g = t + r * self.s[i] * (1.0 - beta) + fitted * beta;
        }
    }

    /// Goal positions g_i (eq. 10), allocating.
    pub fn goals(&self, p: &[Vector3<f64>], beta: f64) -> Vec<Vector3<f64>> {
        let mut out = vec![Vector3::zeros(); self.s.len()];
        self.goals_into(p, beta, &mut out);
        out
    }
}
