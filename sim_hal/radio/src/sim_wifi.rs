//! The simulated WiFi adapters of one robot: `hal::wifi::WifiAdapters` over a [`RadioWorld`].
//!
//! The caller sets the robot's true pose each step ([`SimWifi::set_pose`]); `read_all` samples
//! every adapter at the configured rate at that pose: the world's received power through the
//! adapter's antenna, plus Gaussian measurement noise, rounded to whole dBm, floored at the
//! sensitivity. Every adapter reports the AP the link adapter is associated with (or, while it is
//! not, the strongest AP of the network it hears). A failed adapter reads
//! `Status::Failed(ErrorKind::Disconnected)`; an adapter that hears nothing reads
//! `Status::Failed(ErrorKind::Timeout)`. The noise stream draws the same numbers whatever fails,
//! so two runs that differ only in failures see the same channel.

use doa::AdapterGeometry;
use hal::clock::secs_to_nanos;
use hal::wifi::{
    AdapterPlacement, Bssid, LinkState, MAX_ADAPTERS, RssSample, WifiAdapters, WifiReadings,
};
use hal::{ErrorKind, Nanos, Reading};
use rand_chacha::ChaCha8Rng;

use crate::config::{ConfigError, SimWifiConfig, check};
use crate::link::LinkTracker;
use crate::rng::{gaussian, stream};
use crate::world::RadioWorld;

/// The simulated adapter set.
#[derive(Debug, Clone)]
pub struct SimWifi {
    world: RadioWorld,
    adapters: Vec<AdapterGeometry>,
    link_index: usize,
    network: u32,
    period_ns: Nanos,
    max_age_ns: Nanos,
    pose: [f64; 3],
    next_sample_ns: Option<Nanos>,
    last: Vec<Reading<RssSample>>,
    fail_from: Vec<Option<Nanos>>,
    link: LinkTracker,
    rng: ChaCha8Rng,
    heard: Vec<Option<f64>>,
    reported: Option<usize>,
    gain_errors_db: Vec<f64>,
}

/// Sub-seed stream of the per-adapter gain errors (of the adapters' seed): a stream of its own, so
/// that the noise draws are the same whatever the gain error.
pub const GAIN_ERROR_STREAM: u64 = 0x6761_696e_6572;

