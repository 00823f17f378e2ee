//! The MAV's autopilot link (`devices.mavlink`): how the companion computer reaches PX4 or
//! ArduPilot over MAVLink 2. The connection string and the signing key are parsed here, so a bad
//! robot file is refused at load naming the key, before any socket is opened.

use serde::{Deserialize, Serialize};

use crate::{Validator, within};

/// Where the autopilot is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Connection {
    /// Listen on HOST:PORT; answer whoever talks to us (PX4 SITL's companion port 14540).
    UdpIn {
        /// Local address to bind.
        addr: std::net::SocketAddr,
    },
    /// Send to HOST:PORT from an ephemeral port.
    UdpOut {
        /// The autopilot's address.
        addr: std::net::SocketAddr,
    },
    /// A serial port (telemetry radio, the autopilot's TELEM port).
    Serial {
        /// Device node.
        device: String,
        /// Rate, baud.
        baud: u32,
    },
}

/// The baud rates a Linux serial port can be set to (termios' fixed constants).
pub const BAUDS: &[u32] = &[
    9_600, 19_200, 38_400, 57_600, 115_200, 230_400, 460_800, 921_600, 1_000_000,
];

impl Connection {
    /// Parses `udpin:HOST:PORT`, `udpout:HOST:PORT` or `serial:DEVICE:BAUD`. HOST must be an IP
    /// address (no name lookup at start-up: it may block on DNS); the reason says what is wrong.
    pub fn parse(s: &str) -> Result<Self, String> {
        let (scheme, rest) = s.split_once(':').ok_or_else(|| {
            format!("{s:?} is not SCHEME:ADDRESS (udpin:HOST:PORT, udpout:HOST:PORT or serial:DEVICE:BAUD)")
        })?;
        let addr = |rest: &str| -> Result<std::net::SocketAddr, String> {
            rest.parse().map_err(|_| {
                format!("{rest:?} is not an IP address and port (for example 127.0.0.1:14540)")
            })
        };
        match scheme {
            "udpin" => {
                let addr = addr(rest)?;
                if addr.port() == 0 {
                    return Err("udpin needs a fixed port: the autopilot sends to it".into());
                }
                Ok(Self::UdpIn { addr })
            }
            "udpout" => {
                let addr = addr(rest)?;
                if addr.port() == 0 || addr.ip().is_unspecified() {
                    return Err(format!(
                        "udpout needs the autopilot's address and port, got {rest:?}"
                    ));
                }
                Ok(Self::UdpOut { addr })
            }
            "serial" => {
                let (device, baud) = rest
                    .rsplit_once(':')
                    .ok_or_else(|| format!("{rest:?} is not DEVICE:BAUD"))?;
                let baud: u32 = baud
                    .parse()
                    .map_err(|_| format!("baud {baud:?} is not a number"))?;
                if !BAUDS.contains(&baud) {
                    return Err(format!("baud {baud} is not one of {BAUDS:?}"));
                }
                if device.is_empty() {
                    return Err("the serial device is empty".into());
                }
                Ok(Self::Serial {
                    device: device.to_string(),
                    baud,
                })
            }
            other => Err(format!(
                "scheme {other:?} is not supported (udpin, udpout or serial; tcp is not offered)"
            )),
        }
    }
}

/// Which autopilot firmware: how modes are named in HEARTBEAT's custom mode and set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Autopilot {
    /// PX4: OFFBOARD, AUTO.LOITER, AUTO.LAND.
    #[default]
    Px4,
    /// ArduPilot Copter: GUIDED, LOITER, LAND.
    Ardupilot,
}

