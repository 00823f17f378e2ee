//! Radio configuration: the simulated radio world and adapters of a mission (`[radio]` of the
//! mission file), and the robot's WiFi adapters and DoA task (`[radio]` of the robot file).
//!
//! The channel, AP, wall, link and adapter-failure types are the `sim_radio` backend's own
//! configuration (it re-exports them); they live here so that the settings do not depend on
//! simulator crates. A mission's radio world has no seed of its own: the simulator derives one
//! from the mission seed.

use hal::antenna::{AdapterGeometry, ugv_default_adapters};
use hal::wifi::{AdapterPlacement, MAX_ADAPTERS};
use serde::{Deserialize, Serialize};

use crate::{Check, Validator, finite, non_negative, positive, within};

/// Speed of light, m/s.
pub const SPEED_OF_LIGHT_MPS: f64 = 299_792_458.0;

/// Channel parameters shared by every AP (annex B eq. 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RadioParams {
    /// Carrier frequency, Hz (2.4 GHz: lambda = 0.125 m).
    pub frequency_hz: f64,
    /// Reference distance d0 of the log-distance model, m (1 m, annex B §III-A).
    pub reference_distance_m: f64,
    /// Path-loss exponent eta (3, annex B §IV).
    pub path_loss_exponent: f64,
    /// Shadowing standard deviation sigma, dB (2, annex B §IV).
    pub shadowing_std_db: f64,
    /// Shadowing decorrelation distance d_c, m: the correlation is `exp(-d^2 / d_c^2)`, `e^-1` at d_c.
    pub shadowing_decorrelation_m: f64,
    /// Random Fourier features per shadowing field (our choice: 256 keep the kernel within a few percent).
    pub shadowing_features: usize,
    /// Nakagami m in line of sight (3).
    pub nakagami_m_los: f64,
    /// Nakagami m out of line of sight (1: Rayleigh).
    pub nakagami_m_nlos: f64,
    /// Whether multipath fading is simulated at all (off only for tests of the other terms).
    pub fading_enabled: bool,
    /// Plane waves per Gaussian fading component (our choice: 32 make it Gaussian to the eye).
    pub fading_sinusoids: usize,
    /// Temporal measurement noise of one RSSI reading, dB. Our choice: 1 dB, the jitter of
    /// successive RSSI readings of a still adapter.
    pub measurement_noise_std_db: f64,
    /// Whether readings are rounded to whole dBm, as drivers report them.
    pub quantize_dbm: bool,
    /// Weakest RSS an adapter reports, dBm. Our choice: -95 dBm, 802.11b/g at 1 Mbit/s.
    pub sensitivity_dbm: f64,
    /// The model's distance is clamped to at least this, m (our choice: 0.5 m, keeps eq. 1 finite).
    pub min_distance_m: f64,
}

impl Default for RadioParams {
    fn default() -> Self {
        Self {
            frequency_hz: 2.4e9,
            reference_distance_m: 1.0,
            path_loss_exponent: 3.0,
            shadowing_std_db: 2.0,
            shadowing_decorrelation_m: 3.0,
            shadowing_features: 256,
            nakagami_m_los: 3.0,
            nakagami_m_nlos: 1.0,
            fading_enabled: true,
            fading_sinusoids: 32,
            measurement_noise_std_db: 1.0,
            quantize_dbm: true,
            sensitivity_dbm: -95.0,
            min_distance_m: 0.5,
        }
    }
}

impl RadioParams {
    /// The carrier wavelength, m.
    pub fn wavelength_m(&self) -> f64 {
        SPEED_OF_LIGHT_MPS / self.frequency_hz
    }
}

/// A scripted change of an access point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ApEvent {
    /// The AP stops transmitting at `at_s`.
    SwitchOff {
        /// Mission time, s.
        at_s: f64,
    },
    /// The AP transmits again from `at_s`.
    SwitchOn {
        /// Mission time, s.
        at_s: f64,
    },
    /// The AP is carried to a new place at `at_s` (a new shadowing and fading realisation).
    MoveTo {
        /// Mission time, s.
        at_s: f64,
        /// New position, world frame, m.
        x_m: f64,
        /// New position, world frame, m.
        y_m: f64,
    },
}

