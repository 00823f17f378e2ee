//! Cholesky factor K = L·Lᵀ of the GRF covariance, grown and shrunk one sample at a time.
//!
//! L is stored packed by rows (row i holds i + 1 entries), so appending a sample is a push of one
//! row after an O(n²) forward solve, and removing sample k is an O(n²) copy plus a rank-one
//! *update* of the trailing block: deleting row and column k of K leaves
//! L₃₃'·L₃₃'ᵀ = L₃₃·L₃₃ᵀ + l₃₂·l₃₂ᵀ, which is numerically stable (no downdate is needed).

/// The factor could not be formed: the matrix is not (numerically) positive definite.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("covariance not positive definite at row {row} (pivot {pivot:e})")]
pub struct NotPositiveDefinite {
    /// Row whose pivot failed.
    pub row: usize,
    /// The pivot value (≤ 0 or not finite).
    pub pivot: f64,
}

/// Lower-triangular Cholesky factor in packed row storage.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PackedCholesky {
    n: usize,
    data: Vec<f64>,
}

fn row_start(i: usize) -> usize {
    i * (i + 1) / 2
}

/// Σ a_i b_i with four partial sums, so the compiler can use SIMD lanes (a plain fold must keep
/// the sequential order of floating-point additions and cannot).
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

impl PackedCholesky {
    /// An empty factor (0 × 0).
    pub fn new() -> Self {
        Self::default()
    }

    /// Factors the symmetric n × n matrix whose entry (i, j), j ≤ i, is `a(i, j)` (row-wise
    /// Cholesky–Banachiewicz, n³/6 multiply-adds).
    pub fn factor(n: usize, a: impl Fn(usize, usize) -> f64) -> Result<Self, NotPositiveDefinite> {
        let mut data = vec![0.0; row_start(n)];
        for i in 0..n {
            let ri = row_start(i);
            for j in 0..=i {
                let rj = row_start(j);
                let s = a(i, j) - dot(&data[ri..ri + j], &data[rj..rj + j]);
                if i == j {
                    if !(s > 0.0 && s.is_finite()) {
                        return Err(NotPositiveDefinite { row: i, pivot: s });
                    }
                    data[ri + i] = s.sqrt();
                } else {
                    data[ri + j] = s / data[rj + j];
                }
            }
        }
        Ok(Self { n, data })
    }

    /// Dimension n.
    pub fn len(&self) -> usize {
        self.n
    }

