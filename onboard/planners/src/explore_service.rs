//! The exploration planner (annex D): a surface cloud in, an exploration step's targets out;
//! each touch's measurements update the implicit surface; region queries are answered with the
//! threshold classifier's labels; the zero iso-surface on request.
//!
//! [`ExploreState`] is the planner's logic on the messages of `ipc::tactile_messages`, the
//! same in the mission's process and in the planner process ([`ExploreService`]).
//!
//! Stage times of the answers ([`TactilePlan::times_ms`]):
//! - a surface: `[0]` random field, `[1]` Delaunay, `[2]` ROI selection, `[3]` the implicit
//!   surface's first training, `[4]` the whole step;
//! - a touch: `[0]` the tactile points and the implicit surface's update;
//! - a query: `[0]` the classifier over every region.

use std::sync::Arc;
use std::time::Instant;

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use ipc::catalogue;
use ipc::node::IpcError;
use ipc::{
    IpcNode, MAX_QUERY_REGIONS, MAX_TACTILE_TARGETS, PointCloudMsg, RegionLabelMsg, RegionQueryMsg,
    TactilePlan, TactileTarget, TouchReportMsg, Transport, cloud_role, region_label,
    tactile_status,
};
use settings::tactile::ExplorePlanner;
use tactile::{ExploreConfig, Mesh, Model, TactileSample, TerrainClass, Volume};

use crate::endpoints::Liveness;
use crate::serve::Service;
use crate::tactile_plan::{empty_plan, finite_points, ms};

/// The library's configuration for a mission's `[explore.planner]`: the crate's defaults,
/// overridden by the mission's keys.
pub fn explore_config(p: &ExplorePlanner, force_contact_n: f64) -> ExploreConfig {
    let mut c = ExploreConfig::default();
    c.roi.min_area_m2 = p.min_area_m2;
    c.roi.max_targets = (p.max_targets as usize).min(MAX_TACTILE_TARGETS);
    c.roi.min_separation_m = p.min_separation_m;
    c.classifier.threshold_m = p.classifier_threshold_m;
    // A touch is in contact where the controller says it is.
    c.tactile.contact_threshold_n = force_contact_n;
    c
}

/// The exploration planner's state: the world model once a surface arrived.
pub struct ExploreState {
    config: ExploreConfig,
    model: Option<Model>,
    surface: Vec<[f64; 3]>,
}

impl ExploreState {
    /// A planner with `config` and no surface yet.
    pub fn new(config: ExploreConfig) -> Self {
        Self {
            config,
            model: None,
            surface: Vec::new(),
        }
    }

    /// The world model, once a surface arrived.
    pub fn model(&self) -> Option<&Model> {
        self.model.as_ref()
    }

    /// A cloud: a surface (re)starts the model and answers the step's targets.
    pub fn cloud(&mut self, m: &PointCloudMsg) -> TactilePlan {
        if m.role != cloud_role::SURFACE {
            log::warn!("cloud {}: role {} is not a surface", m.seq, m.role);
            return empty_plan(m.seq, tactile_status::BAD_REQUEST);
        }
        let t = Instant::now();
        let points = finite_points(m);
        let step = match tactile::explore::plan_step(&points, &self.config) {
            Ok(s) => s,
            Err(e) => {
                log::warn!("cloud {}: {e}", m.seq);
                self.model = None;
                return empty_plan(m.seq, tactile_status::FAILED);
            }
        };
        let model = match Model::new(&points, Arc::clone(&step.grf), &self.config) {
            Ok(model) => model,
            Err(e) => {
                log::warn!("cloud {}: {e}", m.seq);
                self.model = None;
                return empty_plan(m.seq, tactile_status::FAILED);
            }
        };
        let mut out = empty_plan(m.seq, tactile_status::OK);
        for (slot, target) in out.targets.iter_mut().zip(&step.targets) {
            *slot = TactileTarget {
                point: target.point,
                approach: target.approach,
                variance: target.variance,
                area_m2: target.area_m2,
            };
        }
        out.targets_len = step.targets.len().min(MAX_TACTILE_TARGETS) as u32;
        out.done = u32::from(step.targets.is_empty());
        out.max_variance = step
            .targets
            .iter()
            .map(|t| t.variance)
            .fold(f64::NAN, f64::max);
        let s = step.times;
        out.times_ms[..5].copy_from_slice(&[
            s.grf_ms,
            s.triangulation_ms,
            s.roi_ms,
            model.build_ms,
            ms(t),
        ]);
        log::info!(
            "surface {}: {} points, {} triangles, {} candidates, {} targets in {:.0} ms",
            m.seq,
            points.len(),
            step.triangles,
            step.candidates,
            step.targets.len(),
            out.times_ms[4]
        );
        self.model = Some(model);
        self.surface = points;
        out
    }