impl ApEvent {
    /// When the event happens, s.
    pub fn at_s(&self) -> f64 {
        match *self {
            Self::SwitchOff { at_s } | Self::SwitchOn { at_s } | Self::MoveTo { at_s, .. } => at_s,
        }
    }
}

/// One access point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ApConfig {
    /// A name for logs.
    pub name: String,
    /// BSSID as six colon-separated hex bytes ("02:00:00:00:00:01").
    #[serde(with = "bssid_serde")]
    pub bssid: [u8; 6],
    /// Network (SSID) id: the robot roams among the APs of its network.
    #[serde(default)]
    pub network: u32,
    /// Position, world frame, m.
    pub x_m: f64,
    /// Position, world frame, m.
    pub y_m: f64,
    /// RSS at the reference distance for a 0 dBi receiver, dBm. Our choice of default: -40 dBm,
    /// 20 dBm transmitted less the 40 dB free-space loss of 1 m at 2.4 GHz.
    #[serde(default = "default_rss_d0")]
    pub rss_d0_dbm: f64,
    /// Scripted switch-offs, switch-ons and moves.
    #[serde(default)]
    pub events: Vec<ApEvent>,
}

fn default_rss_d0() -> f64 {
    -40.0
}

/// One wall segment, world frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallConfig {
    /// First end, m.
    pub x0_m: f64,
    /// First end, m.
    pub y0_m: f64,
    /// Second end, m.
    pub x1_m: f64,
    /// Second end, m.
    pub y1_m: f64,
    /// Loss of a ray through it, dB. Our choice of default: 6 dB, an interior brick wall at 2.4 GHz.
    #[serde(default = "default_wall_db")]
    pub attenuation_db: f64,
}

fn default_wall_db() -> f64 {
    6.0
}

/// The radio world: channel parameters, APs and walls, and the seed of every field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct WorldConfig {
    /// Seed of the shadowing and fading fields.
    pub seed: u64,
    /// Channel parameters.
    pub radio: RadioParams,
    /// Access points.
    pub aps: Vec<ApConfig>,
    /// Walls.
    pub walls: Vec<WallConfig>,
}

/// Link-state rules of the link (centre) adapter.
///
/// The filter is an EWMA of the link adapter's RSS per AP, `alpha` per sample (an AP not heard
/// counts as the sensitivity floor). The link is lost when the filtered RSS of its AP stays below
/// `threshold_dbm` for `loss_time_s`, and (re)gained with the strongest AP of the network once its
/// filtered RSS reaches `threshold_dbm + regain_hysteresis_db`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LinkConfig {
    /// Connection threshold, dBm. Our choice: -85 dBm, where 802.11g still carries video at low rate.
    pub threshold_dbm: f64,
    /// Time below the threshold before the link is lost, s (1 s).
    pub loss_time_s: f64,
    /// Margin above the threshold to (re)connect, dB (3 dB).
    pub regain_hysteresis_db: f64,
    /// EWMA smoothing per sample of the link filter. Our choice: 0.3, a 0.6 s time constant at 5 Hz.
    pub filter_alpha: f64,
    /// A connected robot roams when another AP of its network is this much stronger, dB (our
    /// choice: 6 dB, the usual client margin against ping-pong).
    pub roam_margin_db: f64,
}

impl Default for LinkConfig {
    fn default() -> Self {
        Self {
            threshold_dbm: -85.0,
            loss_time_s: 1.0,
            regain_hysteresis_db: 3.0,
            filter_alpha: 0.3,
            roam_margin_db: 6.0,
        }
    }
}

/// An adapter that fails from a time on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdapterFailure {
    /// Index into `adapters`.
    pub adapter: usize,
    /// Mission time of the failure, s.
    pub at_s: f64,
}

/// The simulated WiFi adapters of one robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimWifiConfig {
    /// Seed of the measurement noise.
    pub seed: u64,
    /// RSS sampling rate, Hz (5 Hz, annex C footnote 3).
    pub sample_rate_hz: f64,
    /// A reading older than this is reported stale, s (our choice: 1 s).
    pub max_age_s: f64,
    /// The network (SSID id) the robot joins.
    pub network: u32,
    /// Link-state rules.
    pub link: LinkConfig,
    /// The adapters, in reading order (default: annex C fig. 3, FR, FL, BR, BL, centre).
    pub adapters: Vec<AdapterGeometry>,
    /// Scripted adapter failures.
    pub failures: Vec<AdapterFailure>,
    /// Bound of each adapter's gain error, dB (see [`SimWifiSettings::gain_error_db`]).
    pub gain_error_db: f64,
}

