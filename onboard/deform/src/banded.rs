//! A banded LU factorisation without pivoting, for the shape-matching solver's system.
//!
//! Row-major grid nodes couple only with nodes at most c−1 rows and columns away, so the
//! system is banded (half-width (c−1)(nx+1)); LU keeps the band (no fill outside it), which
//! makes one factorisation ~n·b² instead of n³. No pivoting: the matrix is the identity minus a
//! blend of local fits, diagonally dominant for β = 0 and close to it otherwise; a tiny pivot is
//! reported as [`DeformError::Singular`] rather than divided by.

use crate::error::{DeformError, Result};

/// An n×n matrix with `bl` sub- and `bu` super-diagonals, factorised in place.
#[derive(Debug, Clone)]
pub(crate) struct BandLu {
    n: usize,
    bl: usize,
    bu: usize,
    a: Vec<f64>,
}

impl BandLu {
    /// A zero matrix.
    pub(crate) fn zeros(n: usize, bl: usize, bu: usize) -> Self {
        Self {
            n,
            bl,
            bu,
            a: vec![0.0; n * (bl + bu + 1)],
        }
    }

    #[inline]
    fn at(&self, i: usize, j: usize) -> usize {
        i * (self.bl + self.bu + 1) + (j + self.bl - i)
    }

    /// Adds `v` to entry (i, j), which must lie in the band.
    pub(crate) fn add(&mut self, i: usize, j: usize, v: f64) {
        debug_assert!(j + self.bl >= i && j <= i + self.bu);
        let k = self.at(i, j);
        self.a[k] += v;
    }

    /// Factorises in place into L (unit lower, below the diagonal) and U.
    pub(crate) fn factor(&mut self) -> Result<()> {
        let scale = self.a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for k in 0..self.n {
            let piv = self.a[self.at(k, k)];
            if piv.is_nan() || piv.abs() <= 1e-12 * scale {
                return Err(DeformError::Singular(k));
            }
            let jend = (k + self.bu).min(self.n - 1);
            let iend = (k + self.bl).min(self.n - 1);
            for i in k + 1..=iend {
                let ik = self.at(i, k);
                let l = self.a[ik] / piv;
                self.a[ik] = l;
                if l == 0.0 {
                    continue;
                }
                // Row k's and row i's entries for columns k+1..=jend, contiguous in both.
                let (rk, ri) = (self.at(k, k + 1), self.at(i, k + 1));
                let len = jend - k;
                let (head, tail) = self.a.split_at_mut(ri);
                let src = &head[rk..rk + len];
                for (d, s) in tail[..len].iter_mut().zip(src) {
                    *d -= l * s;
                }
                debug_assert!(ri >= rk + len, "row i lies after row k's run");
            }
        }
        Ok(())
    }

    /// Solves A x = b in place for three right-hand sides at once (x, y, z of every node).
    pub(crate) fn solve3(&self, b: &mut [[f64; 3]]) {
        for i in 0..self.n {
            let k0 = i.saturating_sub(self.bl);
            let row = self.at(i, k0);
            let (done, rest) = b.split_at_mut(i);
            let mut acc = rest[0];
            for (l, bk) in self.a[row..row + (i - k0)].iter().zip(&done[k0..]) {
                acc[0] -= l * bk[0];
                acc[1] -= l * bk[1];
                acc[2] -= l * bk[2];
            }
            rest[0] = acc;
        }
        for i in (0..self.n).rev() {
            let jend = (i + self.bu).min(self.n - 1);
            let row = self.at(i, i);
            let (head, done) = b.split_at_mut(i + 1);
            let mut acc = head[i];
            for (u, bj) in self.a[row + 1..row + 1 + (jend - i)].iter().zip(&done[..]) {
                acc[0] -= u * bj[0];
                acc[1] -= u * bj[1];
                acc[2] -= u * bj[2];
            }
            let d = self.a[row];
            head[i] = acc.map(|v| v / d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::needless_range_loop)]
    fn solves_a_banded_system() {
        // A 1-D Laplacian-like tridiagonal plus one far band; compare with the known solution.
        let n = 12;
        let (bl, bu) = (3, 2);
        let mut m = BandLu::zeros(n, bl, bu);
        let mut dense = vec![vec![0.0; n]; n];
        for i in 0..n {
            for j in i.saturating_sub(bl)..=(i + bu).min(n - 1) {
                let v = if i == j {
                    4.0
                } else {
                    -0.5 + 0.1 * (i as f64 - j as f64)
                };
                m.add(i, j, v);
                dense[i][j] = v;
            }
        }
        let x: Vec<[f64; 3]> = (0..n)
            .map(|i| [i as f64, 1.0 - i as f64 * 0.3, (i * i) as f64 * 0.01])
            .collect();
        let mut b: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let mut r = [0.0; 3];
                for j in 0..n {
                    for c in 0..3 {
                        r[c] += dense[i][j] * x[j][c];
                    }
                }
                r
            })
            .collect();
        m.factor().expect("factor");
        m.solve3(&mut b);
        for (got, want) in b.iter().zip(&x) {
            for c in 0..3 {
                assert!((got[c] - want[c]).abs() < 1e-12, "{got:?} vs {want:?}");
            }
        }
    }

    #[test]
    fn zero_pivot_is_an_error() {
        let mut m = BandLu::zeros(3, 1, 1);
        m.add(0, 0, 1.0);
        m.add(2, 2, 1.0);
        assert_eq!(m.factor(), Err(DeformError::Singular(1)));
    }
}
