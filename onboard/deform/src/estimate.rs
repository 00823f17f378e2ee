//! The deformability β of one push (annex E §III-C, eq. 13).
//!
//! The virtual object is the initial surface p⁰ fixed at its border; the node p_f nearest the
//! push is held at its pushed position (same xy, z lowered by the observed depth). For each β
//! the shape-matching equilibrium g^β ([`crate::ShapeMatching::simulate`]) is compared with the
//! observed deformed surface X̄ by
//! E(β) = (1/K) Σ_i min_j ‖g_i^β − x̄_j‖ (eq. 13, nearest neighbours by a k-d tree over X̄),
//! for β sampled uniformly in [0, 1) — β_k = k/n, k = 0 … n−1, evaluated in parallel in
//! [`WARM_CHAINS`] runs of consecutive samples — and the sample with the least E is the
//! estimate (the reference). Our optional addition:
//! `refine` golden-section steps within one sample step of the best sample.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{DeformError, Result};
use crate::grid::HeightGrid;
use crate::shape_matching::{Pin, ShapeMatching, SimConfig};

/// Runs of consecutive β samples simulated in parallel, each warm-started along its run (our
/// choice: a fixed number, so that results do not depend on the number of threads; 4 keeps two
/// cores busy). The equilibrium does not depend on the start beyond the solver's tolerance.
pub const WARM_CHAINS: usize = 4;

/// Fewest observed points accepted (a surface, not a point).
pub const MIN_OBSERVED: usize = 3;

/// The push: where, and how far the surface went down there.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Push {
    /// x, y of the contact, m.
    pub xy: [f64; 2],
    /// Observed displacement at the contact, m, positive down.
    pub depth_m: f64,
}

/// Estimation parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BetaConfig {
    /// β samples n, uniform in [0, 1): β_k = k/n. Default 20 (our choice: steps of 0.05; the
    /// reference does not give its number).
    pub samples: usize,
    /// The simulation (cluster 3×3, quadratic by default: see [`SimConfig`]).
    pub sim: SimConfig,
    /// Golden-section steps around the best sample (our addition); default 0 = the reference's
    /// uniform sampling only.
    pub refine: usize,
}

impl Default for BetaConfig {
    fn default() -> Self {
        Self {
            samples: 20,
            sim: SimConfig::default(),
            refine: 0,
        }
    }
}

/// The estimate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BetaEstimate {
    /// β with the least E.
    pub beta: f64,
    /// E(β), m.
    pub error_m: f64,
    /// (β, E(β)) of every sample, β ascending (refinement points not included).
    pub curve: Vec<(f64, f64)>,
    /// Simulation iterations, summed over all simulations.
    pub iterations: usize,
    /// Whether every simulation converged within its iteration limit.
    pub converged: bool,
}

/// The pin of §III-C: the interior node nearest `push.xy`, held `push.depth_m` below its rest
/// height. `Err` if the push is not finite, outside the grid or on its fixed border.
pub fn pushed_pin(grid: &HeightGrid, push: &Push) -> Result<Pin> {
    grid.validate()?;
    if !push.depth_m.is_finite() {
        return Err(DeformError::NonFinite("push depth".into()));
    }
    let node = grid.nearest_interior_node(push.xy)?;
    let [x, y, z] = grid.node(node);
    Ok(Pin {
        node,
        position: [x, y, z - push.depth_m],
    })
}

/// A k-d tree over the observed points, checked.
struct Observed(ImmutableKdTree<f64, 3>);

impl Observed {
    fn new(points: &[[f64; 3]]) -> Result<Self> {
        if points.len() < MIN_OBSERVED {
            return Err(DeformError::TooFewPoints {
                got: points.len(),
                need: MIN_OBSERVED,
            });
        }
        if let Some(i) = points.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
            return Err(DeformError::NonFinite(format!("observed point {i}")));
        }
        Ok(Self(ImmutableKdTree::new_from_slice(points)))
    }

    /// Eq. 13.
    fn error(&self, simulated: &[[f64; 3]]) -> f64 {
        let sum: f64 = simulated
            .iter()
            .map(|q| self.0.nearest_one::<SquaredEuclidean>(q).distance.sqrt())
            .sum();
        sum / simulated.len().max(1) as f64
    }
}

