//! Exact Euclidean distance transform of the obstacle mask (Felzenszwalb & Huttenlocher 2012),
//! giving the robot clearance δ(n) that annex B §III-C.3 uses for its neighbourhood radius.

/// Stand-in for "no obstacle on this line" that keeps the parabola intersections finite.
const FAR: f64 = 1e20;

/// Squared distance transform of one line: `f` holds 0 at obstacles and FAR elsewhere.
fn edt_1d(f: &[f64], out: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    if n == 0 {
        return;
    }
    let mut k = 0;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in 1..n {
        loop {
            let p = v[k];
            let s =
                ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64));
            if s <= z[k] && k > 0 {
                k -= 1;
                continue;
            }
            if s <= z[k] {
                // k == 0: the new parabola dominates from the start.
                v[0] = q;
                z[0] = f64::NEG_INFINITY;
                z[1] = f64::INFINITY;
                break;
            }
            k += 1;
            v[k] = q;
            z[k] = s;
            z[k + 1] = f64::INFINITY;
            break;
        }
    }
    k = 0;
    for (q, o) in out.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let d = q as f64 - v[k] as f64;
        *o = d * d + f[v[k]];
    }
}

/// Distance from each cell centre to the nearest obstacle cell centre, in cells (∞ without any
/// obstacle). `obstacle` is row-major with `nx` columns.
pub fn distance_transform(obstacle: &[bool], nx: usize, ny: usize) -> Vec<f64> {
    let n = nx * ny;
    if n == 0 || !obstacle.iter().any(|&b| b) {
        return vec![f64::INFINITY; n];
    }
    let m = nx.max(ny);
    let mut v = vec![0usize; m];
    let mut z = vec![0.0; m + 1];
    let mut line = vec![0.0; m];
    let mut out = vec![0.0; m];
    let mut grid: Vec<f64> = obstacle
        .iter()
        .map(|&b| if b { 0.0 } else { FAR })
        .collect();
    for i in 0..nx {
        for j in 0..ny {
            line[j] = grid[j * nx + i];
        }
        edt_1d(&line[..ny], &mut out[..ny], &mut v, &mut z);
        for j in 0..ny {
            grid[j * nx + i] = out[j];
        }
    }
    for j in 0..ny {
        line[..nx].copy_from_slice(&grid[j * nx..(j + 1) * nx]);
        edt_1d(&line[..nx], &mut out[..nx], &mut v, &mut z);
        grid[j * nx..(j + 1) * nx].copy_from_slice(&out[..nx]);
    }
    grid.iter()
        .map(|d2| if *d2 >= FAR { f64::INFINITY } else { d2.sqrt() })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_brute_force() {
        let (nx, ny) = (23, 17);
        let obstacle: Vec<bool> = (0..nx * ny)
            .map(|k| (k * 7919) % 37 == 0 || k == 5)
            .collect();
        let d = distance_transform(&obstacle, nx, ny);
        for j in 0..ny {
            for i in 0..nx {
                let mut best = f64::INFINITY;
                for jj in 0..ny {
                    for ii in 0..nx {
                        if obstacle[jj * nx + ii] {
                            let dx = i as f64 - ii as f64;
                            let dy = j as f64 - jj as f64;
                            best = best.min((dx * dx + dy * dy).sqrt());
                        }
                    }
                }
                assert!(
                    (d[j * nx + i] - best).abs() < 1e-9,
                    "({i},{j}): {} vs {best}",
                    d[j * nx + i]
                );
            }
        }
    }

    #[test]
    fn no_obstacle_is_infinitely_far() {
        assert!(
            distance_transform(&[false; 6], 3, 2)
                .iter()
                .all(|d| d.is_infinite())
        );
    }
}
