//! The offline map tool behind
//! `onboard wmg --log LOG.csv [--predict POINTS.csv] [--hyper C,SIGMA_C,SIGMA_W,SIGMA_N]
//! --out OUT.csv [--png MAP.png]`: fit the WMG to a recorded RSS log and write predictions; the
//! radio map on the default grid is returned for the command's picture.
//!
//! Offline there is no capacity schedule: every row of the log is a candidate, thinned to a
//! minimum spacing (kept in time order, spacing widened until at most `max_samples` remain) so
//! that the O(n³) fit stays bounded. With `--hyper` the hyperparameters are used as given;
//! otherwise they are fitted by maximum marginal likelihood. A log with several BSSIDs gets one
//! layer each; predictions are then those of the strongest layer at each point (what the planner
//! uses), unless one BSSID is selected.

pub mod csv;

use std::fs;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use csv::{CsvError, RssLogWriter, parse_points, parse_rss_log, write_predictions};

use crate::geom::{GridSpec, Point};
use crate::kdtree::KdTree;
use crate::wmg::{
    Grf, GrfError, Hyper, Measurement, OptimiseError, OptimiserConfig, Prediction, RadioMap,
    RssField, optimise,
};

/// Why the tool failed.
#[derive(Debug, thiserror::Error)]
pub enum ToolError {
    /// A CSV file is malformed.
    #[error(transparent)]
    Csv(#[from] CsvError),
    /// A file could not be read or written.
    #[error("{}: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// `--hyper` did not parse.
    #[error("--hyper {text:?}: {reason}")]
    Hyper {
        /// The argument.
        text: String,
        /// Why.
        reason: String,
    },
    /// The selected BSSID is not in the log.
    #[error("{}: no rows for BSSID {bssid:?}", .path.display())]
    NoSuchBssid {
        /// The log.
        path: PathBuf,
        /// The BSSID asked for.
        bssid: String,
    },
    /// The GRF could not be built.
    #[error("BSSID {bssid:?}: {source}")]
    Grf {
        /// The layer.
        bssid: String,
        /// What went wrong.
        source: GrfError,
    },
    /// Hyperparameter optimisation failed.
    #[error("BSSID {bssid:?}: {source}")]
    Optimise {
        /// The layer.
        bssid: String,
        /// What went wrong.
        source: OptimiseError,
    },
}

/// How the tool fits a log.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FitConfig {
    /// Smallest spacing of the samples used, m (0: every row).
    pub min_spacing_m: f64,
    /// Most samples used per layer (0: no cap; the fit is O(n³)).
    pub max_samples: usize,
    /// Cells along the longer side of the default grid.
    pub grid_cells: usize,
    /// The default grid extends the log's bounding box by this fraction on each side.
    pub margin_frac: f64,
    /// Start of the hyperparameter search.
    pub initial: Hyper,
    /// Hyperparameter search.
    pub optimiser: OptimiserConfig,
}

impl Default for FitConfig {
    /// 0.5 m as online; 500 samples keep the fit to a few seconds (a likelihood evaluation costs
    /// ~0.5 s at 1000 samples and scales with n³, benches/wmg.rs); a 100-cell grid with 10 %
    /// margin shows the surroundings of the explored area.
    fn default() -> Self {
        Self {
            min_spacing_m: 0.5,
            max_samples: 500,
            grid_cells: 100,
            margin_frac: 0.1,
            initial: Hyper::default(),
            optimiser: OptimiserConfig::default(),
        }
    }
}

/// The command's arguments.
#[derive(Debug, Clone, PartialEq)]
pub struct WmgArgs {
    /// `--log LOG.csv`.
    pub log: PathBuf,
    /// `--predict POINTS.csv`.
    pub predict: Option<PathBuf>,
    /// `--hyper C,SIGMA_C,SIGMA_W,SIGMA_N`, already parsed with [`parse_hyper`].
    pub hyper: Option<Hyper>,
    /// `--out OUT.csv`.
    pub out: PathBuf,
    /// Also return the radio map on the default grid (`--png MAP.png` draws it).
    pub want_map: bool,
    /// Only this BSSID's layer (all layers when None).
    pub bssid: Option<String>,
    /// Fitting settings.
    pub fit: FitConfig,
}

impl WmgArgs {
    /// Arguments with the default fit and no optional flags.
    pub fn new(log: impl Into<PathBuf>, out: impl Into<PathBuf>) -> Self {
        Self {
            log: log.into(),
            predict: None,
            hyper: None,
            out: out.into(),
            want_map: false,
            bssid: None,
            fit: FitConfig::default(),
        }
    }
}

