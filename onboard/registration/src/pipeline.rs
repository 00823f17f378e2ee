//! The registration pipeline (annex F fig. 2 and §IV): prepare both clouds (down-sampling,
//! normals, optional ground removal, key-points or segments), describe, match, estimate, refine
//! with ICP; timed per stage as table III.

use std::time::Instant;

use nalgebra::{Isometry3, Matrix4, Vector3};
use rayon::prelude::*;

use crate::cloud::PointCloud;
use crate::descriptors::{Descriptors, esf, fpfh, shot};
use crate::error::Error;
use crate::estimation::fgr::{FgrOptions, fgr};
use crate::estimation::ransac::{RansacOptions, ransac};
use crate::footprint::{Footprint, FootprintOptions, hypotheses};
use crate::ground::{GroundOptions, remove_ground};
use crate::icp::{Fit, IcpOptions, evaluate, icp};
use crate::keypoints::{IssOptions, iss};
use crate::matching::{MatchOptions, match_descriptors};
use crate::method::{DescriptorKind, Estimator, Feature, Method};
use crate::normals;
use crate::search::Tree3;
use crate::segmentation::{SegmentationOptions, euclidean};

/// Every parameter of a registration. The defaults are for site-scale maps (annex F's
/// datasets); those annex F gives are cited, the others are ours.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RegistrationOptions {
    /// The realization.
    pub method: Method,
    /// Seed of every random choice (RANSAC, FGR's tuples, ground fitting, segment sampling).
    pub seed: u64,
    /// Voxel side of the down-sampling, m (ours: 0.2 m, annex F's 0.2 m resolution of the maps'
    /// agreement, §IV-F).
    pub voxel_m: f32,
    /// Radius of the normals' PCA, m (ours).
    pub normal_radius_m: f32,
    /// Radius of the local mass the normals point away from, m (ours; see `normals::estimate`).
    pub orient_radius_m: f32,
    /// Support radius of FPFH and SHOT (annex F §V-C: 2.0 m).
    pub feature_radius_m: f32,
    /// ISS key-points.
    pub iss: IssOptions,
    /// Euclidean segments.
    pub segmentation: SegmentationOptions,
    /// Ground removal.
    pub ground: GroundOptions,
    /// Key-point matching (FGR's realizations always add the mutual filter, as Zhou 2016).
    pub matching: MatchOptions,
    /// Target candidates per source segment (ours: 3; segments are few and less distinctive).
    pub segment_candidates: usize,
    /// Random triples per ESF (Wohlkinger 2011: 20 000).
    pub esf_samples: usize,
    /// Random pairs per segment FPFH (ours).
    pub segment_fpfh_pairs: usize,
    /// RANSAC.
    pub ransac: RansacOptions,
    /// FGR.
    pub fgr: FgrOptions,
    /// Footprint registration (ours).
    #[serde(default)]
    pub footprint: FootprintOptions,
    /// ICP refinement, and the correspondence distance of the fitness and RMSE.
    pub icp: IcpOptions,
    /// Whether to refine with ICP at all.
    pub refine: bool,
}

impl Default for RegistrationOptions {
    fn default() -> Self {
        Self {
            method: Method::Shot,
            seed: 0,
            voxel_m: 0.2,
            normal_radius_m: 0.6,
            orient_radius_m: 2.0,
            feature_radius_m: 2.0,
            iss: IssOptions::default(),
            segmentation: SegmentationOptions::default(),
            ground: GroundOptions::default(),
            matching: MatchOptions::default(),
            segment_candidates: 3,
            esf_samples: esf::SAMPLES,
            segment_fpfh_pairs: 5000,
            ransac: RansacOptions::default(),
            fgr: FgrOptions::default(),
            footprint: FootprintOptions::default(),
            icp: IcpOptions::default(),
            refine: true,
        }
    }
}

/// Wall time of each stage, ms (the rows of table III; `keypoints` includes down-sampling,
/// normals and ground removal).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct StageTimes {
    /// Down-sampling, normals, ground removal, key-points or segments.
    pub keypoints: f64,
    /// Descriptors.
    pub descriptors: f64,
    /// Descriptor matching.
    pub matching: f64,
    /// RANSAC or FGR.
    pub estimation: f64,
    /// ICP and the final fitness.
    pub refinement: f64,
    /// All of it.
    pub total: f64,
}

