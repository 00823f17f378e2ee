//! The radio planner process (annex B, §1.3.3): learns the radio map (WMG) from the controller's
//! WiFi samples and answers the controller's plan requests with RCAMP paths, replans as the
//! radio map changes, and repairs a lost link by driving to where the map predicts coverage.
//!
//! It speaks the same plan protocol as the A* planner ([`crate::astar_service`]): `PlanRequest`
//! in, `Plan` out, pings answered. Replans reach the controller as `plan_status::MAP_CHANGED`
//! notices, after which it asks again from where it is, so that a lock-step run stays exact.
//! Every radio sample is acknowledged with a `Pong { seq: 0, map_epoch: samples taken so far }`,
//! sent after any notice it caused: a lock-step runner waits for it before the next cycle.

use std::collections::BTreeMap;
use std::time::Instant;

use ipc::{MAX_WAYPOINTS, Plan, PlanRequest, Point2, RadioSample, plan_objective, plan_status};
use radio::Point;
use radio::rcamp::{Objective, PlanError, Rcamp, self_repair};
use radio::terrain::Terrain;
use radio::wmg::{ExtrapolatedMap, MaxOverFields, MaxOverLayers, Measurement, RssField, Wmg};

use config::NoRadioMap;

/// Readings per AP the path-loss model is fitted to at most (an even subsample beyond): the
/// fit is O(candidates × readings).
const MODEL_SAMPLES_MAX: usize = 600;

/// A repair target this close to the robot has been reached, m (about the path follower's
/// goal tolerance plus a robot).
const REPAIR_REACHED_M: f64 = 2.0;

/// How far the hierarchical objective's RSS_min is lowered per retry, dB, and how many times:
/// 3 dB steps down to 12 dB below RSS_min (ours: around the fading margin, and never below the
/// usual connection threshold by much).
const RSS_MIN_STEP_DB: f64 = 3.0;
const RSS_MIN_RELAXATIONS: u32 = 4;

mod config;
mod service;

pub use config::{Extrapolation, RadioPlannerConfig, RadioPlannerKind, terrain_for};
pub use service::RadioService;

/// What a plan was made for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlanPurpose {
    /// A survey (teleoperated-style) leg.
    Survey,
    /// A leg to a mission goal.
    Goal,
    /// A repair: to a place predicted connected, then on to the goal.
    Repair,
}

/// A plan handed out, for the mission report and pictures.
#[derive(Debug, Clone, PartialEq)]
pub struct IssuedPlan {
    /// The radio sample count when it was made.
    pub at_sample: u64,
    /// Why.
    pub purpose: PlanPurpose,
    /// The path.
    pub waypoints: Vec<Point>,
}

#[derive(Debug, Clone, Copy)]
struct Current {
    req: PlanRequest,
    purpose: PlanPurpose,
    at_sample: u64,
}

/// The radio planner's state between messages.
pub struct RadioPlanner {
    cfg: RadioPlannerConfig,
    rcamp: Rcamp,
    wmg: Wmg,
    samples: u64,
    connected: bool,
    link_bssid: Option<[u8; 8]>,
    last_bssid: Option<[u8; 8]>,
    lost_bssid: Option<[u8; 8]>,
    current: Option<Current>,
    plan_seq: u64,
    log: Vec<Measurement>,
    issued: Vec<IssuedPlan>,
    wmg_errors: u64,
    /// The extrapolated map of each layer, and the WMG version they were built at.
    maps: BTreeMap<String, ExtrapolatedMap>,
    maps_version: Option<u64>,
    /// Where the last repair went, and whether reaching it without a link ended repairing
    /// until the link is back (else a robot at a dead start is sent there again and again).
    repair_target: Option<Point>,
    repair_gave_up: bool,
    /// Where the link was down (1 m apart): a fallback repair target there is no target.
    dead_spots: Vec<Point>,
    /// The goal a repair has already regained the link for: a goal beyond coverage loses the
    /// link again on the way, and repairing each time would drive back and forth for ever
    /// (one repair per goal, then on to it).
    repaired_goal: Option<Point>,
}

