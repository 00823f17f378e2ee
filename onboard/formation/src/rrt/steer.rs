//! SELECT_INPUT of algorithm 1: linear interpolation with collision checking (LI-RRT) and, for
//! CBP-RRT, linear interpolation first with CBP as the fallback (annex A §III).

use crate::cbp::{CbpConfig, CbpFailure, CbpWorkspace, run_cbp_flat};
use crate::geom::{Pose, pose_distance};
use crate::scene::Scene;
use crate::state::{formation_error, pose_of, robot_index, write_in_formation};

/// How a tree edge's motion is stored; linear edges are regenerated on demand with exactly the
/// arithmetic that was collision-checked, CBP edges keep their integrated states.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Edge {
    /// The root has no edge.
    Root,
    /// Samples 1..=`j` of an `n`-sample interpolation from the parent toward `to`, scaled by
    /// `s_max` (< 1 when the horizon cut the motion short).
    Linear {
        to: Pose,
        s_max: f64,
        n: u32,
        j: u32,
    },
    /// The states after the parent's, flat, as CBP integrated them.
    Cbp(Vec<f64>),
}

/// A successful extension.
#[derive(Debug, Clone)]
pub(crate) struct Extension {
    /// The new state.
    pub end: Vec<f64>,
    /// The motion from the parent.
    pub edge: Edge,
    /// Whether the extension came within the reach tolerance of its target.
    pub reached: bool,
}

/// Counters of the work SELECT_INPUT did.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct SteerStats {
    pub cbp_runs: usize,
    pub li_tries: usize,
    /// CBP runs that failed: [QP not solved, collision, no progress, bad input].
    pub cbp_failures: [usize; 4],
}

/// A planned linear interpolation: `n` samples, `s_max` of the way to the target.
fn li_plan(from: &Pose, to: &Pose, cfg: &CbpConfig) -> Option<(f64, u32)> {
    let dxy = (to.x - from.x).hypot(to.y - from.y);
    let dth = hal::angle::wrap(to.theta - from.theta).abs();
    // Time at the speed limits; the slower of translation and rotation sets the pace.
    let t = (dxy / cfg.limits.v_max).max(dth / cfg.limits.omega_max);
    if !(t.is_finite() && t > 1e-12) {
        return None;
    }
    let s_max = (cfg.horizon_s / t).min(1.0);
    let n = ((s_max * t / cfg.dt) - 1e-9).ceil().max(1.0) as u32;
    Some((s_max, n))
}

/// Sample `t` of `n` of the interpolation from state `from` toward `to`: the virtual structure
/// moves on the straight (x, y, θ) line and the robots sit in their slots, with the parent's
/// formation error fading out along the segment.
pub(crate) fn li_sample(
    from: &[f64],
    scene: &Scene,
    to: &Pose,
    s_max: f64,
    n: u32,
    t: u32,
    out: &mut [f64],
) {
    let formation = &scene.world().formation;
    let p0 = pose_of(from);
    let frac = f64::from(t) / f64::from(n);
    let s = s_max * frac;
    let dth = hal::angle::wrap(to.theta - p0.theta);
    let pose = Pose::new(
        p0.x + s * (to.x - p0.x),
        p0.y + s * (to.y - p0.y),
        hal::angle::wrap(p0.theta + s * dth),
    );
    write_in_formation(out, pose, formation);
    for i in 0..formation.len() {
        let e = formation_error(from, formation, i);
        let k = robot_index(i);
        out[k] += (1.0 - frac) * e[0];
        out[k + 1] += (1.0 - frac) * e[1];
    }
}

/// The steering machinery of one planner run.
pub(crate) struct Steer<'a> {
    pub scene: &'a Scene,
    pub cfg: CbpConfig,
    ws: CbpWorkspace,
    buf: Vec<f64>,
    traj: Vec<f64>,
    pub stats: SteerStats,
}

impl<'a> Steer<'a> {
    pub fn new(scene: &'a Scene, cfg: CbpConfig) -> Self {
        Self {
            scene,
            cfg,
            ws: CbpWorkspace::new(),
            buf: Vec::new(),
            traj: Vec::new(),
            stats: SteerStats::default(),
        }
    }

    /// QPs solved so far.
    pub fn qp_solves(&self) -> usize {
        self.ws.solves()
    }

