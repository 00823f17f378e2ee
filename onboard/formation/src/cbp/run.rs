//! CBP over one SELECT_INPUT horizon: repeated steps from a state toward a target for up to
//! 5 s (annex A §III, §IV), with a collision check of every robot at every step.

use super::CbpConfig;
use super::qp::{CbpWorkspace, QpError, cbp_step};
use crate::geom::{Pose, pose_distance};
use crate::scene::Scene;
use crate::state::{State, THETA, pose_of, state_len};

/// Why a CBP run produced nothing usable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CbpFailure {
    /// A QP could not be solved (typically infeasible: the constraints leave no input).
    #[error("QP failed at step {step}: {source}")]
    Qp {
        /// Step index (0 = the first step from the start state).
        step: usize,
        /// The QP's reason.
        source: QpError,
    },
    /// The integrated state put a robot inside an obstacle's clearance disk.
    #[error("robot {robot} would come within the clearance of obstacle {obstacle} at step {step}")]
    Collision {
        /// Step index.
        step: usize,
        /// Robot index.
        robot: usize,
        /// Obstacle index in the world.
        obstacle: usize,
    },
    /// The virtual structure moved less than the least useful progress.
    #[error("no progress: the virtual structure moved {moved:.4} in (x, y, θ), less than {min}")]
    NoProgress {
        /// Distance moved in the (x, y, θ) metric.
        moved: f64,
        /// The configured least progress.
        min: f64,
    },
    /// The start state or the configuration is unusable.
    #[error("bad CBP input: {0}")]
    BadInput(String),
}

/// How a CBP run that made progress ended.
#[derive(Debug, Clone, PartialEq)]
pub enum CbpStop {
    /// The virtual structure came within the reach tolerance of the target.
    Reached,
    /// The horizon (5 s) ran out.
    TimeLimit,
    /// The formation stopped moving (a local minimum among obstacles).
    Stalled,
    /// A step failed after some progress; the trajectory ends at the last good state.
    Interrupted(CbpFailure),
}

/// A CBP run that made progress.
#[derive(Debug, Clone, PartialEq)]
pub struct CbpRun {
    /// The start state and then the state after every step (0.2 s apart).
    pub trajectory: Vec<State>,
    /// Why the run ended.
    pub stop: CbpStop,
}

impl CbpRun {
    /// The state the run reached (the last of the trajectory; `None` only for a hand-made,
    /// empty run).
    pub fn reached(&self) -> Option<&State> {
        self.trajectory.last()
    }
}

/// Runs CBP from `start` toward `target` for at most one horizon and returns the trajectory or
/// why nothing usable came out.
pub fn run_cbp(
    ws: &mut CbpWorkspace,
    scene: &Scene,
    start: &State,
    target: &Pose,
    cfg: &CbpConfig,
) -> Result<CbpRun, CbpFailure> {
    let mut flat = Vec::new();
    let stop = run_cbp_flat(ws, scene, &start.q, target, cfg, &mut flat)?;
    let n = start.q.len();
    let trajectory = flat
        .chunks_exact(n)
        .map(|c| State::from_q(c.to_vec()))
        .collect();
    Ok(CbpRun { trajectory, stop })
}

/// [`run_cbp`] writing the trajectory into `out` as consecutive q vectors (start included).
pub(crate) fn run_cbp_flat(
    ws: &mut CbpWorkspace,
    scene: &Scene,
    start: &[f64],
    target: &Pose,
    cfg: &CbpConfig,
    out: &mut Vec<f64>,
) -> Result<CbpStop, CbpFailure> {
    cfg.validate().map_err(CbpFailure::BadInput)?;
    let n = state_len(scene.world().formation.len());
    if start.len() != n {
        return Err(CbpFailure::BadInput(format!(
            "state has {} entries, need {n}",
            start.len()
        )));
    }
    out.clear();
    out.extend_from_slice(start);
    let mut next = vec![0.0; n];
    let mut stop = CbpStop::TimeLimit;
    let steps = cfg.steps();
    for step in 0..=steps {
        let cur = &out[out.len() - n..];
        if pose_distance(&pose_of(cur), target) <= cfg.reach_tolerance {
            stop = CbpStop::Reached;
            break;
        }
        if step == steps {
            break;
        }
        let u = match cbp_step(ws, scene, cur, target, cfg) {
            Ok(s) => s.u,
            Err(source) => {
                stop = CbpStop::Interrupted(CbpFailure::Qp { step, source });
                break;
            }
        };
        // q̇ = u integrated over one step (annex A problem 2.4: kinematic points).
        for ((nx, c), v) in next.iter_mut().zip(cur).zip(u) {
            *nx = c + cfg.dt * v;
        }
        next[THETA] = hal::angle::wrap(next[THETA]);
        if let Some((robot, obstacle)) = scene.state_collision(&next) {
            stop = CbpStop::Interrupted(CbpFailure::Collision {
                step,
                robot,
                obstacle,
            });
            break;
        }
        out.extend_from_slice(&next);
        let len = out.len() / n;
        if cfg.stall_window > 0 && len > cfg.stall_window {
            let back = &out[(len - 1 - cfg.stall_window) * n..][..n];
            if pose_distance(&pose_of(back), &pose_of(&next)) < cfg.stall_motion {
                stop = CbpStop::Stalled;
                break;
            }
        }
    }
    let moved = pose_distance(&pose_of(start), &pose_of(&out[out.len() - n..]));
    if stop != CbpStop::Reached && moved < cfg.min_progress {
        return Err(match stop {
            CbpStop::Interrupted(f) => f,
            _ => CbpFailure::NoProgress {
                moved,
                min: cfg.min_progress,
            },
        });
    }
    Ok(stop)
}
