//! Radio maps on demand: the [`RssField`] the planner queries, and mean/variance grids.

use crate::geom::{GridSpec, Point};
use crate::wmg::grf::{Grf, Prediction};
use crate::wmg::layer::Layer;

/// Anything that predicts RSS at a point; what RCAMP's π2 (annex B eq. 12) reads.
pub trait RssField {
    /// Predicted RSS mean and latent variance at `p`.
    fn predict(&self, p: Point) -> Prediction;
    /// The largest variance the field reports (prior σ_c²), to normalise variance into α_r.
    fn prior_var(&self) -> f64;
    /// Predictions at many points; fields with a faster batched form override this.
    fn predict_many(&self, points: &[Point]) -> Vec<Prediction> {
        points.iter().map(|p| self.predict(*p)).collect()
    }
    /// A counter that changes whenever predictions may have changed, for replanning decisions.
    fn version(&self) -> u64 {
        0
    }
}

impl RssField for Grf {
    fn predict(&self, p: Point) -> Prediction {
        Grf::predict(self, p)
    }
    fn predict_many(&self, points: &[Point]) -> Vec<Prediction> {
        Grf::predict_many(self, points)
    }
    fn prior_var(&self) -> f64 {
        self.hyper().signal_var()
    }
}

impl RssField for Layer {
    /// Before the layer is ready it knows nothing: the prior, with full variance.
    fn predict(&self, p: Point) -> Prediction {
        Layer::predict(self, p).unwrap_or(Prediction {
            mean_dbm: self.grf().hyper().mean_dbm,
            var_db2: self.grf().hyper().signal_var(),
        })
    }
    fn predict_many(&self, points: &[Point]) -> Vec<Prediction> {
        if self.ready() {
            self.grf().predict_many(points)
        } else {
            points.iter().map(|p| RssField::predict(self, *p)).collect()
        }
    }
    fn prior_var(&self) -> f64 {
        self.grf().hyper().signal_var()
    }
}

/// Mean and variance of a field sampled at the centres of a grid, with bilinear lookup.
#[derive(Debug, Clone, PartialEq)]
pub struct RadioMap {
    grid: GridSpec,
    mean: Vec<f64>,
    var: Vec<f64>,
    prior_var: f64,
    version: u64,
}

impl RadioMap {
    /// Samples `field` at every cell centre of `grid` (O(cells · n²) for a GRF, batched).
    pub fn from_field(field: &dyn RssField, grid: GridSpec) -> Self {
        let points: Vec<Point> = grid.centers().collect();
        let (mean, var) = field
            .predict_many(&points)
            .into_iter()
            .map(|pr| (pr.mean_dbm, pr.var_db2))
            .unzip();
        Self {
            grid,
            mean,
            var,
            prior_var: field.prior_var(),
            version: field.version(),
        }
    }

    /// A map from precomputed row-major grids; None when the lengths do not match the grid.
    pub fn from_parts(
        grid: GridSpec,
        mean: Vec<f64>,
        var: Vec<f64>,
        prior_var: f64,
    ) -> Option<Self> {
        (mean.len() == grid.len() && var.len() == grid.len()).then_some(Self {
            grid,
            mean,
            var,
            prior_var,
            version: 0,
        })
    }

    /// The same map carrying `version` (see [`RssField::version`]).
    pub fn with_version(mut self, version: u64) -> Self {
        self.version = version;
        self
    }

    /// The grid.
    pub fn grid(&self) -> &GridSpec {
        &self.grid
    }

    /// Row-major mean, dBm.
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// Row-major latent variance, dB².
    pub fn var(&self) -> &[f64] {
        &self.var
    }

    /// (min, max) of the mean over the grid, dBm.
    pub fn mean_range(&self) -> (f64, f64) {
        range(&self.mean)
    }

    /// (min, max) of the variance over the grid, dB².
    pub fn var_range(&self) -> (f64, f64) {
        range(&self.var)
    }

    fn bilinear(&self, values: &[f64], p: Point) -> f64 {
        let g = &self.grid;
        let fx = ((p[0] - g.origin_m[0]) / g.resolution_m - 0.5).clamp(0.0, (g.nx - 1) as f64);
        let fy = ((p[1] - g.origin_m[1]) / g.resolution_m - 0.5).clamp(0.0, (g.ny - 1) as f64);
        let fx = if fx.is_finite() { fx } else { 0.0 };
        let fy = if fy.is_finite() { fy } else { 0.0 };
        let (i0, j0) = (fx.floor() as usize, fy.floor() as usize);
        let (i1, j1) = ((i0 + 1).min(g.nx - 1), (j0 + 1).min(g.ny - 1));
        let (tx, ty) = (fx - i0 as f64, fy - j0 as f64);
        let v = |i, j| values[g.index(i, j)];
        (1.0 - ty) * ((1.0 - tx) * v(i0, j0) + tx * v(i1, j0))
            + ty * ((1.0 - tx) * v(i0, j1) + tx * v(i1, j1))
    }
}

