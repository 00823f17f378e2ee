//! The per-cycle DoA task: one `update` from readings and odometry to a [`DoaOutput`].

use hal::Nanos;
use hal::base::Odometry;
use hal::wifi::{MAX_ADAPTERS, WifiReadings};

use crate::config::{ConfigError, DoaConfig};
use crate::estimate::{Estimate, confidence};
use crate::finite_diff::FiniteDifference;
use crate::geometry::corner_index;
use crate::input::FrontEnd;
use crate::output::{DoaOutput, DoaStatus, EstimatorKind};
use crate::world_fit::WorldFit;
use hal::angle::wrap as wrap_pi;

/// The DoA task of the controller: filters every adapter and runs the selected estimator.
///
/// Built once at start-up ([`Doa::new`] checks the configuration); [`Doa::update`] then runs
/// every control cycle without allocating, blocking or panicking, whatever the inputs hold.
#[derive(Debug, Clone)]
pub struct Doa {
    kind: EstimatorKind,
    camera_yaw_rad: f64,
    min_gradient: f64,
    confidence_angle: f64,
    corners: [Option<usize>; 4],
    centre: Option<usize>,
    front: FrontEnd,
    fd: FiniteDifference,
    fit: WorldFit,
}

impl Doa {
    /// A task for `cfg`, or the key that is out of range.
    pub fn new(cfg: &DoaConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let mut corners = [None; 4];
        let mut centre = None;
        for (i, a) in cfg.adapters.iter().enumerate().take(MAX_ADAPTERS) {
            match corner_index(a.placement) {
                Some(c) => corners[c] = Some(i),
                None => centre = Some(i),
            }
        }
        Ok(Self {
            kind: cfg.estimator,
            camera_yaw_rad: cfg.camera_yaw_rad,
            min_gradient: cfg.min_gradient_db_per_m,
            confidence_angle: cfg.fit.confidence_angle_rad,
            corners,
            centre,
            front: FrontEnd::new(cfg),
            fd: FiniteDifference::new(cfg),
            fit: WorldFit::new(cfg),
        })
    }

    /// Which estimator runs.
    pub fn estimator(&self) -> EstimatorKind {
        self.kind
    }

    /// Sets the camera's yaw relative to the robot (it pans under free look control), rad.
    pub fn set_camera_yaw(&mut self, yaw_rad: f64) {
        if yaw_rad.is_finite() {
            self.camera_yaw_rad = yaw_rad;
        }
    }

    /// Forgets every sample and filter state.
    pub fn reset(&mut self) {
        self.front.reset();
        self.fit.reset();
    }

    /// One control cycle: ingest the new readings taken at `odom`'s pose and estimate the DoA.
    pub fn update(&mut self, now_ns: Nanos, odom: &Odometry, readings: &WifiReadings) -> DoaOutput {
        let pose_ok = odom.x_m.is_finite() && odom.y_m.is_finite() && odom.yaw_rad.is_finite();
        if !pose_ok || !odom.linear_mps.is_finite() {
            return self.output(now_ns, Err(DoaStatus::InvalidPose));
        }
        let new = self.front.ingest(odom.linear_mps, readings);
        if new.ap_changed {
            self.fit.reset();
        }
        self.fit.observe_pose(odom);
        if self.kind == EstimatorKind::WorldFit {
            self.fit.add(now_ns, odom, &new);
        }
        let result = if self.front.bssid().is_none() || self.front.newest_stamp().is_none() {
            Err(DoaStatus::NoInput)
        } else if !self.front.has_current_input(now_ns) {
            Err(DoaStatus::StaleInput)
        } else {
            match self.kind {
                EstimatorKind::FiniteDifference => self.fd.estimate(&self.front, now_ns),
                EstimatorKind::WorldFit => self.world_fit(now_ns, odom, new.any),
            }
        };
        self.output(now_ns, result)
    }

    fn world_fit(
        &mut self,
        now: Nanos,
        odom: &Odometry,
        new_data: bool,
    ) -> Result<Estimate, DoaStatus> {
        let warm = (0..MAX_ADAPTERS).any(|i| self.front.is_ready(i, now));
        if !warm {
            return Err(
                if (0..MAX_ADAPTERS).any(|i| self.front.is_current(i, now)) {
                    DoaStatus::WarmingUp
                } else {
                    DoaStatus::TooFewAdapters
                },
            );
        }
        self.fit.estimate(now, odom, new_data)
    }

    fn output(&self, now: Nanos, result: Result<Estimate, DoaStatus>) -> DoaOutput {
        let mut out = match result {
            Ok(e) => {
                let [gx, gy] = e.gradient_robot;
                let norm = libm::hypot(gx, gy);
                if !(norm.is_finite()) {
                    DoaOutput::invalid(DoaStatus::IllConditioned, self.kind)
                } else if norm < self.min_gradient {
                    DoaOutput::invalid(DoaStatus::FlatField, self.kind)
                } else {
                    let doa = libm::atan2(gy, gx); // annex C eq. 3
                    DoaOutput {
                        status: DoaStatus::Valid,
                        doa_robot_rad: doa,
                        doa_camera_rad: wrap_pi(doa - self.camera_yaw_rad),
                        gradient_db_per_m: [gx, gy],
                        confidence: confidence(e.angle_std_rad, self.confidence_angle),
                        adapters_used: e.adapters_used,
                        ..DoaOutput::invalid(DoaStatus::Valid, self.kind)
                    }
                }
            }
            Err(status) => DoaOutput::invalid(status, self.kind),
        };
        for (c, slot) in self.corners.iter().enumerate() {
            if let Some(i) = *slot {
                out.corner_rss_dbm[c] =
                    self.front.filtered(i, now).map_or(f32::NAN, |v| v.0 as f32);
            }
        }
        if let Some(i) = self.centre {
            out.centre_rss_dbm = self.front.filtered(i, now).map_or(f32::NAN, |v| v.0 as f32);
        }
        out.bssid = self.front.bssid().unwrap_or_default();
        out.stamp_ns = self.front.newest_stamp().unwrap_or(0);
        out
    }

    /// The world fit's calibrated gain offsets, dB, and the turns they come from.
    pub fn gain_offsets_db(&self) -> (&[f64; MAX_ADAPTERS], u16) {
        (self.fit.gain_offsets_db(), self.fit.calibration_turns())
    }

    /// The world fit's learned path-loss model, once it has one.
    pub fn path_loss(&self) -> Option<crate::path_loss::PathLoss> {
        self.fit.path_loss()
    }

    /// The front end (filters), for telemetry and the evaluation.
    pub fn front_end(&self) -> &FrontEnd {
        &self.front
    }
}