    /// True for the 0 × 0 factor.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Entry L(i, j) for j ≤ i.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        debug_assert!(j <= i && i < self.n);
        self.data[row_start(i) + j]
    }

    /// Row i of L, entries 0..=i.
    pub fn row(&self, i: usize) -> &[f64] {
        let r = row_start(i);
        &self.data[r..r + i + 1]
    }

    /// Adds one row and column to the factored matrix: `cross[i]` = K(new, i) for the existing
    /// rows, `diag` = K(new, new). O(n²).
    pub fn append(&mut self, cross: &[f64], diag: f64) -> Result<(), NotPositiveDefinite> {
        debug_assert_eq!(cross.len(), self.n);
        let mut l = cross.to_vec();
        self.forward_in_place(&mut l);
        let s = diag - dot(&l, &l);
        if !(s > 0.0 && s.is_finite()) {
            return Err(NotPositiveDefinite {
                row: self.n,
                pivot: s,
            });
        }
        self.data.extend_from_slice(&l);
        self.data.push(s.sqrt());
        self.n += 1;
        Ok(())
    }

    /// Removes row and column `k` of the factored matrix. O(n²).
    pub fn remove(&mut self, k: usize) {
        if k >= self.n {
            return;
        }
        let n = self.n;
        let x: Vec<f64> = (k + 1..n).map(|i| self.get(i, k)).collect();
        let mut data = Vec::with_capacity(row_start(n - 1));
        for i in 0..n {
            if i == k {
                continue;
            }
            let row = self.row(i);
            if i < k {
                data.extend_from_slice(row);
            } else {
                data.extend_from_slice(&row[..k]);
                data.extend_from_slice(&row[k + 1..]);
            }
        }
        self.data = data;
        self.n = n - 1;
        // Rank-one update of the trailing block (rows/columns k.. in the new indexing). Row i
        // receives the rotations (c_j, s_j) of columns k..i in the order the column-oriented
        // algorithm applies them; rows go four at a time so that four independent dependency
        // chains run side by side, each reading its row in storage order.
        let m = self.n;
        let mut rot: Vec<(f64, f64, f64)> = Vec::with_capacity(m - k); // (c, s, 1/c)
        let mut i0 = k;
        while i0 < m {
            let b = (m - i0).min(4);
            let mut xs = [0.0; 4];
            xs[..b].copy_from_slice(&x[i0 - k..i0 - k + b]);
            let starts: [usize; 4] = std::array::from_fn(|r| row_start(i0 + r.min(b - 1)));
            for (jj, &(c, s, ic)) in rot.iter().enumerate() {
                let j = k + jj;
                for r in 0..b {
                    let idx = starts[r] + j;
                    let v = (self.data[idx] + s * xs[r]) * ic;
                    self.data[idx] = v;
                    xs[r] = c * xs[r] - s * v;
                }
            }
            for r in 0..b {
                let i = i0 + r;
                let ri = starts[r];
                for q in 0..r {
                    let (c, s, ic) = rot[i0 + q - k];
                    let idx = ri + i0 + q;
                    let v = (self.data[idx] + s * xs[r]) * ic;
                    self.data[idx] = v;
                    xs[r] = c * xs[r] - s * v;
                }
                let lii = self.data[ri + i];
                let rr = lii.hypot(xs[r]);
                rot.push((rr / lii, xs[r] / lii, lii / rr));
                self.data[ri + i] = rr;
            }
            i0 += b;
        }
    }

    /// Solves L·z = b in place (forward substitution).
    pub fn forward_in_place(&self, b: &mut [f64]) {
        for i in 0..b.len().min(self.n) {
            let row = self.row(i);
            b[i] = (b[i] - dot(&row[..i], &b[..i])) / row[i];
        }
    }

    /// Solves Lᵀ·x = z in place (back substitution, column-oriented over the packed rows).
    pub fn backward_in_place(&self, z: &mut [f64]) {
        for i in (0..z.len().min(self.n)).rev() {
            let row = self.row(i);
            let xi = z[i] / row[i];
            z[i] = xi;
            for (zj, lij) in z[..i].iter_mut().zip(&row[..i]) {
                *zj -= lij * xi;
            }
        }
    }

    /// log det K = 2 Σ log L_ii.
    pub fn log_det(&self) -> f64 {
        (0..self.n).map(|i| self.get(i, i).ln()).sum::<f64>() * 2.0
    }

    /// K⁻¹ as a dense row-major n × n matrix: K·X = I solved for blocks of columns (forward
    /// then back substitution with many right-hand sides, about 2n³/3 multiply-adds that run
    /// over contiguous rows and stay in cache).
    pub fn inverse(&self) -> Vec<f64> {
        // 32 right-hand sides: a block of n × 32 values is 256 KB at n = 1000.
        const B: usize = 32;
        let n = self.n;
        let mut inv = vec![0.0; n * n];
        let mut y = vec![0.0; n * B];
        for j0 in (0..n).step_by(B) {
            let b = B.min(n - j0);
            let y = &mut y[..n * b];
            y.fill(0.0);
            for q in 0..b {
                y[(j0 + q) * b + q] = 1.0;
            }
            // L·Y = E: rows above j0 stay zero.
            for i in j0..n {
                let row = self.row(i);
                let (done, rest) = y.split_at_mut(i * b);
                let yi = &mut rest[..b];
                for (kk, l) in row[j0..i].iter().enumerate() {
                    let yk = &done[(j0 + kk) * b..(j0 + kk + 1) * b];
                    yi.iter_mut().zip(yk).for_each(|(a, v)| *a -= l * v);
                }
                let d = row[i];
                yi.iter_mut().for_each(|a| *a /= d);
            }
            // Lᵀ·Z = Y, last row first.
            for i in (0..n).rev() {
                let row = self.row(i);
                let (head, tail) = y.split_at_mut(i * b);
                let zi = &mut tail[..b];
                let d = row[i];
                zi.iter_mut().for_each(|a| *a /= d);
                for (k, l) in row[..i].iter().enumerate() {
                    head[k * b..(k + 1) * b]
                        .iter_mut()
                        .zip(zi.iter())
                        .for_each(|(a, v)| *a -= l * v);
                }
            }
            for (i, yi) in y.chunks_exact(b).enumerate() {
                inv[i * n + j0..i * n + j0 + b].copy_from_slice(yi);
            }
        }
        inv
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn spd(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let b: Vec<f64> = (0..n * n).map(|_| rng.random::<f64>() - 0.5).collect();
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                a[i * n + j] = (0..n).map(|k| b[i * n + k] * b[j * n + k]).sum::<f64>();
            }
            a[i * n + i] += 0.5;
        }
        a
    }

    fn max_diff(a: &PackedCholesky, b: &PackedCholesky) -> f64 {
        assert_eq!(a.len(), b.len());
        a.data
            .iter()
            .zip(&b.data)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn factor_reproduces_matrix_and_solves() {
        let n = 45; // two blocks of the inverse, the second partial
        let a = spd(n, 1);
        let l = PackedCholesky::factor(n, |i, j| a[i * n + j]).expect("spd");
        for i in 0..n {
            for j in 0..=i {
                let v: f64 = (0..=j).map(|k| l.get(i, k) * l.get(j, k)).sum();
                assert!((v - a[i * n + j]).abs() < 1e-12);
            }
        }
        let b: Vec<f64> = (0..n).map(|i| i as f64 - 3.0).collect();
        let mut x = b.clone();
        l.forward_in_place(&mut x);
        l.backward_in_place(&mut x);
        for i in 0..n {
            let ax: f64 = (0..n).map(|j| a[i * n + j] * x[j]).sum();
            assert!((ax - b[i]).abs() < 1e-9);
        }
        let inv = l.inverse();
        for i in 0..n {
            for j in 0..n {
                let v: f64 = (0..n).map(|k| a[i * n + k] * inv[k * n + j]).sum();
                assert!((v - if i == j { 1.0 } else { 0.0 }).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn append_and_remove_match_refactoring() {
        let n = 20;
        let a = spd(n, 2);
        let mut inc = PackedCholesky::new();
        for i in 0..n {
            let cross: Vec<f64> = (0..i).map(|j| a[i * n + j]).collect();
            inc.append(&cross, a[i * n + i]).expect("spd");
        }
        let full = PackedCholesky::factor(n, |i, j| a[i * n + j]).expect("spd");
        assert!(max_diff(&inc, &full) < 1e-12);
        let mut keep: Vec<usize> = (0..n).collect();
        for k in [7usize, 0, 15, 3] {
            inc.remove(k);
            keep.remove(k);
            let m = keep.len();
            let reference =
                PackedCholesky::factor(m, |i, j| a[keep[i] * n + keep[j]]).expect("spd");
            assert!(max_diff(&inc, &reference) < 1e-10);
        }
    }

    #[test]
    fn not_positive_definite_is_reported() {
        let err = PackedCholesky::factor(2, |i, j| if i == j { 1.0 } else { 2.0 })
            .expect_err("must fail");
        assert_eq!(err.row, 1);
        let mut l = PackedCholesky::new();
        assert!(l.append(&[], -1.0).is_err());
        assert!(l.is_empty());
    }
}