impl Default for SimWifiConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            sample_rate_hz: 5.0,
            max_age_s: 1.0,
            network: 0,
            link: LinkConfig::default(),
            adapters: ugv_default_adapters().to_vec(),
            failures: Vec::new(),
            gain_error_db: 0.0,
        }
    }
}

/// The `[radio]` section of a mission: the simulated radio world (channel, APs with their
/// scripted events, walls) and the simulated adapters. The robot file gives the adapters'
/// geometry ([`RobotRadio`]); the seeds come from the mission seed.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MissionRadio {
    /// Channel parameters shared by every AP (`[radio.channel]`).
    pub channel: RadioParams,
    /// Access points (`[[radio.aps]]`).
    pub aps: Vec<ApConfig>,
    /// Walls (`[[radio.walls]]`).
    pub walls: Vec<WallConfig>,
    /// The simulated adapters (`[radio.wifi]`).
    pub wifi: SimWifiSettings,
}

/// The simulated adapters of a mission: sampling, link rules and scripted failures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimWifiSettings {
    /// RSS sampling rate, Hz (5 Hz, annex C footnote 3).
    pub sample_rate_hz: f64,
    /// A reading older than this is reported stale, s (our choice: 1 s).
    pub max_age_s: f64,
    /// The network (SSID id) the robot joins.
    pub network: u32,
    /// Link-state rules (`[radio.wifi.link]`).
    pub link: LinkConfig,
    /// Scripted adapter failures (`[[radio.wifi.failures]]`), by index into the robot's adapters.
    pub failures: Vec<AdapterFailure>,
    /// Each adapter's true gain differs from the robot file's by an error drawn uniformly in
    /// `[-gain_error_db, +gain_error_db]`, dB, seeded from the mission seed: a cable, connector
    /// or unit-to-unit spread the onboard software is not told about (default 0: none).
    pub gain_error_db: f64,
}

/// The largest gain error the simulator accepts, dB (our choice: beyond 10 dB an adapter is broken,
/// not miscalibrated).
pub const MAX_GAIN_ERROR_DB: f64 = 10.0;

impl Default for SimWifiSettings {
    fn default() -> Self {
        let d = SimWifiConfig::default();
        Self {
            sample_rate_hz: d.sample_rate_hz,
            max_age_s: d.max_age_s,
            network: d.network,
            link: d.link,
            failures: d.failures,
            gain_error_db: d.gain_error_db,
        }
    }
}

impl SimWifiConfig {
    /// The simulator's adapter configuration: a mission's `settings` for `adapters`, noise seeded by `seed`.
    pub fn from_settings(
        settings: &SimWifiSettings,
        adapters: &[AdapterGeometry],
        seed: u64,
    ) -> Self {
        Self {
            seed,
            sample_rate_hz: settings.sample_rate_hz,
            max_age_s: settings.max_age_s,
            network: settings.network,
            link: settings.link.clone(),
            adapters: adapters.to_vec(),
            failures: settings.failures.clone(),
            gain_error_db: settings.gain_error_db,
        }
    }
}

impl WorldConfig {
    /// The simulator's world configuration of a mission's radio section, seeded by `seed`.
    pub fn from_mission(radio: &MissionRadio, seed: u64) -> Self {
        Self {
            seed,
            radio: radio.channel.clone(),
            aps: radio.aps.clone(),
            walls: radio.walls.clone(),
        }
    }
}

/// The `[radio]` section of a robot file: the WiFi adapters' geometry and antennas, a hardware
/// description shared by the simulated adapters and the DoA task (whose own settings are the
/// `radio` task's `config` in the task graph).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotRadio {
    /// The adapters in reading order (`[[radio.adapters]]`; default: annex C fig. 3, FR, FL, BR,
    /// BL, centre). Exactly one sits at the centre: the link adapter.
    pub adapters: Vec<AdapterGeometry>,
}

impl Default for RobotRadio {
    fn default() -> Self {
        Self {
            adapters: ugv_default_adapters().to_vec(),
        }
    }
}

