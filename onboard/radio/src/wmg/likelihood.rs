//! Log marginal likelihood of the GRF and its analytic gradient (Rasmussen & Williams eq. 5.9).
//!
//! Parameters are θ = [C, ln σ_c, ln σ_w, ln σ_n]; the scales enter in log-space so that the
//! optimiser works on a well-conditioned, unconstrained-sign problem.

use crate::geom::{Point, dist2};
use crate::wmg::cholesky::{NotPositiveDefinite, PackedCholesky};
use crate::wmg::hyper::Hyper;

/// Number of hyperparameters in θ.
pub const N_PARAMS: usize = 4;

/// θ = [C, ln σ_c, ln σ_w, ln σ_n] for `h`.
pub fn to_theta(h: &Hyper) -> [f64; N_PARAMS] {
    [
        h.mean_dbm,
        h.sigma_c_db.ln(),
        h.sigma_w_m.ln(),
        h.sigma_n_db.ln(),
    ]
}

/// The hyperparameters for θ.
pub fn from_theta(t: &[f64; N_PARAMS]) -> Hyper {
    Hyper {
        mean_dbm: t[0],
        sigma_c_db: t[1].exp(),
        sigma_w_m: t[2].exp(),
        sigma_n_db: t[3].exp(),
    }
}

/// log p(y | X, θ) and ∂/∂θ, O(n³).
pub fn lml_and_gradient(
    xs: &[Point],
    ys: &[f64],
    h: &Hyper,
) -> Result<(f64, [f64; N_PARAMS]), NotPositiveDefinite> {
    let n = xs.len().min(ys.len());
    let sc2 = h.signal_var();
    let sw2 = h.sigma_w_m * h.sigma_w_m;
    let nv = h.noise_var();
    // Signal part K_f and the squared distances, row-major, for the gradient terms.
    let mut kf = vec![0.0; n * n];
    let mut d2 = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let dd = dist2(xs[i], xs[j]);
            let k = sc2 * (-dd / sw2).exp();
            kf[i * n + j] = k;
            kf[j * n + i] = k;
            d2[i * n + j] = dd;
            d2[j * n + i] = dd;
        }
    }
    let chol = PackedCholesky::factor(n, |i, j| kf[i * n + j] + if i == j { nv } else { 0.0 })?;
    let mut alpha: Vec<f64> = ys[..n].iter().map(|y| y - h.mean_dbm).collect();
    let r = alpha.clone();
    chol.forward_in_place(&mut alpha);
    chol.backward_in_place(&mut alpha);
    let fit: f64 = r.iter().zip(&alpha).map(|(a, b)| a * b).sum();
    let lml =
        -0.5 * fit - 0.5 * chol.log_det() - 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();

    let kinv = chol.inverse();
    // ∂lml/∂θ_j = ½ tr((ααᵀ - K⁻¹) ∂K/∂θ_j)                  // R&W eq. 5.9
    // ∂K/∂ln σ_c = 2 K_f,  ∂K/∂ln σ_w = K_f ⊙ 2 d²/σ_w²,  ∂K/∂ln σ_n = 2 σ_n² I
    let mut g_c = 0.0;
    let mut g_w = 0.0;
    let mut g_n = 0.0;
    for i in 0..n {
        for j in 0..=i {
            let w = alpha[i] * alpha[j] - kinv[i * n + j];
            let sym = if i == j { 1.0 } else { 2.0 };
            let k = kf[i * n + j];
            g_c += sym * w * 2.0 * k;
            g_w += sym * w * k * 2.0 * d2[i * n + j] / sw2;
            if i == j {
                g_n += w * 2.0 * nv;
            }
        }
    }
    // ∂lml/∂C = 1ᵀ (K + σ_n² I)⁻¹ (y - C) = Σ α_i
    let g_mean: f64 = alpha.iter().sum();
    Ok((lml, [g_mean, 0.5 * g_c, 0.5 * g_w, 0.5 * g_n]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wmg::grf::Grf;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn gradient_matches_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let xs: Vec<Point> = (0..30)
            .map(|_| [rng.random::<f64>() * 10.0, rng.random::<f64>() * 10.0])
            .collect();
        let ys: Vec<f64> = xs
            .iter()
            .map(|p| -60.0 + 6.0 * (p[0] * 0.4).sin() + rng.random::<f64>())
            .collect();
        let h = Hyper {
            mean_dbm: -58.0,
            sigma_c_db: 5.0,
            sigma_w_m: 2.5,
            sigma_n_db: 0.8,
        };
        let (lml, g) = lml_and_gradient(&xs, &ys, &h).expect("pd");
        let via_grf = Grf::with_samples(h, &xs, &ys)
            .expect("pd")
            .log_marginal_likelihood();
        assert!((lml - via_grf).abs() < 1e-9);
        let t = to_theta(&h);
        for k in 0..N_PARAMS {
            let eps = 1e-5;
            let mut tp = t;
            let mut tm = t;
            tp[k] += eps;
            tm[k] -= eps;
            let (fp, _) = lml_and_gradient(&xs, &ys, &from_theta(&tp)).expect("pd");
            let (fm, _) = lml_and_gradient(&xs, &ys, &from_theta(&tm)).expect("pd");
            let fd = (fp - fm) / (2.0 * eps);
            assert!(
                (fd - g[k]).abs() < 1e-4 * (1.0 + fd.abs()),
                "param {k}: fd {fd} vs {}",
                g[k]
            );
        }
    }
}