impl RadioPlanner {
    /// A planner over `terrain`.
    pub fn new(cfg: RadioPlannerConfig, terrain: Terrain) -> Result<Self, String> {
        let wmg = Wmg::new(cfg.wmg).map_err(|e| e.to_string())?;
        Ok(Self {
            rcamp: Rcamp::new(terrain, cfg.rcamp),
            cfg,
            wmg,
            samples: 0,
            connected: false,
            link_bssid: None,
            last_bssid: None,
            lost_bssid: None,
            current: None,
            plan_seq: 0,
            log: Vec::new(),
            issued: Vec::new(),
            wmg_errors: 0,
            maps: BTreeMap::new(),
            maps_version: None,
            repair_target: None,
            repair_gave_up: false,
            dead_spots: Vec::new(),
            repaired_goal: None,
        })
    }

    /// Takes one radio sample in; returns a replan notice when the controller should ask again.
    pub fn on_sample(&mut self, s: &RadioSample) -> Option<Plan> {
        let was_connected = self.connected || self.samples == 0;
        // Counted here rather than taken from `s.seq`: a controller that restarts its tasks
        // (a new mission phase) numbers its samples from 1 again.
        self.samples += 1;
        let old_bssid = self.link_bssid;
        self.connected = s.connected();
        self.link_bssid = self.connected.then_some(s.link_bssid);
        if self.connected {
            self.last_bssid = self.link_bssid;
        }
        // The link adapter's RSS goes to the layer of the AP it refers to; a lost link teaches
        // the last AP's layer where its coverage ended (at the sensitivity floor).
        let reading = match (self.connected, s.link_rss_dbm()) {
            (true, Some(r)) => Some((f64::from(r), self.link_bssid)),
            (false, _) => self.last_bssid.map(|b| (self.cfg.floor_dbm, Some(b))),
            (true, None) => None,
        };
        if let Some((rss, bssid)) = reading
            && s.pose.x.is_finite()
            && s.pose.y.is_finite()
        {
            let m = Measurement {
                t_s: s.stamp_ns as f64 * 1e-9,
                position: [s.pose.x, s.pose.y],
                rss_dbm: rss,
                bssid: bssid.map(bssid_text),
            };
            if let Err(e) = self.wmg.ingest(&m) {
                self.wmg_errors += 1;
                if self.wmg_errors == 1 {
                    log::warn!("radio map refused a sample: {e}");
                }
            }
            self.log.push(m);
        }

        let here = [s.pose.x, s.pose.y];
        if !self.connected
            && here.iter().all(|v| v.is_finite())
            && self
                .dead_spots
                .iter()
                .all(|d| radio::geom::dist(*d, here) >= 1.0)
        {
            self.dead_spots.push(here);
        }

        let cur = self.current?;
        if self.cfg.kind != RadioPlannerKind::Rcamp || cur.purpose == PlanPurpose::Survey {
            return None;
        }
        let lost = was_connected && !self.connected;
        if lost {
            self.lost_bssid = self.last_bssid;
        }
        let regained = !was_connected && self.connected;
        if regained {
            self.repair_target = None;
            self.repair_gave_up = false;
            if cur.purpose == PlanPurpose::Repair {
                self.repaired_goal = Some([cur.req.goal.x, cur.req.goal.y]);
            }
        }
        let spent = self.repair_spent([cur.req.goal.x, cur.req.goal.y]);
        let roamed = old_bssid.is_some() && self.connected && old_bssid != self.link_bssid;
        let due = self.cfg.replan_every_samples > 0
            && self.samples.saturating_sub(cur.at_sample) >= self.cfg.replan_every_samples;
        let why = if lost && self.cfg.self_repair && !spent {
            "link lost: self-repair"
        } else if regained && cur.purpose == PlanPurpose::Repair {
            "link regained"
        } else if roamed {
            "roamed to another AP"
        } else if due && self.wmg_ready() {
            "radio map changed"
        } else {
            return None;
        };
        log::info!("sample {}: {why}; asking for a new request", self.samples);
        self.current = None;
        self.plan_seq += 1;
        Some(Plan {
            request_seq: cur.req.seq,
            plan_seq: self.plan_seq,
            map_epoch: self.samples,
            status: plan_status::MAP_CHANGED,
            ..Plan::default()
        })
    }

