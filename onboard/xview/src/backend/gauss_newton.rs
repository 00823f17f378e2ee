//! The MAP estimate of annex G eq. (1) by Gauss-Newton: the query's robot poses c_i (4-DoF) and
//! its matched vertices p_j, under odometry constraints Θ_O between consecutive poses,
//! robot-to-vertex observation constraints Θ_V and matching constraints Θ_M to the database.
//!
//! Vertices without an accepted match are left out: their only constraints are their own
//! observations, which they would satisfy exactly without moving any pose.

use std::collections::HashMap;

use nalgebra::{DMatrix, DVector, Point3, Vector3};

use super::pose::{Pose4, drot_t, rot, wrap};
use crate::XViewError;
use crate::config::BackEndConfig;
use crate::graph::{SemanticGraph, yaw_only};
use crate::matching::Match;

/// The optimised query in the database frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// Every frame's body pose.
    pub poses: Vec<Pose4>,
    /// The matched vertices' positions, by query vertex.
    pub vertices: HashMap<usize, Point3<f64>>,
    /// Iterations run.
    pub iterations: usize,
}

/// Accumulates wᵢ Jᵀ J and wᵢ Jᵀ r of residual rows, Jacobian columns given sparsely.
struct Normal {
    h: DMatrix<f64>,
    g: DVector<f64>,
}

impl Normal {
    /// One 3-row residual: `cols` pairs a variable index with its Jacobian column.
    fn add3(&mut self, r: &Vector3<f64>, cols: &[(usize, Vector3<f64>)], w: f64) {
        for &(i, ji) in cols {
            self.g[i] += w * ji.dot(r);
            for &(k, jk) in cols {
                self.h[(i, k)] += w * ji.dot(&jk);
            }
        }
    }

    /// One scalar residual.
    fn add1(&mut self, r: f64, cols: &[(usize, f64)], w: f64) {
        for &(i, ji) in cols {
            self.g[i] += w * ji * r;
            for &(k, jk) in cols {
                self.h[(i, k)] += w * ji * jk;
            }
        }
    }
}

/// Columns of a 3-vector's Jacobian block (a matrix) at variables `at..at + 3`.
fn block(at: usize, m: &nalgebra::Matrix3<f64>) -> [(usize, Vector3<f64>); 3] {
    [
        (at, m.column(0).into()),
        (at + 1, m.column(1).into()),
        (at + 2, m.column(2).into()),
    ]
}

