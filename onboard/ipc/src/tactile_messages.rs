//! Messages of the tactile planners (§1.3.2): the exploration planner (annex D) and the
//! β-field planner (annex E).
//!
//! - [`PointCloudMsg`]: a depth camera's cloud, cropped to the reachable surface, robot ->
//!   planner. Large (32 768 points, 384 KiB): it travels zero-copy through shared memory.
//! - [`TouchReportMsg`]: what the arm measured during one touch (the tip from its joints and the
//!   tared force, base frame), robot -> planner.
//! - [`RegionQueryMsg`]: regions to classify (hole / flat / object), robot -> planner.
//! - [`TactilePlan`]: the planner's answer to any of them: targets to touch, labels, the β of
//!   the last push, time per stage.
//!
//! `#[repr(C)]`, fixed size, versioned by service name.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// The most points a cloud message carries. Our choice: annex D's clouds had 5 000 to 21 000
/// points, annex E's about 12 000.
pub const MAX_CLOUD_POINTS: usize = 32_768;
/// The most samples of one touch (20 s at 200 Hz); a longer touch is decimated by its sender.
pub const MAX_TOUCH_SAMPLES: usize = 4096;
/// The most targets of one plan (annex D's L was 4 to 8).
pub const MAX_TACTILE_TARGETS: usize = 32;
/// The most regions of one query (annex D's tables have two).
pub const MAX_QUERY_REGIONS: usize = 8;
/// The stages a plan times.
pub const PLAN_STAGES: usize = 8;

/// What a cloud is.
pub mod cloud_role {
    /// The first observation of the surface: (re)starts the planner's model.
    pub const SURFACE: u32 = 1;
    /// The observation during a push, the dent in it (annex E).
    pub const DEFORMED: u32 = 2;
}

/// How a touch ended.
pub mod touch_end {
    /// Contact, held at the set force.
    pub const HELD: u32 = 1;
    /// No contact within the overtravel.
    pub const NO_CONTACT: u32 = 2;
    /// Given up (out of time, a fault).
    pub const ABORTED: u32 = 3;
}

/// Outcome of a request.
pub mod tactile_status {
    /// Done: the plan's fields are valid.
    pub const OK: u32 = 0;
    /// The request was malformed (lengths, non-finite values, an unknown role).
    pub const BAD_REQUEST: u32 = 1;
    /// The planner has no surface yet.
    pub const NO_SURFACE: u32 = 2;
    /// The algorithm failed on these data (too few points, a singular model).
    pub const FAILED: u32 = 3;
}

/// A camera's cloud, base frame, m.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
pub struct PointCloudMsg {
    /// Message number, increasing (0 is never used); the plan names it.
    pub seq: u64,
    /// Sender's time, ns.
    pub stamp_ns: u64,
    /// [`cloud_role`].
    pub role: u32,
    /// Points in use.
    pub len: u32,
    /// Points.
    pub points: [[f32; 3]; MAX_CLOUD_POINTS],
}

impl Default for PointCloudMsg {
    fn default() -> Self {
        Self {
            seq: 0,
            stamp_ns: 0,
            role: 0,
            len: 0,
            points: [[0.0; 3]; MAX_CLOUD_POINTS],
        }
    }
}

impl PointCloudMsg {
    /// The points in use.
    pub fn points(&self) -> &[[f32; 3]] {
        &self.points[..(self.len as usize).min(MAX_CLOUD_POINTS)]
    }

    /// Fills the message with `points`; `Err` when there are more than it carries.
    pub fn fill(&mut self, points: &[[f32; 3]]) -> Result<(), String> {
        if points.len() > MAX_CLOUD_POINTS {
            return Err(format!(
                "the cloud has {} points, more than a message carries ({MAX_CLOUD_POINTS})",
                points.len()
            ));
        }
        self.points[..points.len()].copy_from_slice(points);
        self.len = points.len() as u32;
        Ok(())
    }
}

/// One measurement of a touch: the tip from the measured joints, the tared force of the
/// surface on the tool, base frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct TouchSampleMsg {
    /// Controller time, ns.
    pub t_ns: u64,
    /// Tip, m.
    pub tip: [f64; 3],
    /// Force, N.
    pub force_n: [f64; 3],
}

/// One touch's measurements (robot -> planner).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
pub struct TouchReportMsg {
    /// Message number.
    pub seq: u64,
    /// The touch's target: its index in the plan that asked for it.
    pub target: u32,
    /// [`touch_end`].
    pub end: u32,
    /// Samples in use.
    pub len: u32,
    /// Padding.
    pub reserved: u32,
    /// The target touched and its approach (base frame), as the plan gave them.
    pub target_point: [f64; 3],
    /// Unit approach.
    pub approach: [f64; 3],
    /// Samples, in time order.
    pub samples: [TouchSampleMsg; MAX_TOUCH_SAMPLES],
}

