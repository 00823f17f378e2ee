//! Shape matching on a height grid with overlapping clusters (annex E §III-B, eq. 12, and the
//! boundary conditions of §III-C).
//!
//! Particles are the grid's nodes; clusters are the c×c blocks of nodes at stride 1 (fig. 5:
//! 3×3), so an interior node belongs to up to c² clusters. A node's goal is the mean of its
//! clusters' goals (eq. 12). The border nodes are fixed at rest, and [`Pin`]s fix further nodes
//! (the pushed point p_f).
//!
//! Two ways to the same state:
//! - [`ShapeMatching::pbd_step`]: the reference's position-based step p ← p + α(g − p) with the
//!   constraints re-imposed; iterated it converges, but slowly (information crosses one cluster
//!   per step: hundreds to thousands of steps on a 41×41 grid).
//! - [`ShapeMatching::simulate`] (our choice, used by the estimator): the fixed point p = g(p)
//!   directly. For fixed cluster rotations R_j the blended goal is *linear* in the positions
//!   (t and A are least-squares fits, [`crate::cluster`]), and the same scalar weights act on x,
//!   y and z; so each iteration computes all R_j (SVD) and then solves the banded linear system
//!   M_i p_i − Σ_j Σ_k C^j_ik p_k = Σ_j ((1−β) R_j s_i + β R_j v_i) exactly (one banded LU
//!   without pivoting per β). This is the local-global alternation of projective dynamics
//!   applied to PBD's fixed point, with Anderson acceleration; it stops when no particle moves
//!   more than the tolerance, and the PBD residual max‖g_i − p_i‖ is reported. A test checks
//!   that 20 000 plain PBD steps end at the same state (within 1 µm).
//!
//! The pure-PBD stiffness α only sets the speed of approach, not the fixed point, so the
//! estimator has no stiffness parameter.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::banded::BandLu;
use crate::cluster::{ClusterModel, Mode};
use crate::error::{DeformError, Result};
use crate::grid::HeightGrid;

/// Simulation parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    /// Cluster side c, nodes (clusters c×c at stride 1). Default 3: the reference's best
    /// (fig. 5, fig. 8b).
    pub cluster: usize,
    /// Linear or quadratic matching. Default quadratic (eq. 11, the reference's extension for
    /// bending, which a dent is).
    pub mode: Mode,
    /// κ of the Tikhonov term λ = κ·K towards the rotation ([`crate::cluster`]). Default 1e-3
    /// (our choice): 0.1 % pull on directions a cluster spans, while relief below ~3 % of the
    /// cluster radius (≈ 0.2 mm on a 3×3 cluster at 0.5 cm) is treated as flat.
    pub regularisation: f64,
    /// Most outer (rotation) iterations of [`ShapeMatching::simulate`]. Default 100 (our
    /// choice; typically 10-40 are used).
    pub max_iterations: usize,
    /// Convergence: the largest particle move of one iteration, m. Default 1e-7 (our choice:
    /// 0.1 µm, far below a depth camera's noise).
    pub tolerance_m: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            cluster: 3,
            mode: Mode::Quadratic,
            regularisation: 1e-3,
            max_iterations: 100,
            tolerance_m: 1e-7,
        }
    }
}

/// A node held at a position (p_f of §III-C).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pin {
    /// Node index in the grid.
    pub node: usize,
    /// Where it is held, m.
    pub position: [f64; 3],
}

/// The outcome of one simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Simulation {
    /// Final particle positions g^β (fixed nodes at their fixed positions), m.
    pub positions: Vec<[f64; 3]>,
    /// Outer iterations used.
    pub iterations: usize,
    /// Whether the last move was below the tolerance.
    pub converged: bool,
    /// PBD residual: the largest ‖g_i − p_i‖ over free nodes at the end, m.
    pub residual_m: f64,
}

/// Overlapping c×c clusters over a height grid, precomputed.
#[derive(Debug, Clone)]
pub struct ShapeMatching {
    cfg: SimConfig,
    nx: usize,
    rest: Vec<Vector3<f64>>,
    edge: Vec<bool>,
    /// Node indices of each cluster (row-major inside the cluster).
    members: Vec<Vec<usize>>,
    models: Vec<ClusterModel>,
    /// M_i: clusters each node belongs to.
    count: Vec<usize>,
}

