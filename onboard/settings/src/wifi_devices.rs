//! The robot file's WiFi adapters: which Linux interface sits at which corner, and how the real
//! driver samples them.
//!
//! ```toml
//! [[devices.wifi]]
//! interface = "wlan0"
//! placement = "front_right"
//!
//! [devices.wifi_reader]
//! source = "auto"        # or "nl80211", "proc_net_wireless"
//! sample_rate_hz = 10.0
//! max_age_s = 0.5
//! ```
//!
//! The older form, a list of interface names (`wifi = ["wlan0", "wlan1", ...]`), still parses:
//! a bare name takes its placement from its position in the order the simulated UGV and annex C
//! fig. 3 use (front right, front left, back right, back left, centre). Both forms may be mixed.

use serde::de::{self, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use hal::antenna::AdapterGeometry;
use hal::wifi::{AdapterPlacement, MAX_ADAPTERS};

use crate::{Validator, positive, within};

/// Placements of bare interface names, by position (the order of `hal::antenna::ugv_default_adapters`).
pub const POSITIONAL_PLACEMENTS: [AdapterPlacement; 5] = [
    AdapterPlacement::FrontRight,
    AdapterPlacement::FrontLeft,
    AdapterPlacement::BackRight,
    AdapterPlacement::BackLeft,
    AdapterPlacement::Centre,
];

/// One WiFi adapter: its Linux interface and, unless given by position, its placement.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WifiAdapter {
    /// Linux interface name (for example `wlan0`).
    pub interface: String,
    /// Where it sits; `None` for a bare name, placed by position ([`POSITIONAL_PLACEMENTS`]).
    pub placement: Option<AdapterPlacement>,
}

impl WifiAdapter {
    /// The placement of this adapter when it is entry `index` of `devices.wifi`.
    pub fn placement_at(&self, index: usize) -> Option<AdapterPlacement> {
        self.placement
            .or_else(|| POSITIONAL_PLACEMENTS.get(index).copied())
    }
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct AdapterTable {
    interface: String,
    placement: AdapterPlacement,
}

impl<'de> Deserialize<'de> for WifiAdapter {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        // Hand-written rather than `#[serde(untagged)]`, so that a wrong key inside a table is
        // reported as that key instead of "did not match any variant".
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = WifiAdapter;
            fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.write_str("an interface name or a table { interface, placement }")
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<WifiAdapter, E> {
                Ok(WifiAdapter {
                    interface: s.to_string(),
                    placement: None,
                })
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<WifiAdapter, A::Error> {
                let t = AdapterTable::deserialize(de::value::MapAccessDeserializer::new(map))?;
                Ok(WifiAdapter {
                    interface: t.interface,
                    placement: Some(t.placement),
                })
            }
            fn visit_seq<A: SeqAccess<'de>>(self, _seq: A) -> Result<WifiAdapter, A::Error> {
                Err(de::Error::invalid_type(de::Unexpected::Seq, &self))
            }
        }
        d.deserialize_any(V)
    }
}

impl Serialize for WifiAdapter {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self.placement {
            None => s.serialize_str(&self.interface),
            Some(placement) => AdapterTable {
                interface: self.interface.clone(),
                placement,
            }
            .serialize(s),
        }
    }
}

/// Where the real driver reads the wireless stack.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WifiSourceKind {
    /// nl80211 when the kernel has it, else `/proc/net/wireless`.
    #[default]
    Auto,
    /// nl80211 over generic netlink.
    Nl80211,
    /// `/proc/net/wireless` (wireless extensions) plus `SIOCGIWAP` for the BSSID.
    ProcNetWireless,
}

impl WifiSourceKind {
    /// The name used in robot files (and in the driver registry).
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::Nl80211 => "nl80211",
            Self::ProcNetWireless => "proc_net_wireless",
        }
    }
}

/// How the real WiFi driver samples its adapters (`[devices.wifi_reader]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WifiReader {
    /// Which kernel interface to read.
    #[serde(default)]
    pub source: WifiSourceKind,
    /// Samples per second of the reader thread, Hz.
    #[serde(default = "default_rate")]
    pub sample_rate_hz: f64,
    /// A reading older than this is stale, s.
    #[serde(default = "default_max_age")]
    pub max_age_s: f64,
}