/// What a registration found.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RegistrationResult {
    /// The transform mapping source points into the target's frame, 4×4, row-major.
    pub transform: [[f64; 4]; 4],
    /// Correspondences within the estimator's inlier threshold.
    pub inliers: usize,
    /// Fraction of the (down-sampled) source points with a target point within the ICP
    /// correspondence distance after the transform.
    pub fitness: f64,
    /// RMS distance of those points to their nearest target point, m.
    pub rmse_m: f64,
    /// Per-stage wall time, ms.
    pub time_ms: StageTimes,
}

impl RegistrationResult {
    /// The transform as a matrix.
    pub fn matrix(&self) -> Matrix4<f64> {
        Matrix4::from_fn(|r, c| self.transform[r][c])
    }
}

/// A cloud made ready: down-sampled with normals (for ICP), and the part features come from.
struct Prepared {
    full: PointCloud,
    full_tree: Tree3,
    features_cloud: PointCloud,
    features_tree: Tree3,
    /// Key-point indices, or segments (index lists), into `features_cloud`.
    features: Features,
}

enum Features {
    KeyPoints(Vec<usize>),
    Segments(Vec<Vec<usize>>),
    Footprint(Footprint),
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}

fn prepare(
    cloud: &PointCloud,
    which: &'static str,
    opt: &RegistrationOptions,
) -> Result<Prepared, Error> {
    if !cloud.is_finite() {
        return Err(Error::NotFinite(format!("a point of the {which} cloud")));
    }
    let mut full = cloud.voxel_down_sample(opt.voxel_m);
    if full.len() < 10 {
        return Err(Error::TooFewPoints {
            cloud: which,
            stage: "down-sampling",
            needed: 10,
            found: full.len(),
        });
    }
    let full_tree = Tree3::new(&full.points());
    let normals = normals::estimate(&full, &full_tree, opt.normal_radius_m, opt.orient_radius_m);
    full.set_normals(normals);
    let (features_cloud, features_tree) = if opt.method.removes_ground() {
        let (rest, _) = remove_ground(&full, &opt.ground, opt.seed);
        let tree = Tree3::new(&rest.points());
        (rest, tree)
    } else {
        (full.clone(), Tree3::new(&full.points()))
    };
    let features = match opt.method.feature() {
        Feature::KeyPoints => Features::KeyPoints(iss(&features_cloud, &features_tree, &opt.iss)),
        Feature::Segments => Features::Segments(euclidean(
            &features_cloud,
            &features_tree,
            &opt.segmentation,
        )),
        Feature::Footprints => Features::Footprint(
            Footprint::of(&features_cloud, &opt.footprint)
                .expect("the normals were estimated above"),
        ),
    };
    let count = match &features {
        Features::KeyPoints(k) => k.len(),
        Features::Segments(s) => s.len(),
        Features::Footprint(f) => f.cells(),
    };
    if count < 3 {
        return Err(Error::TooFewPoints {
            cloud: which,
            stage: match opt.method.feature() {
                Feature::KeyPoints => "key-point detection (key-points)",
                Feature::Segments => "segmentation (segments)",
                Feature::Footprints => "footprint (cells of vertical surfaces)",
            },
            needed: 3,
            found: count,
        });
    }
    Ok(Prepared {
        full,
        full_tree,
        features_cloud,
        features_tree,
        features,
    })
}

/// The position of each feature: the key-point, or the segment's centroid.
fn positions(p: &Prepared) -> Vec<Vector3<f64>> {
    match &p.features {
        Features::KeyPoints(k) => k
            .iter()
            .map(|&i| p.features_cloud.vector(i).cast())
            .collect(),
        Features::Segments(s) => s
            .iter()
            .map(|seg| {
                seg.iter().fold(Vector3::<f64>::zeros(), |a, &i| {
                    a + p.features_cloud.vector(i).cast()
                }) / seg.len() as f64
            })
            .collect(),
        Features::Footprint(_) => Vec::new(),
    }
}

