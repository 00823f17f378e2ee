//! The β-field planner (annex E §III-D): the surface cloud builds the world model (a Gaussian
//! random field over the surface, "GPR world") and an empty β-field; each push's measurements
//! and the cloud observed during it give one β (the dent's GPR-touch against the world model's
//! shape, by shape matching: `deform::estimate_beta`), which the β-field learns; the answer is
//! the next push (a random point among those whose β-field variance exceeds T_h) or done.
//!
//! [`DeformState`] is the planner's logic on the messages of `ipc::tactile_messages`, the same
//! in the mission's process and in the planner process ([`DeformService`]).
//!
//! Stage times of the answers ([`TactilePlan::times_ms`]):
//! - a surface: `[0]` the world model, `[4]` the β-field's variance and the first target,
//!   `[5]` all;
//! - a push: `[0]` GPR-touch, `[1]` the arm's removal and the ROI crop, `[2]` the shapes on
//!   the grid, `[3]` β (eq. 13), `[4]` the β-field and the next target, `[5]` all.

use std::time::Instant;

use deform::{BetaConfig, HeightGrid, Mode, Push, estimate_beta};
use gp::{ExactGp, SeKernel};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use ipc::catalogue;
use ipc::node::IpcError;
use ipc::{
    IpcNode, PointCloudMsg, TactilePlan, TactileTarget, TouchReportMsg, Transport, cloud_role,
    tactile_status, touch_end,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use settings::tactile::DeformPlanner;
use tactile::{GrfConfig, TerrainGrf};

use crate::endpoints::Liveness;
use crate::serve::Service;
use crate::tactile_plan::{empty_plan, finite_points, ms};

/// The arm's removal from a cloud (annex E: a convex hull from the arm's own kinematics): the
/// robot's model of its stick and hand as two cylinders along the approach from the tip, each
/// with 1.5 cm of margin. Our numbers: the 10 cm stick (6 mm across), then the Jaco2's hand,
/// taken as 5 cm in radius and 15 cm long.
const STICK: (f64, f64) = (0.10, 0.006 + 0.015);
/// See [`STICK`]: the hand's length and radius, m.
const HAND: (f64, f64) = (0.15 + 0.015, 0.05 + 0.015);
/// The Optoforce's sphere at the stick's tip, m (its 8 mm): the virtual tactile points lie on
/// its lower cap.
const TIP_RADIUS_M: f64 = 0.004;
/// The β-field's grid and the next push stay this far inside the surface's edge, m (our
/// choice: a push on the edge tells nothing about the surface and the world model is weak
/// there).
const EDGE_MARGIN_M: f64 = 0.03;

/// No push is planned this close to one the arm could not make, m (our choice: the arm's
/// reach ends within centimetres of an unreachable target).
const EXCLUDED_RADIUS_M: f64 = 0.05;

/// What a push found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PushResult {
    /// Where, m.
    pub xy: [f64; 2],
    /// The dent's depth at the contact, m.
    pub depth_m: f64,
    /// β.
    pub beta: f64,
    /// E(β), m.
    pub error_m: f64,
}

struct Surface {
    world: TerrainGrf,
    /// xy bounds of the β-field's grid, inside the edge margin.
    lo: [f64; 2],
    hi: [f64; 2],
}