    /// A repair already regained the link on the way to `goal`.
    fn repair_spent(&self, goal: Point) -> bool {
        self.repaired_goal
            .is_some_and(|g| radio::geom::dist(g, goal) < 1e-6)
    }

    fn wmg_ready(&self) -> bool {
        self.cfg.oracle.is_some() || self.wmg.layers().any(|(_, l)| l.ready())
    }

    fn is_survey_goal(&self, goal: Point) -> bool {
        self.cfg
            .survey
            .iter()
            .any(|s| (s[0] - goal[0]).hypot(s[1] - goal[1]) < 1e-6)
    }

    /// Rebuilds the extrapolated maps when the WMG has changed since they were built.
    fn refresh_maps(&mut self) {
        let Some(x) = &self.cfg.extrapolation else {
            return;
        };
        let version = self.wmg.version();
        if self.maps_version == Some(version) {
            return;
        }
        let started = Instant::now();
        self.maps.clear();
        // Every reading of each AP fits its path-loss model, so an AP heard only briefly (its
        // layer not ready yet) is mapped too; the residual GRF takes the layer's training set.
        let mut logs: BTreeMap<&str, Vec<(Point, f64)>> = BTreeMap::new();
        for m in &self.log {
            if let Some(b) = m.bssid.as_deref() {
                logs.entry(b).or_default().push((m.position, m.rss_dbm));
            }
        }
        for (bssid, mut log) in logs {
            if log.len() > MODEL_SAMPLES_MAX {
                let step = log.len().div_ceil(MODEL_SAMPLES_MAX);
                log = log.into_iter().step_by(step).collect();
            }
            let layer = self.wmg.layer(bssid).filter(|l| l.ready());
            let thinned;
            let (points, values, start, prior_var): (Vec<Point>, Vec<f64>, _, _) = match layer {
                Some(l) => {
                    let g = l.grf();
                    (
                        g.points().to_vec(),
                        g.values().to_vec(),
                        g.hyper(),
                        g.hyper().signal_var(),
                    )
                }
                None => {
                    thinned = radio::wmg::thin(&log, self.cfg.wmg.sampling.min_spacing_m);
                    let h = self.cfg.wmg.initial_hyper;
                    (
                        thinned.iter().map(|s| s.0).collect(),
                        thinned.iter().map(|s| s.1).collect(),
                        h,
                        h.signal_var(),
                    )
                }
            };
            let built = ExtrapolatedMap::build(
                &log,
                &points,
                &values,
                self.cfg.floor_dbm,
                &x.footprints,
                x.bounds,
                &x.model,
                start,
                &self.cfg.wmg.optimiser,
                prior_var,
            );
            if let Some(m) = built {
                if let Some(b) = m.model.best() {
                    let a = m.model.mean_ap();
                    log::info!(
                        "radio map {bssid}: AP near ({:.1}, {:.1}) (best ({:.1}, {:.1}): P0 {:.0} dBm, eta {:.2}, {:.1} dB a wall), residual sigma_c {:.1} dB over {:.1} m",
                        a[0],
                        a[1],
                        b.ap[0],
                        b.ap[1],
                        b.p0_dbm,
                        b.eta,
                        b.wall_db,
                        m.residual_hyper.sigma_c_db,
                        m.residual_hyper.sigma_w_m
                    );
                }
                self.maps.insert(bssid.to_string(), m);
            }
        }
        self.maps_version = Some(version);
        log::debug!(
            "extrapolated maps rebuilt in {:.1} ms",
            started.elapsed().as_secs_f64() * 1e3
        );
    }

    /// The extrapolated maps by BSSID (empty unless the mission's `map_mean` is `path_loss`).
    pub fn extrapolated(&self) -> &BTreeMap<String, ExtrapolatedMap> {
        &self.maps
    }