/// Optimises from `init` (the RANSAC consensus) over the inlier matches to `database`.
pub fn optimise(
    query: &SemanticGraph,
    database: &SemanticGraph,
    inliers: &[Match],
    init: &Pose4,
    config: &BackEndConfig,
) -> Result<Solution, XViewError> {
    let nf = query.poses.len();
    if nf == 0 {
        return Err(XViewError::EmptyQuery);
    }
    // Variables: 4 per frame (x, y, z, yaw), then 3 per matched vertex.
    let mut slot: HashMap<usize, usize> = HashMap::new();
    for m in inliers {
        let next = 4 * nf + 3 * slot.len();
        slot.entry(m.query).or_insert(next);
    }
    let n = 4 * nf + 3 * slot.len();
    let mut x = DVector::zeros(n);
    let odom: Vec<Pose4> = query
        .poses
        .iter()
        .map(|p| Pose4::from_isometry(&yaw_only(p)))
        .collect();
    for (i, o) in odom.iter().enumerate() {
        let c = init.compose(o);
        x.fixed_rows_mut::<3>(4 * i).copy_from(&c.t);
        x[4 * i + 3] = c.yaw;
    }
    for (&v, &s) in &slot {
        let p = init.apply(&query.vertices[v].position);
        x.fixed_rows_mut::<3>(s).copy_from(&p.coords);
    }
    let w_odom_t = 1.0 / config.odometry_sigma_m.powi(2);
    let w_odom_r = 1.0 / config.odometry_sigma_rad.powi(2);
    let w_obs = 1.0 / config.observation_sigma_m.powi(2);
    let w_reobs = 1.0 / config.reobservation_sigma_m.powi(2);
    let w_match = 1.0 / config.match_sigma_m.powi(2);
    let mut iterations = 0;
    for _ in 0..config.gauss_newton_iterations {
        iterations += 1;
        let mut ne = Normal {
            h: DMatrix::zeros(n, n),
            g: DVector::zeros(n),
        };
        let t = |x: &DVector<f64>, i: usize| -> Vector3<f64> { x.fixed_rows::<3>(4 * i).into() };
        // Θ_O: e = R(θ_i)ᵀ (t_{i+1} - t_i) - Δt, and θ_{i+1} - θ_i - Δθ.
        for i in 0..nf.saturating_sub(1) {
            let (a, b) = (odom[i], odom[i + 1]);
            let dt = rot(a.yaw).transpose() * (b.t - a.t);
            let dyaw = wrap(b.yaw - a.yaw);
            let (ti, tj, yi) = (t(&x, i), t(&x, i + 1), x[4 * i + 3]);
            let rt = rot(yi).transpose();
            let r = rt * (tj - ti) - dt;
            let mut cols: Vec<(usize, Vector3<f64>)> = Vec::with_capacity(7);
            cols.extend(block(4 * i, &(-rt)));
            cols.extend(block(4 * (i + 1), &rt));
            cols.push((4 * i + 3, drot_t(yi) * (tj - ti)));
            ne.add3(&r, &cols, w_odom_t);
            let ry = wrap(x[4 * (i + 1) + 3] - yi - dyaw);
            ne.add1(ry, &[(4 * (i + 1) + 3, 1.0), (4 * i + 3, -1.0)], w_odom_r);
        }
        // Θ_V: e = R(θ_i)ᵀ (p_j - t_i) - z_ij.
        for o in &query.observations {
            let Some(&s) = slot.get(&o.vertex) else {
                continue;
            };
            let (ti, yi) = (t(&x, o.frame), x[4 * o.frame + 3]);
            let p: Vector3<f64> = x.fixed_rows::<3>(s).into();
            let rt = rot(yi).transpose();
            let r = rt * (p - ti) - o.relative;
            let mut cols: Vec<(usize, Vector3<f64>)> = Vec::with_capacity(7);
            cols.extend(block(4 * o.frame, &(-rt)));
            cols.push((4 * o.frame + 3, drot_t(yi) * (p - ti)));
            cols.extend(block(s, &rt));
            ne.add3(&r, &cols, if o.first { w_obs } else { w_reobs });
        }
        // Θ_M: e = p_j - q_k.
        for m in inliers {
            let s = slot[&m.query];
            let p: Vector3<f64> = x.fixed_rows::<3>(s).into();
            let r = p - database.vertices[m.database].position.coords;
            ne.add3(&r, &block(s, &nalgebra::Matrix3::identity()), w_match);
        }
        // A tiny damping keeps the step defined where a yaw is only weakly observed.
        for k in 0..n {
            ne.h[(k, k)] += 1e-9 * (1.0 + ne.h[(k, k)]);
        }
        let chol = ne.h.cholesky().ok_or(XViewError::BackEnd(
            "normal equations not positive definite",
        ))?;
        let step = chol.solve(&(-&ne.g));
        if !step.iter().all(|v| v.is_finite()) {
            return Err(XViewError::BackEnd("non-finite Gauss-Newton step"));
        }
        x += &step;
        if step.norm() < 1e-6 {
            break;
        }
    }
    let poses = (0..nf)
        .map(|i| Pose4 {
            t: x.fixed_rows::<3>(4 * i).into(),
            yaw: wrap(x[4 * i + 3]),
        })
        .collect();
    let vertices = slot
        .iter()
        .map(|(&v, &s)| (v, Point3::from(Vector3::from(x.fixed_rows::<3>(s)))))
        .collect();
    Ok(Solution {
        poses,
        vertices,
        iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::XViewConfig;
    use crate::graph::{Observation, Vertex};
    use nalgebra::Isometry3;

    /// A query of 10 poses on an arc observing 12 vertices; the database is the same world moved
    /// by `truth`.
    fn scene(truth: &Pose4) -> (SemanticGraph, SemanticGraph, Vec<Match>) {
        let poses: Vec<Isometry3<f64>> = (0..10)
            .map(|i| {
                let a = i as f64 * 0.1;
                Isometry3::new(Vector3::new(3.0 * i as f64, a * 5.0, 0.0), Vector3::z() * a)
            })
            .collect();
        let vertices: Vec<Vertex> = (0..12)
            .map(|k| Vertex {
                class: 1,
                position: Point3::new(
                    k as f64 * 3.0,
                    if k % 2 == 0 { 10.0 } else { -8.0 },
                    k as f64 % 3.0,
                ),
            })
            .collect();
        let mut observations = Vec::new();
        for (v, vert) in vertices.iter().enumerate() {
            for (f, pose) in poses.iter().enumerate() {
                if (f as i64 - v as i64).abs() <= 2 {
                    let y = yaw_only(pose);
                    observations.push(Observation {
                        frame: f,
                        vertex: v,
                        relative: y.inverse_transform_vector(
                            &(vert.position.coords - y.translation.vector),
                        ),
                        first: (f as i64) == (v as i64 - 2).max(0),
                    });
                }
            }
        }
        let query = SemanticGraph {
            vertices: vertices.clone(),
            poses,
            observations,
            ..SemanticGraph::default()
        };
        let database = SemanticGraph::from_parts(
            vertices
                .iter()
                .map(|v| Vertex {
                    class: v.class,
                    position: truth.apply(&v.position),
                })
                .collect(),
            &[],
        );
        let matches = (0..12)
            .map(|k| Match {
                query: k,
                database: k,
                similarity: 1.0,
            })
            .collect();
        (query, database, matches)
    }

    #[test]
    fn recovers_a_known_transform_from_exact_matches() {
        let truth = Pose4 {
            t: Vector3::new(200.0, -75.0, 1.5),
            yaw: -2.2,
        };
        let (q, d, m) = scene(&truth);
        let init = Pose4 {
            t: truth.t + Vector3::new(6.0, -4.0, 1.0),
            yaw: truth.yaw + 0.25,
        };
        let cfg = XViewConfig::airsim(vec![1]).back_end;
        let s = optimise(&q, &d, &m, &init, &cfg).expect("solvable");
        for (i, p) in q.poses.iter().enumerate() {
            let expect = truth.compose(&Pose4::from_isometry(p));
            assert!(
                (s.poses[i].t - expect.t).norm() < 1e-6,
                "pose {i}: {:?} vs {expect:?}",
                s.poses[i]
            );
            assert!(wrap(s.poses[i].yaw - expect.yaw).abs() < 1e-8);
        }
        assert!(s.iterations < cfg.gauss_newton_iterations, "converged");
    }
}