/// E of eq. 13: the mean distance from each simulated point to its nearest observed point, m.
pub fn error_eq13(simulated: &[[f64; 3]], observed: &[[f64; 3]]) -> Result<f64> {
    Ok(Observed::new(observed)?.error(simulated))
}

/// One sample: β, and E, iterations and convergence of its simulation.
type Run = (f64, (f64, usize, bool));

/// The β that best explains the observed dent (see the module docs).
pub fn estimate_beta(
    initial: &HeightGrid,
    push: Push,
    observed: &[[f64; 3]],
    cfg: &BetaConfig,
) -> Result<BetaEstimate> {
    if cfg.samples < 2 {
        return Err(DeformError::Config(format!(
            "{} β samples, need at least 2",
            cfg.samples
        )));
    }
    let pin = pushed_pin(initial, &push)?;
    let obs = Observed::new(observed)?;
    let sm = ShapeMatching::new(initial, cfg.sim)?;
    let eval = |beta: f64| -> Result<(f64, usize, bool)> {
        let sim = sm.simulate(beta, &[pin])?;
        Ok((obs.error(&sim.positions), sim.iterations, sim.converged))
    };
    let n = cfg.samples;
    // WARM_CHAINS runs of consecutive samples in parallel; inside a run each simulation starts
    // from the previous β's equilibrium (half the iterations of a start from rest).
    let per = n.div_ceil(WARM_CHAINS);
    let chains: Vec<Vec<Run>> = (0..n.div_ceil(per))
        .into_par_iter()
        .map(|c| {
            let mut prev: Option<Vec<[f64; 3]>> = None;
            (c * per..((c + 1) * per).min(n))
                .map(|k| {
                    let beta = k as f64 / n as f64;
                    let sim = sm.simulate_from(beta, &[pin], prev.as_deref())?;
                    let r = (obs.error(&sim.positions), sim.iterations, sim.converged);
                    prev = Some(sim.positions);
                    Ok((beta, r))
                })
                .collect::<Result<Vec<_>>>()
        })
        .collect::<Result<_>>()?;
    let runs: Vec<Run> = chains.into_iter().flatten().collect();
    let mut iterations = runs.iter().map(|r| r.1.1).sum();
    let mut converged = runs.iter().all(|r| r.1.2);
    let curve: Vec<(f64, f64)> = runs.iter().map(|r| (r.0, r.1.0)).collect();
    let (mut beta, mut error_m) = curve
        .iter()
        .copied()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .ok_or_else(|| DeformError::Config("no β sample".into()))?;
    if cfg.refine > 0 {
        // Golden section on [β* − 1/n, β* + 1/n] ∩ [0, 1]; keeps the best point seen.
        let step = 1.0 / n as f64;
        let (mut lo, mut hi) = ((beta - step).max(0.0), (beta + step).min(1.0));
        let phi = (5f64.sqrt() - 1.0) / 2.0;
        let (mut x1, mut x2) = (hi - phi * (hi - lo), lo + phi * (hi - lo));
        let (mut f1, i1, c1) = eval(x1)?;
        let (mut f2, i2, c2) = eval(x2)?;
        iterations += i1 + i2;
        converged &= c1 && c2;
        for _ in 2..cfg.refine.max(2) {
            if f1 < f2 {
                (hi, x2, f2) = (x2, x1, f1);
                x1 = hi - phi * (hi - lo);
                let (f, i, c) = eval(x1)?;
                (f1, iterations, converged) = (f, iterations + i, converged && c);
            } else {
                (lo, x1, f1) = (x1, x2, f2);
                x2 = lo + phi * (hi - lo);
                let (f, i, c) = eval(x2)?;
                (f2, iterations, converged) = (f, iterations + i, converged && c);
            }
        }
        for (x, f) in [(x1, f1), (x2, f2)] {
            if f < error_m {
                (beta, error_m) = (x, f);
            }
        }
    }
    Ok(BetaEstimate {
        beta,
        error_m,
        curve,
        iterations,
        converged,
    })
}