    /// Answers a request.
    pub fn answer(&mut self, req: &PlanRequest) -> Plan {
        let started = Instant::now();
        self.refresh_maps();
        let start = [req.start.x, req.start.y];
        let goal = [req.goal.x, req.goal.y];
        let survey = self.is_survey_goal(goal);
        // Before the first sample the link state is unknown: no repair on a guess.
        let mut repair = !survey
            && self.cfg.self_repair
            && self.samples > 0
            && !self.connected
            && !self.repair_spent(goal);
        if repair
            && !self.repair_gave_up
            && let Some(t) = self.repair_target
            && radio::geom::dist(t, start) < REPAIR_REACHED_M
        {
            log::info!(
                "repair target ({:.1}, {:.1}) reached without a link: on to the goal",
                t[0],
                t[1]
            );
            self.repair_gave_up = true;
        }
        repair &= !self.repair_gave_up;
        let (purpose, result) = if survey {
            (
                PlanPurpose::Survey,
                self.rcamp
                    .shortest_path(start, goal)
                    .map(|p| (p.waypoints, (plan_objective::SURVEY, 0.0))),
            )
        } else if repair {
            match self.repair_path(start, goal) {
                Ok((w, target)) => {
                    self.repair_target = Some(target);
                    (
                        PlanPurpose::Repair,
                        Ok((w, (plan_objective::SELF_REPAIR, 0.0))),
                    )
                }
                // Nowhere to repair to: on to the goal, as the baseline would.
                Err(e) => {
                    log::info!("self-repair: {e}; on to the goal");
                    self.repair_gave_up = true;
                    (
                        PlanPurpose::Goal,
                        self.goal_path(start, goal).map(|(w, k)| (w, k.code())),
                    )
                }
            }
        } else {
            (
                PlanPurpose::Goal,
                self.goal_path(start, goal).map(|(w, k)| (w, k.code())),
            )
        };
        self.plan_seq += 1;
        let mut plan = Plan {
            request_seq: req.seq,
            plan_seq: self.plan_seq,
            map_epoch: self.samples,
            ..Plan::default()
        };
        match result {
            Ok((waypoints, (objective, rss_min_dbm))) => {
                plan.objective = objective;
                plan.rss_min_dbm = rss_min_dbm;
                let waypoints = fit_waypoints(&waypoints);
                for (slot, p) in plan.waypoints.iter_mut().zip(&waypoints) {
                    *slot = Point2 { x: p[0], y: p[1] };
                }
                plan.len = waypoints.len() as u32;
                plan.status = plan_status::OK;
                self.current = Some(Current {
                    req: *req,
                    purpose,
                    at_sample: self.samples,
                });
                self.issued.push(IssuedPlan {
                    at_sample: self.samples,
                    purpose,
                    waypoints,
                });
            }
            Err(e) => {
                log::warn!("request {}: {e}", req.seq);
                plan.status = match e {
                    PlanError::StartBlocked(_) => plan_status::START_BLOCKED,
                    PlanError::GoalBlocked(_) => plan_status::GOAL_BLOCKED,
                    _ => plan_status::NO_PATH,
                };
                self.current = None;
            }
        }
        log::info!(
            "request {} -> plan {} ({:?}, {} waypoints, status {}) in {:.1} ms",
            req.seq,
            plan.plan_seq,
            purpose,
            plan.len,
            plan.status,
            started.elapsed().as_secs_f64() * 1e3
        );
        log::debug!(
            "plan {}: {:?}",
            plan.plan_seq,
            plan.path()
                .iter()
                .map(|p| (p.x.round(), p.y.round()))
                .collect::<Vec<_>>()
        );
        plan
    }