/// `devices.mavlink` in the robot file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MavlinkSettings {
    /// `udpin:HOST:PORT`, `udpout:HOST:PORT` or `serial:DEVICE:BAUD`.
    pub connection: String,
    /// Our system id. Default 1 (a companion shares its vehicle's system id).
    #[serde(default = "one")]
    pub system_id: u8,
    /// Our component id. Default 191 (MAV_COMP_ID_ONBOARD_COMPUTER).
    #[serde(default = "onboard_computer")]
    pub component_id: u8,
    /// The autopilot's system id. Default 1.
    #[serde(default = "one")]
    pub target_system: u8,
    /// The autopilot's component id. Default 1 (MAV_COMP_ID_AUTOPILOT1).
    #[serde(default = "one")]
    pub target_component: u8,
    /// The autopilot firmware. Default PX4.
    #[serde(default)]
    pub autopilot: Autopilot,
    /// SET_POSITION_TARGET_LOCAL_NED rate, Hz; at least 20 (PX4 leaves offboard below 2 Hz,
    /// and the servoing needs 20). Default 50. The control loop must run at least this fast.
    #[serde(default = "fifty")]
    pub setpoint_rate_hz: f64,
    /// The autopilot's heartbeat is lost after this long, s. Default 1.
    #[serde(default = "one_f")]
    pub heartbeat_timeout_s: f64,
    /// After the heartbeat has been lost this long the MAV is told to land, s. Default 5.
    #[serde(default = "five")]
    pub land_after_s: f64,
    /// How long to wait for a COMMAND_ACK before sending again, s. Default 0.25.
    #[serde(default = "quarter")]
    pub ack_timeout_s: f64,
    /// How many times a command is sent again before it counts as failed. Default 5.
    #[serde(default = "retries")]
    pub retries: u8,
    /// MAVLink 2 signing: the 32-byte secret key as 64 hex digits. Unsigned without it.
    #[serde(default)]
    pub signing_key: Option<String>,
    /// The signing link id. Default 0.
    #[serde(default)]
    pub signing_link_id: u8,
}

fn one() -> u8 {
    1
}
fn onboard_computer() -> u8 {
    191
}
fn fifty() -> f64 {
    50.0
}
fn one_f() -> f64 {
    1.0
}
fn five() -> f64 {
    5.0
}
fn quarter() -> f64 {
    0.25
}
fn retries() -> u8 {
    5
}

/// A 64-hex-digit key as 32 bytes.
pub fn parse_key(hex: &str) -> Result<[u8; 32], String> {
    let hex = hex.trim();
    if hex.len() != 64 || !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(format!(
            "must be 64 hex digits (a 32-byte key), got {} characters",
            hex.len()
        ));
    }
    let mut key = [0u8; 32];
    for (i, k) in key.iter_mut().enumerate() {
        *k =
            u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).map_err(|e| format!("byte {i}: {e}"))?;
    }
    Ok(key)
}

impl MavlinkSettings {
    /// The defaults of every key but the connection.
    pub fn with_connection(connection: &str) -> Self {
        Self {
            connection: connection.to_string(),
            system_id: one(),
            component_id: onboard_computer(),
            target_system: one(),
            target_component: one(),
            autopilot: Autopilot::default(),
            setpoint_rate_hz: fifty(),
            heartbeat_timeout_s: one_f(),
            land_after_s: five(),
            ack_timeout_s: quarter(),
            retries: retries(),
            signing_key: None,
            signing_link_id: 0,
        }
    }

    /// The parsed connection.
    pub fn connection(&self) -> Result<Connection, String> {
        Connection::parse(&self.connection)
    }

    /// The signing key, if one is given.
    pub fn key(&self) -> Result<Option<[u8; 32]>, String> {
        self.signing_key.as_deref().map(parse_key).transpose()
    }

