//! One touch's training points for the implicit surface (annex D §IV-B, §V-A, fig. 6).
//!
//! The fingertip's samples (position and contact force, one frame) become:
//! - along the trajectory without contact, downsampled to one sample per `spacing_m`: a 4 × 4
//!   grid of 8 mm × 8 mm (the spherical sensor's size) centred on the tip, orthogonal to the
//!   motion, labelled +1 (above the surface);
//! - at contact (|force| ≥ threshold): the same grid orthogonal to the force, labelled 0 (on
//!   the surface), and a copy moved `below_offset_m` along the force, into the surface,
//!   labelled −1 (below).
//!
//! `force` is the force the tip applies to the surface, pointing into it (pressing down on a
//! table: −z); a sensor that reports the reaction on itself must be negated first.

use crate::{Error, check_finite, check_positive};

/// One sample of a fingertip: position and contact force, same frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TactileSample {
    /// Sensor (tip) position, m.
    pub tip: [f64; 3],
    /// Force applied by the tip on the surface, N (into the surface).
    pub force: [f64; 3],
}

/// Eq. 6's label of a training point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Label {
    /// Below the surface, −1.
    Below,
    /// On the surface, 0.
    On,
    /// Above the surface, +1.
    Above,
}

impl Label {
    /// The GPIS training value of eq. 6.
    pub fn value(self) -> f64 {
        match self {
            Label::Below => -1.0,
            Label::On => 0.0,
            Label::Above => 1.0,
        }
    }
}

/// A tactile training point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TactilePoint {
    /// Position, m.
    pub position: [f64; 3],
    /// Its label.
    pub label: Label,
}

/// How samples become points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TactileConfig {
    /// |force| at or above which a sample is in contact, N. Default 0.5 N: above an Optoforce
    /// sensor's noise and drift in free motion, below the hybrid controller's minimum contact
    /// force.
    pub contact_threshold_n: f64,
    /// Side of the square grid, m. Default 8 mm (§V-A, the sensor's size).
    pub grid_size_m: f64,
    /// Points per side of the grid. Default 4 (16 points, §V-A).
    pub grid_points_per_side: usize,
    /// Trajectory downsampling: a sample is used when this far from the last used one, m.
    /// Default 1 cm, about the cloud's density and the grid's size.
    pub spacing_m: f64,
    /// How far the below-surface copy is moved along the force, m. Default 10 mm ("a few
    /// millimetres", §IV-B; as far as the grid is wide, so it stays a distinct layer).
    pub below_offset_m: f64,
}

impl Default for TactileConfig {
    fn default() -> Self {
        Self {
            contact_threshold_n: 0.5,
            grid_size_m: 0.008,
            grid_points_per_side: 4,
            spacing_m: 0.01,
            below_offset_m: 0.01,
        }
    }
}

impl TactileConfig {
    fn validate(&self) -> Result<(), Error> {
        check_positive("contact_threshold_n", self.contact_threshold_n)?;
        check_positive("grid_size_m", self.grid_size_m)?;
        check_positive("spacing_m", self.spacing_m)?;
        check_positive("below_offset_m", self.below_offset_m)?;
        if self.grid_points_per_side == 0 {
            return Err(Error::BadParameter {
                name: "grid_points_per_side",
                value: 0.0,
            });
        }
        Ok(())
    }
}

/// The training points of one touch's samples, in time order.
pub fn tactile_points(
    samples: &[TactileSample],
    config: &TactileConfig,
) -> Result<Vec<TactilePoint>, Error> {
    config.validate()?;
    let tips: Vec<[f64; 3]> = samples.iter().map(|s| s.tip).collect();
    let forces: Vec<[f64; 3]> = samples.iter().map(|s| s.force).collect();
    check_finite("tip position", &tips)?;
    check_finite("force", &forces)?;
    // A sample exactly one spacing on counts, despite rounding of the trajectory's steps.
    let spacing = config.spacing_m * (1.0 - 1e-9);
    let mut out = Vec::new();
    let mut last_free: Option<[f64; 3]> = None;
    let mut last_contact: Option<[f64; 3]> = None;
    for (i, s) in samples.iter().enumerate() {
        let f = norm(&s.force);
        if f >= config.contact_threshold_n {
            if last_contact.is_some_and(|p| dist(&p, &s.tip) < spacing) {
                continue;
            }
            last_contact = Some(s.tip);
            let into = s.force.map(|c| c / f);
            let on = grid(&s.tip, &into, config);
            out.extend(on.iter().map(|&position| TactilePoint {
                position,
                label: Label::On,
            }));
            out.extend(on.iter().map(|p| TactilePoint {
                position: std::array::from_fn(|k| p[k] + into[k] * config.below_offset_m),
                label: Label::Below,
            }));
        } else {
            if last_free.is_some_and(|p| dist(&p, &s.tip) < spacing) {
                continue;
            }
            last_free = Some(s.tip);
            let motion = motion_direction(samples, i);
            out.extend(
                grid(&s.tip, &motion, config)
                    .into_iter()
                    .map(|position| TactilePoint {
                        position,
                        label: Label::Above,
                    }),
            );
        }
    }
    Ok(out)
}

