//! Shape matching (annex E §III-B): rest shapes kept, rigid motions recovered, the fast solver's
//! equilibrium equal to the reference's PBD iteration.

mod common;

use deform::{ClusterModel, HeightGrid, Mode, Pin, ShapeMatching, SimConfig};
use nalgebra::{Rotation3, Vector3};

fn max_dist(a: &[[f64; 3]], b: &[Vector3<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (Vector3::from(*p) - q).norm())
        .fold(0.0, f64::max)
}

#[test]
fn no_push_keeps_the_rest_shape() {
    let grid = common::bumpy(0.1, 11);
    for mode in [Mode::Linear, Mode::Quadratic] {
        let sm = ShapeMatching::new(
            &grid,
            SimConfig {
                mode,
                ..SimConfig::default()
            },
        )
        .expect("sm");
        for beta in [0.0, 0.5, 1.0] {
            let sim = sm.simulate(beta, &[]).expect("sim");
            assert!(sim.converged);
            let d = max_dist(&sim.positions, sm.rest());
            assert!(d < 1e-9, "{mode:?} β = {beta}: moved {d} m");
        }
    }
}

#[test]
fn rigid_motion_of_a_cluster_is_recovered_exactly() {
    let grid = common::bumpy(0.01, 3);
    let rest: Vec<Vector3<f64>> = grid.points().into_iter().map(Vector3::from).collect();
    let q = Rotation3::from_euler_angles(0.4, -0.3, 1.2).into_inner();
    let shift = Vector3::new(0.1, -0.2, 0.05);
    let moved: Vec<Vector3<f64>> = rest.iter().map(|p| q * p + shift).collect();
    for mode in [Mode::Linear, Mode::Quadratic] {
        let model = ClusterModel::new(&rest, mode, 1e-3).expect("model");
        let fit = model.fit(&moved);
        assert!((fit.r - q).norm() < 1e-10, "{mode:?}: R = {}", fit.r);
        assert!((fit.r.determinant() - 1.0).abs() < 1e-12);
        let t0 = rest.iter().sum::<Vector3<f64>>() / rest.len() as f64;
        assert!((fit.t - (q * t0 + shift)).norm() < 1e-12);
        for beta in [0.0, 0.3, 1.0] {
            let g = model.goals(&moved, beta);
            let err = g
                .iter()
                .zip(&moved)
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max);
            assert!(err < 1e-12, "{mode:?} β = {beta}: goal error {err} m");
        }
    }
}

#[test]
fn flat_cluster_rigid_motion_too() {
    // s_z = 0: A_s is singular without the regularisation; rigid motions must stay exact.
    let grid = common::flat(0.01, 3);
    let rest: Vec<Vector3<f64>> = grid.points().into_iter().map(Vector3::from).collect();
    let q = Rotation3::from_euler_angles(-0.7, 0.2, 0.5).into_inner();
    let moved: Vec<Vector3<f64>> = rest.iter().map(|p| q * p).collect();
    for mode in [Mode::Linear, Mode::Quadratic] {
        let model = ClusterModel::new(&rest, mode, 1e-3).expect("model");
        assert!((model.fit(&moved).r - q).norm() < 1e-9);
        let g = model.goals(&moved, 0.7);
        let err = g
            .iter()
            .zip(&moved)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        assert!(err < 1e-12, "{mode:?}: {err}");
    }
}