/// The β-field grid's bounds for a surface cloud: its points' xy bounds, [`EDGE_MARGIN_M`]
/// inside; `None` when that leaves nothing.
pub fn grid_bounds(points: &[[f64; 3]]) -> Option<[[f64; 2]; 2]> {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in points.iter().filter(|p| p.iter().all(|c| c.is_finite())) {
        for d in 0..2 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    let lo = [lo[0] + EDGE_MARGIN_M, lo[1] + EDGE_MARGIN_M];
    let hi = [hi[0] - EDGE_MARGIN_M, hi[1] - EDGE_MARGIN_M];
    (hi[0] > lo[0] && hi[1] > lo[1]).then_some([lo, hi])
}

/// The β-field of `pushes` (eq. 3-5 over their xy, the mission's kernel, the pushes' mean β as
/// the prior mean) on a grid of `p.grid_m` over `bounds`: (grid, mean, variance), row-major in
/// x; with no push the mean is NaN and the variance the prior's.
pub fn beta_grid(
    p: &DeformPlanner,
    bounds: [[f64; 2]; 2],
    pushes: &[PushResult],
) -> Option<(HeightGrid, Vec<f64>, Vec<f64>)> {
    let [lo, hi] = bounds;
    let g = p.grid_m;
    let nx = ((hi[0] - lo[0]) / g).floor() as usize + 1;
    let ny = ((hi[1] - lo[1]) / g).floor() as usize + 1;
    let grid = HeightGrid::from_fn(lo, g, nx, ny, |_, _| 0.0).ok()?;
    let xy: Vec<[f64; 2]> = (0..grid.len())
        .map(|i| {
            let [x, y, _] = grid.node(i);
            [x, y]
        })
        .collect();
    let prior = p.beta_prior_sd.powi(2);
    let field = (!pushes.is_empty())
        .then(|| {
            let at: Vec<[f64; 2]> = pushes.iter().map(|q| q.xy).collect();
            let beta: Vec<f64> = pushes.iter().map(|q| q.beta).collect();
            let mean = beta.iter().sum::<f64>() / beta.len() as f64;
            let kernel = SeKernel {
                sigma_c: p.beta_prior_sd,
                length_m: p.beta_length_m,
                noise: p.beta_noise_sd,
            };
            ExactGp::new(&at, &beta, mean, kernel).ok()
        })
        .flatten();
    let (mean, var) = match field {
        Some(f) => f.predict_many(&xy).iter().map(|q| (q.mean, q.var)).unzip(),
        None => (vec![f64::NAN; xy.len()], vec![prior; xy.len()]),
    };
    Some((grid, mean, var))
}

/// The β-field planner's state.
pub struct DeformState {
    p: DeformPlanner,
    surface: Option<Surface>,
    pushes: Vec<PushResult>,
    pending: Option<TouchReportMsg>,
    /// Targets the arm could not push (out of reach): no push is planned near them again.
    excluded: Vec<[f64; 2]>,
    seed: u64,
    rng: ChaCha8Rng,
}

impl DeformState {
    /// A planner with the mission's parameters; `seed` with each surface's message number
    /// draws the pushes after the first (so a run's pushes are the same in the mission's
    /// process and in the planner process).
    pub fn new(p: DeformPlanner, seed: u64) -> Self {
        Self {
            p,
            surface: None,
            pushes: Vec::new(),
            pending: None,
            excluded: Vec::new(),
            seed,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// The pushes so far.
    pub fn pushes(&self) -> &[PushResult] {
        &self.pushes
    }

    /// A cloud: the surface (re)starts the planner; a deformed one completes the pending push.
    pub fn cloud(&mut self, m: &PointCloudMsg) -> TactilePlan {
        match m.role {
            cloud_role::SURFACE => self.surface_cloud(m),
            cloud_role::DEFORMED => self.deformed_cloud(m),
            r => {
                log::warn!("cloud {}: unknown role {r}", m.seq);
                empty_plan(m.seq, tactile_status::BAD_REQUEST)
            }
        }
    }

    /// A push's measurements: a held push is kept until the cloud observed during it arrives
    /// (`None`); a push that could not be made is answered at once with another target, away
    /// from it.
    pub fn touch(&mut self, m: &TouchReportMsg) -> Option<TactilePlan> {
        if m.end == touch_end::HELD {
            self.pending = Some(*m);
            return None;
        }
        self.excluded.push([m.target_point[0], m.target_point[1]]);
        let mut out = empty_plan(m.seq, tactile_status::OK);
        self.next_target(&mut out);
        Some(out)
    }

    fn surface_cloud(&mut self, m: &PointCloudMsg) -> TactilePlan {
        let t = Instant::now();
        self.pushes.clear();
        self.pending = None;
        self.excluded.clear();
        self.rng = ChaCha8Rng::seed_from_u64(self.seed ^ m.seq.rotate_left(32));
        let points = finite_points(m);
        let world = match TerrainGrf::fit(&points, &GrfConfig::default()) {
            Ok(w) => w,
            Err(e) => {
                log::warn!("surface {}: {e}", m.seq);
                self.surface = None;
                return empty_plan(m.seq, tactile_status::FAILED);
            }
        };
        let Some([[x0, y0], [x1, y1]]) = grid_bounds(&points) else {
            self.surface = None;
            return empty_plan(m.seq, tactile_status::FAILED);
        };
        self.surface = Some(Surface {
            world,
            lo: [x0, y0],
            hi: [x1, y1],
        });
        let world_ms = ms(t);
        let t4 = Instant::now();
        let centre = [(x0 + x1) / 2.0, (y0 + y1) / 2.0];
        let first = [
            (centre[0] + self.p.first_push_m[0]).clamp(x0, x1),
            (centre[1] + self.p.first_push_m[1]).clamp(y0, y1),
        ];
        let mut out = empty_plan(m.seq, tactile_status::OK);
        out.targets[0] = self.target_at(first, self.p.beta_prior_sd.powi(2));
        out.targets_len = 1;
        out.max_variance = self.p.beta_prior_sd.powi(2);
        out.times_ms[0] = world_ms;
        out.times_ms[4] = ms(t4);
        out.times_ms[5] = ms(t);
        out
    }

    fn target_at(&self, xy: [f64; 2], variance: f64) -> TactileTarget {
        let Some(s) = &self.surface else {
            return TactileTarget::default();
        };
        // The approach is against the world model's normal (finite differences of its mean).
        let h = self.p.grid_m;
        let z = |x: f64, y: f64| s.world.mean_var(x, y).mean;
        let gx = (z(xy[0] + h, xy[1]) - z(xy[0] - h, xy[1])) / (2.0 * h);
        let gy = (z(xy[0], xy[1] + h) - z(xy[0], xy[1] - h)) / (2.0 * h);
        let n = (gx * gx + gy * gy + 1.0).sqrt();
        TactileTarget {
            point: [xy[0], xy[1], z(xy[0], xy[1])],
            approach: [gx / n, gy / n, -1.0 / n],
            variance,
            area_m2: 0.0,
        }
    }

    /// The β-field's mean and variance on its grid: (grid, mean, variance), row-major in x.
    pub fn beta_grid(&self) -> Option<(HeightGrid, Vec<f64>, Vec<f64>)> {
        let s = self.surface.as_ref()?;
        beta_grid(&self.p, [s.lo, s.hi], &self.pushes)
    }

    fn deformed_cloud(&mut self, m: &PointCloudMsg) -> TactilePlan {
        let t = Instant::now();
        let Some(report) = self.pending.take() else {
            log::warn!("deformed cloud {} without a push before it", m.seq);
            return empty_plan(m.seq, tactile_status::BAD_REQUEST);
        };
        if self.surface.is_none() {
            return empty_plan(m.seq, tactile_status::NO_SURFACE);
        }
        let Some(last) = report.samples().last().copied() else {
            return empty_plan(m.seq, tactile_status::BAD_REQUEST);
        };
        let mut out = empty_plan(m.seq, tactile_status::OK);
        if report.end == touch_end::HELD {
            match self.estimate(m, &report, last.tip, &mut out.times_ms) {
                Ok(r) => {
                    out.beta = r.beta;
                    out.beta_error_m = r.error_m;
                    self.pushes.push(r);
                }
                Err(e) => {
                    log::warn!("push {}: {e}", report.seq);
                    out.status = tactile_status::FAILED;
                }
            }
        } else {
            log::warn!("push {} ended without a held contact", report.seq);
            out.status = tactile_status::FAILED;
        }
        let t4 = Instant::now();
        self.next_target(&mut out);
        out.times_ms[4] = ms(t4);
        out.times_ms[5] = ms(t);
        out
    }

    fn next_target(&mut self, out: &mut TactilePlan) {
        let Some((grid, _, var)) = self.beta_grid() else {
            out.done = 1;
            return;
        };
        let max = var.iter().copied().fold(0.0, f64::max);
        out.max_variance = max;
        if max <= self.p.variance_threshold
            || self.pushes.len() + self.excluded.len() >= self.p.max_pushes as usize
        {
            out.done = 1;
            return;
        }
        // Annex E: a point drawn at random "among the regions carrying higher uncertainty":
        // those above the threshold and within the top tenth of the variance's span above it
        // (our reading), away from pushes the arm could not make.
        let floor = max - 0.1 * (max - self.p.variance_threshold);
        let candidates: Vec<usize> = (0..var.len())
            .filter(|&i| var[i] >= floor && var[i] > self.p.variance_threshold)
            .filter(|&i| {
                let [x, y, _] = grid.node(i);
                self.excluded
                    .iter()
                    .all(|e| (e[0] - x).hypot(e[1] - y) > EXCLUDED_RADIUS_M)
            })
            .collect();
        if candidates.is_empty() {
            out.done = 1;
            return;
        }
        let i = candidates[self.rng.random_range(0..candidates.len())];
        let [x, y, _] = grid.node(i);
        out.targets[0] = self.target_at([x, y], var[i]);
        out.targets_len = 1;
    }

    fn estimate(
        &self,
        m: &PointCloudMsg,
        report: &TouchReportMsg,
        tip: [f64; 3],
        times: &mut [f64; ipc::PLAN_STAGES],
    ) -> Result<PushResult, String> {
        let Some(s) = &self.surface else {
            return Err("no surface".into());
        };
        let p = &self.p;
        let t1 = Instant::now();
        let a = report.approach;
        let an = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        if an.is_nan() || an <= 1e-9 {
            return Err("the push's approach is zero".into());
        }
        let a = a.map(|c| c / an);
        // The arm: points near the stick's axis behind the tip are removed; then the ROI.
        let points: Vec<[f64; 3]> = finite_points(m)
            .into_iter()
            .filter(|q| {
                let d = [q[0] - tip[0], q[1] - tip[1], q[2] - tip[2]];
                let along = -(d[0] * a[0] + d[1] * a[1] + d[2] * a[2]);
                let r2 = d.iter().map(|c| c * c).sum::<f64>() - along * along;
                let on_stick = along > -TIP_RADIUS_M && along < STICK.0 && r2 < STICK.1.powi(2);
                let on_hand = along >= STICK.0 && along < STICK.0 + HAND.0 && r2 < HAND.1.powi(2);
                !(on_stick || on_hand)
            })
            .filter(|q| {
                (q[0] - tip[0]).abs() <= p.roi_half_m && (q[1] - tip[1]).abs() <= p.roi_half_m
            })
            .collect();
        times[1] = ms(t1);
        let n_roi = points.len();
        // GPR-touch: the cropped dent and the virtual tactile points on the sensor's lower cap
        // (its lowest point and rings around it), where the arm hides the surface.
        let t0 = Instant::now();
        let bottom = [
            tip[0] + a[0] * TIP_RADIUS_M,
            tip[1] + a[1] * TIP_RADIUS_M,
            tip[2] + a[2] * TIP_RADIUS_M,
        ];
        let mut training = points;
        let n = p.tactile_points as usize;
        for k in 0..n {
            if k == 0 {
                training.push(bottom);
                continue;
            }
            // The others on a ring 35° up the sphere from its lowest point.
            let phi = std::f64::consts::TAU * (k - 1) as f64 / (n - 1).max(1) as f64;
            let (s35, c35) = 35f64.to_radians().sin_cos();
            let r = TIP_RADIUS_M * s35;
            training.push([
                tip[0] + r * phi.cos(),
                tip[1] + r * phi.sin(),
                tip[2] - TIP_RADIUS_M * c35,
            ]);
        }
        let touch = TerrainGrf::fit(&training, &GrfConfig::default()).map_err(|e| e.to_string())?;
        times[0] = ms(t0);
        // The shapes on one grid over the ROI: before (the world model) and after (GPR-touch).
        let t2 = Instant::now();
        let g = p.grid_m;
        let side = (2.0 * p.roi_half_m / g).round() as usize + 1;
        let origin = [tip[0] - p.roi_half_m, tip[1] - p.roi_half_m];
        let initial =
            HeightGrid::from_fn(origin, g, side, side, |x, y| s.world.mean_var(x, y).mean)
                .map_err(|e| e.to_string())?;
        let observed: Vec<[f64; 3]> = initial
            .points()
            .iter()
            .map(|q| [q[0], q[1], touch.mean_var(q[0], q[1]).mean])
            .collect();
        let rest_z = s.world.mean_var(tip[0], tip[1]).mean;
        let depth_m = rest_z - bottom[2];
        times[2] = ms(t2);
        let t3 = Instant::now();
        let mut cfg = BetaConfig {
            samples: p.beta_samples as usize,
            ..BetaConfig::default()
        };
        cfg.sim.cluster = p.cluster as usize;
        cfg.sim.mode = if p.quadratic {
            Mode::Quadratic
        } else {
            Mode::Linear
        };
        let est = estimate_beta(
            &initial,
            Push {
                xy: [tip[0], tip[1]],
                depth_m,
            },
            &observed,
            &cfg,
        )
        .map_err(|e| e.to_string())?;
        times[3] = ms(t3);
        log::debug!(
            "push {}: observed {} points in the ROI, E(β) {:?}",
            report.seq,
            n_roi,
            est.curve
                .iter()
                .map(|(b, e)| (*b, (e * 1e4).round() / 10.0))
                .collect::<Vec<_>>()
        );
        log::info!(
            "push {} at ({:.3}, {:.3}): dent {:.1} mm, β {:.2} (E {:.2} mm)",
            report.seq,
            tip[0],
            tip[1],
            depth_m * 1e3,
            est.beta,
            est.error_m * 1e3
        );
        Ok(PushResult {
            xy: [tip[0], tip[1]],
            depth_m,
            beta: est.beta,
            error_m: est.error_m,
        })
    }
}

/// The β-field planner's service: its state and endpoints, served by [`crate::serve::serve`].
pub struct DeformService {
    state: DeformState,
    clouds: Subscriber<Transport, PointCloudMsg, ()>,
    touches: Subscriber<Transport, TouchReportMsg, ()>,
    plans: Publisher<Transport, TactilePlan, ()>,
    liveness: Liveness,
}

impl DeformService {
    /// Opens `robot`'s β-field services in `namespace` for `state`.
    pub fn open(
        node: &IpcNode,
        namespace: &str,
        robot: &str,
        state: DeformState,
    ) -> Result<Self, IpcError> {
        Ok(Self {
            state,
            clouds: catalogue::DEFORM_CLOUD.subscriber(node, namespace, robot)?,
            touches: catalogue::DEFORM_TOUCH.subscriber(node, namespace, robot)?,
            plans: catalogue::DEFORM_PLAN.publisher(node, namespace, robot)?,
            liveness: Liveness::open(
                node,
                namespace,
                robot,
                &catalogue::DEFORM_PING,
                &catalogue::DEFORM_PONG,
            )?,
        })
    }
}

impl DeformService {
    fn send(&self, p: TactilePlan) {
        if let Err(e) = self.plans.send_copy(p) {
            log::warn!("plan for {} not sent: {e:?}", p.request_seq);
        }
    }

    /// Takes every push report in, answering those that need no cloud; true if any came.
    fn take_touches(&mut self) -> bool {
        let mut any = false;
        while let Ok(Some(touch)) = self.touches.receive() {
            any = true;
            if let Some(p) = self.state.touch(&touch) {
                self.send(p);
            }
        }
        any
    }
}

impl Service for DeformService {
    fn poll(&mut self) -> bool {
        let mut busy = self.liveness.answer_pings(0);
        // A push's measurements come before the cloud observed during it.
        busy |= self.take_touches();
        while let Ok(Some(sample)) = self.clouds.receive() {
            busy = true;
            // A push sent before this cloud is delivered by now (iceoryx2 delivers on send).
            self.take_touches();
            let p = self.state.cloud(&sample);
            self.send(p);
        }
        busy
    }
}
