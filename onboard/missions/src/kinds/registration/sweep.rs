//! The trials and the sweep of one realization in one set-up over the growing sub-map: table
//! II's "minimal number of LiDAR scans" found by registering sub-maps of increasing size in
//! every trial, and scoring each estimate against the simulator's truth (which the registration
//! never sees).

use ::registration::{
    PointCloud, PreparedMap, RegistrationOptions, StageTimes, prepare_map, register,
    register_to_map,
};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::Serialize;
use settings::registration::{RegistrationMission, UgvScanner};
use sim_hal::site::uav::{UavConfig, UavMap, reconstruct};
use sim_hal::site::ugv::{Setup, UgvConfig, UgvRun, drive, errors, target_for};
use sim_hal::site::{Site, SiteKind};

use crate::kinds::xview::report::Spread;

/// One trial's data: the site, the UAV's map of it and the UGV's run, all from its seed.
pub struct Trial {
    /// The trial's seed.
    pub seed: u64,
    /// The UAV's reconstruction, in its own frame.
    pub uav: UavMap,
    /// The UGV's scans along the path.
    pub run: UgvRun,
}

impl Trial {
    /// Draws the trial of `seed` on a site of `kind` with the simulator's UAV and `scanner`.
    pub fn draw(kind: SiteKind, scanner: UgvScanner, seed: u64) -> Self {
        let site = Site::generate(kind, seed);
        let uav = reconstruct(&site, &UavConfig::default(), seed);
        let ugv = match scanner {
            UgvScanner::Multibeam => UgvConfig::default(),
            UgvScanner::Rotating2d => UgvConfig::rotating_2d(),
        };
        let run = drive(&site, &ugv, seed);
        Self { seed, uav, run }
    }

    /// The sub-map of `n` scans (UGV frame) and the UAV map it is registered against in
    /// `setup`.
    pub fn clouds(&self, setup: Setup, n: u32, margin_m: f64) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
        let n = n as usize;
        (
            self.run.submap(n),
            target_for(&self.run, &self.uav, setup, n, margin_m),
        )
    }
}

impl Trial {
    /// The truth as the rigid transform a registration should find for `submap`: the true map
    /// at the sub-map's centroid and the true rotation there, the UAV map's scale error left in
    /// (it is in the data the registration sees). Scored by [`errors`] it has no error.
    pub fn rigid_truth(&self, submap: &[[f32; 3]]) -> Isometry3<f64> {
        let truth = |p: [f64; 3]| Vector3::from(self.run.to_uav(&self.uav.frame, p));
        let n = submap.len().max(1) as f64;
        let c: [f64; 3] =
            core::array::from_fn(|i| submap.iter().map(|p| f64::from(p[i])).sum::<f64>() / n);
        let o = truth(c);
        let axis = |k: usize| {
            let mut q = c;
            q[k] += 1.0;
            (truth(q) - o).normalize()
        };
        let r = Matrix3::from_columns(&[axis(0), axis(1), axis(2)]);
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&r));
        Isometry3::from_parts(
            Translation3::from(o - rotation * Vector3::from(c)),
            rotation,
        )
    }
}

/// One registration of one trial.
#[derive(Debug, Clone, Copy)]
pub struct Attempt {
    /// Translation error at the sub-map's centroid, m (`None`: the registration failed).
    pub e_t_m: Option<f64>,
    /// Rotation error, degrees.
    pub e_r_deg: Option<f64>,
    /// Within both bounds.
    pub success: bool,
    /// Time per stage.
    pub times: Option<StageTimes>,
    /// Points of the sub-map, and of the target (raw crop in the basic set-up, the prepared
    /// map's down-sampled points otherwise).
    pub points: (usize, usize),
}

/// The UAV map the sub-maps of `setup` are registered against, when it is the same for every
/// size (intermediate and complex), prepared once per trial as a UGV would on receiving it;
/// `None` for the basic set-up, whose crop follows the sub-map.
pub enum Map {
    /// Prepared (or the reason it could not be).
    Fixed(Box<Result<PreparedMap, String>>),
    /// Cropped anew for each size.
    PerSize,
}

