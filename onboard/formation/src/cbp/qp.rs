//! One CBP step: the QP of annex A problem 2.4 (eqs. 11-13) built from eqs. 14-19 and solved
//! with Clarabel, in a workspace that keeps the solver between steps.

use super::functions::{f_b, f_c};
use super::{CbpConfig, FormationConstraint};
use crate::geom::{Pose, rotate_perp};
use crate::scene::Scene;
use crate::state::{formation_error, robot_of, state_len};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// Why one QP gave no input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QpError {
    /// The state, target or configuration is unusable.
    #[error("bad CBP input: {0}")]
    BadInput(String),
    /// Clarabel refused the problem data.
    #[error("QP set-up failed: {0}")]
    Setup(String),
    /// Clarabel ended without a solution (e.g. primal infeasible: no input keeps every
    /// constraint).
    #[error("QP not solved: solver status {status} after {iterations} iterations")]
    NotSolved {
        /// Clarabel's status.
        status: String,
        /// Interior-point iterations spent.
        iterations: u32,
    },
}

/// The input chosen by one CBP step.
#[derive(Debug, Clone, Copy)]
pub struct Step<'a> {
    /// u = q̇ = [u_vs, ω_vs, u_1 … u_M].
    pub u: &'a [f64],
    /// Obstacle rows (robot-obstacle pairs) that entered the QP.
    pub obstacles_in_range: usize,
    /// Interior-point iterations spent.
    pub iterations: u32,
}

/// Row structure of the QP; the solver is kept while it stays the same.
#[derive(Debug, Clone, PartialEq, Default)]
struct Layout {
    robots: usize,
    /// Obstacle rows reserved per robot; unused ones are padded with 0·u ≤ 1.
    caps: Vec<usize>,
    squared: bool,
}

/// Reusable memory of [`cbp_step`]: the Clarabel solver, the sparse matrices and the
/// per-robot obstacle lists. Steps reuse all of it; the solver is rebuilt only when a robot has
/// more obstacles in range than rows reserved for it.
pub struct CbpWorkspace {
    solver: Option<DefaultSolver<f64>>,
    layout: Layout,
    near: Vec<Vec<usize>>,
    vbar: Vec<f64>,
    errors: Vec<[f64; 2]>,
    offsets: Vec<usize>,
    seen: Vec<u32>,
    epoch: u32,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    nzval: Vec<f64>,
    b: Vec<f64>,
    q: Vec<f64>,
    p_diag: Vec<f64>,
    solver_p: Vec<f64>,
    u: Vec<f64>,
    rebuilds: usize,
    solves: usize,
}

impl std::fmt::Debug for CbpWorkspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CbpWorkspace")
            .field("layout", &self.layout)
            .field("rebuilds", &self.rebuilds)
            .field("solves", &self.solves)
            .finish_non_exhaustive()
    }
}

impl Default for CbpWorkspace {
    fn default() -> Self {
        Self::new()
    }
}

impl CbpWorkspace {
    /// An empty workspace; memory is taken on the first step.
    pub fn new() -> Self {
        Self {
            solver: None,
            layout: Layout::default(),
            near: Vec::new(),
            vbar: Vec::new(),
            errors: Vec::new(),
            offsets: Vec::new(),
            seen: Vec::new(),
            epoch: 0,
            colptr: Vec::new(),
            rowval: Vec::new(),
            nzval: Vec::new(),
            b: Vec::new(),
            q: Vec::new(),
            p_diag: Vec::new(),
            solver_p: Vec::new(),
            u: Vec::new(),
            rebuilds: 0,
            solves: 0,
        }
    }

    /// How often the Clarabel solver had to be built anew.
    pub fn rebuilds(&self) -> usize {
        self.rebuilds
    }

    /// How many QPs were solved.
    pub fn solves(&self) -> usize {
        self.solves
    }
}

/// Obstacle rows reserved per robot from the start, chosen: the range rule rarely admits more
/// than four obstacles per robot at annex A densities, so most workspaces never rebuild.
const MIN_ROWS: usize = 4;

/// Speed cap of a robot in [`FormationConstraint::Squared`] mode, chosen: the slot's own speed
/// (v_max + ω_max‖d_i‖) plus v_max to catch up with it.
fn squared_cap(cfg: &CbpConfig, d_norm: f64) -> f64 {
    2.0 * cfg.limits.v_max + cfg.limits.omega_max * d_norm
}

