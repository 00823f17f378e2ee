//! What the two tactile planners' answers share: an empty answer, stage timing, the finite
//! points of a cloud message.

use std::time::Instant;

use ipc::{PointCloudMsg, TactilePlan};

/// An answer to message `request_seq` with `status` and nothing else (β and variances NaN).
pub fn empty_plan(request_seq: u64, status: u32) -> TactilePlan {
    TactilePlan {
        request_seq,
        status,
        beta: f64::NAN,
        beta_error_m: f64::NAN,
        max_variance: f64::NAN,
        ..TactilePlan::default()
    }
}

/// Milliseconds since `t`.
pub fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// The cloud's points as f64, non-finite ones dropped.
pub fn finite_points(m: &PointCloudMsg) -> Vec<[f64; 3]> {
    m.points()
        .iter()
        .map(|p| p.map(f64::from))
        .filter(|p| p.iter().all(|c| c.is_finite()))
        .collect()
}