    /// A touch's measurements: the implicit surface learns them.
    pub fn touch(&mut self, m: &TouchReportMsg) -> TactilePlan {
        let Some(model) = self.model.as_mut() else {
            return empty_plan(m.seq, tactile_status::NO_SURFACE);
        };
        let samples: Vec<TactileSample> = m
            .samples()
            .iter()
            // The message carries the surface's force on the tool; the library takes the
            // tip's force on the surface.
            .map(|s| TactileSample {
                tip: s.tip,
                force: s.force_n.map(|c| -c),
            })
            .collect();
        if samples
            .iter()
            .any(|s| !(s.tip.iter().chain(&s.force).all(|c| c.is_finite())))
        {
            return empty_plan(m.seq, tactile_status::BAD_REQUEST);
        }
        let t = Instant::now();
        match model.touch(&samples) {
            Ok(r) => {
                let mut out = empty_plan(m.seq, tactile_status::OK);
                out.times_ms[0] = ms(t);
                log::info!(
                    "touch {} (target {}): {} samples, {} tactile points, {:.1} ms",
                    m.seq,
                    m.target,
                    samples.len(),
                    r.points,
                    out.times_ms[0]
                );
                out
            }
            Err(e) => {
                log::warn!("touch {}: {e}", m.seq);
                empty_plan(m.seq, tactile_status::FAILED)
            }
        }
    }

    /// A region query: each region's label from the model.
    pub fn query(&self, m: &RegionQueryMsg) -> TactilePlan {
        let Some(model) = self.model.as_ref() else {
            return empty_plan(m.seq, tactile_status::NO_SURFACE);
        };
        let t = Instant::now();
        let mut out = empty_plan(m.seq, tactile_status::OK);
        for (slot, r) in out.labels.iter_mut().zip(m.regions()) {
            let finite = [r.x, r.y, r.radius_m].iter().all(|v| v.is_finite());
            if !finite || r.radius_m <= 0.0 {
                return empty_plan(m.seq, tactile_status::BAD_REQUEST);
            }
            *slot = match model.classify([r.x, r.y], r.radius_m) {
                Ok(c) => RegionLabelMsg {
                    label: match c.class {
                        TerrainClass::Hole => region_label::HOLE,
                        TerrainClass::Flat => region_label::FLAT,
                        TerrainClass::Object => region_label::OBJECT,
                    },
                    reserved: 0,
                    height_m: c.mean_height_m,
                    table_m: c.reference_m,
                },
                Err(e) => {
                    log::warn!("query {}: {e}", m.seq);
                    RegionLabelMsg {
                        label: region_label::UNKNOWN,
                        reserved: 0,
                        height_m: f64::NAN,
                        table_m: model.reference_m(),
                    }
                }
            };
        }
        out.labels_len = m.regions().len().min(MAX_QUERY_REGIONS) as u32;
        out.times_ms[0] = ms(t);
        out
    }

    /// [`Self::mesh`] with the margins of [`MESH_MARGIN_M`], written as PLY to `path`.
    pub fn write_mesh(&self, path: &std::path::Path, cell_m: f64) -> Result<(), String> {
        let mesh = self.mesh(cell_m, MESH_MARGIN_M.0, MESH_MARGIN_M.1)?;
        tactile::isosurface::write_mesh_ply(path, &mesh)
            .map_err(|e| format!("{}: {e}", path.display()))
    }

