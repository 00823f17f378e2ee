//! Wireless Map Generator (annex B §III-B, §1.3.3): a multi-layer Gaussian random field of RSS
//! over (x, y), one layer per access point (BSSID), learned online from the robot's readings.
//!
//! Layers start predicting after the robot has travelled `start_distance_m` (≈ 5 m, annex B);
//! each new reading updates its layer's Cholesky factor incrementally (O(n²), [`Grf::push`]);
//! removals use an O(n²) rank-one update of the factor, and re-optimisation refactors (O(n³)).

mod cholesky;
mod extrapolate;
mod grf;
mod hyper;
mod layer;
mod likelihood;
mod map;
mod optimise;
#[cfg(test)]
mod tests;

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

pub use cholesky::{NotPositiveDefinite, PackedCholesky};
pub use extrapolate::{
    ApHypothesis, ExtrapolatedMap, Footprint, PathLossConfig, PathLossModel, thin, walls_crossed,
};
pub use grf::{Grf, GrfError, Prediction};
pub use hyper::Hyper;
pub use layer::{Admission, Layer, LayerUpdate, SamplingConfig};
pub use likelihood::lml_and_gradient;
pub use map::{MaxOverFields, MaxOverLayers, RadioMap, RssField};
pub use optimise::{HyperBounds, OptimiseError, OptimiseReport, OptimiserConfig, optimise};

use crate::geom::{Point, dist};

/// Layer name used for readings that carry no BSSID.
pub const ANY_BSSID: &str = "";

/// Configuration of the WMG.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WmgConfig {
    /// Travel before predictions start, m (annex B: "around 5 meters of displacement").
    pub start_distance_m: f64,
    /// Hyperparameters of a new layer before its first optimisation.
    pub initial_hyper: Hyper,
    /// Training-set management.
    pub sampling: SamplingConfig,
    /// Hyperparameter search.
    pub optimiser: OptimiserConfig,
}

impl Default for WmgConfig {
    fn default() -> Self {
        Self {
            start_distance_m: 5.0,
            initial_hyper: Hyper::default(),
            sampling: SamplingConfig::default(),
            optimiser: OptimiserConfig::default(),
        }
    }
}

/// One RSS reading. A link that is lost is reported by the mission at the adapter floor (e.g.
/// -95 dBm) so that the layer learns where coverage ends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Measurement {
    /// Time, s.
    pub t_s: f64,
    /// Robot position, m.
    pub position: Point,
    /// RSS, dBm.
    pub rss_dbm: f64,
    /// Access point; None feeds the [`ANY_BSSID`] layer.
    pub bssid: Option<String>,
}

/// Why the WMG refused something.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WmgError {
    /// The configuration is inconsistent.
    #[error("WMG configuration: {0}")]
    Config(String),
    /// A layer's field rejected the reading.
    #[error("WMG layer {bssid:?}: {source}")]
    Layer {
        /// The layer.
        bssid: String,
        /// What went wrong.
        source: GrfError,
    },
}

/// What [`Wmg::ingest`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct IngestOutcome {
    /// The layer the reading went to.
    pub bssid: String,
    /// What that layer did with it.
    pub update: LayerUpdate,
}

/// The multi-layer wireless map.
#[derive(Debug, Clone)]
pub struct Wmg {
    cfg: WmgConfig,
    layers: BTreeMap<String, Layer>,
    travelled_m: f64,
    last_position: Option<Point>,
    version: u64,
}

impl Wmg {
    /// An empty map.
    pub fn new(cfg: WmgConfig) -> Result<Self, WmgError> {
        cfg.sampling.validate().map_err(WmgError::Config)?;
        cfg.initial_hyper.validate().map_err(WmgError::Config)?;
        if cfg.start_distance_m.is_nan() || cfg.start_distance_m < 0.0 {
            return Err(WmgError::Config(format!(
                "start_distance_m must be >= 0, got {}",
                cfg.start_distance_m
            )));
        }
        Ok(Self {
            cfg,
            layers: BTreeMap::new(),
            travelled_m: 0.0,
            last_position: None,
            version: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &WmgConfig {
        &self.cfg
    }

    /// Feeds one reading to its layer (created on first sight).
    pub fn ingest(&mut self, m: &Measurement) -> Result<IngestOutcome, WmgError> {
        let bssid = m.bssid.clone().unwrap_or_else(|| ANY_BSSID.to_string());
        let layer_err = |source| WmgError::Layer {
            bssid: bssid.clone(),
            source,
        };
        if !(m.position[0].is_finite() && m.position[1].is_finite()) {
            return Err(layer_err(GrfError::InvalidSample {
                x: m.position[0],
                y: m.position[1],
                value: m.rss_dbm,
            }));
        }
        if let Some(last) = self.last_position {
            self.travelled_m += dist(last, m.position);
        }
        self.last_position = Some(m.position);
        let cfg = self.cfg;
        let layer = match self.layers.get_mut(&bssid) {
            Some(l) => l,
            None => {
                let l = Layer::new(cfg.initial_hyper, &cfg.sampling).map_err(layer_err)?;
                self.layers.entry(bssid.clone()).or_insert(l)
            }
        };
        let update = layer
            .ingest(m.t_s, m.position, m.rss_dbm, self.travelled_m, &cfg)
            .map_err(layer_err)?;
        if update.admission != Admission::Rejected
            || update.evicted > 0
            || update.optimised.is_some()
        {
            self.version += 1;
        }
        Ok(IngestOutcome { bssid, update })
    }

    /// Distance the robot travelled so far, m.
    pub fn travelled_m(&self) -> f64 {
        self.travelled_m
    }

    /// Changes whenever any layer's predictions may have changed.
    pub fn version(&self) -> u64 {
        self.version
    }

    /// The layer of `bssid`, if seen.
    pub fn layer(&self, bssid: &str) -> Option<&Layer> {
        self.layers.get(bssid)
    }

    /// All layers by BSSID.
    pub fn layers(&self) -> impl Iterator<Item = (&str, &Layer)> {
        self.layers.iter().map(|(k, v)| (k.as_str(), v))
    }

    /// Mutable access to a layer, e.g. to re-optimise it by hand.
    pub fn layer_mut(&mut self, bssid: &str) -> Option<&mut Layer> {
        self.version += 1;
        self.layers.get_mut(bssid)
    }

    /// References to all layers, for [`MaxOverLayers`].
    pub fn layer_refs(&self) -> Vec<&Layer> {
        self.layers.values().collect()
    }

    /// Predicted (mean, variance) of one layer at `p`, or None before it is ready.
    pub fn predict(&self, bssid: &str, p: Point) -> Option<Prediction> {
        self.layers.get(bssid)?.predict(p)
    }

    /// Mean and variance map of one layer over `grid`, or None when the layer is unknown.
    pub fn map(&self, bssid: &str, grid: crate::geom::GridSpec) -> Option<RadioMap> {
        self.layers
            .get(bssid)
            .map(|l| RadioMap::from_field(l, grid).with_version(self.version))
    }
}