impl Default for TouchReportMsg {
    fn default() -> Self {
        Self {
            seq: 0,
            target: 0,
            end: 0,
            len: 0,
            reserved: 0,
            target_point: [0.0; 3],
            approach: [0.0; 3],
            samples: [TouchSampleMsg::default(); MAX_TOUCH_SAMPLES],
        }
    }
}

impl TouchReportMsg {
    /// The samples in use.
    pub fn samples(&self) -> &[TouchSampleMsg] {
        &self.samples[..(self.len as usize).min(MAX_TOUCH_SAMPLES)]
    }

    /// Fills the message with `samples`, every k-th when there are more than it carries (the
    /// last one always kept).
    pub fn fill(&mut self, samples: &[TouchSampleMsg]) {
        let n = samples.len();
        if n <= MAX_TOUCH_SAMPLES {
            self.samples[..n].copy_from_slice(samples);
            self.len = n as u32;
            return;
        }
        let k = n.div_ceil(MAX_TOUCH_SAMPLES - 1);
        let mut len = 0;
        for s in samples.iter().step_by(k) {
            self.samples[len] = *s;
            len += 1;
        }
        if let Some(last) = samples.last()
            && self.samples[len - 1] != *last
        {
            self.samples[len] = *last;
            len += 1;
        }
        self.len = len as u32;
    }
}

/// A region to classify: its centre (x, y) and radius, m.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct QueryRegion {
    /// Centre x, m.
    pub x: f64,
    /// Centre y, m.
    pub y: f64,
    /// Radius, m.
    pub radius_m: f64,
}

/// Regions to classify (robot -> the exploration planner).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct RegionQueryMsg {
    /// Message number.
    pub seq: u64,
    /// Regions in use.
    pub len: u32,
    /// Padding.
    pub reserved: u32,
    /// Regions.
    pub regions: [QueryRegion; MAX_QUERY_REGIONS],
}

impl RegionQueryMsg {
    /// The regions in use.
    pub fn regions(&self) -> &[QueryRegion] {
        &self.regions[..(self.len as usize).min(MAX_QUERY_REGIONS)]
    }
}

/// A place to touch: the point and the approach into the surface (unit), base frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct TactileTarget {
    /// m.
    pub point: [f64; 3],
    /// Unit.
    pub approach: [f64; 3],
    /// The model's variance there (the GRF's, or the β-field's).
    pub variance: f64,
    /// The Delaunay triangle's area (annex D), m²; 0 for a push (annex E).
    pub area_m2: f64,
}

/// Terrain labels of annex D's threshold classifier.
pub mod region_label {
    /// No label (no model there).
    pub const UNKNOWN: u32 = 0;
    /// Below the table by more than T_h.
    pub const HOLE: u32 = 1;
    /// Within T_h of the table.
    pub const FLAT: u32 = 2;
    /// Above the table by more than T_h.
    pub const OBJECT: u32 = 3;
}

/// A classified region.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct RegionLabelMsg {
    /// [`region_label`].
    pub label: u32,
    /// Padding.
    pub reserved: u32,
    /// The region's mean surface height in the model, m.
    pub height_m: f64,
    /// The table's height the label is relative to, m.
    pub table_m: f64,
}

/// A planner's answer (planner -> robot).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct TactilePlan {
    /// The message this answers.
    pub request_seq: u64,
    /// [`tactile_status`].
    pub status: u32,
    /// Targets in use.
    pub targets_len: u32,
    /// Labels in use (an answer to a region query).
    pub labels_len: u32,
    /// 1: nothing more to touch (annex E: no region above the variance threshold).
    pub done: u32,
    /// Targets to touch, in order.
    pub targets: [TactileTarget; MAX_TACTILE_TARGETS],
    /// Labels, in the query's order.
    pub labels: [RegionLabelMsg; MAX_QUERY_REGIONS],
    /// The β of the push just reported (annex E); NaN otherwise.
    pub beta: f64,
    /// Its residual E(β) (eq. 13), m.
    pub beta_error_m: f64,
    /// The largest variance left (the β-field's, or the GRF's among the candidates).
    pub max_variance: f64,
    /// Time per stage, ms; each planner names its stages.
    pub times_ms: [f64; PLAN_STAGES],
}

