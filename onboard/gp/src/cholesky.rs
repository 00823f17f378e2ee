//! A small dense Cholesky factor for the local GPs' k × k systems (k ≈ 16-64): row-major in one
//! `Vec`, no allocation per solve, cheaper than a general matrix type at this size.

/// Lower-triangular L with A = L Lᵀ, row-major n × n (upper part unused).
pub struct Cholesky {
    n: usize,
    l: Vec<f64>,
}

impl Cholesky {
    /// Factors the symmetric row-major `a` (n × n; only the lower triangle is read). If it is
    /// not numerically positive definite, retries with a jitter growing from 1e-10 of the
    /// diagonal's mean; None if that fails too.
    pub fn factor(a: Vec<f64>, n: usize) -> Option<Self> {
        debug_assert_eq!(a.len(), n * n);
        let mean_diag = (0..n).map(|i| a[i * n + i]).sum::<f64>() / n.max(1) as f64;
        let mut jitter = 0.0;
        for _ in 0..6 {
            let mut l = a.clone();
            if jitter > 0.0 {
                for i in 0..n {
                    l[i * n + i] += jitter;
                }
            }
            if factor_in_place(&mut l, n) {
                return Some(Self { n, l });
            }
            jitter = if jitter == 0.0 {
                1e-10 * mean_diag.max(f64::MIN_POSITIVE)
            } else {
                jitter * 100.0
            };
        }
        None
    }

    /// Solves L x = b in place.
    pub fn solve_lower(&self, b: &mut [f64]) {
        let n = self.n;
        for i in 0..n {
            let row = &self.l[i * n..i * n + i];
            let s: f64 = row.iter().zip(&b[..i]).map(|(l, x)| l * x).sum();
            b[i] = (b[i] - s) / self.l[i * n + i];
        }
    }

    /// Solves Lᵀ x = b in place.
    pub fn solve_upper(&self, b: &mut [f64]) {
        let n = self.n;
        for i in (0..n).rev() {
            let s: f64 = (i + 1..n)
                .zip(&b[i + 1..])
                .map(|(j, x)| self.l[j * n + i] * x)
                .sum();
            b[i] = (b[i] - s) / self.l[i * n + i];
        }
    }

    /// Solves A x = b in place.
    pub fn solve(&self, b: &mut [f64]) {
        self.solve_lower(b);
        self.solve_upper(b);
    }

    /// log det A = 2 Σ log L_ii.
    pub fn log_det(&self) -> f64 {
        (0..self.n).map(|i| 2.0 * self.l[i * self.n + i].ln()).sum()
    }
}

/// In-place Cholesky–Banachiewicz, row by row on slices (no index checks in the dot
/// products); false if a pivot is not positive.
fn factor_in_place(a: &mut [f64], n: usize) -> bool {
    for i in 0..n {
        let (done, rest) = a.split_at_mut(i * n);
        let row = &mut rest[..n];
        for j in 0..i {
            let rj = &done[j * n..j * n + j];
            let s: f64 = row[..j].iter().zip(rj).map(|(x, y)| x * y).sum();
            row[j] = (row[j] - s) / done[j * n + j];
        }
        let d = row[i] - row[..i].iter().map(|x| x * x).sum::<f64>();
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        row[i] = d.sqrt();
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_known_system() {
        // A = [[4, 2], [2, 3]], x = [1, -1] → b = [2, -1].
        let c = Cholesky::factor(vec![4.0, 2.0, 2.0, 3.0], 2).expect("positive definite");
        let mut b = [2.0, -1.0];
        c.solve(&mut b);
        assert!(
            (b[0] - 1.0).abs() < 1e-12 && (b[1] + 1.0).abs() < 1e-12,
            "{b:?}"
        );
        assert!((c.log_det() - 8.0f64.ln()).abs() < 1e-12);
    }

    #[test]
    fn rejects_an_indefinite_matrix() {
        assert!(Cholesky::factor(vec![1.0, 2.0, 2.0, 1.0], 2).is_none());
    }
}