impl Map {
    /// The map of `trial` in `setup` for `method`.
    pub fn of(
        m: &RegistrationMission,
        method: ::registration::Method,
        setup: Setup,
        trial: &Trial,
    ) -> Self {
        if setup == Setup::Basic {
            return Self::PerSize;
        }
        // The target does not depend on the size outside the basic set-up.
        let (_, target) = trial.clouds(setup, 1, m.crop_margin_m);
        Self::Fixed(Box::new(
            prepare_map(&PointCloud::from_points(&target), &options(method, trial))
                .map_err(|e| e.to_string()),
        ))
    }

    /// The preparation time, ms, when prepared.
    pub fn preparation_ms(&self) -> Option<f64> {
        match self {
            Self::Fixed(p) => p.as_ref().as_ref().ok().map(|p| p.time_ms.total),
            Self::PerSize => None,
        }
    }
}

fn options(method: ::registration::Method, trial: &Trial) -> RegistrationOptions {
    RegistrationOptions {
        method,
        seed: trial.seed,
        ..RegistrationOptions::default()
    }
}

/// Registers `trial`'s sub-map of `n` scans in `setup` by `method` and scores it.
pub fn attempt(
    m: &RegistrationMission,
    method: ::registration::Method,
    setup: Setup,
    trial: &Trial,
    map: &Map,
    n: u32,
) -> Attempt {
    let opt = options(method, trial);
    let source = trial.run.submap(n as usize);
    let (result, target_points) = match map {
        Map::PerSize => {
            let target = target_for(&trial.run, &trial.uav, setup, n as usize, m.crop_margin_m);
            let r = register(
                &PointCloud::from_points(&source),
                &PointCloud::from_points(&target),
                &opt,
            )
            .map_err(|e| e.to_string());
            (r, target.len())
        }
        Map::Fixed(prepared) => match prepared.as_ref() {
            Ok(prepared) => (
                register_to_map(&PointCloud::from_points(&source), prepared, &opt)
                    .map_err(|e| e.to_string()),
                prepared.len(),
            ),
            Err(e) => (Err(format!("the UAV map: {e}")), 0),
        },
    };
    let points = (source.len(), target_points);
    match result {
        Ok(r) => {
            let (e_t, e_r) = errors(&trial.run, &trial.uav.frame, &source, &r.transform);
            let e_r_deg = e_r.to_degrees();
            Attempt {
                e_t_m: Some(e_t),
                e_r_deg: Some(e_r_deg),
                success: e_t <= m.max_translation_m && e_r_deg <= m.max_rotation_deg,
                times: Some(r.time_ms),
                points,
            }
        }
        Err(e) => {
            log::info!(
                "{method} {} seed {} {n} scans: no registration: {e}",
                setup.name(),
                trial.seed
            );
            Attempt {
                e_t_m: None,
                e_r_deg: None,
                success: false,
                times: None,
                points,
            }
        }
    }
}

/// The figures of one sub-map size.
#[derive(Debug, Clone, Serialize)]
pub struct SizeResult {
    /// Scans in the sub-map.
    pub scans: u32,
    /// Trials registered (fewer than the mission's once too many failed for this size to be
    /// reliable: the rest could not change that).
    pub trials_run: usize,
    /// Within both error bounds.
    pub successes: usize,
    /// Registrations that returned no transform (too few features or matches).
    pub no_transform: usize,
    /// At least the reliable fraction of all the mission's trials succeeded.
    pub reliable: bool,
    /// Translation error, m.
    pub e_t_m: Spread,
    /// Rotation error, degrees.
    pub e_r_deg: Spread,
    /// Mean points of the sub-map and of the target.
    pub mean_points: (f64, f64),
}

/// One realization in one set-up.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The sizes registered, ascending.
    pub sizes: Vec<SizeResult>,
    /// The smallest reliable size (table II), `None` when no size was.
    pub min_scans: Option<u32>,
    /// Every registration's stage times.
    pub times: Vec<StageTimes>,
    /// Each trial's one-time preparation of the fixed UAV map, ms (empty in the basic set-up).
    pub map_preparation_ms: Vec<f64>,
    /// False when a stop request cut the sweep short.
    pub complete: bool,
}