fn describe(p: &Prepared, opt: &RegistrationOptions) -> Descriptors {
    let cloud = &p.features_cloud;
    match &p.features {
        Features::KeyPoints(k) => match opt.method.descriptor() {
            DescriptorKind::Fpfh => {
                fpfh::describe(cloud, &p.features_tree, opt.feature_radius_m, k)
            }
            // ESF is a segment descriptor and a footprint has none; `Method` pairs them with
            // segments and footprints only.
            DescriptorKind::Shot | DescriptorKind::Esf | DescriptorKind::Footprint => {
                shot::describe(cloud, &p.features_tree, opt.feature_radius_m, k)
            }
        },
        Features::Segments(segments) => {
            let rows = segments
                .par_iter()
                .enumerate()
                .map(|(s, seg)| {
                    let seed = opt.seed.wrapping_add(s as u64);
                    match opt.method.descriptor() {
                        DescriptorKind::Esf => {
                            esf::describe_segment(cloud, seg, opt.esf_samples, seed)
                        }
                        DescriptorKind::Fpfh => {
                            fpfh::describe_segment(cloud, seg, opt.segment_fpfh_pairs, seed)
                        }
                        DescriptorKind::Shot | DescriptorKind::Footprint => {
                            segment_shot(cloud, seg)
                        }
                    }
                })
                .collect();
            let dim = match opt.method.descriptor() {
                DescriptorKind::Esf => esf::DIM,
                DescriptorKind::Fpfh => fpfh::DIM,
                DescriptorKind::Shot | DescriptorKind::Footprint => shot::DIM,
            };
            Descriptors::from_rows(dim, rows)
        }
        // Compared whole, by voting (`footprint.rs`).
        Features::Footprint(_) => Descriptors::from_rows(0, Vec::new()),
    }
}

/// SHOT of a whole segment: at its centroid, over all its points, radius its extent.
fn segment_shot(cloud: &PointCloud, seg: &[usize]) -> Option<Vec<f32>> {
    let c = seg
        .iter()
        .fold(Vector3::<f32>::zeros(), |a, &i| a + cloud.vector(i))
        / seg.len() as f32;
    let near: Vec<(usize, f32)> = seg
        .iter()
        .map(|&i| (i, (cloud.vector(i) - c).norm_squared()))
        .collect();
    let radius = near.iter().map(|n| n.1).fold(0.0f32, f32::max).sqrt() * 1.01;
    shot::shot_at(cloud, c, &near, radius)
}

/// Refuses radii and thresholds that are not positive and finite.
fn validate(opt: &RegistrationOptions) -> Result<(), Error> {
    let lengths = [
        ("voxel_m", opt.voxel_m),
        ("normal_radius_m", opt.normal_radius_m),
        ("orient_radius_m", opt.orient_radius_m),
        ("feature_radius_m", opt.feature_radius_m),
        ("iss.salient_radius_m", opt.iss.salient_radius_m),
        ("iss.non_max_radius_m", opt.iss.non_max_radius_m),
        ("segmentation.tolerance_m", opt.segmentation.tolerance_m),
        ("ground.distance_m", opt.ground.distance_m),
        ("icp.max_correspondence_m", opt.icp.max_correspondence_m),
        ("ransac.inlier_m", opt.ransac.inlier_m as f32),
        ("fgr.inlier_m", opt.fgr.inlier_m as f32),
        ("footprint.cell_m", opt.footprint.cell_m),
        ("footprint.height_bin_m", opt.footprint.height_bin_m),
    ];
    for (name, v) in lengths {
        if !(v.is_finite() && v > 0.0) {
            return Err(Error::InvalidOption(format!(
                "{name} = {v}: must be positive and finite"
            )));
        }
    }
    Ok(())
}

/// A target map made ready once: down-sampled with normals, its features found and described.
/// The UAV's map does not change while the UGV's sub-map grows, so a registration against it
/// ([`register_to_map`]) prepares and describes only the source.
pub struct PreparedMap {
    prepared: Prepared,
    descriptors: Descriptors,
    positions: Vec<Vector3<f64>>,
    /// The options it was prepared with (the seed aside: it only picks ground-fit samples).
    options: RegistrationOptions,
    /// Preparation (`keypoints`) and description (`descriptors`) time, ms.
    pub time_ms: StageTimes,
}

impl PreparedMap {
    /// Points of the down-sampled map.
    pub fn len(&self) -> usize {
        self.prepared.full.len()
    }

    /// Whether the down-sampled map is empty (never, once prepared).
    pub fn is_empty(&self) -> bool {
        self.prepared.full.is_empty()
    }

    /// Features found on the map: key-points, segments or footprint cells.
    pub fn features(&self) -> usize {
        match &self.prepared.features {
            Features::KeyPoints(k) => k.len(),
            Features::Segments(s) => s.len(),
            Features::Footprint(f) => f.cells(),
        }
    }
}

/// Prepares `target` for registrations by `opt`'s realization.
pub fn prepare_map(target: &PointCloud, opt: &RegistrationOptions) -> Result<PreparedMap, Error> {
    validate(opt)?;
    let start = Instant::now();
    let prepared = prepare(target, "target", opt)?;
    let keypoints = ms(start);
    let t = Instant::now();
    let descriptors = describe(&prepared, opt);
    let described = ms(t);
    Ok(PreparedMap {
        positions: positions(&prepared),
        prepared,
        descriptors,
        options: RegistrationOptions {
            seed: 0,
            ..opt.clone()
        },
        time_ms: StageTimes {
            keypoints,
            descriptors: described,
            total: ms(start),
            ..StageTimes::default()
        },
    })
}

