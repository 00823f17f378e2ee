//! Serde configuration of the radio world and the simulated adapters, with the mission defaults.

use doa::AdapterGeometry;
use serde::{Deserialize, Serialize};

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
}

impl Default for SimWifiConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            sample_rate_hz: 5.0,
            max_age_s: 1.0,
            network: 0,
            link: LinkConfig::default(),
            adapters: doa::ugv_default_adapters().iter().copied().collect(),
            failures: Vec::new(),
        }
    }
}

/// A configuration value out of its range, with the key it sits under.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("radio config: `{key}` {reason}")]
pub struct ConfigError {
    /// The key, as written in the file (`aps[1].events[0].at_s`).
    pub key: String,
    /// What is wrong with it.
    pub reason: String,
}

pub(crate) fn check(ok: bool, key: impl Into<String>, reason: &str) -> Result<(), ConfigError> {
    if ok {
        Ok(())
    } else {
        Err(ConfigError {
            key: key.into(),
            reason: reason.to_owned(),
        })
    }
}

impl RadioParams {
    /// Checks every value's range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        check(pos(self.frequency_hz), "radio.frequency_hz", "must be > 0")?;
        check(
            pos(self.reference_distance_m),
            "radio.reference_distance_m",
            "must be > 0",
        )?;
        check(
            pos(self.path_loss_exponent),
            "radio.path_loss_exponent",
            "must be > 0",
        )?;
        check(
            self.shadowing_std_db.is_finite() && self.shadowing_std_db >= 0.0,
            "radio.shadowing_std_db",
            "must be >= 0",
        )?;
        check(
            pos(self.shadowing_decorrelation_m),
            "radio.shadowing_decorrelation_m",
            "must be > 0",
        )?;
        check(
            self.shadowing_features > 0,
            "radio.shadowing_features",
            "must be > 0",
        )?;
        let m_ok = |m: f64| m.is_finite() && (0.5..=8.0).contains(&m);
        check(
            m_ok(self.nakagami_m_los),
            "radio.nakagami_m_los",
            "must be in [0.5, 8]",
        )?;
        check(
            m_ok(self.nakagami_m_nlos),
            "radio.nakagami_m_nlos",
            "must be in [0.5, 8]",
        )?;
        check(
            self.fading_sinusoids > 0,
            "radio.fading_sinusoids",
            "must be > 0",
        )?;
        check(
            self.measurement_noise_std_db.is_finite() && self.measurement_noise_std_db >= 0.0,
            "radio.measurement_noise_std_db",
            "must be >= 0",
        )?;
        check(
            self.sensitivity_dbm.is_finite(),
            "radio.sensitivity_dbm",
            "must be finite",
        )?;
        check(
            pos(self.min_distance_m),
            "radio.min_distance_m",
            "must be > 0",
        )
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