#[test]
fn beta_one_quadratic_reproduces_a_bent_cluster() {
    // A flat cluster bent into z = a·x² + b·x·y. Centred quadratic terms: the fit at β = 1
    // follows it exactly, the rigid one (β = 0) does not. The literal s̄ of eq. 11 (the
    // reference's): not kept.
    let grid = common::flat(0.02, 3);
    let rest: Vec<Vector3<f64>> = grid.points().into_iter().map(Vector3::from).collect();
    let bent: Vec<Vector3<f64>> = rest
        .iter()
        .map(|p| Vector3::new(p.x, p.y, 5.0 * p.x * p.x + 3.0 * p.x * p.y))
        .collect();
    let err = |mode: Mode, beta: f64| {
        let model = ClusterModel::new(&rest, mode, 1e-6).expect("model");
        let g = model.goals(&bent, beta);
        let d: Vec<Vector3<f64>> = g.iter().zip(&bent).map(|(a, b)| a - b).collect();
        let max = d.iter().map(|v| v.norm()).fold(0.0, f64::max);
        (max, d)
    };
    assert!(err(Mode::QuadraticCentred, 0.0).0 > 1e-4);
    assert!(err(Mode::QuadraticCentred, 1.0).0 < 1e-8);
    // Literal: the parabola is not kept; the centre node's goal is off by mean(5x²) =
    // 5·(2/3)·(1 cm)² = 0.333 mm, and the goals' centroid leaves t.
    let (max, d) = err(Mode::Quadratic, 1.0);
    assert!((max - 5.0 * 2.0 / 3.0 * 1e-4).abs() < 1e-8, "{max}");
    let mean_z = d.iter().map(|v| v.z).sum::<f64>() / d.len() as f64;
    assert!(mean_z > 5e-5, "goal centroid shift {mean_z}");
}

#[test]
fn fast_solver_reaches_the_pbd_fixed_point() {
    let grid = common::bumpy(0.05, 11);
    let pin = Pin {
        node: grid.index(5, 5),
        position: {
            let [x, y, z] = grid.node(grid.index(5, 5));
            [x, y, z - 0.004]
        },
    };
    for (mode, beta) in [
        (Mode::Quadratic, 0.0),
        (Mode::Quadratic, 0.6),
        (Mode::Linear, 0.4),
    ] {
        let cfg = SimConfig {
            mode,
            tolerance_m: 1e-10,
            max_iterations: 300,
            ..SimConfig::default()
        };
        let sm = ShapeMatching::new(&grid, cfg).expect("sm");
        let sim = sm.simulate(beta, &[pin]).expect("sim");
        assert!(
            sim.converged,
            "{mode:?} β = {beta}: {} iterations",
            sim.iterations
        );
        assert!(sim.residual_m < 1e-8, "residual {}", sim.residual_m);
        // The reference's iteration from the same start.
        let mut p: Vec<Vector3<f64>> = sm.rest().to_vec();
        p[pin.node] = Vector3::from(pin.position);
        for _ in 0..20_000 {
            sm.pbd_step(&mut p, beta, 1.0, &[pin]).expect("step");
        }
        let d = max_dist(&sim.positions, &p);
        assert!(
            d < 1e-6,
            "{mode:?} β = {beta}: PBD and fast solver differ by {d} m"
        );
    }
}

#[test]
fn literal_quadratic_dent_narrows_with_beta() {
    // What β does on a pushed flat patch: at the same pinned depth, with the literal s̄ a larger
    // β gives a more local dent; with centred quadratic terms the shape hardly changes.
    let grid: HeightGrid = common::flat(0.2, 21);
    let c = grid.index(10, 10);
    let pin = Pin {
        node: c,
        position: [0.1, 0.1, -0.01],
    };
    let at = |mode: Mode, beta: f64| {
        let sm = ShapeMatching::new(
            &grid,
            SimConfig {
                mode,
                ..SimConfig::default()
            },
        )
        .expect("sm");
        sm.simulate(beta, &[pin]).expect("sim").positions[grid.index(14, 10)][2]
    };
    let z: Vec<f64> = [0.0, 0.5, 0.9].map(|b| at(Mode::Quadratic, b)).to_vec();
    assert!(
        z[0] < z[1] && z[1] < z[2] && z[2] < 0.0,
        "literal, z 4 cm out: {z:?}"
    );
    assert!(
        z[2] - z[0] > 0.002,
        "literal: β moves the flank by > 2 mm: {z:?}"
    );
    // Centred quadratic terms: β moves the same point by less than 0.5 mm.
    let zc: Vec<f64> = [0.0, 0.5, 0.9]
        .map(|b| at(Mode::QuadraticCentred, b))
        .to_vec();
    assert!(
        (zc[2] - zc[0]).abs() < 0.0005,
        "centred, z 4 cm out: {zc:?}"
    );
}
