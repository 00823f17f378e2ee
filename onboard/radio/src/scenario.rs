//! Synthetic worlds after annex B figs. 2-4, shared by tests, benchmarks and simulations.
//!
//! Scenario 1 (fig. 2): a 40 m × 40 m site with a damaged building in the middle and one AP in
//! the north. The building shadows the south, so the AP covers the northern half only. Start
//! and goal lie west and east of the building, in coverage; the short way round the building
//! is through the uncovered south, the covered way round the north is about 25 % longer.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::geom::Point;
use crate::radio_model::LogDistanceAp;
use crate::terrain::{CellClass, Primitive, Terrain, TerrainError, TerrainSpec};
use crate::wmg::Measurement;

/// A world: terrain, access points, a task.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The terrain.
    pub terrain: Terrain,
    /// The APs (ground truth, for simulation only).
    pub aps: Vec<LogDistanceAp>,
    /// Start, m.
    pub start: Point,
    /// Goal, m.
    pub goal: Point,
    /// RSS at which the link is usable, dBm.
    pub connected_above_dbm: f64,
}

/// The building of scenario 1: (min, max) corners, m.
pub const SCENARIO1_BUILDING: (Point, Point) = ([13.0, 15.0], [27.0, 33.0]);

/// Scenario 1 (annex B fig. 2); `resolution_m` is the terrain cell (0.25 m in tests).
pub fn scenario1(resolution_m: f64) -> Result<Scenario, TerrainError> {
    let (bmin, bmax) = SCENARIO1_BUILDING;
    let spec = TerrainSpec {
        origin_m: [0.0, 0.0],
        size_m: [40.0, 40.0],
        resolution_m,
        base: Default::default(),
        robot: Default::default(),
        weights: Default::default(),
        primitives: vec![
            Primitive::Rect {
                min_m: bmin,
                max_m: bmax,
                class: CellClass::Obstacle,
                height_m: None,
                roughness_m: None,
            },
            Primitive::Circle {
                center_m: [6.0, 35.0],
                radius_m: 3.0,
                class: CellClass::Grass,
                height_m: None,
                roughness_m: None,
            },
            Primitive::Circle {
                center_m: [33.0, 6.0],
                radius_m: 2.5,
                class: CellClass::Rubble,
                height_m: None,
                roughness_m: Some(0.05),
            },
        ],
    };
    let terrain = Terrain::from_spec(&spec)?;
    // -30 dBm at 1 m (a 23 dBm AP with a 5 dBi antenna), η = 3 and σ = 2 dB (annex B §IV).
    let ap = LogDistanceAp {
        position: [20.0, 37.5],
        rss_d0_dbm: -30.0,
        ..LogDistanceAp::default()
    };
    Ok(Scenario {
        terrain,
        aps: vec![ap],
        start: [4.0, 22.0],
        goal: [36.0, 22.0],
        connected_above_dbm: -85.0,
    })
}

impl Scenario {
    /// Noise-free RSS of the strongest AP at `p`, dBm.
    pub fn true_rss(&self, p: Point) -> f64 {
        self.aps
            .iter()
            .map(|ap| ap.mean_rss(p, Some(&self.terrain)))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Readings of AP `ap` on a jittered grid of `spacing_m` over the traversable map, as a
    /// survey drive would collect them (one second apart, no BSSID).
    pub fn survey(&self, ap: usize, spacing_m: f64, seed: u64) -> Vec<Measurement> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let g = *self.terrain.grid();
        let (lo, hi) = (g.origin_m, g.max_corner());
        let mut out = Vec::new();
        let Some(truth) = self.aps.get(ap) else {
            return out;
        };
        let (nx, ny) = (
            ((hi[0] - lo[0]) / spacing_m) as usize,
            ((hi[1] - lo[1]) / spacing_m) as usize,
        );
        for j in 0..ny {
            for i in 0..nx {
                let p = [
                    lo[0] + (i as f64 + 0.25 + 0.5 * rng.random::<f64>()) * spacing_m,
                    lo[1] + (j as f64 + 0.25 + 0.5 * rng.random::<f64>()) * spacing_m,
                ];
                if !self.terrain.is_traversable(p) {
                    continue;
                }
                let rss = truth.sample(p, Some(&self.terrain), &mut rng);
                out.push(Measurement {
                    t_s: out.len() as f64,
                    position: p,
                    rss_dbm: rss,
                    bssid: None,
                });
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenario1_covers_the_north_and_not_the_south() {
        let s = scenario1(0.25).expect("valid resolution");
        let thr = s.connected_above_dbm;
        assert!(
            s.true_rss(s.start) > thr + 5.0,
            "start {}",
            s.true_rss(s.start)
        );
        assert!(
            s.true_rss(s.goal) > thr + 5.0,
            "goal {}",
            s.true_rss(s.goal)
        );
        assert!(s.true_rss([20.0, 36.0]) > thr + 20.0);
        for x in [12.0, 16.0, 20.0, 24.0, 28.0] {
            assert!(
                s.true_rss([x, 13.5]) < thr,
                "south passage at x = {x}: {}",
                s.true_rss([x, 13.5])
            );
        }
        assert!(s.terrain.is_traversable(s.start) && s.terrain.is_traversable(s.goal));
        assert!(!s.terrain.is_traversable([20.0, 24.0]));
    }
}