impl RobotRadio {
    /// Index of the link (centre) adapter.
    pub fn link_adapter(&self) -> Option<usize> {
        self.adapters
            .iter()
            .position(|a| a.placement == AdapterPlacement::Centre)
    }

    /// Index of the adapter at `placement`.
    pub fn adapter_at(&self, placement: AdapterPlacement) -> Option<usize> {
        self.adapters.iter().position(|a| a.placement == placement)
    }

    /// Checks the adapters; keys start with `radio.`.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let mut v = Validator::new();
        let n = self.adapters.len();
        if !(1..=MAX_ADAPTERS).contains(&n) {
            v.check(
                "radio.adapters",
                Err(format!("must list 1 to {MAX_ADAPTERS} adapters, got {n}")),
            );
        }
        let centres = self
            .adapters
            .iter()
            .filter(|a| a.placement == AdapterPlacement::Centre)
            .count();
        if centres != 1 {
            v.check(
                "radio.adapters",
                Err(format!(
                    "needs exactly one adapter at the centre (the link adapter), got {centres}"
                )),
            );
        }
        for (i, a) in self.adapters.iter().enumerate() {
            v.check(format!("radio.adapters[{i}].x_m"), finite(a.x_m));
            v.check(format!("radio.adapters[{i}].y_m"), finite(a.y_m));
            v.check(
                format!("radio.adapters[{i}].boresight_rad"),
                finite(a.boresight_rad),
            );
            if !a.antenna.is_valid() {
                v.check(
                    format!("radio.adapters[{i}].antenna"),
                    Err(
                        "needs finite gains, front_to_back_db > 3 and a beamwidth in (0, 2 pi)"
                            .into(),
                    ),
                );
            }
        }
        v.finish()
    }
}

impl RadioParams {
    /// Checks every value's range; `Err((key, reason))` with the key inside the table
    /// (`path_loss_exponent`).
    pub fn validate(&self) -> Result<(), (String, String)> {
        let mut v = Validator::new();
        let count = |n: usize| -> Check {
            if n > 0 {
                Ok(())
            } else {
                Err("must be > 0".into())
            }
        };
        v.check("frequency_hz", positive(self.frequency_hz));
        v.check("reference_distance_m", positive(self.reference_distance_m));
        v.check("path_loss_exponent", positive(self.path_loss_exponent));
        v.check("shadowing_std_db", non_negative(self.shadowing_std_db));
        v.check(
            "shadowing_decorrelation_m",
            positive(self.shadowing_decorrelation_m),
        );
        v.check("shadowing_features", count(self.shadowing_features));
        v.check("nakagami_m_los", within(self.nakagami_m_los, 0.5, 8.0));
        v.check("nakagami_m_nlos", within(self.nakagami_m_nlos, 0.5, 8.0));
        v.check("fading_sinusoids", count(self.fading_sinusoids));
        v.check(
            "measurement_noise_std_db",
            non_negative(self.measurement_noise_std_db),
        );
        v.check("sensitivity_dbm", finite(self.sensitivity_dbm));
        v.check("min_distance_m", positive(self.min_distance_m));
        v.finish()
    }
}

/// The fastest WiFi sampling: the kernel refreshes a station's signal per received frame, and
/// the DoA filters of annex C run on a few samples per second; more only repeats readings.
pub const MAX_WIFI_SAMPLE_RATE_HZ: f64 = 100.0;

/// `v` in `(0, hi]`.
pub(crate) fn within_open_low(v: f64, hi: f64) -> crate::Check {
    if v.is_finite() && v > 0.0 && v <= hi {
        Ok(())
    } else {
        Err(format!(
            "must be a number > 0 and at most {hi}, got {}",
            crate::num(v)
        ))
    }
}

