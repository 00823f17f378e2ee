//! Multipath fading Omega of annex B eq. 1: a spatially indexed Nakagami-m field.
//!
//! Each of `2m` real Gaussian components is a sum of `K` plane waves of wavenumber `2 pi / lambda`
//! arriving from stratified random directions, `g(x) = sqrt(2 / K) sum_k cos(k0 u_k . x + phi_k)`
//! (Clarke's isotropic scattering). The fading power is `(1 / 2m) sum g_i^2`, a Gamma(m, 1/m)
//! variable of mean 1: the power of a Nakagami-m amplitude with unit mean power. The field is a
//! function of position only, so a stopped robot keeps its fading and a moving one decorrelates
//! over about half a wavelength: the components' correlation is `J0(k0 d)`, the power's
//! `J0(k0 d)^2` (0.09 at lambda / 2). An `m` that is not a multiple of 1/2 is rounded to the
//! nearest one (`2m` components).

use crate::rng::uniform;

/// The most Gaussian components (m up to 8); our choice, well past line-of-sight m = 3.
pub const MAX_COMPONENTS: usize = 16;

/// Deepest fade reported, dB below the local mean (keeps the dB value finite).
const DEEPEST_FADE_DB: f64 = -60.0;

/// One realisation of the fading field: up to [`MAX_COMPONENTS`] Gaussian components.
#[derive(Debug, Clone)]
pub struct FadingField {
    /// Wave vectors (k0 u_k), per component, `K` each.
    k: Vec<[f64; 2]>,
    phase: Vec<f64>,
    per_component: usize,
    components: usize,
}

/// The number of Gaussian components for Nakagami `m`: `2m` rounded, in [1, MAX_COMPONENTS].
pub fn components_for(m: f64) -> usize {
    ((2.0 * m).round() as usize).clamp(1, MAX_COMPONENTS)
}

impl FadingField {
    /// A field with `components` Gaussian components of `sinusoids` plane waves each.
    pub fn new<R: rand::Rng>(
        wavelength_m: f64,
        components: usize,
        sinusoids: usize,
        rng: &mut R,
    ) -> Self {
        let k0 = std::f64::consts::TAU / wavelength_m;
        let components = components.clamp(1, MAX_COMPONENTS);
        let sinusoids = sinusoids.max(1);
        let mut k = Vec::with_capacity(components * sinusoids);
        let mut phase = Vec::with_capacity(components * sinusoids);
        for _ in 0..components {
            let offset = uniform(rng);
            for s in 0..sinusoids {
                // Stratified directions: one per sector, so every component is close to isotropic.
                let a = std::f64::consts::TAU * (s as f64 + offset + 0.5 * (uniform(rng) - 0.5))
                    / sinusoids as f64;
                k.push([k0 * a.cos(), k0 * a.sin()]);
                phase.push(std::f64::consts::TAU * uniform(rng));
            }
        }
        Self {
            k,
            phase,
            per_component: sinusoids,
            components,
        }
    }

    /// Component `i` (a unit-variance Gaussian field) at `p`.
    pub fn component(&self, i: usize, p: [f64; 2]) -> f64 {
        let lo = i * self.per_component;
        let hi = lo + self.per_component;
        let mut s = 0.0;
        for (k, ph) in self.k[lo..hi].iter().zip(&self.phase[lo..hi]) {
            s += (k[0] * p[0] + k[1] * p[1] + ph).cos();
        }
        s * (2.0 / self.per_component as f64).sqrt()
    }

    /// Fading power (linear, mean 1) at `p` for Nakagami `m`.
    pub fn power(&self, p: [f64; 2], m: f64) -> f64 {
        let n = components_for(m).min(self.components);
        let mut s = 0.0;
        for i in 0..n {
            let g = self.component(i, p);
            s += g * g;
        }
        s / n as f64
    }

    /// Fading gain at `p` for Nakagami `m`, dB (added to the local mean).
    pub fn gain_db(&self, p: [f64; 2], m: f64) -> f64 {
        (10.0 * self.power(p, m).log10()).max(DEEPEST_FADE_DB)
    }
}
