//! The foams' mechanics: a Winkler–Pasternak elastic foundation (annex E §IV-B: foams of
//! hardness H, the force compressing them to 40 %, table I). It is deliberately not the
//! estimator's model (meshless shape matching, annex E §III-C): the simulated world must not be
//! the model that is fitted to it.
//!
//! From the hardness to the foundation (our derivation, every step a modelling choice):
//!
//! - Hardness as ISO 2439 (method B) measures it: a flat circular plate of 200 mm diameter
//!   (area A = π · 0.1² m²) compresses the slab to 40 % of its thickness t (strain 0.4) with
//!   force H. Taken as linear (a foam's plateau and densification are ignored), the secant
//!   compressive modulus is E = H / (0.4 · A).
//! - Winkler subgrade modulus of a layer of thickness t on a rigid table: k = E / t (N/m³).
//! - Pasternak shear layer from Vlasov's linear decay through the thickness: G_p = G · t / 3
//!   with G = E / (2 (1 + ν)), ν = 0.25 (a foam's Poisson ratio is 0–0.3; our choice), so
//!   the characteristic length is λ = √(G_p / k) = t / √(6 (1 + ν)) ≈ 0.37 t.
//! - The surface's deflection outside a loaded disc of radius a that sinks by δ is
//!   w(r) = δ · K0(r/λ) / K0(a/λ) (r ≥ a; the Pasternak equation's axisymmetric solution), δ
//!   under it: the dent the camera sees, its width set by λ, its depth by the force.
//! - The force on that disc: the springs under it plus the shear ring at its edge,
//!   F = δ · [π a² k + 2π G_p (a/λ) K1(a/λ) / K0(a/λ)]; the spherical tip of radius R indented
//!   by δ loads a disc of a = √(δ (2R − δ)) (R once δ ≥ R): the secant stiffness F/δ grows
//!   with δ at first, then is constant. F grows with H; under the same force a softer foam
//!   dents deeper.
//!
//! Superposition holds (the foundation is linear), so several dents add. A dent stops at its
//! slab's edges (the shear coupling between two slabs side by side is ignored).

use std::f64::consts::PI;

/// Diameter of the ISO 2439 indenter plate, m.
pub const ISO2439_PLATE_DIAMETER_M: f64 = 0.2;
/// The compression at which the hardness is the force (ISO 2439 method B: 40 %).
pub const HARDNESS_STRAIN: f64 = 0.4;
/// Poisson ratio of the foams (our choice).
pub const FOAM_POISSON: f64 = 0.25;
/// A contact disc's radius is never taken below this, m (K0 is singular at 0).
const MIN_CONTACT_RADIUS_M: f64 = 1e-4;
/// Beyond a + this many λ the dent is taken as 0 (K0(10)/K0(0.2) < 1e-5).
const INFLUENCE_LAMBDAS: f64 = 10.0;

/// The modified Bessel function K0 (Abramowitz & Stegun 9.8.5–9.8.6, |ε| < 2e-7).
pub fn bessel_k0(x: f64) -> f64 {
    if x.is_nan() || x <= 0.0 {
        return f64::INFINITY;
    }
    if x <= 2.0 {
        let y = x * x / 4.0;
        -(x / 2.0).ln() * bessel_i0(x)
            + (-0.577_215_66
                + y * (0.422_784_20
                    + y * (0.230_697_56
                        + y * (0.034_885_90
                            + y * (0.002_626_98 + y * (0.000_107_50 + y * 0.000_007_40))))))
    } else {
        let y = 2.0 / x;
        (-x).exp() / x.sqrt()
            * (1.253_314_14
                + y * (-0.078_323_58
                    + y * (0.021_895_68
                        + y * (-0.010_624_46
                            + y * (0.005_878_72 + y * (-0.002_515_40 + y * 0.000_532_08))))))
    }
}

/// The modified Bessel function K1 (Abramowitz & Stegun 9.8.7–9.8.8, |ε| < 8e-7).
pub fn bessel_k1(x: f64) -> f64 {
    if x.is_nan() || x <= 0.0 {
        return f64::INFINITY;
    }
    if x <= 2.0 {
        let y = x * x / 4.0;
        ((x / 2.0).ln() * bessel_i1(x))
            + (1.0 / x)
                * (1.0
                    + y * (0.154_431_44
                        + y * (-0.672_785_79
                            + y * (-0.181_568_97
                                + y * (-0.019_194_02
                                    + y * (-0.001_104_04 + y * (-0.000_046_86)))))))
    } else {
        let y = 2.0 / x;
        (-x).exp() / x.sqrt()
            * (1.253_314_14
                + y * (0.234_986_19
                    + y * (-0.036_556_20
                        + y * (0.015_042_68
                            + y * (-0.007_803_53 + y * (0.003_256_14 + y * (-0.000_682_45)))))))
    }
}