impl MissionRadio {
    /// Checks every value's range; keys start with `radio.`.
    pub fn validate(&self) -> Result<(), (String, String)> {
        self.channel
            .validate()
            .map_err(|(k, r)| (format!("radio.channel.{k}"), r))?;
        let mut v = Validator::new();
        for (i, a) in self.aps.iter().enumerate() {
            let key = |k: &str| format!("radio.aps[{i}].{k}");
            v.check(key("x_m"), finite(a.x_m));
            v.check(key("y_m"), finite(a.y_m));
            // Received power at the reference distance: from a 30 dBm (1 W, the legal
            // maximum of most bands) transmitter down to the noise floor.
            v.check(key("rss_d0_dbm"), within(a.rss_d0_dbm, -120.0, 30.0));
            for (j, e) in a.events.iter().enumerate() {
                v.check(key(&format!("events[{j}].at_s")), non_negative(e.at_s()));
                if let ApEvent::MoveTo { x_m, y_m, .. } = *e {
                    v.check(key(&format!("events[{j}].x_m")), finite(x_m));
                    v.check(key(&format!("events[{j}].y_m")), finite(y_m));
                }
            }
        }
        for (i, w) in self.walls.iter().enumerate() {
            let key = |k: &str| format!("radio.walls[{i}].{k}");
            for (k, x) in [
                ("x0_m", w.x0_m),
                ("y0_m", w.y0_m),
                ("x1_m", w.x1_m),
                ("y1_m", w.y1_m),
            ] {
                v.check(key(k), finite(x));
            }
            v.check(key("attenuation_db"), non_negative(w.attenuation_db));
        }
        let s = &self.wifi;
        v.check(
            "radio.wifi.sample_rate_hz",
            within_open_low(s.sample_rate_hz, MAX_WIFI_SAMPLE_RATE_HZ),
        );
        v.check("radio.wifi.max_age_s", positive(s.max_age_s));
        let l = &s.link;
        v.check(
            "radio.wifi.link.filter_alpha",
            if l.filter_alpha > 0.0 && l.filter_alpha <= 1.0 {
                Ok(())
            } else {
                Err(format!("must be in (0, 1], got {}", l.filter_alpha))
            },
        );
        v.check("radio.wifi.link.threshold_dbm", finite(l.threshold_dbm));
        if l.threshold_dbm.is_finite() && l.threshold_dbm <= self.channel.sensitivity_dbm {
            v.check(
                "radio.wifi.link.threshold_dbm",
                Err("must exceed radio.channel.sensitivity_dbm".into()),
            );
        }
        v.check("radio.wifi.link.loss_time_s", non_negative(l.loss_time_s));
        v.check(
            "radio.wifi.link.regain_hysteresis_db",
            non_negative(l.regain_hysteresis_db),
        );
        v.check(
            "radio.wifi.link.roam_margin_db",
            non_negative(l.roam_margin_db),
        );
        for (j, f) in s.failures.iter().enumerate() {
            v.check(
                format!("radio.wifi.failures[{j}].at_s"),
                non_negative(f.at_s),
            );
        }
        v.check(
            "radio.wifi.gain_error_db",
            within(s.gain_error_db, 0.0, MAX_GAIN_ERROR_DB),
        );
        v.finish()
    }

    /// Checks what depends on the robot: every failure names one of its adapters.
    pub fn validate_against(&self, robot: &RobotRadio) -> Result<(), (String, String)> {
        let mut v = Validator::new();
        for (j, f) in self.wifi.failures.iter().enumerate() {
            if f.adapter >= robot.adapters.len() {
                v.check(
                    format!("radio.wifi.failures[{j}].adapter"),
                    Err(format!(
                        "is not an adapter index: the robot has {} adapters",
                        robot.adapters.len()
                    )),
                );
            }
        }
        v.finish()
    }
}

/// Serde for a BSSID as "aa:bb:cc:dd:ee:ff".
pub mod bssid_serde {
    use serde::{Deserialize, Deserializer, Serializer, de::Error};

