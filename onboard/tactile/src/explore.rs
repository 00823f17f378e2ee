//! One exploration step as the mission calls it (annex D fig. 3 and §IV): the random field on
//! P_VRS and the Delaunay triangulation (run side by side), then the ROI selector; and the
//! [`Model`] (random field + implicit surface) that takes each touch and answers the mesh and
//! the classifier. Each stage's compute time is returned for the mission's report.

use std::sync::Arc;
use std::time::Instant;

use crate::Error;
use crate::classify::{Classification, ClassifierConfig, classify, reference_height};
use crate::gpis::{Gpis, GpisConfig};
use crate::grf::{GrfConfig, TerrainGrf};
use crate::isosurface::{Mesh, Volume, extract};
use crate::roi::{RoiConfig, Target, select_targets};
use crate::tactile_points::{TactileConfig, TactileSample, tactile_points};
use crate::triangulation::triangulate;

/// Everything an exploration needs; each part's defaults are documented there.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExploreConfig {
    /// The random field.
    pub grf: GrfConfig,
    /// The ROI selector.
    pub roi: RoiConfig,
    /// The implicit surface.
    pub gpis: GpisConfig,
    /// Tactile samples → points.
    pub tactile: TactileConfig,
    /// The threshold classifier.
    pub classifier: ClassifierConfig,
}

/// Compute time of a step's stages, ms.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepTimes {
    /// Random field: kernel learning (if on) and the k-d tree.
    pub grf_ms: f64,
    /// Delaunay triangulation (concurrent with the random field).
    pub triangulation_ms: f64,
    /// ROI selection: variance at the candidate barycentres, ranking.
    pub roi_ms: f64,
    /// The whole step, wall clock.
    pub total_ms: f64,
}

/// An exploration step's output.
pub struct Step {
    /// The random field, shared with the [`Model`].
    pub grf: Arc<TerrainGrf>,
    /// Touch targets, most uncertain first.
    pub targets: Vec<Target>,
    /// Delaunay triangles (T_VRS).
    pub triangles: usize,
    /// Triangles that met the area constraint (B_VRS).
    pub candidates: usize,
    /// Stage times.
    pub times: StepTimes,
}

/// Runs one step on P_VRS: the random field, the triangulation, the targets.
pub fn plan_step(points: &[[f64; 3]], config: &ExploreConfig) -> Result<Step, Error> {
    let start = Instant::now();
    // The random field and the triangulation are independent: one core each.
    let (grf, triangles) = rayon::join(
        || timed(|| TerrainGrf::fit(points, &config.grf)),
        || timed(|| triangulate(points)),
    );
    let ((grf, grf_ms), (triangles, triangulation_ms)) = (grf?, triangles?);
    let t = Instant::now();
    let selection = select_targets(&triangles, &grf, &config.roi)?;
    let roi_ms = t.elapsed().as_secs_f64() * 1e3;
    Ok(Step {
        grf: Arc::new(grf),
        targets: selection.targets,
        triangles: triangles.len(),
        candidates: selection.candidates,
        times: StepTimes {
            grf_ms,
            triangulation_ms,
            roi_ms,
            total_ms: start.elapsed().as_secs_f64() * 1e3,
        },
    })
}

/// Runs `f`; its result and its time, ms.
fn timed<T>(f: impl FnOnce() -> Result<T, Error>) -> Result<(T, f64), Error> {
    let t = Instant::now();
    f().map(|v| (v, t.elapsed().as_secs_f64() * 1e3))
}

/// What one touch added.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TouchReport {
    /// Tactile training points added.
    pub points: usize,
    /// Compute time of the points and the GPIS update, ms.
    pub update_ms: f64,
}

/// The world model: the random field and the implicit surface, updated by each touch.
pub struct Model {
    grf: Arc<TerrainGrf>,
    gpis: Gpis,
    reference_m: f64,
    config: ExploreConfig,
    /// Compute time of the GPIS's initial training, ms.
    pub build_ms: f64,
}

impl Model {
    /// The implicit surface on P_VRS with `grf` (a step's) as its prior; the reference height
    /// for the classifier is P_VRS's median z.
    pub fn new(
        points: &[[f64; 3]],
        grf: Arc<TerrainGrf>,
        config: &ExploreConfig,
    ) -> Result<Self, Error> {
        let t = Instant::now();
        let reference_m = reference_height(points)?;
        let gpis = Gpis::new(points, grf.clone(), &config.gpis)?;
        Ok(Self {
            grf,
            gpis,
            reference_m,
            config: *config,
            build_ms: t.elapsed().as_secs_f64() * 1e3,
        })
    }

    /// Adds one fingertip's samples of a touch.
    pub fn touch(&mut self, samples: &[TactileSample]) -> Result<TouchReport, Error> {
        let t = Instant::now();
        let points = tactile_points(samples, &self.config.tactile)?;
        self.gpis.update(&points)?;
        Ok(TouchReport {
            points: points.len(),
            update_ms: t.elapsed().as_secs_f64() * 1e3,
        })
    }

    /// T_h's label of the disc about `centre`.
    pub fn classify(&self, centre: [f64; 2], radius_m: f64) -> Result<Classification, Error> {
        classify(
            &self.gpis,
            centre,
            radius_m,
            self.reference_m,
            &self.config.classifier,
        )
    }

    /// The implicit surface's zero level set over `volume`.
    pub fn mesh(&self, volume: &Volume) -> Result<Mesh, Error> {
        extract(&self.gpis, volume)
    }

    /// The implicit surface.
    pub fn gpis(&self) -> &Gpis {
        &self.gpis
    }

    /// The random field.
    pub fn grf(&self) -> &TerrainGrf {
        &self.grf
    }

    /// The classifier's reference height, m.
    pub fn reference_m(&self) -> f64 {
        self.reference_m
    }
}