impl ShapeMatching {
    /// Clusters over `grid` (validated). `Err` for a bad grid or configuration, or a grid with
    /// fewer than max(c, 3) nodes a side.
    pub fn new(grid: &HeightGrid, cfg: SimConfig) -> Result<Self> {
        grid.validate()?;
        let c = cfg.cluster;
        if !(2..=9).contains(&c) {
            return Err(DeformError::Config(format!(
                "cluster size {c} outside 2..=9"
            )));
        }
        if !(cfg.tolerance_m.is_finite() && cfg.tolerance_m > 0.0) || cfg.max_iterations == 0 {
            return Err(DeformError::Config(
                "tolerance must be positive and max_iterations ≥ 1".into(),
            ));
        }
        if grid.nx < c.max(3) || grid.ny < c.max(3) {
            return Err(DeformError::GridTooSmall {
                nx: grid.nx,
                ny: grid.ny,
                cluster: c,
            });
        }
        let rest: Vec<Vector3<f64>> = grid.points().into_iter().map(Vector3::from).collect();
        let edge = (0..grid.len()).map(|i| grid.is_edge(i)).collect();
        let mut members = Vec::new();
        let mut models = Vec::new();
        let mut count = vec![0; grid.len()];
        for cy in 0..=grid.ny - c {
            for cx in 0..=grid.nx - c {
                let nodes: Vec<usize> = (0..c * c)
                    .map(|k| grid.index(cx + k % c, cy + k / c))
                    .collect();
                let pts: Vec<Vector3<f64>> = nodes.iter().map(|&i| rest[i]).collect();
                models.push(ClusterModel::new(&pts, cfg.mode, cfg.regularisation)?);
                for &i in &nodes {
                    count[i] += 1;
                }
                members.push(nodes);
            }
        }
        Ok(Self {
            cfg,
            nx: grid.nx,
            rest,
            edge,
            members,
            models,
            count,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// Rest positions p⁰, m.
    pub fn rest(&self) -> &[Vector3<f64>] {
        &self.rest
    }

    /// Number of clusters.
    pub fn clusters(&self) -> usize {
        self.models.len()
    }

    fn check_beta(beta: f64) -> Result<()> {
        if (0.0..=1.0).contains(&beta) {
            Ok(())
        } else {
            Err(DeformError::Config(format!("β = {beta} outside [0, 1]")))
        }
    }

    /// Which nodes are fixed and where: the border at rest, then the pins.
    fn constraints(&self, pins: &[Pin]) -> Result<(Vec<bool>, Vec<Vector3<f64>>)> {
        let mut fixed = self.edge.clone();
        let mut at = self.rest.clone();
        for pin in pins {
            if pin.node >= self.rest.len() {
                return Err(DeformError::Config(format!("pin on node {}", pin.node)));
            }
            if !pin.position.iter().all(|v| v.is_finite()) {
                return Err(DeformError::NonFinite("pin position".into()));
            }
            fixed[pin.node] = true;
            at[pin.node] = Vector3::from(pin.position);
        }
        Ok((fixed, at))
    }

    /// Blended goals g_i (eq. 12) of every node for positions `p`, into `out`.
    pub fn goals_into(&self, p: &[Vector3<f64>], beta: f64, out: &mut [Vector3<f64>]) {
        out.iter_mut().for_each(|g| *g = Vector3::zeros());
        let k = self.cfg.cluster * self.cfg.cluster;
        let (mut local, mut goals) = (vec![Vector3::zeros(); k], vec![Vector3::zeros(); k]);
        for (nodes, model) in self.members.iter().zip(&self.models) {
            for (l, &i) in local.iter_mut().zip(nodes) {
                *l = p[i];
            }
            model.goals_into(&local, beta, &mut goals);
            for (g, &i) in goals.iter().zip(nodes) {
                out[i] += g;
            }
        }
        for (g, &m) in out.iter_mut().zip(&self.count) {
            *g /= m as f64;
        }
    }

    /// One position-based step (the reference's iteration): p ← p + α(g − p) for free nodes,
    /// then the fixed nodes (border at rest, pins) re-imposed. α ∈ (0, 1] is the stiffness
    /// (1: jump to the goals).
    pub fn pbd_step(
        &self,
        p: &mut [Vector3<f64>],
        beta: f64,
        stiffness: f64,
        pins: &[Pin],
    ) -> Result<()> {
        Self::check_beta(beta)?;
        if !(stiffness > 0.0 && stiffness <= 1.0) || p.len() != self.rest.len() {
            return Err(DeformError::Config(
                "stiffness outside (0, 1] or wrong particle count".into(),
            ));
        }
        let (fixed, at) = self.constraints(pins)?;
        let mut g = vec![Vector3::zeros(); p.len()];
        self.goals_into(p, beta, &mut g);
        for i in 0..p.len() {
            p[i] = if fixed[i] {
                at[i]
            } else {
                p[i] + (g[i] - p[i]) * stiffness
            };
        }
        Ok(())
    }

    /// The system matrix for β: rows of free nodes M_i p_i − Σ_j Σ_k C^j_ik p_k, identity rows
    /// for fixed nodes, factorised.
    fn system(&self, beta: f64, fixed: &[bool]) -> Result<BandLu> {
        let c = self.cfg.cluster;
        let band = (c - 1) * (self.nx + 1);
        let n = self.rest.len();
        let mut a = BandLu::zeros(n, band, band);
        for (i, (&f, &m)) in fixed.iter().zip(&self.count).enumerate() {
            a.add(i, i, if f { 1.0 } else { m as f64 });
        }
        let kf = (c * c) as f64;
        for (nodes, model) in self.members.iter().zip(&self.models) {
            for (li, &i) in nodes.iter().enumerate() {
                if fixed[i] {
                    continue;
                }
                let om = model.omega(li) / kf;
                for (lk, &k) in nodes.iter().enumerate() {
                    // Coefficient of p_k in g_i^j: 1/K (from t) + β (w_ki − ω_i / K).
                    let coef = 1.0 / kf + beta * (model.weight(lk, li) - om);
                    a.add(i, k, -coef);
                }
            }
        }
        a.factor()?;
        Ok(a)
    }

    /// One local-global step: the rotations R_j of positions `p`, then the exact solution of
    /// the linear system for those rotations, written to `out`.
    fn local_global(
        &self,
        lu: &BandLu,
        beta: f64,
        (fixed, at): (&[bool], &[Vector3<f64>]),
        p: &[Vector3<f64>],
        rhs: &mut [[f64; 3]],
        out: &mut [Vector3<f64>],
    ) {
        for (r, (&f, a)) in rhs.iter_mut().zip(fixed.iter().zip(at)) {
            *r = if f { [a.x, a.y, a.z] } else { [0.0; 3] };
        }
        let k = self.cfg.cluster * self.cfg.cluster;
        let mut local = [Vector3::zeros(); MAX_CLUSTER_NODES];
        let local = &mut local[..k];
        for (nodes, model) in self.members.iter().zip(&self.models) {
            for (l, &i) in local.iter_mut().zip(nodes) {
                *l = p[i];
            }
            let r = model.fit(local).r;
            for (li, &i) in nodes.iter().enumerate() {
                if fixed[i] {
                    continue;
                }
                let b = r * (model.offsets()[li] * (1.0 - beta) + model.reg(li) * beta);
                for (d, v) in rhs[i].iter_mut().zip(b.iter()) {
                    *d += v;
                }
            }
        }
        lu.solve3(rhs);
        for (o, r) in out.iter_mut().zip(rhs.iter()) {
            *o = Vector3::from(*r);
        }
    }

    /// The shape-matching equilibrium for β with the border fixed and `pins` held (see the
    /// module docs). Starts from the rest shape with the pins applied. The local-global
    /// iteration x ← G(x) is sped up by Anderson acceleration ([`ANDERSON_DEPTH`] past steps,
    /// reset whenever the step residual grows), as for ARAP's local-global solver (Peng et al.,
    /// 2018): its fixed point is the same, reached in tens instead of hundreds of iterations at
    /// small β.
    pub fn simulate(&self, beta: f64, pins: &[Pin]) -> Result<Simulation> {
        self.simulate_from(beta, pins, None)
    }

    /// [`ShapeMatching::simulate`] started from `start` (e.g. the equilibrium of a nearby β,
    /// which saves iterations) instead of the rest shape; the fixed nodes are re-imposed.
    /// `Err` if `start` has the wrong length or non-finite positions.
    pub fn simulate_from(
        &self,
        beta: f64,
        pins: &[Pin],
        start: Option<&[[f64; 3]]>,
    ) -> Result<Simulation> {
        Self::check_beta(beta)?;
        let (fixed, at) = self.constraints(pins)?;
        let n = self.rest.len();
        let mut x = at.clone();
        if let Some(start) = start {
            if start.len() != n || !start.iter().flatten().all(|v| v.is_finite()) {
                return Err(DeformError::Config(
                    "start: wrong length or not finite".into(),
                ));
            }
            for (xi, (s, &f)) in x.iter_mut().zip(start.iter().zip(&fixed)) {
                if !f {
                    *xi = Vector3::from(*s);
                }
            }
        }
        let lu = self.system(beta, &fixed)?;
        let mut gx = vec![Vector3::zeros(); n];
        let mut rhs = vec![[0.0; 3]; n];
        let mut anderson = Anderson::new(ANDERSON_DEPTH);
        let (mut iterations, mut converged) = (0, false);
        while iterations < self.cfg.max_iterations {
            iterations += 1;
            self.local_global(&lu, beta, (&fixed, &at), &x, &mut rhs, &mut gx);
            let moved = x
                .iter()
                .zip(&gx)
                .map(|(a, b)| (a - b).norm())
                .fold(0.0f64, f64::max);
            if !moved.is_finite() {
                return Err(DeformError::NonFinite("simulation diverged".into()));
            }
            if moved < self.cfg.tolerance_m {
                converged = true;
                x.copy_from_slice(&gx);
                break;
            }
            anderson.step(&mut x, &gx);
        }
        if !converged {
            x.copy_from_slice(&gx);
        }
        let mut g = vec![Vector3::zeros(); n];
        self.goals_into(&x, beta, &mut g);
        let residual_m = (0..n)
            .filter(|&i| !fixed[i])
            .map(|i| (g[i] - x[i]).norm())
            .fold(0.0, f64::max);
        Ok(Simulation {
            positions: x.iter().map(|v| [v.x, v.y, v.z]).collect(),
            iterations,
            converged,
            residual_m,
        })
    }
}

/// Largest cluster (nodes) the solver's stack buffers hold: 9×9 (cluster side ≤ 9).
pub const MAX_CLUSTER_NODES: usize = 81;

/// Past steps kept by the Anderson acceleration of [`ShapeMatching::simulate`] (our choice).
pub const ANDERSON_DEPTH: usize = 6;

/// Anderson acceleration (type II) of a fixed-point iteration x ← G(x) on flat vectors.
struct Anderson {
    depth: usize,
    /// Past differences of residuals f = G(x) − x and of G(x), newest last.
    df: Vec<Vec<f64>>,
    dg: Vec<Vec<f64>>,
    prev: Option<(Vec<f64>, Vec<f64>, f64)>,
}

impl Anderson {
    fn new(depth: usize) -> Self {
        Self {
            depth,
            df: Vec::new(),
            dg: Vec::new(),
            prev: None,
        }
    }

    /// Replaces x by the accelerated next iterate, given G(x).
    fn step(&mut self, x: &mut [Vector3<f64>], gx: &[Vector3<f64>]) {
        let g: Vec<f64> = gx.iter().flat_map(|v| [v.x, v.y, v.z]).collect();
        let f: Vec<f64> = x
            .iter()
            .zip(gx)
            .flat_map(|(a, b)| {
                let d = b - a;
                [d.x, d.y, d.z]
            })
            .collect();
        let fnorm = f.iter().map(|v| v * v).sum::<f64>();
        if let Some((pf, pg, pnorm)) = self.prev.take() {
            if fnorm > pnorm {
                // The residual grew: forget the history, take the plain step.
                self.df.clear();
                self.dg.clear();
            } else {
                self.df
                    .push(f.iter().zip(&pf).map(|(a, b)| a - b).collect());
                self.dg
                    .push(g.iter().zip(&pg).map(|(a, b)| a - b).collect());
                if self.df.len() > self.depth {
                    self.df.remove(0);
                    self.dg.remove(0);
                }
            }
        }
        let mut next = g.clone();
        let m = self.df.len();
        if m > 0 {
            // γ = argmin ‖f − ΔF γ‖ by the normal equations (m ≤ depth), lightly regularised.
            let mut a = nalgebra::DMatrix::<f64>::zeros(m, m);
            let mut b = nalgebra::DVector::<f64>::zeros(m);
            for i in 0..m {
                b[i] = dot(&self.df[i], &f);
                for j in 0..=i {
                    let v = dot(&self.df[i], &self.df[j]);
                    a[(i, j)] = v;
                    a[(j, i)] = v;
                }
            }
            let tr = a.trace();
            for i in 0..m {
                a[(i, i)] += 1e-10 * tr + f64::MIN_POSITIVE;
            }
            if let Some(gamma) = a.cholesky().map(|c| c.solve(&b)) {
                for (j, dg) in self.dg.iter().enumerate() {
                    for (nv, d) in next.iter_mut().zip(dg) {
                        *nv -= gamma[j] * d;
                    }
                }
            } else {
                self.df.clear();
                self.dg.clear();
            }
        }
        for (xi, c) in x.iter_mut().zip(next.chunks_exact(3)) {
            *xi = Vector3::new(c[0], c[1], c[2]);
        }
        self.prev = Some((f, g, fnorm));
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
