//! The radio world: access points under the log-distance model of annex B eq. 1, and ground truth.
//!
//! `RSS(x) = RSS_d0 - 10 eta log10(d / d0) - Psi(x) - walls(x) + Omega(x) + G_rx`: path loss,
//! shadowing ([`crate::shadowing`]), the loss of every wall the direct ray crosses, multipath
//! fading ([`crate::fading`], Nakagami m by line of sight) and the receiving antenna's gain. The
//! local mean (everything but fading and the antenna) and its gradient are the ground truth the
//! DoA is scored against. Each placement of an AP (its start and every scripted move) has its own
//! shadowing and fading realisation, derived from the world seed alone.

use hal::Nanos;
use hal::clock::secs_to_nanos;
use hal::wifi::Bssid;

use crate::config::{ApEvent, ConfigError, RadioParams, WorldConfig, check};
use crate::fading::{FadingField, components_for};
use crate::rng::stream;
use crate::shadowing::ShadowingField;
use crate::walls::{Wall, ray_loss};

#[derive(Debug, Clone)]
struct Placement {
    from_ns: Nanos,
    pos: [f64; 2],
    shadowing: ShadowingField,
    fading: FadingField,
}

#[derive(Debug, Clone)]
struct AccessPoint {
    name: String,
    bssid: Bssid,
    network: u32,
    rss_d0_dbm: f64,
    placements: Vec<Placement>,
    /// (from, on) in time order; on before the first.
    power: Vec<(Nanos, bool)>,
}

impl AccessPoint {
    fn placement(&self, t: Nanos) -> &Placement {
        let i = self
            .placements
            .iter()
            .rposition(|p| p.from_ns <= t)
            .unwrap_or(0);
        &self.placements[i]
    }

    fn is_on(&self, t: Nanos) -> bool {
        self.power
            .iter()
            .rev()
            .find(|(from, _)| *from <= t)
            .is_none_or(|(_, on)| *on)
    }
}

/// The simulated radio environment: APs, walls and the channel parameters.
#[derive(Debug, Clone)]
pub struct RadioWorld {
    radio: RadioParams,
    wavelength_m: f64,
    aps: Vec<AccessPoint>,
    walls: Vec<Wall>,
}

impl RadioWorld {
    /// Builds every field from `cfg` (allocates here, never afterwards).
    pub fn new(cfg: &WorldConfig) -> Result<Self, ConfigError> {
        let r = &cfg.radio;
        r.validate().map_err(|(key, reason)| ConfigError {
            key: format!("radio.{key}"),
            reason,
        })?;
        let wavelength_m = r.wavelength_m();
        let components = components_for(r.nakagami_m_los).max(components_for(r.nakagami_m_nlos));
        let mut aps = Vec::with_capacity(cfg.aps.len());
        for (i, a) in cfg.aps.iter().enumerate() {
            let key = |k: &str| format!("aps[{i}].{k}");
            check(
                a.x_m.is_finite() && a.y_m.is_finite(),
                key("x_m"),
                "must be finite",
            )?;
            check(
                a.rss_d0_dbm.is_finite(),
                key("rss_d0_dbm"),
                "must be finite",
            )?;
            let mut events: Vec<&ApEvent> = a.events.iter().collect();
            for (j, e) in events.iter().enumerate() {
                check(
                    e.at_s().is_finite() && e.at_s() >= 0.0,
                    key(&format!("events[{j}].at_s")),
                    "must be >= 0",
                )?;
            }
            events.sort_by(|x, y| x.at_s().total_cmp(&y.at_s()));
            let mut positions = vec![(0, [a.x_m, a.y_m])];
            let mut power = Vec::new();
            for e in events {
                let at = secs_to_nanos(e.at_s());
                match *e {
                    ApEvent::SwitchOff { .. } => power.push((at, false)),
                    ApEvent::SwitchOn { .. } => power.push((at, true)),
                    ApEvent::MoveTo { x_m, y_m, .. } => {
                        check(
                            x_m.is_finite() && y_m.is_finite(),
                            key("events.x_m"),
                            "must be finite",
                        )?;
                        positions.push((at, [x_m, y_m]));
                    }
                }
            }
            let placements = positions
                .into_iter()
                .enumerate()
                .map(|(k, (from_ns, pos))| {
                    let mut rng = stream(cfg.seed, ((i as u64) << 16) | k as u64);
                    Placement {
                        from_ns,
                        pos,
                        shadowing: ShadowingField::new(
                            r.shadowing_std_db,
                            r.shadowing_decorrelation_m,
                            r.shadowing_features,
                            &mut rng,
                        ),
                        fading: FadingField::new(
                            wavelength_m,
                            components,
                            r.fading_sinusoids,
                            &mut rng,
                        ),
                    }
                })
                .collect();
            aps.push(AccessPoint {
                name: a.name.clone(),
                bssid: Bssid(a.bssid),
                network: a.network,
                rss_d0_dbm: a.rss_d0_dbm,
                placements,
                power,
            });
        }
        let mut walls = Vec::with_capacity(cfg.walls.len());
        for (i, w) in cfg.walls.iter().enumerate() {
            let finite = [w.x0_m, w.y0_m, w.x1_m, w.y1_m]
                .iter()
                .all(|v| v.is_finite());
            check(finite, format!("walls[{i}].x0_m"), "ends must be finite")?;
            check(
                w.attenuation_db.is_finite() && w.attenuation_db >= 0.0,
                format!("walls[{i}].attenuation_db"),
                "must be >= 0",
            )?;
            walls.push(Wall {
                a: [w.x0_m, w.y0_m],
                b: [w.x1_m, w.y1_m],
                attenuation_db: w.attenuation_db,
            });
        }
        Ok(Self {
            radio: r.clone(),
            wavelength_m,
            aps,
            walls,
        })
    }