/// One CBP step (annex A problem 2.4): builds the QP for state `q` and target `target` and
/// returns the input u that minimises uᵀQu + ∇f_Aᵀu (eqs. 11, 14, 17) subject to the formation
/// equalities (eqs. 13, 15, 18), the obstacle inequalities ḟ_Cik ≥ −k f_Cik (eqs. 12, 16, 19) and
/// the speed limits.
///
/// Range rule: robot i's speed is bounded by v̄_i (in the default mode the equality gives
/// ‖u_i‖ ≤ v_max + ω_max‖d_i‖ + k_B‖e_i‖), so ḟ_Cik ≥ −2‖p_i − p_k‖v̄_i. Obstacle k therefore
/// enters only when k_C f_Cik < 2‖p_i − p_k‖v̄_i; every other row is implied by the speed limits,
/// so leaving it out changes nothing in the solution.
pub fn cbp_step<'a>(
    ws: &'a mut CbpWorkspace,
    scene: &Scene,
    q: &[f64],
    target: &Pose,
    cfg: &CbpConfig,
) -> Result<Step<'a>, QpError> {
    let world = scene.world();
    let formation = &world.formation;
    let m = formation.len();
    let n = state_len(m);
    if q.len() != n {
        return Err(QpError::BadInput(format!(
            "state has {} entries, {} robots need {n}",
            q.len(),
            m
        )));
    }
    if q.iter().any(|v| !v.is_finite()) || !target.is_finite() {
        return Err(QpError::BadInput("state or target is not finite".into()));
    }
    cfg.validate().map_err(QpError::BadInput)?;
    let squared = cfg.formation == FormationConstraint::Squared;
    let rho_extra = world.clearance + cfg.safety_margin;
    let kc = cfg.k_obstacle;

    // Obstacles in range, per robot (annex A eq. 16 with r_k + clearance + margin).
    ws.near.resize_with(m, Vec::new);
    ws.vbar.resize(m, 0.0);
    ws.errors.resize(m, [0.0; 2]);
    if ws.seen.len() < world.obstacles.len() {
        ws.seen.resize(world.obstacles.len(), 0);
    }
    let mut in_range = 0;
    for i in 0..m {
        let e = formation_error(q, formation, i);
        ws.errors[i] = e;
        let dn = formation[i].norm();
        let vbar = if squared {
            squared_cap(cfg, dn)
        } else {
            // 1 % and 1 µm/s of slack, chosen, cover the solver's equality residual.
            (cfg.limits.v_max + cfg.limits.omega_max * dn + cfg.k_formation * e[0].hypot(e[1]))
                * 1.01
                + 1e-6
        };
        ws.vbar[i] = vbar;
        let rho_max = scene.r_max() + rho_extra;
        let reach = (vbar + (vbar * vbar + kc * kc * rho_max * rho_max).sqrt()) / kc;
        let p = robot_of(q, i);
        ws.epoch = ws.epoch.wrapping_add(1);
        if ws.epoch == 0 {
            ws.seen.iter_mut().for_each(|s| *s = 0);
            ws.epoch = 1;
        }
        let (near, seen, epoch) = (&mut ws.near[i], &mut ws.seen, ws.epoch);
        near.clear();
        let obstacles = &world.obstacles;
        let consider = |k: usize| {
            if seen[k] == epoch {
                return;
            }
            seen[k] = epoch;
            let o = &obstacles[k];
            let d = (p[0] - o.x).hypot(p[1] - o.y);
            let rho = o.r + rho_extra;
            if !cfg.range_rule || kc * (d * d - rho * rho) < 2.0 * d * vbar {
                near.push(k);
            }
        };
        if cfg.range_rule {
            scene.grid().for_each_near(p, reach, consider);
        } else {
            (0..obstacles.len()).for_each(consider);
        }
        in_range += near.len();
    }

    // Keep the solver unless a robot needs more obstacle rows than reserved.
    let mut rebuild = ws.solver.is_none() || ws.layout.robots != m || ws.layout.squared != squared;
    if rebuild {
        ws.layout = Layout {
            robots: m,
            caps: vec![MIN_ROWS; m],
            squared,
        };
    }
    for i in 0..m {
        let need = ws.near[i].len();
        if need > ws.layout.caps[i] {
            // Rows grow in powers of two so the solver is rebuilt only a few times.
            ws.layout.caps[i] = need.next_power_of_two().max(MIN_ROWS);
            rebuild = true;
        }
    }
    let rows = assemble(ws, scene, q, target, cfg);

    if !rebuild {
        rebuild = update_solver(ws).is_err();
    }
    if rebuild {
        build_solver(ws, rows, n)?;
    }
    let Some(solver) = ws.solver.as_mut() else {
        return Err(QpError::Setup("no solver".into()));
    };
    solver.solve();
    ws.solves += 1;
    let status = solver.solution.status;
    let iterations = solver.solution.iterations;
    if !matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
        return Err(QpError::NotSolved {
            status: status.to_string(),
            iterations,
        });
    }
    ws.u.clear();
    ws.u.extend_from_slice(&solver.solution.x);
    if ws.u.iter().any(|v| !v.is_finite()) {
        return Err(QpError::NotSolved {
            status: "non-finite solution".into(),
            iterations,
        });
    }
    Ok(Step {
        u: &ws.u,
        obstacles_in_range: in_range,
        iterations,
    })
}