    /// The field to plan on. Connected: the layer of the associated AP, when it is ready (the
    /// robot stays with its AP while it hears it; another AP's layer knows nothing of where this
    /// one reaches). Otherwise the best ready layer at each point, leaving out the AP whose link
    /// was lost last (it failed, or the robot left its coverage). The oracle plans on its field.
    fn with_field<R>(&self, f: impl FnOnce(&dyn RssField) -> R) -> R {
        if let Some(truth) = &self.cfg.oracle {
            return f(truth);
        }
        let version = self.wmg.version();
        if !self.maps.is_empty() {
            let link = self.link_bssid.map(bssid_text);
            if let Some(m) = link.as_deref().and_then(|b| self.maps.get(b)) {
                return f(&m.map);
            }
            let skip = self.lost_bssid.map(bssid_text);
            let fields: Vec<&dyn RssField> = self
                .maps
                .iter()
                .filter(|(b, _)| skip.as_deref() != Some(b.as_str()))
                .map(|(_, m)| &m.map as &dyn RssField)
                .collect();
            if !fields.is_empty() {
                return f(&MaxOverFields::new(fields, version));
            }
        }
        if let Some(layer) = self
            .link_bssid
            .map(bssid_text)
            .and_then(|b| self.wmg.layer(&b))
            .filter(|l| l.ready())
        {
            let layers = [layer];
            return f(&MaxOverLayers::new(&layers, version));
        }
        let skip = self.lost_bssid.map(bssid_text);
        let layers: Vec<_> = self
            .wmg
            .layers()
            .filter(|(b, l)| l.ready() && skip.as_deref() != Some(*b))
            .map(|(_, l)| l)
            .collect();
        if layers.is_empty() {
            f(&NoRadioMap)
        } else {
            f(&MaxOverLayers::new(&layers, version))
        }
    }

    /// The global plan to the goal, its first stretch replaced by the local planner's path
    /// through the window around the robot (annex B §III-C.3: the global planner keeps the
    /// route, the local one the next metres, both replanned as the maps change).
    fn goal_path(&self, start: Point, goal: Point) -> Result<(Vec<Point>, Kept), PlanError> {
        let (global, kept) = self.global_path(start, goal)?;
        if self.cfg.kind != RadioPlannerKind::Rcamp {
            return Ok((global, kept));
        }
        let path = self.with_field(|field| {
            let mean_only = MeanOnly(field);
            let field: &dyn RssField = if kept.mean_only { &mean_only } else { field };
            match self.rcamp.plan_local(start, &global, field, kept.objective) {
                Ok(local) => splice(&local.waypoints, &global),
                Err(e) => {
                    log::debug!("local plan: {e}; following the global plan");
                    global
                }
            }
        });
        Ok((path, kept))
    }

    /// The global plan and the objective it kept.
    fn global_path(&self, start: Point, goal: Point) -> Result<(Vec<Point>, Kept), PlanError> {
        let objective = match self.cfg.kind {
            RadioPlannerKind::ShortestPath => Objective::ShortestPath,
            RadioPlannerKind::Rcamp if !self.wmg_ready() => Objective::ShortestPath,
            RadioPlannerKind::Rcamp => self.cfg.objective,
        };
        self.with_field(|field| {
            let Objective::Hierarchical { rss_min_dbm } = objective else {
                return self
                    .rcamp
                    .plan(start, goal, field, objective)
                    .map(|p| (p.waypoints, Kept::full(objective)));
            };
            // No path keeps RSS_min all the way (the robot or the goal may sit where the map
            // predicts less): keep the best floor there is, RSS_min lowered in steps, before
            // settling for eq. 12's compromise.
            for k in 0..=RSS_MIN_RELAXATIONS {
                let floor = rss_min_dbm - RSS_MIN_STEP_DB * f64::from(k);
                let o = Objective::Hierarchical { rss_min_dbm: floor };
                match self.rcamp.plan(start, goal, field, o) {
                    Ok(p) => {
                        if k > 0 {
                            log::info!("path keeps a predicted {floor:.0} dBm (RSS_min lowered)");
                        }
                        return Ok((p.waypoints, Kept::full(o)));
                    }
                    Err(PlanError::GoalBelowRssMin { .. }) | Err(PlanError::NoPath { .. }) => {}
                    Err(e) => return Err(e),
                }
            }
            // Then on the predicted mean alone: a path the map expects to keep the link is
            // better than eq. 12, which prefers ground it knows nothing about to ground it
            // knows is weak.
            let mean_only = MeanOnly(field);
            for floor in [rss_min_dbm, rss_min_dbm - 2.0 * RSS_MIN_STEP_DB] {
                let o = Objective::Hierarchical { rss_min_dbm: floor };
                match self.rcamp.plan(start, goal, &mean_only, o) {
                    Ok(p) => {
                        log::info!("path keeps a predicted mean of {floor:.0} dBm");
                        return Ok((
                            p.waypoints,
                            Kept {
                                objective: o,
                                mean_only: true,
                            },
                        ));
                    }
                    Err(PlanError::GoalBelowRssMin { .. }) | Err(PlanError::NoPath { .. }) => {}
                    Err(e) => return Err(e),
                }
            }
            log::warn!("no path keeps even the lowered RSS_min: planning with eq. 12 alone");
            self.rcamp
                .plan(start, goal, field, Objective::Rcamp)
                .map(|p| (p.waypoints, Kept::full(Objective::Rcamp)))
        })
    }