    /// The channel parameters.
    pub fn params(&self) -> &RadioParams {
        &self.radio
    }

    /// The carrier wavelength, m.
    pub fn wavelength_m(&self) -> f64 {
        self.wavelength_m
    }

    /// How many APs there are.
    pub fn ap_count(&self) -> usize {
        self.aps.len()
    }

    /// AP `i`'s BSSID (index past the end: all zeros).
    pub fn ap_bssid(&self, i: usize) -> Bssid {
        self.aps.get(i).map_or(Bssid([0; 6]), |a| a.bssid)
    }

    /// AP `i`'s network id.
    pub fn ap_network(&self, i: usize) -> Option<u32> {
        self.aps.get(i).map(|a| a.network)
    }

    /// AP `i`'s name.
    pub fn ap_name(&self, i: usize) -> Option<&str> {
        self.aps.get(i).map(|a| a.name.as_str())
    }

    /// The index of the AP with `bssid`.
    pub fn ap_index(&self, bssid: Bssid) -> Option<usize> {
        self.aps.iter().position(|a| a.bssid == bssid)
    }

    /// True when AP `i` transmits at `t`.
    pub fn ap_is_on(&self, i: usize, t: Nanos) -> bool {
        self.aps.get(i).is_some_and(|a| a.is_on(t))
    }

    /// AP `i`'s position at `t`, m.
    pub fn ap_position(&self, i: usize, t: Nanos) -> Option<[f64; 2]> {
        self.aps.get(i).map(|a| a.placement(t).pos)
    }

    /// The walls.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }

    fn on_ap(&self, i: usize, t: Nanos) -> Option<(&AccessPoint, &Placement)> {
        let a = self.aps.get(i)?;
        a.is_on(t).then(|| (a, a.placement(t)))
    }

    /// Path loss alone, `RSS_d0 - 10 eta log10(d / d0)` at `p`, dBm (annex B eq. 1); `None` when off.
    pub fn path_loss_dbm(&self, i: usize, p: [f64; 2], t: Nanos) -> Option<f64> {
        let (a, pl) = self.on_ap(i, t)?;
        let d = (p[0] - pl.pos[0])
            .hypot(p[1] - pl.pos[1])
            .max(self.radio.min_distance_m);
        Some(
            a.rss_d0_dbm
                - 10.0
                    * self.radio.path_loss_exponent
                    * (d / self.radio.reference_distance_m).log10(),
        )
    }

    /// The local-mean RSS at `p`: path loss, shadowing and walls, no fading, 0 dBi; `None` when off.
    pub fn local_mean_dbm(&self, i: usize, p: [f64; 2], t: Nanos) -> Option<f64> {
        let (_, pl) = self.on_ap(i, t)?;
        let (walls, _) = ray_loss(&self.walls, pl.pos, p);
        Some(self.path_loss_dbm(i, p, t)? - pl.shadowing.value(p) - walls)
    }

    /// The spatial gradient of [`Self::local_mean_dbm`] at `p`, dB/m (walls are steps: no gradient).
    pub fn local_mean_gradient(&self, i: usize, p: [f64; 2], t: Nanos) -> Option<[f64; 2]> {
        let (_, pl) = self.on_ap(i, t)?;
        let (dx, dy) = (p[0] - pl.pos[0], p[1] - pl.pos[1]);
        let d2 = dx * dx + dy * dy;
        let k = if d2.sqrt() > self.radio.min_distance_m {
            -10.0 * self.radio.path_loss_exponent / std::f64::consts::LN_10 / d2
        } else {
            0.0
        };
        let s = pl.shadowing.gradient(p);
        Some([k * dx - s[0], k * dy - s[1]])
    }

    /// True when no wall blocks the direct ray from AP `i` to `p`.
    pub fn line_of_sight(&self, i: usize, p: [f64; 2], t: Nanos) -> bool {
        self.aps
            .get(i)
            .is_some_and(|a| ray_loss(&self.walls, a.placement(t).pos, p).1)
    }

    /// The Nakagami m at `p`: line of sight or not.
    pub fn nakagami_m(&self, i: usize, p: [f64; 2], t: Nanos) -> f64 {
        if self.line_of_sight(i, p, t) {
            self.radio.nakagami_m_los
        } else {
            self.radio.nakagami_m_nlos
        }
    }

    /// Multipath fading gain Omega at `p`, dB (0 when fading is off); `None` when the AP is off.
    pub fn fading_db(&self, i: usize, p: [f64; 2], t: Nanos) -> Option<f64> {
        let (_, pl) = self.on_ap(i, t)?;
        if !self.radio.fading_enabled {
            return Some(0.0);
        }
        Some(pl.fading.gain_db(p, self.nakagami_m(i, p, t)))
    }

    /// Bearing from `p` to AP `i`, rad (world frame, counter-clockwise from x).
    pub fn bearing(&self, i: usize, p: [f64; 2], t: Nanos) -> Option<f64> {
        let pos = self.ap_position(i, t)?;
        Some((pos[1] - p[1]).atan2(pos[0] - p[0]))
    }

    /// Noise-free received power at `p` for an antenna of gain `gain_db` toward the AP, dBm.
    pub fn received_dbm(&self, i: usize, p: [f64; 2], t: Nanos, gain_db: f64) -> Option<f64> {
        Some(self.local_mean_dbm(i, p, t)? + self.fading_db(i, p, t)? + gain_db)
    }
}
