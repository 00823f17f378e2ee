//! Descriptors of local features (annex F §IV-B): FPFH, SHOT and ESF, stored as one flat table.

pub mod esf;
pub mod fpfh;
pub mod shot;

/// One descriptor per feature, rows of `dim` values; a row is invalid where the feature's
/// neighbourhood was too small to describe (it is then never matched).
#[derive(Debug, Clone, PartialEq)]
pub struct Descriptors {
    dim: usize,
    data: Vec<f32>,
    valid: Vec<bool>,
}

impl Descriptors {
    /// A table of `dim`-wide rows; `None` rows are invalid (stored as zeros).
    pub fn from_rows(dim: usize, rows: Vec<Option<Vec<f32>>>) -> Self {
        let mut data = Vec::with_capacity(dim * rows.len());
        let mut valid = Vec::with_capacity(rows.len());
        for row in rows {
            match row {
                Some(r) if r.len() == dim && r.iter().all(|v| v.is_finite()) => {
                    data.extend_from_slice(&r);
                    valid.push(true);
                }
                _ => {
                    data.extend(std::iter::repeat_n(0.0, dim));
                    valid.push(false);
                }
            }
        }
        Self { dim, data, valid }
    }

    /// Width of a row.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.valid.len()
    }

    /// True if there is no row.
    pub fn is_empty(&self) -> bool {
        self.valid.is_empty()
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f32] {
        &self.data[i * self.dim..(i + 1) * self.dim]
    }

    /// Whether row `i` describes its feature.
    pub fn is_valid(&self, i: usize) -> bool {
        self.valid[i]
    }

    /// The flat table, row after row.
    pub fn data(&self) -> &[f32] {
        &self.data
    }
}