/// Writes P, q, A and b of the step into the workspace and returns the number of rows.
///
/// Rows: formation equalities (2 per robot, or 1 in squared mode), then the nonnegative rows
/// (ω ≤ ω_max, −ω ≤ ω_max, the obstacle rows of each robot), then the second-order cone
/// ‖u_vs‖ ≤ v_max (and one per robot in squared mode). Clarabel's form is Au + s = b, s ∈ K.
fn assemble(
    ws: &mut CbpWorkspace,
    scene: &Scene,
    q: &[f64],
    target: &Pose,
    cfg: &CbpConfig,
) -> usize {
    let world = scene.world();
    let formation = &world.formation;
    let m = formation.len();
    let squared = ws.layout.squared;
    let theta = q[2];
    let (kb, kc) = (cfg.k_formation, cfg.k_obstacle);
    let rho_extra = world.clearance + cfg.safety_margin;
    let e_rows = if squared { m } else { 2 * m };
    let i0 = e_rows;
    ws.offsets.clear();
    let mut next = i0 + 2;
    for i in 0..m {
        ws.offsets.push(next);
        next += ws.layout.caps[i];
    }
    let s0 = next;
    let rows = s0 + 3 + if squared { 3 * m } else { 0 };

    // Objective, annex A eq. 11 with p = ∇f_A (eq. 17); Clarabel minimises ½uᵀPu + qᵀu, P = 2Q.
    let n = state_len(m);
    ws.p_diag.clear();
    ws.p_diag
        .extend_from_slice(&[2.0 * cfg.q_vs, 2.0 * cfg.q_vs, 2.0 * cfg.q_theta]);
    ws.p_diag
        .extend(std::iter::repeat_n(2.0 * cfg.q_robot, 2 * m));
    ws.q.clear();
    ws.q.resize(n, 0.0);
    ws.q[0] = 2.0 * (q[0] - target.x);
    ws.q[1] = 2.0 * (q[1] - target.y);
    ws.q[2] = 2.0 * hal::angle::wrap(theta - target.theta);

    let CbpWorkspace {
        colptr,
        rowval,
        nzval,
        errors,
        near,
        offsets,
        layout,
        ..
    } = ws;
    let mut a = Csc {
        colptr,
        rowval,
        nzval,
    };
    a.colptr.clear();
    a.rowval.clear();
    a.nzval.clear();
    a.colptr.push(0);
    // Columns u_vs,x and u_vs,y.
    for c in 0..2 {
        for (i, e) in errors.iter().enumerate() {
            if squared {
                a.push(i, -2.0 * e[c]); // eq. 18: −2e_iᵀu_vs
            } else {
                a.push(2 * i + c, -1.0);
            }
        }
        a.push(s0 + 1 + c, -1.0); // s = [v_max, u_vs] ∈ SOC
        a.close();
    }
    // Column ω_vs.
    for (i, e) in errors.iter().enumerate() {
        let rp = rotate_perp(theta, formation[i].xy());
        if squared {
            a.push(i, -2.0 * (e[0] * rp[0] + e[1] * rp[1])); // eq. 18: −2e_iᵀR(θ+π/2)d_i ω
        } else {
            a.push(2 * i, -rp[0]);
            a.push(2 * i + 1, -rp[1]);
        }
    }
    a.push(i0, 1.0);
    a.push(i0 + 1, -1.0);
    a.close();
    // Columns u_i,x and u_i,y.
    let obstacles = &world.obstacles;
    for i in 0..m {
        let p = robot_of(q, i);
        for c in 0..2 {
            if squared {
                a.push(i, 2.0 * errors[i][c]);
            } else {
                a.push(2 * i + c, 1.0);
            }
            for j in 0..layout.caps[i] {
                let v = match near[i].get(j) {
                    // eq. 12 row from eq. 19: −2(p_i − p_obs-k)ᵀu_i ≤ k f_Cik
                    Some(&k) => {
                        -2.0 * (p[c]
                            - if c == 0 {
                                obstacles[k].x
                            } else {
                                obstacles[k].y
                            })
                    }
                    None => 0.0,
                };
                a.push(offsets[i] + j, v);
            }
            if squared {
                a.push(s0 + 3 + 3 * i + 1 + c, -1.0);
            }
            a.close();
        }
    }

    // Right-hand side b.
    let b = &mut ws.b;
    b.clear();
    b.resize(rows, 0.0);
    for (i, e) in errors.iter().enumerate() {
        if squared {
            b[i] = -kb * f_b(q, &formation[i], i); // eq. 13 from eq. 18: ḟ_Bi = −k f_Bi
        } else {
            b[2 * i] = -kb * e[0];
            b[2 * i + 1] = -kb * e[1];
        }
    }
    b[i0] = cfg.limits.omega_max;
    b[i0 + 1] = cfg.limits.omega_max;
    for i in 0..m {
        for j in 0..layout.caps[i] {
            b[offsets[i] + j] = match near[i].get(j) {
                Some(&k) => {
                    let o = &obstacles[k];
                    kc * f_c(q, i, [o.x, o.y], o.r + rho_extra) // k f_Cik, eq. 16
                }
                None => 1.0, // padding row 0·u ≤ 1
            };
        }
    }
    b[s0] = cfg.limits.v_max;
    if squared {
        for i in 0..m {
            b[s0 + 3 + 3 * i] = squared_cap(cfg, formation[i].norm());
        }
    }
    rows
}