    /// Writes the six bytes as colon-separated hex.
    pub fn serialize<S: Serializer>(b: &[u8; 6], s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&format!(
            "{:02x}:{:02x}:{:02x}:{:02x}:{:02x}:{:02x}",
            b[0], b[1], b[2], b[3], b[4], b[5]
        ))
    }

    /// Reads six colon-separated hex bytes.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[u8; 6], D::Error> {
        let s = String::deserialize(d)?;
        parse(&s)
            .ok_or_else(|| D::Error::custom(format!("`{s}` is not a BSSID like 02:00:00:00:00:01")))
    }

    /// Parses "aa:bb:cc:dd:ee:ff".
    pub fn parse(s: &str) -> Option<[u8; 6]> {
        let mut out = [0u8; 6];
        let mut parts = s.split(':');
        for b in &mut out {
            *b = u8::from_str_radix(parts.next()?, 16).ok()?;
        }
        parts.next().is_none().then_some(out)
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::parse_toml;

    const MISSION_RADIO: &str = r#"
[channel]
path_loss_exponent = 3.0
[[aps]]
name = "ap1"
bssid = "02:00:00:00:00:01"
x_m = 1.0
y_m = 2.0
events = [{ kind = "switch_off", at_s = 30.0 }]
[[walls]]
x0_m = 0.0
y0_m = 5.0
x1_m = 4.0
y1_m = 5.0
[wifi]
sample_rate_hz = 5.0
failures = [{ adapter = 1, at_s = 0.0 }]
[wifi.link]
threshold_dbm = -80.0
"#;

    #[test]
    fn mission_radio_parses_and_names_nested_keys() {
        let r: MissionRadio = parse_toml(Path::new("m.toml"), MISSION_RADIO).expect("parses");
        assert_eq!(r.aps[0].bssid, [2, 0, 0, 0, 0, 1]);
        assert_eq!(r.walls[0].attenuation_db, 6.0);
        assert_eq!(r.wifi.link.threshold_dbm, -80.0);
        assert_eq!(r.validate(), Ok(()));
        let typo = MISSION_RADIO.replace("threshold_dbm", "threshold");
        let e = parse_toml::<MissionRadio>(Path::new("m.toml"), &typo).expect_err("unknown key");
        assert!(e.to_string().contains("wifi.link"), "{e}");
        let mut bad = r.clone();
        bad.channel.nakagami_m_los = 9.0;
        assert_eq!(
            bad.validate().map_err(|e| e.0),
            Err("radio.channel.nakagami_m_los".into())
        );
        let mut bad = r.clone();
        bad.wifi.failures[0].adapter = 5;
        assert_eq!(
            bad.validate_against(&RobotRadio::default())
                .map_err(|e| e.0),
            Err("radio.wifi.failures[0].adapter".into())
        );
    }

    #[test]
    fn gain_error_setting_is_checked_with_its_key() {
        let r: MissionRadio = parse_toml(Path::new("m.toml"), MISSION_RADIO).expect("parses");
        assert_eq!(r.wifi.gain_error_db, 0.0, "no gain error unless asked for");
        let with = MISSION_RADIO.replace("[wifi]\n", "[wifi]\ngain_error_db = 3.0\n");
        let ok: MissionRadio = parse_toml(Path::new("m.toml"), &with).expect("parses");
        assert_eq!(ok.wifi.gain_error_db, 3.0);
        assert_eq!(ok.validate(), Ok(()));
        for bad_value in [-1.0, f64::NAN, f64::INFINITY, MAX_GAIN_ERROR_DB + 0.5] {
            let mut bad = ok.clone();
            bad.wifi.gain_error_db = bad_value;
            let e = bad.validate().expect_err("out of range");
            assert_eq!(e.0, "radio.wifi.gain_error_db", "{bad_value}: {e:?}");
        }
        let text = MISSION_RADIO.replace("[wifi]\n", "[wifi]\ngain_error_db = \"3 dB\"\n");
        let e = parse_toml::<MissionRadio>(Path::new("m.toml"), &text).expect_err("not a number");
        assert!(e.to_string().contains("gain_error_db"), "{e}");
    }

    #[test]
    fn robot_radio_defaults_and_checks() {
        let r: RobotRadio = parse_toml(Path::new("r.toml"), "").expect("parses");
        assert_eq!(r.adapters.len(), 5);
        assert_eq!(r.link_adapter(), Some(4));
        assert_eq!(r.validate(), Ok(()));
        let mut bad = r.clone();
        bad.adapters.pop();
        assert_eq!(
            bad.validate().map_err(|e| e.0),
            Err("radio.adapters".into())
        );
        let text = "[[adapters]]\nplacement = \"centre\"\nx_m = 0.0\ny_m = 0.0\nboresight_rad = 0.0\nantenna = { kind = \"omni\", gain_dbi = 2.0 }\n";
        let one: RobotRadio = parse_toml(Path::new("r.toml"), text).expect("parses");
        assert_eq!(one.validate(), Ok(()));
        let wrong = text.replace("gain_dbi = 2.0", "peak_gain_dbi = 2.0");
        let e = parse_toml::<RobotRadio>(Path::new("r.toml"), &wrong).expect_err("wrong keys");
        assert!(e.to_string().contains("exactly `gain_dbi`"), "{e}");
    }
}
