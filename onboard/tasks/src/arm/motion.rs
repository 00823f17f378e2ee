//! The free motion of the touch: home to the standoff pose, jerk-limited by Ruckig and
//! sampled at the control period — at start-up, when the task is built, never in a cycle: the
//! crates.io `ruckig` bindings allocate in every call (see `crate::formation::trajectory`).
//! The motion starts from the robot file's home pose, which the arm must be at (the task
//! checks it before it moves); the loop then reads one precomputed sample per cycle.

use arm::JOINTS;
use ruckig::{InputParameter, Ruckig, Trajectory};

/// Per-joint limits of the motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionLimits {
    /// rad/s.
    pub velocity: f64,
    /// rad/s².
    pub acceleration: f64,
    /// rad/s³.
    pub jerk: f64,
}

/// The samples from `from` to `to` (both at rest), one per `period_s`, the last at `to`.
pub fn joint_motion(
    from: &[f64; JOINTS],
    to: &[f64; JOINTS],
    limits: &MotionLimits,
    period_s: f64,
) -> Result<Vec<[f64; JOINTS]>, String> {
    let mut otg = Ruckig::new_direct_and_offline(JOINTS);
    let mut traj = Trajectory::new_direct(JOINTS);
    let mut input = InputParameter::new(JOINTS);
    input.max_velocity = vec![limits.velocity; JOINTS];
    input.max_acceleration = vec![limits.acceleration; JOINTS];
    input.max_jerk = vec![limits.jerk; JOINTS];
    for k in 0..JOINTS {
        input.current_position[k] = from[k];
        input.current_velocity[k] = 0.0;
        input.current_acceleration[k] = 0.0;
        input.target_position[k] = to[k];
        input.target_velocity[k] = 0.0;
        input.target_acceleration[k] = 0.0;
    }
    let r = otg.calculate(&mut input, &mut traj);
    if !matches!(r, ruckig::Result::Working | ruckig::Result::Finished) {
        return Err(format!("Ruckig could not plan the free motion: {r:?}"));
    }
    let d = traj.get_duration();
    let n = (d / period_s).ceil() as usize;
    let mut out = Vec::with_capacity(n + 1);
    for i in 1..=n {
        let (p, _, _) = traj.at_time((i as f64 * period_s).min(d));
        let mut q = [0.0; JOINTS];
        for (qk, pk) in q.iter_mut().zip(&p) {
            *qk = *pk;
        }
        out.push(q);
    }
    out.push(*to);
    Ok(out)
}
