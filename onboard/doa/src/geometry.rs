//! Where the adapters sit on the robot and which antenna each has (annex C fig. 3).

use core::f64::consts::FRAC_PI_4;
use hal::wifi::{AdapterPlacement, MAX_ADAPTERS};

use crate::pattern::AntennaPattern;

/// One adapter's mounting: offset from the robot centre and antenna boresight, robot frame (REP-103).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct AdapterGeometry {
    /// Where the adapter sits (names the corner for eq. 2).
    #[cfg_attr(feature = "serde", serde(with = "placement_serde"))]
    pub placement: AdapterPlacement,
    /// Forward offset from the robot centre, m.
    pub x_m: f64,
    /// Leftward offset from the robot centre, m.
    pub y_m: f64,
    /// Antenna boresight, rad, counter-clockwise from the robot's x axis.
    pub boresight_rad: f64,
    /// The antenna's gain pattern.
    pub antenna: AntennaPattern,
}

/// The directional corner antenna of the default UGV.
///
/// Our choice, typical of a small 2.4 GHz patch: 6 dBi, 15 dB front-to-back, 90 degree beam.
pub const DEFAULT_CORNER_ANTENNA: AntennaPattern = AntennaPattern::Directional {
    peak_gain_dbi: 6.0,
    front_to_back_db: 15.0,
    half_power_beamwidth_rad: core::f64::consts::FRAC_PI_2,
};

/// The omnidirectional centre (link) antenna of the default UGV: a 2 dBi dipole (our choice).
pub const DEFAULT_CENTRE_ANTENNA: AntennaPattern = AntennaPattern::Omni { gain_dbi: 2.0 };

/// The five adapters of annex C fig. 3 on a youBot-sized base, in the order FR, FL, BR, BL, centre.
///
/// The corner offsets (+-0.25 m forward, +-0.2 m sideways) are our choice, the corners of a
/// 0.58 m x 0.38 m base like the youBot of annex C fig. 1; each corner antenna points diagonally
/// outward ("the orientation of each antenna is aligned with its placement", annex C §3.2).
pub fn ugv_default_adapters() -> heapless::Vec<AdapterGeometry, MAX_ADAPTERS> {
    let corner = |placement, x_m: f64, y_m: f64| AdapterGeometry {
        placement,
        x_m,
        y_m,
        boresight_rad: libm::atan2(y_m.signum(), x_m.signum()),
        antenna: DEFAULT_CORNER_ANTENNA,
    };
    let all = [
        corner(AdapterPlacement::FrontRight, 0.25, -0.2),
        corner(AdapterPlacement::FrontLeft, 0.25, 0.2),
        corner(AdapterPlacement::BackRight, -0.25, -0.2),
        corner(AdapterPlacement::BackLeft, -0.25, 0.2),
        AdapterGeometry {
            placement: AdapterPlacement::Centre,
            x_m: 0.0,
            y_m: 0.0,
            boresight_rad: 0.0,
            antenna: DEFAULT_CENTRE_ANTENNA,
        },
    ];
    let mut v = heapless::Vec::new();
    for a in all {
        // Five fit in MAX_ADAPTERS (8); a push that cannot fail.
        let _ = v.push(a);
    }
    debug_assert!((v[0].boresight_rad + FRAC_PI_4).abs() < 1e-12);
    v
}

/// Index of the corner in eq. 2's arrays: FR 0, FL 1, BR 2, BL 3; `None` for the centre.
pub const fn corner_index(p: AdapterPlacement) -> Option<usize> {
    match p {
        AdapterPlacement::FrontRight => Some(0),
        AdapterPlacement::FrontLeft => Some(1),
        AdapterPlacement::BackRight => Some(2),
        AdapterPlacement::BackLeft => Some(3),
        AdapterPlacement::Centre => None,
    }
}

/// Serde for the `hal` placement as snake-case names ("front_right", ..., "centre").
#[cfg(feature = "serde")]
pub mod placement_serde {
    use hal::wifi::AdapterPlacement;
    use serde::de::{Error, Visitor};
    use serde::{Deserializer, Serializer};

    const NAMES: [(&str, AdapterPlacement); 5] = [
        ("front_right", AdapterPlacement::FrontRight),
        ("front_left", AdapterPlacement::FrontLeft),
        ("back_right", AdapterPlacement::BackRight),
        ("back_left", AdapterPlacement::BackLeft),
        ("centre", AdapterPlacement::Centre),
    ];

    /// Writes the placement's name.
    pub fn serialize<S: Serializer>(p: &AdapterPlacement, s: S) -> Result<S::Ok, S::Error> {
        let name = NAMES
            .iter()
            .find(|(_, q)| q == p)
            .map_or("centre", |(n, _)| *n);
        s.serialize_str(name)
    }

    /// Reads a placement name, rejecting unknown ones.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<AdapterPlacement, D::Error> {
        d.deserialize_str(PlacementVisitor)
    }

    struct PlacementVisitor;

    impl Visitor<'_> for PlacementVisitor {
        type Value = AdapterPlacement;

        fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
            f.write_str("one of front_right, front_left, back_right, back_left, centre")
        }

        fn visit_str<E: Error>(self, name: &str) -> Result<AdapterPlacement, E> {
            NAMES
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, p)| *p)
                .ok_or_else(|| {
                    E::unknown_variant(
                        name,
                        &[
                            "front_right",
                            "front_left",
                            "back_right",
                            "back_left",
                            "centre",
                        ],
                    )
                })
        }
    }
}
