//! Synthetic RSS for the doa tests: a linear field seen through the configured antennas.
#![allow(dead_code)]

use doa::{AdapterGeometry, DoaConfig};
use hal::base::Odometry;
use hal::wifi::{Bssid, LinkState, MAX_ADAPTERS, RssSample, WifiReadings};
use hal::{ErrorKind, Nanos, Reading};

/// A linear RSS field `c + g . p` plus each antenna's gain toward a far AP at `ap_bearing_rad`.
pub struct Synth {
    pub c_dbm: f64,
    pub g: [f64; 2],
    pub ap_bearing_rad: f64,
    pub noise_db: f64,
    pub adapters: Vec<AdapterGeometry>,
    pub bssid: Bssid,
    state: u64,
}

impl Synth {
    pub fn new(cfg: &DoaConfig, g: [f64; 2], noise_db: f64) -> Self {
        Self {
            c_dbm: -60.0,
            g,
            ap_bearing_rad: g[1].atan2(g[0]),
            noise_db,
            adapters: cfg.adapters.iter().copied().collect(),
            bssid: Bssid([2, 0, 0, 0, 0, 1]),
            state: 0x9e37_79b9_7f4a_7c15,
        }
    }

    /// A standard normal draw (xorshift64* and Box-Muller; deterministic).
    pub fn gauss(&mut self) -> f64 {
        let mut u = || {
            self.state ^= self.state >> 12;
            self.state ^= self.state << 25;
            self.state ^= self.state >> 27;
            ((self.state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 + 0.5)
                / (1u64 << 53) as f64
        };
        let (a, b) = (u(), u());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }

    /// One set of readings at `pose` (x, y, yaw), taken at `stamp`; adapters in `failed` fail.
    pub fn readings(&mut self, pose: [f64; 3], stamp: Nanos, failed: &[usize]) -> WifiReadings {
        let mut out = WifiReadings {
            count: self.adapters.len() as u8,
            ..WifiReadings::default()
        };
        let (s, c) = pose[2].sin_cos();
        for i in 0..self.adapters.len().min(MAX_ADAPTERS) {
            let a = self.adapters[i];
            let p = [
                pose[0] + c * a.x_m - s * a.y_m,
                pose[1] + s * a.x_m + c * a.y_m,
            ];
            let gain = a
                .antenna
                .gain_db(self.ap_bearing_rad - pose[2] - a.boresight_rad);
            let noise = self.noise_db * self.gauss();
            let rss = self.c_dbm + self.g[0] * p[0] + self.g[1] * p[1] + gain + noise;
            let value = RssSample {
                rss_dbm: rss as f32,
                link: LinkState::Connected,
                bssid: self.bssid,
            };
            out.adapters[i] = if failed.contains(&i) {
                Reading::failed(value, ErrorKind::Disconnected, stamp)
            } else {
                Reading::fresh(value, stamp)
            };
        }
        out
    }
}

/// Odometry of pose `p` moving at `v` m/s.
pub fn odom(p: [f64; 3], v: f64) -> Odometry {
    Odometry {
        x_m: p[0],
        y_m: p[1],
        yaw_rad: p[2],
        linear_mps: v,
        angular_radps: 0.0,
    }
}

/// A teleoperation-like test path: forward at 0.3 m/s with a slow weave, pose at time `t` s.
pub fn weave(t: f64) -> [f64; 3] {
    let v = 0.3;
    let yaw = 0.6 * (0.15 * t).sin() + 0.4;
    // Integrate the heading numerically so that the pose is consistent with the yaw.
    let steps = (t * 20.0) as usize;
    let (mut x, mut y) = (0.0, 0.0);
    for k in 0..steps {
        let tk = k as f64 / 20.0;
        let h = 0.6 * (0.15 * tk).sin() + 0.4;
        x += v / 20.0 * h.cos();
        y += v / 20.0 * h.sin();
    }
    [x, y, yaw]
}

/// The angle between two directions, rad.
pub fn angle_err(a: f64, b: f64) -> f64 {
    doa::angle::angle_between(a, b)
}