    /// Linear interpolation from `from` toward `to` within one horizon, checked at every
    /// sample. Returns the last collision-free state and its edge, the number of samples that
    /// were free, and whether all were.
    pub fn linear(&mut self, from: &[f64], to: &Pose) -> Option<(Extension, bool)> {
        self.stats.li_tries += 1;
        let (s_max, n) = li_plan(&pose_of(from), to, &self.cfg)?;
        self.buf.clear();
        self.buf.resize(from.len(), 0.0);
        let mut j = 0;
        for t in 1..=n {
            li_sample(from, self.scene, to, s_max, n, t, &mut self.buf);
            if self.scene.state_collision(&self.buf).is_some() {
                break;
            }
            j = t;
        }
        if j == 0 {
            return None;
        }
        let full = j == n;
        if j < n {
            li_sample(from, self.scene, to, s_max, n, j, &mut self.buf);
        }
        let reached = full && s_max >= 1.0;
        Some((
            Extension {
                end: self.buf.clone(),
                edge: Edge::Linear {
                    to: *to,
                    s_max,
                    n,
                    j,
                },
                reached,
            },
            full,
        ))
    }

    /// LI-RRT's SELECT_INPUT: the collision-free prefix of the interpolation, if it moves the
    /// formation at least the least useful progress.
    pub fn extend_li(&mut self, from: &[f64], to: &Pose) -> Option<Extension> {
        let (ext, _) = self.linear(from, to)?;
        let moved = pose_distance(&pose_of(from), &pose_of(&ext.end));
        (ext.reached || moved >= self.cfg.min_progress).then_some(ext)
    }

    /// CBP-RRT's SELECT_INPUT: linear interpolation when the whole (horizon-limited) segment is
    /// free, otherwise a CBP run.
    pub fn extend_cbp(&mut self, from: &[f64], to: &Pose) -> Option<Extension> {
        if let Some((ext, true)) = self.linear(from, to) {
            return Some(ext);
        }
        self.stats.cbp_runs += 1;
        let stop = match run_cbp_flat(
            &mut self.ws,
            self.scene,
            from,
            to,
            &self.cfg,
            &mut self.traj,
        ) {
            Ok(stop) => stop,
            Err(f) => {
                let k = match f {
                    CbpFailure::Qp { .. } => 0,
                    CbpFailure::Collision { .. } => 1,
                    CbpFailure::NoProgress { .. } => 2,
                    CbpFailure::BadInput(_) => 3,
                };
                self.stats.cbp_failures[k] += 1;
                return None;
            }
        };
        let n = from.len();
        let end = self.traj[self.traj.len() - n..].to_vec();
        let reached = matches!(stop, crate::cbp::CbpStop::Reached);
        Some(Extension {
            end,
            edge: Edge::Cbp(self.traj[n..].to_vec()),
            reached,
        })
    }

    /// Exact connection for RRT*: the full linear interpolation to `to`, or nothing.
    pub fn connect_exact(&mut self, from: &[f64], to: &Pose) -> Option<Extension> {
        match self.linear(from, to)? {
            (ext, true) if ext.reached => Some(ext),
            _ => None,
        }
    }
}

/// Appends the states of `edge` after the parent state `from` to `out` (flat).
pub(crate) fn edge_states(scene: &Scene, from: &[f64], edge: &Edge, out: &mut Vec<f64>) {
    match edge {
        Edge::Root => {}
        Edge::Linear { to, s_max, n, j } => {
            let len = from.len();
            for t in 1..=*j {
                let start = out.len();
                out.resize(start + len, 0.0);
                li_sample(from, scene, to, *s_max, *n, t, &mut out[start..]);
            }
        }
        Edge::Cbp(states) => out.extend_from_slice(states),
    }
}

/// Length of an edge in the (x, y, θ) metric, the RRT* cost.
pub(crate) fn edge_cost(scene: &Scene, from: &[f64], edge: &Edge) -> f64 {
    match edge {
        Edge::Root => 0.0,
        Edge::Linear { to, s_max, n, j } => {
            let mut end = vec![0.0; from.len()];
            li_sample(from, scene, to, *s_max, *n, *j, &mut end);
            pose_distance(&pose_of(from), &pose_of(&end))
        }
        Edge::Cbp(states) => {
            let n = from.len();
            let mut prev = pose_of(from);
            let mut sum = 0.0;
            for c in states.chunks_exact(n) {
                let p = pose_of(c);
                sum += pose_distance(&prev, &p);
                prev = p;
            }
            sum
        }
    }
}