fn default_rate() -> f64 {
    // Drivers update the station signal per received frame, but the DoA filters of annex C run on
    // a few samples per second; 10 Hz is well above that and cheap for the kernel.
    10.0
}

fn default_max_age() -> f64 {
    // Five missed samples at the default rate.
    0.5
}

impl Default for WifiReader {
    fn default() -> Self {
        Self {
            source: WifiSourceKind::Auto,
            sample_rate_hz: default_rate(),
            max_age_s: default_max_age(),
        }
    }
}

/// Checks `devices.wifi` and `devices.wifi_reader`, naming the key of the first problem.
///
/// The adapters' readings are in `devices.wifi` order, and the DoA task takes them in
/// `radio.adapters` order (`radio`, the robot's radio section or its default), so the two lists
/// must name the same placements in the same order.
pub(crate) fn validate(
    adapters: &[WifiAdapter],
    reader: &WifiReader,
    radio: &[AdapterGeometry],
    v: &mut Validator,
) {
    if adapters.len() > MAX_ADAPTERS {
        v.check(
            "devices.wifi",
            Err(format!(
                "at most {MAX_ADAPTERS} adapters, got {}",
                adapters.len()
            )),
        );
    }
    if !adapters.is_empty() && adapters.len() != radio.len() {
        v.check(
            "devices.wifi",
            Err(format!(
                "lists {} adapters but radio.adapters has {}; readings are matched to radio.adapters by position",
                adapters.len(),
                radio.len()
            )),
        );
    }
    for (i, (a, g)) in adapters.iter().zip(radio).enumerate() {
        if let Some(p) = a.placement_at(i)
            && p != g.placement
        {
            v.check(
                format!("devices.wifi[{i}].placement"),
                Err(format!(
                    "is {} but radio.adapters[{i}] is {}; readings are matched to radio.adapters by position",
                    p.name(),
                    g.placement.name()
                )),
            );
        }
    }
    for (i, a) in adapters.iter().enumerate() {
        let key = format!("devices.wifi[{i}]");
        v.check(format!("{key}.interface"), interface_name(&a.interface));
        let Some(p) = a.placement_at(i) else {
            v.check(
                key,
                Err(format!(
                    "a bare interface name is placed by its position, and only the first {} have one; write {{ interface = {:?}, placement = \"...\" }}",
                    POSITIONAL_PLACEMENTS.len(),
                    a.interface
                )),
            );
            continue;
        };
        for (j, b) in adapters[..i].iter().enumerate() {
            if b.interface == a.interface {
                v.check(
                    format!("{key}.interface"),
                    Err(format!("{:?} is already devices.wifi[{j}]", a.interface)),
                );
            }
            if b.placement_at(j) == Some(p) {
                v.check(
                    format!("{key}.placement"),
                    Err(format!(
                        "{} is already taken by devices.wifi[{j}]",
                        p.name()
                    )),
                );
            }
        }
    }
    v.check(
        "devices.wifi_reader.sample_rate_hz",
        within(reader.sample_rate_hz, 0.1, 1000.0),
    );
    v.check("devices.wifi_reader.max_age_s", positive(reader.max_age_s));
    if reader.sample_rate_hz.is_finite()
        && reader.sample_rate_hz > 0.0
        && reader.max_age_s.is_finite()
        && reader.max_age_s * reader.sample_rate_hz < 1.0
    {
        v.check(
            "devices.wifi_reader.max_age_s",
            Err(format!(
                "must be at least one sample period (1 / sample_rate_hz = {} s), or every reading is stale",
                1.0 / reader.sample_rate_hz
            )),
        );
    }
}