    /// The implicit surface's zero level set over the surface's bounding box, `below_m` under
    /// its lowest point to `above_m` over its highest, on a grid of `cell_m`.
    pub fn mesh(&self, cell_m: f64, below_m: f64, above_m: f64) -> Result<Mesh, String> {
        let model = self.model.as_ref().ok_or("no surface yet")?;
        let mut min = [f64::INFINITY; 3];
        let mut max = [f64::NEG_INFINITY; 3];
        for p in &self.surface {
            for k in 0..3 {
                min[k] = min[k].min(p[k]);
                max[k] = max[k].max(p[k]);
            }
        }
        min[2] -= below_m;
        max[2] += above_m;
        model
            .mesh(&Volume { min, max, cell_m })
            .map_err(|e| e.to_string())
    }
}

/// Where a planner process writes the iso-surface of each region query: `dir/iso_q<seq>.ply`.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshOutput {
    /// The folder.
    pub dir: std::path::PathBuf,
    /// The grid's cell, m.
    pub cell_m: f64,
}

/// Below the surface's lowest point and above its highest, the iso-surface's volume, m (our
/// choice: annex D's holes are up to 10 cm deep, its objects 12 cm high).
pub const MESH_MARGIN_M: (f64, f64) = (0.12, 0.05);

impl MeshOutput {
    /// The file of the query `seq`.
    pub fn path(&self, seq: u64) -> std::path::PathBuf {
        self.dir.join(format!("iso_q{seq}.ply"))
    }

    fn write(&self, state: &ExploreState, seq: u64) {
        let path = self.path(seq);
        if let Err(e) = state.write_mesh(&path, self.cell_m) {
            log::warn!("{}: iso-surface not written: {e}", path.display());
        }
    }
}

/// The exploration planner's service: its state and endpoints, served by [`crate::serve::serve`].
pub struct ExploreService {
    state: ExploreState,
    meshes: Option<MeshOutput>,
    clouds: Subscriber<Transport, PointCloudMsg, ()>,
    touches: Subscriber<Transport, TouchReportMsg, ()>,
    queries: Subscriber<Transport, RegionQueryMsg, ()>,
    plans: Publisher<Transport, TactilePlan, ()>,
    liveness: Liveness,
}

impl ExploreService {
    /// Opens `robot`'s exploration services in `namespace` for `state`; with `meshes`, each
    /// region query also writes the iso-surface there.
    pub fn open(
        node: &IpcNode,
        namespace: &str,
        robot: &str,
        state: ExploreState,
        meshes: Option<MeshOutput>,
    ) -> Result<Self, IpcError> {
        Ok(Self {
            state,
            meshes,
            clouds: catalogue::EXPLORE_CLOUD.subscriber(node, namespace, robot)?,
            touches: catalogue::EXPLORE_TOUCH.subscriber(node, namespace, robot)?,
            queries: catalogue::EXPLORE_QUERY.subscriber(node, namespace, robot)?,
            plans: catalogue::EXPLORE_PLAN.publisher(node, namespace, robot)?,
            liveness: Liveness::open(
                node,
                namespace,
                robot,
                &catalogue::EXPLORE_PING,
                &catalogue::EXPLORE_PONG,
            )?,
        })
    }

    fn send(&self, p: TactilePlan) {
        if let Err(e) = self.plans.send_copy(p) {
            log::warn!("plan for {} not sent: {e:?}", p.request_seq);
        }
    }
}

impl Service for ExploreService {
    fn poll(&mut self) -> bool {
        let mut busy = self.liveness.answer_pings(0);
        // A robot sends a surface, then touches, then queries, each after the answer to the
        // one before: taking them in this order keeps that order.
        while let Ok(Some(sample)) = self.clouds.receive() {
            busy = true;
            let p = self.state.cloud(&sample);
            self.send(p);
        }
        while let Ok(Some(sample)) = self.touches.receive() {
            busy = true;
            let p = self.state.touch(&sample);
            self.send(p);
        }
        while let Ok(Some(sample)) = self.queries.receive() {
            busy = true;
            let p = self.state.query(&sample);
            if let Some(out) = &self.meshes {
                out.write(&self.state, sample.seq);
            }
            self.send(p);
        }
        busy
    }
}