impl SimWifi {
    /// Adapters per `cfg` in `world`; the link adapter is the one placed at the centre.
    pub fn new(world: RadioWorld, cfg: &SimWifiConfig) -> Result<Self, ConfigError> {
        let n = cfg.adapters.len();
        check(
            (1..=MAX_ADAPTERS).contains(&n),
            "adapters",
            "must list 1 to 8 adapters",
        )?;
        check(
            cfg.sample_rate_hz.is_finite() && cfg.sample_rate_hz > 0.0,
            "sample_rate_hz",
            "must be > 0",
        )?;
        check(
            cfg.max_age_s.is_finite() && cfg.max_age_s > 0.0,
            "max_age_s",
            "must be > 0",
        )?;
        check(
            cfg.gain_error_db.is_finite()
                && (0.0..=settings::radio::MAX_GAIN_ERROR_DB).contains(&cfg.gain_error_db),
            "gain_error_db",
            "must be between 0 and 10 dB",
        )?;
        let l = &cfg.link;
        check(
            l.filter_alpha > 0.0 && l.filter_alpha <= 1.0,
            "link.filter_alpha",
            "must be in (0, 1]",
        )?;
        check(
            l.threshold_dbm > world.params().sensitivity_dbm,
            "link.threshold_dbm",
            "must exceed radio.sensitivity_dbm",
        )?;
        check(
            l.loss_time_s.is_finite() && l.loss_time_s >= 0.0,
            "link.loss_time_s",
            "must be >= 0",
        )?;
        check(
            l.regain_hysteresis_db.is_finite() && l.regain_hysteresis_db >= 0.0,
            "link.regain_hysteresis_db",
            "must be >= 0",
        )?;
        check(
            l.roam_margin_db.is_finite() && l.roam_margin_db >= 0.0,
            "link.roam_margin_db",
            "must be >= 0",
        )?;
        for (i, a) in cfg.adapters.iter().enumerate() {
            check(
                a.antenna.is_valid(),
                format!("adapters[{i}].antenna"),
                "is out of range",
            )?;
            check(
                a.x_m.is_finite() && a.y_m.is_finite() && a.boresight_rad.is_finite(),
                format!("adapters[{i}].x_m"),
                "must be finite",
            )?;
        }
        let link_index = cfg
            .adapters
            .iter()
            .position(|a| a.placement == AdapterPlacement::Centre);
        let Some(link_index) = link_index else {
            return Err(ConfigError {
                key: "adapters".into(),
                reason: "needs a centre (link) adapter".into(),
            });
        };
        let mut fail_from = vec![None; n];
        for (j, f) in cfg.failures.iter().enumerate() {
            check(
                f.adapter < n,
                format!("failures[{j}].adapter"),
                "is not an adapter index",
            )?;
            check(
                f.at_s.is_finite() && f.at_s >= 0.0,
                format!("failures[{j}].at_s"),
                "must be >= 0",
            )?;
            fail_from[f.adapter] = Some(secs_to_nanos(f.at_s));
        }
        let eligible = (0..world.ap_count())
            .map(|i| world.ap_network(i) == Some(cfg.network))
            .collect();
        let link = LinkTracker::new(&cfg.link, eligible, world.params().sensitivity_dbm);
        let blank = Reading::failed(
            RssSample {
                rss_dbm: f32::NAN,
                link: LinkState::Disconnected,
                bssid: Bssid([0; 6]),
            },
            ErrorKind::Timeout,
            0,
        );
        let mut gains = stream(cfg.seed, GAIN_ERROR_STREAM);
        let gain_errors_db = (0..n)
            .map(|_| {
                let e = cfg.gain_error_db * (2.0 * crate::rng::uniform(&mut gains) - 1.0);
                // No error is +0, not the -0 of a zero bound times a negative draw.
                if e == 0.0 { 0.0 } else { e }
            })
            .collect();
        Ok(Self {
            gain_errors_db,
            heard: vec![None; world.ap_count()],
            world,
            adapters: cfg.adapters.clone(),
            link_index,
            network: cfg.network,
            period_ns: secs_to_nanos(1.0 / cfg.sample_rate_hz).max(1),
            max_age_ns: secs_to_nanos(cfg.max_age_s),
            pose: [0.0; 3],
            next_sample_ns: None,
            last: vec![blank; n],
            fail_from,
            link,
            rng: stream(cfg.seed, 0x5157_4946),
            reported: None,
        })
    }

    /// Sets the robot's true pose (x, y in the world frame, m; yaw, rad) for samples from `now` on.
    pub fn set_pose(&mut self, x_m: f64, y_m: f64, yaw_rad: f64, _now: Nanos) {
        if x_m.is_finite() && y_m.is_finite() && yaw_rad.is_finite() {
            self.pose = [x_m, y_m, yaw_rad];
        }
    }

    /// Fails adapter `index` from `from` on (its readings become `Failed(Disconnected)`).
    pub fn fail_adapter(&mut self, index: usize, from: Nanos) {
        if let Some(f) = self.fail_from.get_mut(index) {
            *f = Some(from);
        }
    }

    /// Repairs adapter `index`.
    pub fn restore_adapter(&mut self, index: usize) {
        if let Some(f) = self.fail_from.get_mut(index) {
            *f = None;
        }
    }

    /// The world the adapters sit in (ground truth for metrics).
    pub fn world(&self) -> &RadioWorld {
        &self.world
    }

    /// The link adapter's state.
    pub fn link_state(&self) -> LinkState {
        self.link.state()
    }

    /// The AP the link is associated with.
    pub fn connected_ap(&self) -> Option<usize> {
        self.link.ap()
    }