/// A Linux interface name: 1 to 15 bytes (`IFNAMSIZ` - 1), no '/', ':' or whitespace.
fn interface_name(name: &str) -> Result<(), String> {
    let ok = !name.is_empty()
        && name.len() < 16
        && name != "."
        && name != ".."
        && !name
            .chars()
            .any(|c| c == '/' || c == ':' || c.is_whitespace() || c.is_control());
    if ok {
        Ok(())
    } else {
        Err(format!(
            "must be a Linux interface name (1 to 15 bytes, no '/', ':' or spaces), got {name:?}"
        ))
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::{RobotConfig, parse_toml};

    const ROBOT: &str = include_str!("../../../config/robots/ugv.toml");

    fn robot(devices: &str) -> Result<RobotConfig, String> {
        let text = format!("{ROBOT}\n[devices]\n{devices}\n");
        let r: RobotConfig = parse_toml(Path::new("r.toml"), &text).map_err(|e| e.to_string())?;
        r.validate()
            .map_err(|(k, reason)| format!("{k}: {reason}"))?;
        Ok(r)
    }

    #[test]
    fn the_real_robot_file_maps_interfaces_to_corners() {
        let r = crate::load_robot(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/robots/ugv_real.toml"),
        )
        .expect("loads");
        let w = &r.devices.wifi;
        assert_eq!(w.len(), 5);
        assert_eq!(
            (w[0].interface.as_str(), w[0].placement_at(0)),
            ("wlan0", Some(AdapterPlacement::FrontRight))
        );
        assert_eq!(w[4].placement_at(4), Some(AdapterPlacement::Centre));
        assert_eq!(r.devices.wifi_reader, WifiReader::default());
    }

    #[test]
    fn bare_names_are_placed_by_position_and_mix_with_tables() {
        let r = robot(r#"wifi = ["wlan0", "wlan1", "wlan2", "wlan3", "wlan4"]"#).expect("legacy");
        let p: Vec<_> = r
            .devices
            .wifi
            .iter()
            .enumerate()
            .map(|(i, a)| a.placement_at(i))
            .collect();
        assert_eq!(p, POSITIONAL_PLACEMENTS.map(Some).to_vec());
        let r =
            robot(r#"wifi = ["a", { interface = "b", placement = "front_left" }, "c", "d", "e"]"#)
                .expect("mixed");
        assert_eq!(
            r.devices.wifi[1].placement,
            Some(AdapterPlacement::FrontLeft)
        );
        // Serialised back, bare names stay bare.
        let text = toml::to_string(&r.devices).expect("serialises");
        assert!(text.contains("\"a\""), "{text}");
    }

    #[test]
    fn schema_errors_name_the_key() {
        let e =
            robot("[[devices.wifi]]\ninterface = \"wlan0\"\nplace = \"centre\"").expect_err("bad");
        assert!(e.contains("devices.wifi") && e.contains("place"), "{e}");
        let e = robot("[[devices.wifi]]\ninterface = \"wlan0\"\nplacement = \"roof\"")
            .expect_err("bad");
        assert!(
            e.contains("devices.wifi[0].placement") && e.contains("roof"),
            "{e}"
        );
        let e = robot("wifi = [3]").expect_err("bad");
        assert!(e.contains("devices.wifi[0]"), "{e}");
        let e = robot("[devices.wifi_reader]\nsource = \"iw\"").expect_err("bad");
        assert!(e.contains("devices.wifi_reader.source"), "{e}");
    }

    #[test]
    fn range_errors_name_the_key() {
        let five = r#"wifi = ["w0", "w1", "w2", "w3", "w4"]"#;
        let cases = [
            (
                r#"wifi = ["w0", "w0", "w2", "w3", "w4"]"#.to_string(),
                "devices.wifi[1].interface",
            ),
            (
                r#"wifi = ["w0", "w1", "w2", "w3", "bad name"]"#.to_string(),
                "devices.wifi[4].interface",
            ),
            (
                r#"wifi = ["w0", "w1", "w2", "w3", "w4", "w5"]"#.to_string(),
                "devices.wifi",
            ),
            (r#"wifi = ["w0", "w1"]"#.to_string(), "devices.wifi"),
            (
                r#"wifi = [{ interface = "w0", placement = "centre" }, "w1", "w2", "w3", "w4"]"#
                    .to_string(),
                "devices.wifi[0].placement",
            ),
            (
                format!("{five}\n[devices.wifi_reader]\nsample_rate_hz = 0"),
                "devices.wifi_reader.sample_rate_hz",
            ),
            (
                format!("{five}\n[devices.wifi_reader]\nmax_age_s = 0.01"),
                "devices.wifi_reader.max_age_s",
            ),
        ];
        for (devices, key) in cases {
            let e = robot(&devices).expect_err(&devices);
            assert!(e.starts_with(&format!("{key}: ")), "{devices}: {e}");
        }
        assert!(robot(five).is_ok());
        assert!(robot("").is_ok(), "no WiFi at all is fine");
    }
}