/// I0 for |x| ≤ 3.75 (A&S 9.8.1), what K0 needs below 2.
fn bessel_i0(x: f64) -> f64 {
    let t = (x / 3.75).powi(2);
    1.0 + t
        * (3.515_622_9
            + t * (3.089_942_4
                + t * (1.206_749_2 + t * (0.265_973_2 + t * (0.036_076_8 + t * 0.004_581_3)))))
}

/// I1 for |x| ≤ 3.75 (A&S 9.8.3).
fn bessel_i1(x: f64) -> f64 {
    let t = (x / 3.75).powi(2);
    x * (0.5
        + t * (0.878_905_94
            + t * (0.514_988_69
                + t * (0.150_849_34 + t * (0.026_587_33 + t * (0.003_015_32 + t * 0.000_324_11))))))
}

/// A foam slab's foundation constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FoamMechanics {
    /// Hardness: the force compressing it to 40 % under the ISO plate, N.
    pub hardness_n: f64,
    /// Thickness, m.
    pub thickness_m: f64,
    /// Secant compressive modulus E, Pa.
    pub modulus_pa: f64,
    /// Winkler subgrade modulus k, N/m³.
    pub subgrade_npm3: f64,
    /// Pasternak shear parameter G_p, N/m.
    pub shear_npm: f64,
    /// Characteristic length λ = √(G_p / k), m.
    pub lambda_m: f64,
}

impl FoamMechanics {
    /// The foundation of a slab of hardness `hardness_n` and thickness `thickness_m`; `None`
    /// unless both are finite and positive.
    pub fn from_hardness(hardness_n: f64, thickness_m: f64) -> Option<Self> {
        if !(hardness_n.is_finite() && hardness_n > 0.0 && thickness_m.is_finite())
            || thickness_m <= 0.0
        {
            return None;
        }
        let plate = PI * (ISO2439_PLATE_DIAMETER_M / 2.0).powi(2);
        let modulus = hardness_n / (HARDNESS_STRAIN * plate);
        let subgrade = modulus / thickness_m;
        let g = modulus / (2.0 * (1.0 + FOAM_POISSON));
        let shear = g * thickness_m / 3.0;
        Some(Self {
            hardness_n,
            thickness_m,
            modulus_pa: modulus,
            subgrade_npm3: subgrade,
            shear_npm: shear,
            lambda_m: (shear / subgrade).sqrt(),
        })
    }

    /// The radius of the disc a sphere of radius `tip_radius_m` loads when `depth_m` in, m.
    pub fn contact_radius_m(tip_radius_m: f64, depth_m: f64) -> f64 {
        let r = tip_radius_m.max(MIN_CONTACT_RADIUS_M);
        let d = depth_m.clamp(0.0, r);
        (d * (2.0 * r - d)).sqrt().max(MIN_CONTACT_RADIUS_M)
    }

    /// The stiffness of a disc of radius `a` m pushed in as a whole, N/m.
    pub fn disc_stiffness_npm(&self, a: f64) -> f64 {
        let a = a.max(MIN_CONTACT_RADIUS_M);
        let x = a / self.lambda_m;
        PI * a * a * self.subgrade_npm3
            + 2.0 * PI * self.shear_npm * x * bessel_k1(x) / bessel_k0(x)
    }

    /// The secant stiffness a spherical tip feels `depth_m` in, N/m.
    pub fn tip_stiffness_npm(&self, tip_radius_m: f64, depth_m: f64) -> f64 {
        self.disc_stiffness_npm(Self::contact_radius_m(tip_radius_m, depth_m))
    }

    /// The force on a spherical tip `depth_m` in, N (0 out of contact).
    pub fn force_n(&self, tip_radius_m: f64, depth_m: f64) -> f64 {
        if depth_m.is_nan() || depth_m <= 0.0 {
            return 0.0;
        }
        self.tip_stiffness_npm(tip_radius_m, depth_m) * depth_m
    }