    /// The AP the latest readings refer to (the associated one, or the strongest heard).
    pub fn reported_ap(&self) -> Option<usize> {
        self.reported
    }

    /// The link filter's RSS of AP `i`, dBm.
    pub fn link_filtered_dbm(&self, i: usize) -> Option<f64> {
        self.link.filtered_dbm(i)
    }

    /// Each adapter's true gain less the robot file's, dB (ground truth: for tests and reports,
    /// never for onboard code).
    pub fn gain_errors_db(&self) -> &[f64] {
        &self.gain_errors_db
    }

    /// Index of the link (centre) adapter.
    pub fn link_index(&self) -> usize {
        self.link_index
    }

    /// The network the robot joins.
    pub fn network(&self) -> u32 {
        self.network
    }

    /// World position of adapter `i` at the current pose, m.
    pub fn adapter_position(&self, i: usize) -> [f64; 2] {
        let a = &self.adapters[i.min(self.adapters.len() - 1)];
        let [x, y, yaw] = self.pose;
        let (s, c) = yaw.sin_cos();
        [x + c * a.x_m - s * a.y_m, y + s * a.x_m + c * a.y_m]
    }

    /// The noise-free mean RSS the link adapter would see with its centre at `p` at `now`: the
    /// best local mean of the APs of its network that are on, plus the antenna's gain toward
    /// that AP with the robot facing it (the link adapter is omni on the robots we model). The
    /// simulator's truth, for the layout benchmark's oracle only.
    pub fn link_mean_dbm(&self, p: [f64; 2], now: Nanos) -> Option<f64> {
        let a = self.adapters.get(self.link_index)?;
        (0..self.world.ap_count())
            .filter(|&i| self.world.ap_network(i) == Some(self.network))
            .filter_map(|i| {
                let mean = self.world.local_mean_dbm(i, p, now)?;
                Some(mean + a.antenna.gain_db(-a.boresight_rad))
            })
            .max_by(f64::total_cmp)
    }

    fn measure(&self, ap: usize, adapter: usize, now: Nanos, noise: f64) -> Option<f64> {
        let p = self.adapter_position(adapter);
        let a = &self.adapters[adapter];
        let bearing = self.world.bearing(ap, p, now)?;
        // The true antenna: the robot file's pattern plus this unit's (unknown) gain error.
        let gain = a.antenna.gain_db(bearing - self.pose[2] - a.boresight_rad)
            + self.gain_errors_db.get(adapter).copied().unwrap_or(0.0);
        let r = self.world.params();
        let mut v = self.world.received_dbm(ap, p, now, gain)? + r.measurement_noise_std_db * noise;
        if r.quantize_dbm {
            v = v.round();
        }
        (v >= r.sensitivity_dbm).then_some(v)
    }

    fn sample(&mut self, now: Nanos) {
        for i in 0..self.heard.len() {
            let noise = gaussian(&mut self.rng);
            self.heard[i] = self.measure(i, self.link_index, now, noise);
        }
        let before = (self.link.state(), self.link.ap());
        self.link.step(now, &self.heard);
        if (self.link.state(), self.link.ap()) != before {
            let name = self
                .link
                .ap()
                .and_then(|i| self.world.ap_name(i))
                .unwrap_or("-");
            log::info!(
                "sim wifi: link {:?} with {name} at {:.1} s",
                self.link.state(),
                hal::clock::nanos_to_secs(now)
            );
        }
        self.reported = self.link.ap().or_else(|| {
            let mut best: Option<(usize, f64)> = None;
            for (i, h) in self.heard.iter().enumerate() {
                if let (Some(v), Some(net)) = (*h, self.world.ap_network(i))
                    && net == self.network
                    && best.is_none_or(|(_, b)| v > b)
                {
                    best = Some((i, v));
                }
            }
            best.map(|(i, _)| i)
        });
        let state = self.link.state();
        for j in 0..self.adapters.len() {
            let noise = gaussian(&mut self.rng);
            let value = match self.reported {
                Some(ap) if j == self.link_index => self.heard[ap],
                Some(ap) => self.measure(ap, j, now, noise),
                None => None,
            };
            let failed = self.fail_from[j].is_some_and(|t| t <= now);
            let last = self.last[j].value;
            self.last[j] = match (failed, value, self.reported) {
                (true, _, _) => Reading::failed(last, ErrorKind::Disconnected, now),
                (false, Some(v), Some(ap)) => Reading::fresh(
                    RssSample {
                        rss_dbm: v as f32,
                        link: state,
                        bssid: self.world.ap_bssid(ap),
                    },
                    now,
                ),
                _ => Reading::failed(last, ErrorKind::Timeout, now),
            };
        }
    }
}