    /// The repair path and its target.
    fn repair_path(&self, start: Point, goal: Point) -> Result<(Vec<Point>, Point), PlanError> {
        self.with_field(|field| {
            // The mission start stands for a working link only until the robot has been there
            // without one.
            let home = self.cfg.start;
            let home = self
                .dead_spots
                .iter()
                .all(|d| radio::geom::dist(*d, home) >= REPAIR_REACHED_M)
                .then_some(home);
            let r = self_repair(
                &self.rcamp,
                start,
                Some(goal),
                home,
                &[],
                field,
                &self.cfg.repair,
            )?;
            log::info!(
                "self-repair: to ({:.1}, {:.1}) ({:?}), then to the goal",
                r.target[0],
                r.target[1],
                r.kind
            );
            let mut path = r.to_target.waypoints;
            if let Some(Ok(on)) = r.to_goal {
                path.extend(on.waypoints.into_iter().skip(1));
            }
            Ok((path, r.target))
        })
    }

    /// Samples processed (the acknowledgement the runner waits for).
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Every reading given to the WMG, in order (the mission's RSS log).
    pub fn log(&self) -> &[Measurement] {
        &self.log
    }

    /// Every plan handed out.
    pub fn issued(&self) -> &[IssuedPlan] {
        &self.issued
    }

    /// The radio map.
    pub fn wmg(&self) -> &Wmg {
        &self.wmg
    }

    /// The traversability map.
    pub fn terrain(&self) -> &Terrain {
        self.rcamp.terrain()
    }
}

/// A field's mean with no uncertainty: the hierarchical constraint on the prediction alone.
struct MeanOnly<'a>(&'a dyn RssField);

impl RssField for MeanOnly<'_> {
    fn predict(&self, p: Point) -> radio::wmg::Prediction {
        radio::wmg::Prediction {
            var_db2: 0.0,
            ..self.0.predict(p)
        }
    }
    fn prior_var(&self) -> f64 {
        self.0.prior_var()
    }
    fn version(&self) -> u64 {
        self.0.version()
    }
}

/// A BSSID as the WMG names its layers ("02:00:00:00:00:01").
pub fn bssid_text(b: [u8; 8]) -> String {
    b[..6]
        .iter()
        .map(|x| format!("{x:02x}"))
        .collect::<Vec<_>>()
        .join(":")
}

/// The local path, then the global path from the waypoint the local one ends at.
fn splice(local: &[Point], global: &[Point]) -> Vec<Point> {
    let Some(&end) = local.last() else {
        return global.to_vec();
    };
    let Some(k) = (0..global.len()).min_by(|&a, &b| {
        let d = |i: usize| (global[i][0] - end[0]).hypot(global[i][1] - end[1]);
        d(a).total_cmp(&d(b))
    }) else {
        return local.to_vec();
    };
    let mut path = local.to_vec();
    path.extend(global[k..].iter().skip_while(|p| **p == end));
    path
}

/// Thins a path to at most [`MAX_WAYPOINTS`] points, keeping both ends.
fn fit_waypoints(path: &[Point]) -> Vec<Point> {
    if path.len() <= MAX_WAYPOINTS {
        return path.to_vec();
    }
    let n = MAX_WAYPOINTS - 1;
    let step = (path.len() - 1) as f64 / n as f64;
    (0..=n)
        .map(|i| path[((i as f64 * step).round() as usize).min(path.len() - 1)])
        .collect()
}

