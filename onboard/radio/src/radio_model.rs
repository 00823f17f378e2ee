//! The log-distance radio model of annex B eq. 1, for synthetic worlds, tests and benchmarks.
//!
//! Onboard code never calls this as ground truth; the planner only sees what the WMG learns from
//! measurements. Walls add a loss per metre crossed (a deterministic stand-in for the shadowing
//! term Ψ of eq. 1 behind a building), and readings are clipped at the adapter's sensitivity.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::geom::{Point, dist, sample_segment};
use crate::terrain::Terrain;

/// One access point following eq. 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogDistanceAp {
    /// AP position, m.
    pub position: Point,
    /// RSS at the reference distance, RSS_d0, dBm.
    pub rss_d0_dbm: f64,
    /// Reference distance d0, m.
    pub d0_m: f64,
    /// Path-loss exponent η.
    pub eta: f64,
    /// Adapter sensitivity: readings never go below this, dBm.
    pub floor_dbm: f64,
    /// Extra loss per metre of obstacle on the line of sight, dB/m.
    pub wall_loss_db_per_m: f64,
    /// Cap on the obstacle loss, dB.
    pub max_wall_loss_db: f64,
    /// Standard deviation of the per-reading shadowing/fading noise, dB.
    pub noise_sigma_db: f64,
}

impl Default for LogDistanceAp {
    /// η = 3 and σ = 2 dB as in annex B §IV (2.4 GHz WiFi). The rest we chose: -35 dBm at 1 m
    /// (a typical 20 dBm AP with small antennas), -95 dBm sensitivity (common 802.11n adapters),
    /// 2 dB per metre of rubble or wall, capped at 30 dB.
    fn default() -> Self {
        Self {
            position: [0.0, 0.0],
            rss_d0_dbm: -35.0,
            d0_m: 1.0,
            eta: 3.0,
            floor_dbm: -95.0,
            wall_loss_db_per_m: 2.0,
            max_wall_loss_db: 30.0,
            noise_sigma_db: 2.0,
        }
    }
}

impl LogDistanceAp {
    /// Noise-free RSS at `p`: path loss of eq. 1 plus obstacle loss from `terrain`, clipped at
    /// the floor, dBm.
    pub fn mean_rss(&self, p: Point, terrain: Option<&Terrain>) -> f64 {
        let d = dist(p, self.position).max(self.d0_m);
        // annex B eq. 1, path-loss term
        let path_loss = 10.0 * self.eta * (d / self.d0_m).log10();
        let wall = terrain.map_or(0.0, |t| self.wall_loss(p, t));
        (self.rss_d0_dbm - path_loss - wall).max(self.floor_dbm)
    }

    /// One noisy reading at `p`, dBm.
    pub fn sample(&self, p: Point, terrain: Option<&Terrain>, rng: &mut impl Rng) -> f64 {
        let v = self.mean_rss(p, terrain) + self.noise_sigma_db * standard_normal(rng);
        v.max(self.floor_dbm)
    }

    fn wall_loss(&self, p: Point, terrain: &Terrain) -> f64 {
        let step = 0.5 * terrain.grid().resolution_m;
        let blocked = sample_segment(self.position, p, step)
            .skip(1)
            .filter(|q| terrain.is_obstacle(*q))
            .count();
        (blocked as f64 * step * self.wall_loss_db_per_m).min(self.max_wall_loss_db)
    }
}

/// A standard normal draw (Box-Muller), so that no distribution crate is needed.
pub fn standard_normal(rng: &mut impl Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn path_loss_follows_eq1() {
        let ap = LogDistanceAp::default();
        assert!((ap.mean_rss([1.0, 0.0], None) - -35.0).abs() < 1e-12);
        // 10× the distance costs 10·η dB.
        assert!((ap.mean_rss([10.0, 0.0], None) - -65.0).abs() < 1e-12);
        assert_eq!(ap.mean_rss([1e6, 0.0], None), ap.floor_dbm);
    }

    #[test]
    fn normal_draws_have_unit_variance() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let n = 20_000;
        let xs: Vec<f64> = (0..n).map(|_| standard_normal(&mut rng)).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(
            mean.abs() < 0.03 && (var - 1.0).abs() < 0.05,
            "{mean} {var}"
        );
    }
}