/// Registers `source` (the UGV's map) into `target` (the UAV's map).
pub fn register(
    source: &PointCloud,
    target: &PointCloud,
    opt: &RegistrationOptions,
) -> Result<RegistrationResult, Error> {
    validate(opt)?;
    let start = Instant::now();
    let mut times = StageTimes::default();

    let t = Instant::now();
    let (src, dst) = rayon::join(
        || prepare(source, "source", opt),
        || prepare(target, "target", opt),
    );
    let (src, dst) = (src?, dst?);
    times.keypoints = ms(t);

    let t = Instant::now();
    let (src_desc, dst_desc) = rayon::join(|| describe(&src, opt), || describe(&dst, opt));
    times.descriptors = ms(t);
    let map = PreparedMap {
        positions: positions(&dst),
        prepared: dst,
        descriptors: dst_desc,
        options: opt.clone(),
        time_ms: StageTimes::default(),
    };
    finish(&src, &src_desc, &map, opt, start, times)
}

/// Registers `source` into a map prepared by [`prepare_map`] with the same options (the seed
/// may differ); the stage times are the source's and the registration's, not the map's.
pub fn register_to_map(
    source: &PointCloud,
    map: &PreparedMap,
    opt: &RegistrationOptions,
) -> Result<RegistrationResult, Error> {
    validate(opt)?;
    let unseeded = RegistrationOptions {
        seed: 0,
        ..opt.clone()
    };
    if unseeded != map.options {
        return Err(Error::InvalidOption(format!(
            "the map was prepared for {} with other options than this registration's ({})",
            map.options.method, opt.method
        )));
    }
    let start = Instant::now();
    let mut times = StageTimes::default();
    let t = Instant::now();
    let src = prepare(source, "source", opt)?;
    times.keypoints = ms(t);
    let t = Instant::now();
    let src_desc = describe(&src, opt);
    times.descriptors = ms(t);
    finish(&src, &src_desc, map, opt, start, times)
}

/// Matching, estimation and refinement of a prepared source against a prepared map.
fn finish(
    src: &Prepared,
    src_desc: &Descriptors,
    map: &PreparedMap,
    opt: &RegistrationOptions,
    start: Instant,
    mut times: StageTimes,
) -> Result<RegistrationResult, Error> {
    let dst = &map.prepared;
    if let (Features::Footprint(s), Features::Footprint(d)) = (&src.features, &dst.features) {
        return finish_footprint(src, s, dst, d, opt, start, times);
    }
    let t = Instant::now();
    let matching = matching_options(opt);
    let matches = match_descriptors(src_desc, &map.descriptors, &matching);
    let src_pos = positions(src);
    let s: Vec<Vector3<f64>> = matches.iter().map(|m| src_pos[m.source]).collect();
    let d: Vec<Vector3<f64>> = matches.iter().map(|m| map.positions[m.target]).collect();
    times.matching = ms(t);
    if s.len() < 3 {
        return Err(Error::TooFewCorrespondences {
            stage: "descriptor matching",
            found: s.len(),
        });
    }

    let t = Instant::now();
    let estimate = match opt.method.estimator() {
        Estimator::Ransac => ransac(&s, &d, &opt.ransac, opt.seed),
        Estimator::Fgr => fgr(&s, &d, &opt.fgr, opt.seed),
        Estimator::Voting => unreachable!("footprints finish in finish_footprint"),
    };
    times.estimation = ms(t);
    let Some(estimate) = estimate else {
        return Err(Error::TooFewCorrespondences {
            stage: match opt.method.estimator() {
                Estimator::Ransac => "RANSAC's prerejection",
                Estimator::Fgr => "FGR's tuple test",
                Estimator::Voting => "footprint voting",
            },
            found: 0,
        });
    };

    let t = Instant::now();
    let transform: Isometry3<f64> = if opt.refine {
        icp(
            &src.full,
            &dst.full,
            &dst.full_tree,
            estimate.transform,
            &opt.icp,
        )
    } else {
        estimate.transform
    };
    let fit = evaluate(
        &src.full,
        &dst.full_tree,
        &transform,
        opt.icp.max_correspondence_m,
    );
    times.refinement = ms(t);
    times.total = ms(start);

    Ok(result(&transform, estimate.inliers.len(), fit, times))
}