/// Unit motion direction at sample `i` (central difference); −z when the tip does not move.
fn motion_direction(samples: &[TactileSample], i: usize) -> [f64; 3] {
    let a = samples[i.saturating_sub(1)].tip;
    let b = samples[(i + 1).min(samples.len() - 1)].tip;
    let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let n = norm(&d);
    if n > 1e-9 {
        d.map(|c| c / n)
    } else {
        [0.0, 0.0, -1.0]
    }
}

/// A square grid of `grid_points_per_side`² points, side `grid_size_m`, centred on `centre`,
/// in the plane orthogonal to the unit `normal`.
pub fn grid(centre: &[f64; 3], normal: &[f64; 3], config: &TactileConfig) -> Vec<[f64; 3]> {
    let (u, v) = orthonormal_basis(normal);
    let n = config.grid_points_per_side;
    let step = if n > 1 {
        config.grid_size_m / (n - 1) as f64
    } else {
        0.0
    };
    let half = 0.5 * step * (n.max(1) - 1) as f64;
    let mut out = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            let (a, b) = (i as f64 * step - half, j as f64 * step - half);
            out.push(std::array::from_fn(|k| centre[k] + a * u[k] + b * v[k]));
        }
    }
    out
}

/// Two unit vectors orthogonal to the unit `n` and to each other.
fn orthonormal_basis(n: &[f64; 3]) -> ([f64; 3], [f64; 3]) {
    // Cross with the axis least aligned with n: never near-parallel.
    let axis = if n[0].abs() <= n[1].abs() && n[0].abs() <= n[2].abs() {
        [1.0, 0.0, 0.0]
    } else if n[1].abs() <= n[2].abs() {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    let u = cross(n, &axis);
    let un = norm(&u);
    let u = u.map(|c| c / un);
    (u, cross(n, &u))
}

fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn norm(a: &[f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    norm(&[a[0] - b[0], a[1] - b[1], a[2] - b[2]])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A vertical descent from z = 0.1 to 0 in 1 mm steps, pressing 2 N down at the bottom.
    fn descent() -> Vec<TactileSample> {
        let mut s: Vec<TactileSample> = (0..=100)
            .map(|i| TactileSample {
                tip: [0.2, 0.3, 0.1 - i as f64 * 0.001],
                force: [0.0; 3],
            })
            .collect();
        for _ in 0..5 {
            s.push(TactileSample {
                tip: [0.2, 0.3, 0.0],
                force: [0.0, 0.0, -2.0],
            });
        }
        s
    }

    #[test]
    fn a_descent_to_contact_gives_above_on_and_below_grids() {
        let points = tactile_points(&descent(), &TactileConfig::default()).expect("points");
        let count = |l| points.iter().filter(|p| p.label == l).count();
        // 0.1 m at 1 cm spacing: 11 free samples (z = 0.10 … 0.00); one contact grid (the
        // contact samples do not move).
        assert_eq!(count(Label::Above), 11 * 16);
        assert_eq!(count(Label::On), 16);
        assert_eq!(count(Label::Below), 16);
        for p in &points {
            match p.label {
                Label::On => assert!(p.position[2].abs() < 1e-12),
                Label::Below => assert!((p.position[2] + 0.01).abs() < 1e-12),
                Label::Above => assert!(p.position[2] >= -1e-12),
            }
            // Grids orthogonal to z: 8 mm squares centred on the tip's xy.
            assert!(
                (p.position[0] - 0.2).abs() <= 0.004 + 1e-12
                    && (p.position[1] - 0.3).abs() <= 0.004 + 1e-12
            );
        }
        let xs: Vec<f64> = points
            .iter()
            .filter(|p| p.label == Label::On)
            .map(|p| p.position[0])
            .collect();
        let span = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - xs.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!((span - 0.008).abs() < 1e-12, "{span}");
    }

    #[test]
    fn a_sideways_force_orients_the_grid_and_moves_the_copy_sideways() {
        let s = [TactileSample {
            tip: [0.0, 0.0, 0.05],
            force: [3.0, 0.0, 0.0],
        }];
        let points = tactile_points(&s, &TactileConfig::default()).expect("points");
        for p in points.iter().filter(|p| p.label == Label::On) {
            assert!(p.position[0].abs() < 1e-12);
        }
        for p in points.iter().filter(|p| p.label == Label::Below) {
            assert!((p.position[0] - 0.01).abs() < 1e-12);
        }
    }

    #[test]
    fn bad_input_is_an_error() {
        let s = [TactileSample {
            tip: [f64::NAN, 0.0, 0.0],
            force: [0.0; 3],
        }];
        assert!(matches!(
            tactile_points(&s, &TactileConfig::default()),
            Err(Error::NotFinite { .. })
        ));
        let c = TactileConfig {
            spacing_m: 0.0,
            ..TactileConfig::default()
        };
        assert!(matches!(
            tactile_points(&descent(), &c),
            Err(Error::BadParameter { .. })
        ));
        assert!(
            tactile_points(&[], &TactileConfig::default())
                .expect("empty")
                .is_empty()
        );
    }
}