    /// The indentation at which the tip feels `force_n`, m (bisection; capped at the
    /// thickness, where the table below takes over).
    pub fn depth_for_force(&self, tip_radius_m: f64, force_n: f64) -> f64 {
        if force_n.is_nan() || force_n <= 0.0 {
            return 0.0;
        }
        let (mut lo, mut hi) = (0.0, self.thickness_m);
        if self.force_n(tip_radius_m, hi) <= force_n {
            return hi;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if self.force_n(tip_radius_m, mid) < force_n {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// The dent's depth at distance `r_m` from its centre, m: `depth_m` under the contact disc
    /// of radius `a_m`, δ · K0(r/λ) / K0(a/λ) outside.
    pub fn dent_at(&self, depth_m: f64, a_m: f64, r_m: f64) -> f64 {
        let a = a_m.max(MIN_CONTACT_RADIUS_M);
        if r_m <= a {
            return depth_m;
        }
        if r_m >= self.influence_radius_m(a) {
            return 0.0;
        }
        depth_m * bessel_k0(r_m / self.lambda_m) / bessel_k0(a / self.lambda_m)
    }

    /// Beyond this distance from its centre a dent with contact radius `a_m` is 0, m.
    pub fn influence_radius_m(&self, a_m: f64) -> f64 {
        a_m + INFLUENCE_LAMBDAS * self.lambda_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bessel_values() {
        // Tabulated (A&S table 9.8).
        for (x, k0, k1) in [
            (0.1, 2.427_069_0, 9.853_844_8),
            (1.0, 0.421_024_4, 0.601_907_2),
            (2.0, 0.113_893_9, 0.139_865_9),
            (3.0, 0.034_739_5, 0.040_156_4),
        ] {
            assert!((bessel_k0(x) - k0).abs() < 1e-6 * k0.max(1.0), "K0({x})");
            assert!((bessel_k1(x) - k1).abs() < 1e-6 * k1.max(1.0), "K1({x})");
        }
        assert!(bessel_k0(0.0).is_infinite() && bessel_k0(f64::NAN).is_infinite());
    }

    #[test]
    fn foundation_constants() {
        let m = FoamMechanics::from_hardness(60.0, 0.05).expect("valid");
        // E = 60 / (0.4 · π 0.01) ≈ 4775 Pa.
        assert!((m.modulus_pa - 4774.6).abs() < 1.0, "{}", m.modulus_pa);
        assert!((m.lambda_m - 0.05 / (7.5f64).sqrt()).abs() < 1e-9);
        assert!(FoamMechanics::from_hardness(-1.0, 0.05).is_none());
        assert!(FoamMechanics::from_hardness(60.0, 0.0).is_none());
        assert!(FoamMechanics::from_hardness(f64::NAN, 0.05).is_none());
    }

    #[test]
    fn force_grows_with_hardness_and_softer_dents_deeper() {
        let r = 0.004;
        let f: Vec<f64> = [60.0, 110.0, 150.0]
            .iter()
            .map(|&h| {
                FoamMechanics::from_hardness(h, 0.05)
                    .expect("valid")
                    .force_n(r, 0.01)
            })
            .collect();
        assert!(f[0] < f[1] && f[1] < f[2], "{f:?}");
        let d: Vec<f64> = [60.0, 110.0, 150.0]
            .iter()
            .map(|&h| {
                FoamMechanics::from_hardness(h, 0.05)
                    .expect("valid")
                    .depth_for_force(r, 1.0)
            })
            .collect();
        assert!(d[0] > d[1] && d[1] > d[2], "{d:?}");
        // The inverse is the inverse.
        let m = FoamMechanics::from_hardness(110.0, 0.05).expect("valid");
        assert!((m.force_n(r, d[1]) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn dent_profile_is_smooth_and_decays() {
        let m = FoamMechanics::from_hardness(110.0, 0.05).expect("valid");
        let a = 0.004;
        assert_eq!(m.dent_at(0.01, a, 0.0), 0.01);
        // Continuous at the disc's edge, decreasing outside, 0 far away.
        assert!((m.dent_at(0.01, a, a * 1.0001) - 0.01).abs() < 1e-5);
        let mut last = 0.01;
        for k in 1..40 {
            let w = m.dent_at(0.01, a, a + k as f64 * 0.005);
            assert!(w <= last && w >= 0.0);
            last = w;
        }
        assert_eq!(m.dent_at(0.01, a, 1.0), 0.0);
    }
}
