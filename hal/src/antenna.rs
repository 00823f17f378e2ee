//! The adapters' hardware: where each sits on the robot and which antenna it has (annex C
//! fig. 3). A hardware description shared by the simulator, the settings and the DoA estimator.

use core::f64::consts::{FRAC_PI_4, TAU};

use serde::{Deserialize, Serialize};

use crate::wifi::AdapterPlacement;

/// The gain of one adapter's antenna as a function of the arrival angle off its boresight.
///
/// The directional pattern is `G(t) = G0 + 10 log10(b + (1 - b) ((1 + cos t) / 2)^n)` with
/// `b = 10^(-F/B / 10)`: the peak `G0` on boresight, exactly `G0 - F/B` straight behind, and the
/// exponent `n` set so that the gain is 3 dB down at half the half-power beamwidth. The form is our
/// choice: a raised cardioid is the textbook shape of a patch or panel antenna and needs only the
/// three numbers a datasheet gives.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(into = "PatternRepr", try_from = "PatternRepr")]
pub enum AntennaPattern {
    /// The same gain in every direction.
    Omni {
        /// Gain, dBi.
        gain_dbi: f64,
    },
    /// A single lobe on boresight.
    Directional {
        /// Gain on boresight, dBi.
        peak_gain_dbi: f64,
        /// Boresight gain minus the gain straight behind, dB (> 3).
        front_to_back_db: f64,
        /// Full angle between the -3 dB points, rad, in (0, 2 pi).
        half_power_beamwidth_rad: f64,
    },
}

impl AntennaPattern {
    /// True when the pattern's numbers are finite and in their ranges.
    pub fn is_valid(&self) -> bool {
        match *self {
            Self::Omni { gain_dbi } => gain_dbi.is_finite(),
            Self::Directional {
                peak_gain_dbi,
                front_to_back_db,
                half_power_beamwidth_rad,
            } => {
                peak_gain_dbi.is_finite()
                    && front_to_back_db.is_finite()
                    && front_to_back_db > 3.0
                    && half_power_beamwidth_rad > 0.0
                    && half_power_beamwidth_rad < TAU
            }
        }
    }

    /// True for a pattern whose gain depends on the arrival direction.
    pub fn is_directional(&self) -> bool {
        matches!(self, Self::Directional { .. })
    }

    /// Gain in dBi for a wave arriving `off_boresight_rad` off the antenna's boresight.
    pub fn gain_db(&self, off_boresight_rad: f64) -> f64 {
        match *self {
            Self::Omni { gain_dbi } => gain_dbi,
            Self::Directional {
                peak_gain_dbi,
                front_to_back_db,
                half_power_beamwidth_rad,
            } => {
                let b = libm::pow(10.0, -front_to_back_db / 10.0);
                let c3 = (1.0 + libm::cos(half_power_beamwidth_rad / 2.0)) / 2.0;
                // 3 dB down at the beam edge: b + (1 - b) c3^n = 1/2.
                let n = libm::log((0.5 - b) / (1.0 - b)) / libm::log(c3);
                let c = (1.0 + libm::cos(off_boresight_rad)) / 2.0;
                peak_gain_dbi + 10.0 * libm::log10(b + (1.0 - b) * libm::pow(c, n))
            }
        }
    }
}

/// The pattern as written in a file: `kind = "omni"` with `gain_dbi`, or `kind = "directional"`
/// with the three datasheet numbers. A flat form rather than serde's internal tagging, which needs
/// an allocator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PatternRepr {
    kind: PatternKind,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    gain_dbi: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    peak_gain_dbi: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    front_to_back_db: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    half_power_beamwidth_rad: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum PatternKind {
    Omni,
    Directional,
}

impl From<AntennaPattern> for PatternRepr {
    fn from(p: AntennaPattern) -> Self {
        let none = Self {
            kind: PatternKind::Omni,
            gain_dbi: None,
            peak_gain_dbi: None,
            front_to_back_db: None,
            half_power_beamwidth_rad: None,
        };
        match p {
            AntennaPattern::Omni { gain_dbi } => Self {
                gain_dbi: Some(gain_dbi),
                ..none
            },
            AntennaPattern::Directional {
                peak_gain_dbi,
                front_to_back_db,
                half_power_beamwidth_rad,
            } => Self {
                kind: PatternKind::Directional,
                peak_gain_dbi: Some(peak_gain_dbi),
                front_to_back_db: Some(front_to_back_db),
                half_power_beamwidth_rad: Some(half_power_beamwidth_rad),
                ..none
            },
        }
    }
}

impl TryFrom<PatternRepr> for AntennaPattern {
    type Error = &'static str;

    fn try_from(r: PatternRepr) -> Result<Self, Self::Error> {
        match r {
            PatternRepr {
                kind: PatternKind::Omni,
                gain_dbi: Some(gain_dbi),
                peak_gain_dbi: None,
                front_to_back_db: None,
                half_power_beamwidth_rad: None,
            } => Ok(Self::Omni { gain_dbi }),
            PatternRepr {
                kind: PatternKind::Directional,
                gain_dbi: None,
                peak_gain_dbi: Some(peak_gain_dbi),
                front_to_back_db: Some(front_to_back_db),
                half_power_beamwidth_rad: Some(half_power_beamwidth_rad),
            } => Ok(Self::Directional {
                peak_gain_dbi,
                front_to_back_db,
                half_power_beamwidth_rad,
            }),
            PatternRepr {
                kind: PatternKind::Omni,
                ..
            } => Err("an omni antenna takes exactly `gain_dbi`"),
            _ => Err(
                "a directional antenna takes exactly `peak_gain_dbi`, `front_to_back_db` and `half_power_beamwidth_rad`",
            ),
        }
    }
}

/// One adapter's mounting: offset from the robot centre and antenna boresight, robot frame (REP-103).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdapterGeometry {
    /// Where the adapter sits (names the corner for eq. 2).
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
pub fn ugv_default_adapters() -> [AdapterGeometry; 5] {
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
    debug_assert!((all[0].boresight_rad + FRAC_PI_4).abs() < 1e-12);
    all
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