    /// Checks every value; `control_rate_hz` is the loop's rate (setpoints go out from it).
    pub(crate) fn validate(&self, control_rate_hz: f64, v: &mut Validator) {
        let k = |s: &str| format!("devices.mavlink.{s}");
        v.check(k("connection"), self.connection().map(|_| ()));
        v.check(k("signing_key"), self.key().map(|_| ()));
        v.check(
            k("setpoint_rate_hz"),
            within(self.setpoint_rate_hz, 20.0, 500.0),
        );
        if self.setpoint_rate_hz.is_finite() && control_rate_hz < self.setpoint_rate_hz {
            v.check(
                k("setpoint_rate_hz"),
                Err(format!(
                    "{} Hz is faster than the control loop's {control_rate_hz} Hz (control.rate_hz)",
                    self.setpoint_rate_hz
                )),
            );
        }
        v.check(
            k("heartbeat_timeout_s"),
            within(self.heartbeat_timeout_s, 0.1, 10.0),
        );
        v.check(k("land_after_s"), within(self.land_after_s, 0.0, 600.0));
        if self.land_after_s < self.heartbeat_timeout_s {
            v.check(
                k("land_after_s"),
                Err("must not be shorter than heartbeat_timeout_s (hold first, then land)".into()),
            );
        }
        v.check(k("ack_timeout_s"), within(self.ack_timeout_s, 0.01, 5.0));
        for (key, id) in [
            ("system_id", self.system_id),
            ("target_system", self.target_system),
        ] {
            if id == 0 {
                v.check(k(key), Err("0 is the broadcast id, not a system".into()));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn connections_parse_and_bad_ones_say_why() {
        assert_eq!(
            Connection::parse("udpin:0.0.0.0:14540"),
            Ok(Connection::UdpIn {
                addr: "0.0.0.0:14540".parse().expect("addr")
            })
        );
        assert!(matches!(
            Connection::parse("udpout:127.0.0.1:14580"),
            Ok(Connection::UdpOut { .. })
        ));
        assert_eq!(
            Connection::parse("serial:/dev/ttyACM0:921600"),
            Ok(Connection::Serial {
                device: "/dev/ttyACM0".into(),
                baud: 921_600
            })
        );
        for (bad, why) in [
            ("tcp:127.0.0.1:5760", "not supported"),
            ("udpin:localhost:14540", "not an IP address"),
            ("udpout:0.0.0.0:14540", "autopilot's address"),
            ("udpin:0.0.0.0:0", "fixed port"),
            ("serial:/dev/ttyUSB0:12345", "12345"),
            ("serial:/dev/ttyUSB0", "DEVICE:BAUD"),
            ("14540", "SCHEME:ADDRESS"),
        ] {
            let e = Connection::parse(bad).expect_err(bad);
            assert!(e.contains(why), "{bad}: {e}");
        }
    }

    #[test]
    fn a_section_parses_with_defaults_and_bad_values_name_their_key() {
        let s: MavlinkSettings = toml::from_str(
            "connection = \"udpin:0.0.0.0:14540\"\nautopilot = \"ardupilot\"\nsystem_id = 2",
        )
        .expect("parses");
        assert_eq!(s.autopilot, Autopilot::Ardupilot);
        assert_eq!(
            (s.system_id, s.component_id, s.setpoint_rate_hz),
            (2, 191, 50.0)
        );
        let mut v = Validator::new();
        s.validate(100.0, &mut v);
        assert_eq!(v.finish(), Ok(()));
        assert!(
            toml::from_str::<MavlinkSettings>("connection = \"udpin:0.0.0.0:1\"\nrate = 3")
                .is_err()
        );
        for (edit, key) in [
            (
                &(|s: &mut MavlinkSettings| s.connection = "tcp:1.2.3.4:5".into())
                    as &dyn Fn(&mut MavlinkSettings),
                "connection",
            ),
            (
                &|s: &mut MavlinkSettings| s.setpoint_rate_hz = 10.0,
                "setpoint_rate_hz",
            ),
            (
                &|s: &mut MavlinkSettings| s.setpoint_rate_hz = 200.0,
                "setpoint_rate_hz",
            ),
            (
                &|s: &mut MavlinkSettings| s.signing_key = Some("00".into()),
                "signing_key",
            ),
            (
                &|s: &mut MavlinkSettings| s.land_after_s = 0.5,
                "land_after_s",
            ),
            (
                &|s: &mut MavlinkSettings| s.target_system = 0,
                "target_system",
            ),
        ] {
            let mut bad = s.clone();
            edit(&mut bad);
            let mut v = Validator::new();
            bad.validate(100.0, &mut v);
            let (k, reason) = v.finish().expect_err(key);
            assert_eq!(k, format!("devices.mavlink.{key}"), "{reason}");
        }
    }

    #[test]
    fn keys_are_64_hex_digits() {
        let k = parse_key(&"0f".repeat(32)).expect("key");
        assert_eq!(k, [0x0f; 32]);
        assert!(parse_key("abc").is_err());
        assert!(parse_key(&"zz".repeat(32)).is_err());
    }
}