/// One fitted layer.
#[derive(Debug, Clone)]
pub struct FittedLayer {
    /// BSSID ("" for rows without one).
    pub bssid: String,
    /// Rows of the log for this layer.
    pub rows: usize,
    /// The field, conditioned on the thinned samples.
    pub grf: Grf,
    /// log marginal likelihood at the hyperparameters used.
    pub lml: f64,
    /// True when the hyperparameters came from `--hyper`.
    pub given_hyper: bool,
}

/// What the tool did.
#[derive(Debug, Clone)]
pub struct WmgReport {
    /// The fitted layers.
    pub layers: Vec<FittedLayer>,
    /// Rows written to OUT.csv.
    pub points_written: usize,
    /// The grid used when no points were given.
    pub grid: Option<GridSpec>,
    /// The radio map on the default grid, when [`WmgArgs::want_map`].
    pub map: Option<RadioMap>,
    /// The log's positions, in time order.
    pub log_points: Vec<Point>,
}

/// Parses `C,SIGMA_C,SIGMA_W,SIGMA_N` (dBm, dB, m, dB).
pub fn parse_hyper(text: &str) -> Result<Hyper, ToolError> {
    let err = |reason: String| ToolError::Hyper {
        text: text.to_string(),
        reason,
    };
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 4 {
        return Err(err(format!(
            "expected 4 comma-separated numbers C,SIGMA_C,SIGMA_W,SIGMA_N, got {}",
            parts.len()
        )));
    }
    let mut v = [0.0; 4];
    for (slot, part) in v.iter_mut().zip(&parts) {
        *slot = part
            .parse()
            .map_err(|_| err(format!("{part:?} is not a number")))?;
    }
    let h = Hyper {
        mean_dbm: v[0],
        sigma_c_db: v[1],
        sigma_w_m: v[2],
        sigma_n_db: v[3],
    };
    h.validate().map_err(err)?;
    Ok(h)
}

fn read(path: &Path) -> Result<String, ToolError> {
    fs::read_to_string(path).map_err(|source| ToolError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Indices of rows kept by spatial sparsity (time order): no two closer than `min_spacing_m`
/// (0: every row), and at most `max` of them (0: no cap), the spacing widened until they fit.
pub fn thin(points: &[Point], min_spacing_m: f64, max: usize) -> Vec<usize> {
    let cap = if max == 0 { usize::MAX } else { max };
    if min_spacing_m <= 0.0 && points.len() <= cap {
        return (0..points.len()).collect();
    }
    // A cap with no spacing starts widening from 1 mm.
    let mut spacing = if min_spacing_m > 0.0 {
        min_spacing_m
    } else {
        1e-3
    };
    loop {
        let mut tree = KdTree::new();
        let mut kept = Vec::new();
        for (i, p) in points.iter().enumerate() {
            if tree
                .nearest(*p)
                .is_none_or(|(_, d2)| d2 >= spacing * spacing)
            {
                tree.insert(*p, i);
                kept.push(i);
            }
        }
        if kept.len() <= cap {
            return kept;
        }
        // 30 % wider each round: a handful of rounds even for long logs.
        spacing *= 1.3;
    }
}

/// Fits one layer per BSSID (or only `bssid`) of `rows`.
pub fn fit_layers(
    rows: &[Measurement],
    log: &Path,
    bssid: Option<&str>,
    hyper: Option<Hyper>,
    fit: &FitConfig,
) -> Result<Vec<FittedLayer>, ToolError> {
    let mut names: Vec<String> = rows
        .iter()
        .map(|m| m.bssid.clone().unwrap_or_default())
        .collect();
    names.sort();
    names.dedup();
    if let Some(b) = bssid {
        if !names.iter().any(|n| n == b) {
            return Err(ToolError::NoSuchBssid {
                path: log.to_path_buf(),
                bssid: b.to_string(),
            });
        }
        names = vec![b.to_string()];
    }
    names
        .into_iter()
        .map(|name| {
            let layer: Vec<&Measurement> = rows
                .iter()
                .filter(|m| m.bssid.as_deref().unwrap_or("") == name)
                .collect();
            let pts: Vec<Point> = layer.iter().map(|m| m.position).collect();
            let keep = thin(&pts, fit.min_spacing_m, fit.max_samples);
            let xs: Vec<Point> = keep.iter().map(|&i| pts[i]).collect();
            let ys: Vec<f64> = keep.iter().map(|&i| layer[i].rss_dbm).collect();
            let h = match hyper {
                Some(h) => h,
                None => {
                    optimise(&xs, &ys, &fit.initial, &fit.optimiser)
                        .map_err(|source| ToolError::Optimise {
                            bssid: name.clone(),
                            source,
                        })?
                        .hyper
                }
            };
            let grf = Grf::with_samples(h, &xs, &ys).map_err(|source| ToolError::Grf {
                bssid: name.clone(),
                source,
            })?;
            log::info!(
                "WMG layer {name:?}: {} rows, {} samples, {h:?}",
                layer.len(),
                xs.len()
            );
            Ok(FittedLayer {
                lml: grf.log_marginal_likelihood(),
                bssid: name,
                rows: layer.len(),
                grf,
                given_hyper: hyper.is_some(),
            })
        })
        .collect()
}

/// The strongest of several fitted layers.
struct Strongest<'a>(&'a [FittedLayer]);

impl RssField for Strongest<'_> {
    fn predict(&self, p: Point) -> Prediction {
        self.0
            .iter()
            .map(|l| l.grf.predict(p))
            .max_by(|a, b| a.mean_dbm.total_cmp(&b.mean_dbm))
            .unwrap_or(Prediction {
                mean_dbm: f64::NAN,
                var_db2: f64::NAN,
            })
    }
    fn predict_many(&self, points: &[Point]) -> Vec<Prediction> {
        let none = Prediction {
            mean_dbm: f64::NAN,
            var_db2: f64::NAN,
        };
        let mut best = vec![none; points.len()];
        for l in self.0 {
            for (b, p) in best.iter_mut().zip(l.grf.predict_many(points)) {
                if b.mean_dbm.is_nan() || p.mean_dbm > b.mean_dbm {
                    *b = p;
                }
            }
        }
        best
    }
    fn prior_var(&self) -> f64 {
        self.0
            .iter()
            .map(|l| l.grf.hyper().signal_var())
            .fold(0.0, f64::max)
    }
}