/// The matching of `opt`'s realization: segments take several candidates each, FGR's
/// realizations add the mutual filter (Zhou 2016).
fn matching_options(opt: &RegistrationOptions) -> MatchOptions {
    let mut matching = opt.matching.clone();
    if opt.method.feature() == Feature::Segments {
        matching.k = opt.segment_candidates.max(1);
    } else if opt.method.estimator() == Estimator::Fgr {
        matching.mutual = true;
    }
    matching
}

/// A registration's result from its final transform and fit.
fn result(
    transform: &Isometry3<f64>,
    inliers: usize,
    fit: Fit,
    times: StageTimes,
) -> RegistrationResult {
    let m = transform.to_homogeneous();
    RegistrationResult {
        transform: std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)])),
        inliers,
        fitness: fit.fitness,
        rmse_m: fit.rmse_m,
        time_ms: times,
    }
}

/// Footprint registration's last stages: voting (`matching`), the hypotheses' heights
/// (`estimation`, inside the voting's call), and ICP from each hypothesis (`refinement`), the
/// one that fits best kept; `inliers` is its votes.
fn finish_footprint(
    src: &Prepared,
    src_footprint: &Footprint,
    dst: &Prepared,
    dst_footprint: &Footprint,
    opt: &RegistrationOptions,
    start: Instant,
    mut times: StageTimes,
) -> Result<RegistrationResult, Error> {
    let t = Instant::now();
    let found = hypotheses(src_footprint, dst_footprint, &opt.footprint);
    times.matching = ms(t);
    if found.is_empty() {
        return Err(Error::TooFewCorrespondences {
            stage: "footprint voting",
            found: 0,
        });
    }
    let t = Instant::now();
    let refined = found.iter().map(|h| {
        let init = h.isometry();
        let transform = if opt.refine {
            icp(&src.full, &dst.full, &dst.full_tree, init, &opt.icp)
        } else {
            init
        };
        let fit = evaluate(
            &src.full,
            &dst.full_tree,
            &transform,
            opt.icp.max_correspondence_m,
        );
        (transform, fit, h.votes)
    });
    let (transform, fit, votes) = refined
        .max_by(|a, b| a.1.fitness.total_cmp(&b.1.fitness))
        .expect("at least one hypothesis");
    times.refinement = ms(t);
    times.total = ms(start);
    Ok(result(&transform, votes as usize, fit, times))
}

/// What the descriptor matches of one registration are worth, judged by a truth the
/// registration never sees (a diagnostic for evaluations: it explains a failure as too few
/// features, or as matches the truth does not bear out).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MatchCheck {
    /// Features found on the source.
    pub source_features: usize,
    /// Features on the map.
    pub map_features: usize,
    /// Matches made.
    pub matches: usize,
    /// Matches whose map feature lies within the tolerance of the source feature's true place.
    pub true_matches: usize,
    /// Source features with some map feature within the tolerance of their true place (the
    /// most true matches there could be: the features' repeatability across the two maps).
    pub repeatable: usize,
}

/// Matches `source` against `map` as [`register_to_map`] would, and counts the matches that
/// `truth` (a source point's true place in the map's frame) puts within `within_m`.
pub fn check_matches(
    source: &PointCloud,
    map: &PreparedMap,
    opt: &RegistrationOptions,
    truth: &dyn Fn([f64; 3]) -> [f64; 3],
    within_m: f64,
) -> Result<MatchCheck, Error> {
    validate(opt)?;
    let src = prepare(source, "source", opt)?;
    let desc = describe(&src, opt);
    let matching = matching_options(opt);
    let matches = match_descriptors(&desc, &map.descriptors, &matching);
    let src_pos = positions(&src);
    let true_matches = matches
        .iter()
        .filter(|m| {
            let p = src_pos[m.source];
            let q = Vector3::from(truth([p.x, p.y, p.z]));
            (q - map.positions[m.target]).norm() <= within_m
        })
        .count();
    let places: Vec<Vector3<f64>> = src_pos
        .iter()
        .map(|p| Vector3::from(truth([p.x, p.y, p.z])))
        .collect();
    let repeatable = places
        .iter()
        .filter(|q| map.positions.iter().any(|m| (*m - **q).norm() <= within_m))
        .count();
    Ok(MatchCheck {
        repeatable,
        source_features: src_pos.len(),
        map_features: map.positions.len(),
        matches: matches.len(),
        true_matches,
    })
}