/// Column-by-column writer of a CSC matrix.
struct Csc<'v> {
    colptr: &'v mut Vec<usize>,
    rowval: &'v mut Vec<usize>,
    nzval: &'v mut Vec<f64>,
}

impl Csc<'_> {
    /// Adds entry (r, current column); rows must increase within a column.
    fn push(&mut self, r: usize, v: f64) {
        self.rowval.push(r);
        self.nzval.push(v);
    }

    /// Ends the current column.
    fn close(&mut self) {
        self.colptr.push(self.rowval.len());
    }
}

/// Overwrites the data of the kept solver; fails when Clarabel refuses the update.
fn update_solver(ws: &mut CbpWorkspace) -> Result<(), ()> {
    let solver = ws.solver.as_mut().ok_or(())?;
    if ws.solver_p != ws.p_diag {
        solver.update_P(&ws.p_diag).map_err(|_| ())?;
        ws.solver_p.clone_from(&ws.p_diag);
    }
    solver.update_q(&ws.q).map_err(|_| ())?;
    solver.update_A(&ws.nzval).map_err(|_| ())?;
    solver.update_b(&ws.b).map_err(|_| ())?;
    Ok(())
}

/// Builds a new Clarabel solver for the assembled data.
fn build_solver(ws: &mut CbpWorkspace, rows: usize, n: usize) -> Result<(), QpError> {
    ws.rebuilds += 1;
    let p = CscMatrix::new(n, n, (0..=n).collect(), (0..n).collect(), ws.p_diag.clone());
    let a = CscMatrix::new(
        rows,
        n,
        ws.colptr.clone(),
        ws.rowval.clone(),
        ws.nzval.clone(),
    );
    let squared = ws.layout.squared;
    let m = ws.layout.robots;
    let e_rows = if squared { m } else { 2 * m };
    let nonneg = 2 + ws.layout.caps.iter().sum::<usize>();
    let mut cones = vec![
        SupportedConeT::ZeroConeT(e_rows),
        SupportedConeT::NonnegativeConeT(nonneg),
        SupportedConeT::SecondOrderConeT(3),
    ];
    if squared {
        cones.extend(std::iter::repeat_n(SupportedConeT::SecondOrderConeT(3), m));
    }
    // Presolve and zero dropping off: both would forbid the in-place data updates.
    let settings = DefaultSettings::<f64> {
        verbose: false,
        presolve_enable: false,
        input_sparse_dropzeros: false,
        // Chosen: 1e-6 is three orders below the 1 mm safety margin's effect on the step, and
        // saves one or two interior-point iterations over the 1e-8 default.
        tol_gap_abs: 1e-6,
        tol_gap_rel: 1e-6,
        tol_feas: 1e-6,
        // The KKT system has 3 + 2M variables and a few dozen rows and is regularised and
        // well scaled; iterative refinement cost ~40 % of the solve time here for no gain in
        // the accuracy that matters (see benches/cbp_step.rs).
        iterative_refinement_enable: false,
        ..DefaultSettings::default()
    };
    let solver = DefaultSolver::new(&p, &ws.q, &a, &ws.b, &cones, settings)
        .map_err(|e| QpError::Setup(e.to_string()))?;
    ws.solver_p.clone_from(&ws.p_diag);
    ws.solver = Some(solver);
    Ok(())
}