impl TactilePlan {
    /// The targets in use.
    pub fn targets(&self) -> &[TactileTarget] {
        &self.targets[..(self.targets_len as usize).min(MAX_TACTILE_TARGETS)]
    }

    /// The labels in use.
    pub fn labels(&self) -> &[RegionLabelMsg] {
        &self.labels[..(self.labels_len as usize).min(MAX_QUERY_REGIONS)]
    }
}

/// Serialised with only the points in use.
impl Serialize for PointCloudMsg {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("PointCloudMsg", 4)?;
        st.serialize_field("seq", &self.seq)?;
        st.serialize_field("stamp_ns", &self.stamp_ns)?;
        st.serialize_field("role", &self.role)?;
        st.serialize_field("points", self.points())?;
        st.end()
    }
}

#[derive(Deserialize)]
struct PointCloudRepr {
    seq: u64,
    stamp_ns: u64,
    role: u32,
    points: Vec<[f32; 3]>,
}

impl<'de> Deserialize<'de> for PointCloudMsg {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let r = PointCloudRepr::deserialize(d)?;
        let mut m = Self {
            seq: r.seq,
            stamp_ns: r.stamp_ns,
            role: r.role,
            ..Self::default()
        };
        m.fill(&r.points).map_err(serde::de::Error::custom)?;
        Ok(m)
    }
}

/// Serialised with only the samples in use.
impl Serialize for TouchReportMsg {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("TouchReportMsg", 6)?;
        st.serialize_field("seq", &self.seq)?;
        st.serialize_field("target", &self.target)?;
        st.serialize_field("end", &self.end)?;
        st.serialize_field("target_point", &self.target_point)?;
        st.serialize_field("approach", &self.approach)?;
        st.serialize_field("samples", self.samples())?;
        st.end()
    }
}

#[derive(Deserialize)]
struct TouchReportRepr {
    seq: u64,
    target: u32,
    end: u32,
    target_point: [f64; 3],
    approach: [f64; 3],
    samples: Vec<TouchSampleMsg>,
}

impl<'de> Deserialize<'de> for TouchReportMsg {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let r = TouchReportRepr::deserialize(d)?;
        if r.samples.len() > MAX_TOUCH_SAMPLES {
            return Err(serde::de::Error::custom(format!(
                "{} samples, more than {MAX_TOUCH_SAMPLES}",
                r.samples.len()
            )));
        }
        let mut m = Self {
            seq: r.seq,
            target: r.target,
            end: r.end,
            target_point: r.target_point,
            approach: r.approach,
            ..Self::default()
        };
        m.fill(&r.samples);
        Ok(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cloud_round_trips_with_only_its_points() {
        let mut m = Box::<PointCloudMsg>::default();
        m.seq = 3;
        m.role = cloud_role::SURFACE;
        m.fill(&[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]).expect("fits");
        let text = serde_json::to_string(&*m).expect("serialises");
        assert!(text.len() < 200, "{text}");
        let back: Box<PointCloudMsg> = Box::new(serde_json::from_str(&text).expect("parses"));
        assert_eq!(back.points(), m.points());
        assert_eq!(back.seq, 3);
        let too_many = vec![[0.0f32; 3]; MAX_CLOUD_POINTS + 1];
        assert!(m.fill(&too_many).is_err());
        m.len = u32::MAX;
        assert_eq!(m.points().len(), MAX_CLOUD_POINTS);
    }

    #[test]
    fn a_long_touch_is_decimated_and_keeps_its_last_sample() {
        let samples: Vec<TouchSampleMsg> = (0..10_000u64)
            .map(|i| TouchSampleMsg {
                t_ns: i,
                ..TouchSampleMsg::default()
            })
            .collect();
        let mut m = Box::<TouchReportMsg>::default();
        m.fill(&samples);
        let got = m.samples();
        assert!(got.len() <= MAX_TOUCH_SAMPLES && got.len() > MAX_TOUCH_SAMPLES / 2);
        assert_eq!(got[0].t_ns, 0);
        assert_eq!(got[got.len() - 1].t_ns, 9_999);
        assert!(got.windows(2).all(|w| w[0].t_ns < w[1].t_ns));
        m.fill(&samples[..10]);
        assert_eq!(m.samples().len(), 10);
    }

    #[test]
    fn layouts_are_multiples_of_eight_bytes() {
        assert_eq!(std::mem::size_of::<PointCloudMsg>() % 8, 0);
        assert_eq!(std::mem::size_of::<TouchReportMsg>() % 8, 0);
        assert_eq!(std::mem::size_of::<TactilePlan>() % 8, 0);
        assert_eq!(std::mem::size_of::<RegionQueryMsg>() % 8, 0);
    }
}