impl hal::Device for SimWifi {
    type Error = ErrorKind;

    /// Adapters only listen: nothing to make safe.
    fn safe_state(&mut self, _now: Nanos) -> Result<(), ErrorKind> {
        Ok(())
    }
}

impl WifiAdapters for SimWifi {
    fn adapter_count(&self) -> usize {
        self.adapters.len()
    }

    fn placement(&self, index: usize) -> AdapterPlacement {
        self.adapters
            .get(index)
            .map_or(AdapterPlacement::Centre, |a| a.placement)
    }

    fn read_all(&mut self, now: Nanos, out: &mut WifiReadings) {
        if self.next_sample_ns.is_none_or(|t| now >= t) {
            self.sample(now);
            let next = self.next_sample_ns.map_or(now, |t| t) + self.period_ns;
            // A caller that fell behind resumes the grid from now instead of sampling in a burst.
            self.next_sample_ns = Some(if next <= now {
                now + self.period_ns
            } else {
                next
            });
        }
        let n = self.adapters.len().min(MAX_ADAPTERS);
        out.count = n as u8;
        for j in 0..n {
            let mut r = self.last[j].aged(now, self.max_age_ns);
            if self.fail_from[j].is_some_and(|t| t <= now) {
                r = Reading::failed(r.value, ErrorKind::Disconnected, now);
            }
            out.adapters[j] = r;
        }
    }
}

/// Sub-seed stream of a mission's radio world (from the mission seed).
pub const WORLD_SEED_STREAM: u64 = 0x7261_6469_6f00;
/// Sub-seed stream of a mission's adapter noise (from the mission seed).
pub const WIFI_SEED_STREAM: u64 = 0x7261_6469_6f01;

impl SimWifi {
    /// The simulated adapters of `robot` in the radio world of `mission`, or `None` when the
    /// mission has no `[radio]` section. The world and the noise are seeded from the mission
    /// seed (sub-seeds [`WORLD_SEED_STREAM`], [`WIFI_SEED_STREAM`]); the adapters are the robot
    /// file's `[radio]` adapters (annex C's five when it has none).
    pub fn from_mission(
        mission: &settings::MissionConfig,
        robot: &settings::RobotConfig,
    ) -> Result<Option<Self>, ConfigError> {
        let Some(radio) = &mission.radio else {
            return Ok(None);
        };
        let world_cfg = crate::config::WorldConfig::from_mission(
            radio,
            crate::rng::sub_seed(mission.seed, WORLD_SEED_STREAM),
        );
        let world = RadioWorld::new(&world_cfg).map_err(|e| ConfigError {
            key: format!("radio.{}", e.key.replacen("radio.", "channel.", 1)),
            reason: e.reason,
        })?;
        let adapters = robot.radio_or_default().adapters;
        let wifi_cfg = SimWifiConfig::from_settings(
            &radio.wifi,
            &adapters,
            crate::rng::sub_seed(mission.seed, WIFI_SEED_STREAM),
        );
        Self::new(world, &wifi_cfg)
            .map(Some)
            .map_err(|e| ConfigError {
                key: if e.key.starts_with("adapters") {
                    format!("robot radio.{}", e.key)
                } else {
                    format!("radio.wifi.{}", e.key)
                },
                reason: e.reason,
            })
    }
}