/// The default grid: the log's bounding box plus a margin, `cells` along the longer side.
pub fn default_grid(points: &[Point], cells: usize, margin_frac: f64) -> GridSpec {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in points {
        for a in 0..2 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    // A log at one spot still gets a 1 m map.
    let span = [(hi[0] - lo[0]).max(1.0), (hi[1] - lo[1]).max(1.0)];
    let m = [span[0] * margin_frac, span[1] * margin_frac];
    let (lo, hi) = ([lo[0] - m[0], lo[1] - m[1]], [hi[0] + m[0], hi[1] + m[1]]);
    let cells = cells.max(2);
    let longer = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let res = longer / (cells - 1) as f64;
    let nx = (((hi[0] - lo[0]) / res).round() as usize + 1).clamp(2, cells);
    let ny = (((hi[1] - lo[1]) / res).round() as usize + 1).clamp(2, cells);
    GridSpec::covering(lo, hi, nx, ny)
}

/// Runs the command: read, fit, predict, write OUT.csv (and return the map if wanted).
pub fn run_wmg(args: &WmgArgs) -> Result<WmgReport, ToolError> {
    let rows = parse_rss_log(&read(&args.log)?, &args.log)?;
    let layers = fit_layers(
        &rows,
        &args.log,
        args.bssid.as_deref(),
        args.hyper,
        &args.fit,
    )?;
    let field = Strongest(&layers);
    let log_points: Vec<Point> = rows.iter().map(|m| m.position).collect();
    let grid = default_grid(&log_points, args.fit.grid_cells, args.fit.margin_frac);
    let (points, grid_used) = match &args.predict {
        Some(path) => (parse_points(&read(path)?, path)?, None),
        None => (grid.centers().collect(), Some(grid)),
    };
    let predictions: Vec<(Point, Prediction)> = points
        .iter()
        .copied()
        .zip(field.predict_many(&points))
        .collect();
    let file = fs::File::create(&args.out).map_err(|source| ToolError::Io {
        path: args.out.clone(),
        source,
    })?;
    write_predictions(BufWriter::new(file), &predictions).map_err(|source| ToolError::Io {
        path: args.out.clone(),
        source,
    })?;
    let map = args.want_map.then(|| {
        grid_used
            .and_then(|g| {
                let (mean, var) = predictions
                    .iter()
                    .map(|(_, pr)| (pr.mean_dbm, pr.var_db2))
                    .unzip();
                RadioMap::from_parts(g, mean, var, field.prior_var())
            })
            .unwrap_or_else(|| RadioMap::from_field(&field, grid))
    });
    Ok(WmgReport {
        points_written: predictions.len(),
        layers,
        grid: grid_used,
        map,
        log_points,
    })
}

#[cfg(test)]
mod tests;