fn range(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
            (lo.min(*x), hi.max(*x))
        })
}

impl RssField for RadioMap {
    /// Bilinear between cell centres; outside the grid the border value.
    fn predict(&self, p: Point) -> Prediction {
        if self.grid.is_empty() {
            return Prediction {
                mean_dbm: f64::NAN,
                var_db2: self.prior_var,
            };
        }
        Prediction {
            mean_dbm: self.bilinear(&self.mean, p),
            var_db2: self.bilinear(&self.var, p),
        }
    }
    fn prior_var(&self) -> f64 {
        self.prior_var
    }
    fn version(&self) -> u64 {
        self.version
    }
}

/// The best of several layers at each point: where the robot can roam to any AP of the same
/// network, the strongest predicted AP is the one it will use.
#[derive(Clone, Copy)]
pub struct MaxOverLayers<'a> {
    layers: &'a [&'a Layer],
    version: u64,
}

impl<'a> MaxOverLayers<'a> {
    /// The pointwise maximum of the ready layers in `layers` (all of them if none is ready).
    pub fn new(layers: &'a [&'a Layer], version: u64) -> Self {
        Self { layers, version }
    }
}

impl RssField for MaxOverLayers<'_> {
    fn predict(&self, p: Point) -> Prediction {
        let any_ready = self.layers.iter().any(|l| l.ready());
        self.layers
            .iter()
            .filter(|l| l.ready() || !any_ready)
            .map(|l| RssField::predict(*l, p))
            .max_by(|a, b| a.mean_dbm.total_cmp(&b.mean_dbm))
            .unwrap_or(Prediction {
                mean_dbm: f64::NAN,
                var_db2: f64::INFINITY,
            })
    }
    fn prior_var(&self) -> f64 {
        self.layers
            .iter()
            .map(|l| RssField::prior_var(*l))
            .fold(0.0, f64::max)
    }
    fn version(&self) -> u64 {
        self.version
    }
}

/// The best of several fields at each point (the extrapolated maps of several APs).
pub struct MaxOverFields<'a> {
    fields: Vec<&'a dyn RssField>,
    version: u64,
}

impl<'a> MaxOverFields<'a> {
    /// The pointwise maximum of `fields`.
    pub fn new(fields: Vec<&'a dyn RssField>, version: u64) -> Self {
        Self { fields, version }
    }
}

impl RssField for MaxOverFields<'_> {
    fn predict(&self, p: Point) -> Prediction {
        self.fields
            .iter()
            .map(|f| f.predict(p))
            .max_by(|a, b| a.mean_dbm.total_cmp(&b.mean_dbm))
            .unwrap_or(Prediction {
                mean_dbm: f64::NAN,
                var_db2: f64::INFINITY,
            })
    }
    fn prior_var(&self) -> f64 {
        self.fields
            .iter()
            .map(|f| f.prior_var())
            .fold(0.0, f64::max)
    }
    fn version(&self) -> u64 {
        self.version
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wmg::hyper::Hyper;

    #[test]
    fn radio_map_reproduces_the_field_at_centres_and_interpolates() {
        let h = Hyper::default();
        let g = Grf::with_samples(
            h,
            &[[1.0, 1.0], [4.0, 3.0], [2.0, 5.0]],
            &[-50.0, -70.0, -60.0],
        )
        .expect("pd");
        let grid = GridSpec {
            origin_m: [0.0, 0.0],
            resolution_m: 0.5,
            nx: 12,
            ny: 12,
        };
        let map = RadioMap::from_field(&g, grid);
        for k in [0usize, 13, 77, 143] {
            let c = grid.center_of_index(k);
            let direct = g.predict(c);
            let looked = RssField::predict(&map, c);
            assert!((direct.mean_dbm - looked.mean_dbm).abs() < 1e-9);
            assert!((direct.var_db2 - looked.var_db2).abs() < 1e-9);
        }
        // Half-way between two centres: the average.
        let a = grid.center(3, 4);
        let b = grid.center(4, 4);
        let mid = RssField::predict(&map, [0.5 * (a[0] + b[0]), a[1]]).mean_dbm;
        let avg = 0.5 * (map.mean()[grid.index(3, 4)] + map.mean()[grid.index(4, 4)]);
        assert!((mid - avg).abs() < 1e-9);
        let (lo, hi) = map.mean_range();
        let min = map.mean().iter().copied().fold(f64::INFINITY, f64::min);
        let max = map.mean().iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!((lo, hi), (min, max));
        assert!(lo < -50.0 && hi > -70.0);
    }
}
