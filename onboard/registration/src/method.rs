//! The eleven realizations of annex F (table I and §IV-E: the seven of table I, and the four
//! key-point ones again with the ground removed first, "gr"), and ours beyond them
//! ([`Method::Footprint`], `footprint.rs`).

use std::fmt;
use std::str::FromStr;

use crate::error::Error;

/// What is matched (annex F §IV-A).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feature {
    /// ISS key-points.
    KeyPoints,
    /// Euclidean segments.
    Segments,
    /// The footprint of vertical surfaces on the ground plane, compared whole.
    Footprints,
}

/// How features are described (annex F §IV-B).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DescriptorKind {
    /// Fast point feature histograms, 33-D.
    Fpfh,
    /// Signatures of histograms of orientations, 352-D.
    Shot,
    /// Ensemble of shape functions, 640-D (segments only).
    Esf,
    /// None: a footprint is compared as a grid, not described.
    Footprint,
}

/// How the transform is estimated from matches (annex F §IV-D).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Estimator {
    /// RANSAC with prerejection.
    Ransac,
    /// Fast global registration.
    Fgr,
    /// Votes of cell pairs over yaw and translation (footprints only).
    Voting,
}

/// One realization of the registration pipeline; names as in table I, lower case, words joined
/// by `-` (`fpfh`, `fpfh-gr`, `shot-fgr-gr`, `esf-seg`, …).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Key-points, FPFH, RANSAC.
    Fpfh,
    /// The same after ground removal.
    FpfhGr,
    /// Key-points, FPFH, FGR.
    FpfhFgr,
    /// The same after ground removal.
    FpfhFgrGr,
    /// Key-points, SHOT, RANSAC.
    Shot,
    /// The same after ground removal.
    ShotGr,
    /// Key-points, SHOT, FGR.
    ShotFgr,
    /// The same after ground removal.
    ShotFgrGr,
    /// Segments, FPFH, RANSAC.
    FpfhSeg,
    /// Segments, SHOT, RANSAC.
    ShotSeg,
    /// Segments, ESF, RANSAC (SegMatch [15]).
    EsfSeg,
    /// Ours, beyond table I: footprints of vertical surfaces, voting, ICP.
    Footprint,
}

impl Method {
    /// All eleven, in the order of table II.
    pub const ALL: [Method; 11] = [
        Method::Fpfh,
        Method::FpfhGr,
        Method::FpfhFgr,
        Method::FpfhFgrGr,
        Method::Shot,
        Method::ShotGr,
        Method::ShotFgr,
        Method::ShotFgrGr,
        Method::FpfhSeg,
        Method::ShotSeg,
        Method::EsfSeg,
    ];

    /// Ours, beyond table I (no figure of the reference to compare with).
    pub const OURS: [Method; 1] = [Method::Footprint];

    /// Every method the command and the missions accept: table I's, then ours.
    pub fn every() -> impl Iterator<Item = Method> {
        Method::ALL.into_iter().chain(Method::OURS)
    }

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Fpfh => "fpfh",
            Method::FpfhGr => "fpfh-gr",
            Method::FpfhFgr => "fpfh-fgr",
            Method::FpfhFgrGr => "fpfh-fgr-gr",
            Method::Shot => "shot",
            Method::ShotGr => "shot-gr",
            Method::ShotFgr => "shot-fgr",
            Method::ShotFgrGr => "shot-fgr-gr",
            Method::FpfhSeg => "fpfh-seg",
            Method::ShotSeg => "shot-seg",
            Method::EsfSeg => "esf-seg",
            Method::Footprint => "footprint",
        }
    }

    /// Key-points or segments.
    pub fn feature(self) -> Feature {
        match self {
            Method::FpfhSeg | Method::ShotSeg | Method::EsfSeg => Feature::Segments,
            Method::Footprint => Feature::Footprints,
            _ => Feature::KeyPoints,
        }
    }

    /// The descriptor.
    pub fn descriptor(self) -> DescriptorKind {
        match self {
            Method::Fpfh
            | Method::FpfhGr
            | Method::FpfhFgr
            | Method::FpfhFgrGr
            | Method::FpfhSeg => DescriptorKind::Fpfh,
            Method::Shot
            | Method::ShotGr
            | Method::ShotFgr
            | Method::ShotFgrGr
            | Method::ShotSeg => DescriptorKind::Shot,
            Method::EsfSeg => DescriptorKind::Esf,
            Method::Footprint => DescriptorKind::Footprint,
        }
    }

    /// The estimator.
    pub fn estimator(self) -> Estimator {
        match self {
            Method::FpfhFgr | Method::FpfhFgrGr | Method::ShotFgr | Method::ShotFgrGr => {
                Estimator::Fgr
            }
            Method::Footprint => Estimator::Voting,
            _ => Estimator::Ransac,
        }
    }

    /// Whether the ground plane is removed before features are extracted. Always for segments:
    /// Euclidean clusters on the ground would be one segment (annex F §V-D).
    pub fn removes_ground(self) -> bool {
        matches!(
            self,
            Method::FpfhGr | Method::FpfhFgrGr | Method::ShotGr | Method::ShotFgrGr
        ) || self.feature() == Feature::Segments
    }

    /// This method with FGR and/or ground removal added (the command's `--fgr` and
    /// `--ground-removal`); an error for a combination table I does not have (FGR on segments).
    pub fn with(self, fgr: bool, ground_removal: bool) -> Result<Method, Error> {
        if self.feature() == Feature::Footprints {
            return match (fgr, ground_removal) {
                (false, false) => Ok(self),
                _ => Err(Error::InvalidOption(format!(
                    "{self} takes neither FGR (it votes) nor ground removal (it needs the ground \
                     for the height)"
                ))),
            };
        }
        let fgr = fgr || self.estimator() == Estimator::Fgr;
        let gr = ground_removal || self.removes_ground();
        let m = match (self.feature(), self.descriptor(), fgr, gr) {
            (Feature::Segments, _, true, _) => {
                return Err(Error::InvalidOption(format!(
                    "{self} with FGR is not a realization of table I (segments use RANSAC)"
                )));
            }
            (Feature::Segments, _, false, _) | (Feature::Footprints, ..) => self,
            (_, DescriptorKind::Fpfh, false, false) => Method::Fpfh,
            (_, DescriptorKind::Fpfh, false, true) => Method::FpfhGr,
            (_, DescriptorKind::Fpfh, true, false) => Method::FpfhFgr,
            (_, DescriptorKind::Fpfh, true, true) => Method::FpfhFgrGr,
            (_, _, false, false) => Method::Shot,
            (_, _, false, true) => Method::ShotGr,
            (_, _, true, false) => Method::ShotFgr,
            (_, _, true, true) => Method::ShotFgrGr,
        };
        Ok(m)
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::every().find(|m| m.name() == s).ok_or_else(|| {
            let names: Vec<&str> = Method::every().map(|m| m.name()).collect();
            format!("unknown method {s:?}: use one of {}", names.join(", "))
        })
    }
}
