//! The CBP functions of annex A eqs. 14-16 and their time derivatives, eqs. 17-19. The QP rows
//! in `qp.rs` are their gradients; the tests check both against finite differences.
// Some are used only by the tests, which hold the QP rows to them.
#![cfg_attr(not(test), allow(dead_code))]

use crate::geom::{Point, Pose, rotate, rotate_perp};
use crate::state::{THETA, robot_index};

/// f_A(q) = ‖p_vs − p_goal‖² + (θ_vs − θ_goal)², annex A eq. 14; the heading difference is
/// wrapped to (-π, π] so the formation turns the short way.
pub(crate) fn f_a(q: &[f64], goal: &Pose) -> f64 {
    let dt = hal::angle::wrap(q[THETA] - goal.theta);
    (q[0] - goal.x).powi(2) + (q[1] - goal.y).powi(2) + dt * dt
}

/// ḟ_A = 2(p_vs − p_goal)ᵀu_vs + 2(θ_vs − θ_goal)ω_vs, annex A eq. 17.
pub(crate) fn f_a_dot(q: &[f64], u: &[f64], goal: &Pose) -> f64 {
    let dt = hal::angle::wrap(q[THETA] - goal.theta);
    2.0 * (q[0] - goal.x) * u[0] + 2.0 * (q[1] - goal.y) * u[1] + 2.0 * dt * u[THETA]
}

/// e_i = p_i − p_vs − R(θ)d_i, the residual whose squared norm is f_Bi.
fn residual(q: &[f64], d: &Point, i: usize) -> [f64; 2] {
    let r = rotate(q[THETA], d.xy());
    let k = robot_index(i);
    [q[k] - q[0] - r[0], q[k + 1] - q[1] - r[1]]
}

/// f_Bi(q) = ‖p_i − p_vs − R(θ)d_i‖², annex A eq. 15 (zero when robot i is in its slot).
pub(crate) fn f_b(q: &[f64], d: &Point, i: usize) -> f64 {
    let e = residual(q, d, i);
    e[0] * e[0] + e[1] * e[1]
}

/// ḟ_Bi = 2(p_i − p_vs − R(θ)d_i)ᵀ(u_i − u_vs − R(θ + π/2)d_i ω_vs), annex A eq. 18.
pub(crate) fn f_b_dot(q: &[f64], u: &[f64], d: &Point, i: usize) -> f64 {
    let e = residual(q, d, i);
    let rp = rotate_perp(q[THETA], d.xy());
    let k = robot_index(i);
    let w = u[THETA];
    2.0 * (e[0] * (u[k] - u[0] - rp[0] * w) + e[1] * (u[k + 1] - u[1] - rp[1] * w))
}

/// f_Cik(q) = ‖p_i − p_obs-k‖² − r_k², annex A eq. 16 (≥ 0 outside the disk of radius `r`).
pub(crate) fn f_c(q: &[f64], i: usize, obs: [f64; 2], r: f64) -> f64 {
    let k = robot_index(i);
    (q[k] - obs[0]).powi(2) + (q[k + 1] - obs[1]).powi(2) - r * r
}

/// ḟ_Cik = 2(p_i − p_obs-k)ᵀu_i, annex A eq. 19.
pub(crate) fn f_c_dot(q: &[f64], u: &[f64], i: usize, obs: [f64; 2]) -> f64 {
    let k = robot_index(i);
    2.0 * ((q[k] - obs[0]) * u[k] + (q[k + 1] - obs[1]) * u[k + 1])
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Central difference of f along q̇ = u: (f(q + hu) − f(q − hu)) / 2h.
    fn fd(f: impl Fn(&[f64]) -> f64, q: &[f64], u: &[f64]) -> f64 {
        let h = 1e-6;
        let plus: Vec<f64> = q.iter().zip(u).map(|(a, b)| a + h * b).collect();
        let minus: Vec<f64> = q.iter().zip(u).map(|(a, b)| a - h * b).collect();
        (f(&plus) - f(&minus)) / (2.0 * h)
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        let formation = crate::world::World::paper_formation();
        let n = 3 + 2 * formation.len();
        for _ in 0..200 {
            let q: Vec<f64> = (0..n).map(|_| rng.random_range(-3.0..3.0)).collect();
            let u: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            // Keep θ − θ_goal away from ±π, where the wrap makes f_A non-smooth.
            let goal = Pose::new(
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
                q[THETA] + 0.5,
            );
            let tol = |x: f64| 1e-6 * (1.0 + x.abs());
            let (a, b) = (f_a_dot(&q, &u, &goal), fd(|q| f_a(q, &goal), &q, &u));
            assert!((a - b).abs() < tol(b), "eq. 17: {a} vs {b}");
            for (i, d) in formation.iter().enumerate() {
                let (a, b) = (f_b_dot(&q, &u, d, i), fd(|q| f_b(q, d, i), &q, &u));
                assert!((a - b).abs() < tol(b), "eq. 18 robot {i}: {a} vs {b}");
                let obs = [rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)];
                let (a, b) = (f_c_dot(&q, &u, i, obs), fd(|q| f_c(q, i, obs, 0.5), &q, &u));
                assert!((a - b).abs() < tol(b), "eq. 19 robot {i}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn f_b_is_zero_in_formation_and_f_c_sign_follows_clearance() {
        let formation = crate::world::World::paper_formation();
        let pose = Pose::new(1.0, 2.0, 0.7);
        let s = crate::state::State::in_formation(pose, &formation);
        for (i, d) in formation.iter().enumerate() {
            assert!(f_b(&s.q, d, i).abs() < 1e-24);
        }
        assert!(f_c(&s.q, 0, [1.0, 2.4], 0.5) < 0.0);
        assert!(f_c(&s.q, 0, [1.0, 2.6], 0.5) > 0.0);
    }
}