/// What a goal path was planned with: the objective, and whether the hierarchical floor was
/// kept by the predicted mean alone (no confidence margin).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Kept {
    objective: Objective,
    mean_only: bool,
}

impl Kept {
    fn full(objective: Objective) -> Self {
        Self {
            objective,
            mean_only: false,
        }
    }

    /// As the plan message carries it: code and RSS floor.
    fn code(self) -> (u32, f32) {
        match self.objective {
            Objective::ShortestPath => (plan_objective::SHORTEST_PATH, 0.0),
            Objective::Rcamp => (plan_objective::RCAMP, 0.0),
            Objective::Hierarchical { rss_min_dbm } if self.mean_only => {
                (plan_objective::HIERARCHICAL_MEAN, rss_min_dbm as f32)
            }
            Objective::Hierarchical { rss_min_dbm } => {
                (plan_objective::HIERARCHICAL, rss_min_dbm as f32)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The radio planner of scenario 1 (building in the middle, start west, goal east).
    fn scenario1_planner() -> RadioPlanner {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/missions/rcamp_scenario1.toml");
        let (mission, robot) = settings::load_mission(&path).expect("scenario 1 loads");
        let rc = mission.rcamp.as_ref().expect("rcamp section");
        let terrain = terrain_for(&mission, rc, robot.geometry.radius_m).expect("terrain");
        let cfg = RadioPlannerConfig::for_mission(&mission, RadioPlannerKind::Rcamp, -95.0)
            .expect("config");
        RadioPlanner::new(cfg, terrain).expect("planner")
    }

    const AP: [u8; 8] = [2, 0, 0, 0, 0, 1, 0, 0];

    fn sample(seq: u64, at: Point, rss: Option<f32>) -> RadioSample {
        let mut s = RadioSample {
            seq,
            stamp_ns: seq * 200_000_000,
            pose: ipc::Pose2 {
                x: at[0],
                y: at[1],
                yaw: 0.0,
            },
            count: 1,
            link_adapter: 0,
            link_state: if rss.is_some() {
                ipc::link_code::CONNECTED
            } else {
                ipc::link_code::DISCONNECTED
            },
            link_bssid: if rss.is_some() { AP } else { [0; 8] },
            ..RadioSample::default()
        };
        s.rss_dbm[0] = rss.unwrap_or(f32::NAN);
        s.status[0] = 0;
        s
    }

    fn request(seq: u64, from: Point, goal: Point) -> PlanRequest {
        PlanRequest {
            seq,
            stamp_ns: 0,
            start: ipc::Pose2 {
                x: from[0],
                y: from[1],
                yaw: 0.0,
            },
            goal: Point2 {
                x: goal[0],
                y: goal[1],
            },
            goal_tolerance_m: 0.5,
        }
    }

    /// Connected readings every 0.5 m from (4, 13) north to (4, 25): the layer becomes ready.
    fn drive_north(p: &mut RadioPlanner, rss: f32) -> u64 {
        let mut seq = 0;
        for k in 0..25 {
            seq += 1;
            p.on_sample(&sample(seq, [4.0, 13.0 + 0.5 * f64::from(k)], Some(rss)));
        }
        seq
    }

    #[test]
    fn a_goal_beyond_coverage_gets_one_repair_then_the_robot_goes_on() {
        let mut p = scenario1_planner();
        let goal = [36.0, 13.0];
        let mut seq = drive_north(&mut p, -60.0);
        let plan = p.answer(&request(1, [4.0, 25.0], goal));
        assert_eq!(plan.status, plan_status::OK);
        // The link drops: a repair is asked for and planned.
        seq += 1;
        let notice = p.on_sample(&sample(seq, [10.0, 25.0], None));
        assert_eq!(notice.map(|n| n.status), Some(plan_status::MAP_CHANGED));
        let repair = p.answer(&request(2, [10.0, 25.0], goal));
        assert_eq!(repair.objective, plan_objective::SELF_REPAIR);
        // It comes back on the repair leg; the goal leg follows.
        seq += 1;
        assert!(
            p.on_sample(&sample(seq, [8.0, 25.0], Some(-70.0)))
                .is_some()
        );
        let on = p.answer(&request(3, [8.0, 25.0], goal));
        assert_ne!(on.objective, plan_objective::SELF_REPAIR);
        // Lost again on the way: no second repair for this goal.
        seq += 1;
        let _ = p.on_sample(&sample(seq, [20.0, 25.0], None));
        let again = p.answer(&request(4, [20.0, 25.0], goal));
        assert_eq!(again.status, plan_status::OK);
        assert_ne!(again.objective, plan_objective::SELF_REPAIR);
        // A new goal may be repaired for again.
        let other = p.answer(&request(5, [20.0, 25.0], [36.0, 20.0]));
        assert_eq!(other.objective, plan_objective::SELF_REPAIR);
    }

    #[test]
    fn the_map_extrapolates_only_for_rcamp_with_the_path_loss_mean() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/missions/rcamp_scenario1.toml");
        let (mut mission, _) = settings::load_mission(&path).expect("scenario 1 loads");
        let cfg = |m: &settings::MissionConfig, k| {
            RadioPlannerConfig::for_mission(m, k, -95.0).expect("config")
        };
        let x = cfg(&mission, RadioPlannerKind::Rcamp)
            .extrapolation
            .expect("path loss is the default");
        // The robot's map: the one building, as the mission's world has it.
        assert_eq!(x.footprints.len(), 1);
        assert_eq!(x.footprints[0].min, [14.0, 8.0]);
        assert_eq!(x.footprints[0].max, [26.0, 20.0]);
        assert!(
            cfg(&mission, RadioPlannerKind::ShortestPath)
                .extrapolation
                .is_none()
        );
        if let Some(rc) = mission.rcamp.as_mut() {
            rc.map_mean = settings::rcamp::MapMean::Constant;
        }
        assert!(
            cfg(&mission, RadioPlannerKind::Rcamp)
                .extrapolation
                .is_none()
        );
    }

    #[test]
    fn with_no_place_to_repair_to_the_robot_goes_on_to_the_goal() {
        // The plain map (eq. 6's constant mean): the extrapolating one would place a hoped-for
        // AP somewhere and send the robot looking.
        let mut p = scenario1_planner();
        p.cfg.extrapolation = None;
        // A weak link everywhere it went, then none at the start itself: no predicted coverage,
        // and the start is no longer a known-good place.
        let mut seq = drive_north(&mut p, -84.0);
        for k in 0..24 {
            seq += 1;
            let y = 25.0 - 0.5 * f64::from(k);
            p.on_sample(&sample(seq, [4.0, y], Some(-84.0)));
        }
        seq += 1;
        p.on_sample(&sample(seq, [4.0, 13.0], None));
        let plan = p.answer(&request(1, [4.0, 13.0], [36.0, 13.0]));
        assert_eq!(plan.status, plan_status::OK, "{plan:?}");
        assert_ne!(plan.objective, plan_objective::SELF_REPAIR);
    }

    #[test]
    fn the_local_path_replaces_the_global_one_up_to_where_it_ends() {
        let global = [[0.0, 0.0], [5.0, 0.0], [10.0, 0.0], [15.0, 0.0]];
        let local = [[0.0, 0.0], [2.0, 1.0], [5.0, 0.0]];
        assert_eq!(
            splice(&local, &global),
            vec![[0.0, 0.0], [2.0, 1.0], [5.0, 0.0], [10.0, 0.0], [15.0, 0.0]]
        );
        assert_eq!(splice(&[], &global), global.to_vec());
    }

    #[test]
    fn long_paths_are_thinned_keeping_both_ends() {
        let path: Vec<Point> = (0..2000).map(|i| [f64::from(i), 0.0]).collect();
        let thin = fit_waypoints(&path);
        assert_eq!(thin.len(), MAX_WAYPOINTS);
        assert_eq!(thin.first(), path.first());
        assert_eq!(thin.last(), path.last());
    }

    #[test]
    fn bssids_are_named_as_the_radio_map_names_its_layers() {
        assert_eq!(bssid_text([2, 0, 0, 0, 0, 0x1a, 0, 0]), "02:00:00:00:00:1a");
    }
}