/// Failures a size can have and still be reliable.
pub fn allowed_failures(trials: usize, reliable_fraction: f64) -> usize {
    // The small epsilon keeps 0.9 × 20 at 18, not 18.000000000000004 → 19.
    let needed = (reliable_fraction * trials as f64 - 1e-9).ceil().max(0.0) as usize;
    trials.saturating_sub(needed)
}

/// Sweeps `method` in `setup` over the mission's sizes and `trials`.
pub fn sweep(
    m: &RegistrationMission,
    method: ::registration::Method,
    setup: Setup,
    trials: &[Trial],
    stop_requested: &dyn Fn() -> bool,
) -> Sweep {
    let allowed = allowed_failures(trials.len(), m.reliable_fraction);
    let mut out = Sweep {
        sizes: Vec::new(),
        min_scans: None,
        times: Vec::new(),
        map_preparation_ms: Vec::new(),
        complete: true,
    };
    // Prepared on first use: a sweep that stops at its first size prepares no more than it needs.
    let mut maps: Vec<Option<Map>> = trials.iter().map(|_| None).collect();
    for &n in &m.scans {
        let mut attempts = Vec::with_capacity(trials.len());
        for (trial, map) in trials.iter().zip(maps.iter_mut()) {
            if stop_requested() {
                out.complete = false;
                return out;
            }
            let map = map.get_or_insert_with(|| {
                let map = Map::of(m, method, setup, trial);
                out.map_preparation_ms.extend(map.preparation_ms());
                map
            });
            let a = attempt(m, method, setup, trial, map, n);
            out.times.extend(a.times);
            attempts.push(a);
            if attempts.iter().filter(|a| !a.success).count() > allowed {
                break;
            }
        }
        let size = size_result(n, &attempts, trials.len(), allowed);
        log::info!(
            "{method} {}: {n} scans: {}/{} trials within bounds{}",
            setup.name(),
            size.successes,
            size.trials_run,
            if size.reliable { " (reliable)" } else { "" }
        );
        let reliable = size.reliable;
        out.sizes.push(size);
        if reliable && out.min_scans.is_none() {
            out.min_scans = Some(n);
            if !m.all_sizes {
                break;
            }
        }
    }
    out
}

fn size_result(n: u32, attempts: &[Attempt], trials: usize, allowed: usize) -> SizeResult {
    let successes = attempts.iter().filter(|a| a.success).count();
    let k = attempts.len().max(1) as f64;
    SizeResult {
        scans: n,
        trials_run: attempts.len(),
        successes,
        no_transform: attempts.iter().filter(|a| a.times.is_none()).count(),
        reliable: attempts.len() == trials && trials - successes <= allowed,
        e_t_m: Spread::of(attempts.iter().filter_map(|a| a.e_t_m)),
        e_r_deg: Spread::of(attempts.iter().filter_map(|a| a.e_r_deg)),
        mean_points: (
            attempts.iter().map(|a| a.points.0 as f64).sum::<f64>() / k,
            attempts.iter().map(|a| a.points.1 as f64).sum::<f64>() / k,
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn allowed_failures_follow_the_reliable_fraction() {
        assert_eq!(allowed_failures(20, 0.9), 2);
        assert_eq!(allowed_failures(10, 0.9), 1);
        assert_eq!(allowed_failures(3, 0.9), 0);
        assert_eq!(allowed_failures(20, 1.0), 0);
        assert_eq!(allowed_failures(20, 0.0), 20);
    }

    fn a(success: bool) -> Attempt {
        Attempt {
            e_t_m: Some(if success { 0.5 } else { 20.0 }),
            e_r_deg: Some(1.0),
            success,
            times: Some(StageTimes::default()),
            points: (100, 1000),
        }
    }

    #[test]
    fn a_size_is_reliable_only_over_every_trial() {
        let all = [a(true), a(true), a(false), a(true)];
        assert!(size_result(5, &all, 4, 1).reliable);
        assert!(!size_result(5, &all, 4, 0).reliable);
        // Cut short after too many failures: not reliable, whatever the rest would do.
        assert!(!size_result(5, &all[..2], 4, 1).reliable);
        let r = size_result(5, &all, 4, 1);
        assert_eq!((r.successes, r.trials_run, r.no_transform), (3, 4, 0));
        assert_eq!(r.mean_points, (100.0, 1000.0));
    }
}
