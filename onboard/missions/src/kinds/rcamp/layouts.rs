//! Random RCAMP sites for the layout benchmark (issue 10): one to three buildings with walls,
//! one or two APs, start and goal on opposite sides, and a short exploration loop around the
//! start that never follows the route. A layout is written as an ordinary mission file, so any
//! one of them can be run again alone with `onboard sim`.
//!
//! The generator was fixed before its first benchmark run; its ranges are site properties, not
//! knobs to make a figure pass.

use std::fmt::Write;
use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Gap kept between buildings, and between a building and the world's edge, m: room to drive.
const BUILDING_GAP_M: f64 = 3.0;
/// Start and goal keep this far from every building, m (the loop's radius plus a robot).
const CLEAR_OF_ENDS_M: f64 = 5.0;
/// Radius of the exploration loop around the start, m (a loop about 6 m across).
const LOOP_RADIUS_M: f64 = 3.0;
/// Waypoints on the loop.
const LOOP_POINTS: usize = 6;

/// An axis-aligned building, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Building {
    /// Lower-left corner.
    pub min: [f64; 2],
    /// Upper-right corner.
    pub max: [f64; 2],
    /// Loss of each of its walls, dB.
    pub wall_db: f64,
}

impl Building {
    fn grown(&self, m: f64) -> ([f64; 2], [f64; 2]) {
        (
            [self.min[0] - m, self.min[1] - m],
            [self.max[0] + m, self.max[1] + m],
        )
    }

    fn overlaps(&self, other: &Building, gap: f64) -> bool {
        let (lo, hi) = self.grown(gap);
        lo[0] < other.max[0] && other.min[0] < hi[0] && lo[1] < other.max[1] && other.min[1] < hi[1]
    }

    fn near(&self, p: [f64; 2], m: f64) -> bool {
        let (lo, hi) = self.grown(m);
        (lo[0]..=hi[0]).contains(&p[0]) && (lo[1]..=hi[1]).contains(&p[1])
    }
}

/// An access point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ap {
    /// Position, m.
    pub at: [f64; 2],
    /// RSS at 1 m, dBm.
    pub rss_d0_dbm: f64,
}

/// One random site.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// The seed it was drawn from (also the mission's seed).
    pub seed: u64,
    /// World size, m (origin at 0, 0).
    pub size: [f64; 2],
    /// Buildings.
    pub buildings: Vec<Building>,
    /// Access points.
    pub aps: Vec<Ap>,
    /// Path-loss exponent of the site.
    pub path_loss_exponent: f64,
    /// Start, m, and heading, rad.
    pub start: [f64; 3],
    /// Goal, m.
    pub goal: [f64; 2],
    /// The exploration loop's waypoints, ending at the start.
    pub survey: Vec<[f64; 2]>,
}

impl Layout {
    /// Draws the site of `seed`.
    pub fn random(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let size = [rng.random_range(36.0..50.0), rng.random_range(26.0..36.0)];
        let side_y = |rng: &mut ChaCha8Rng| rng.random_range(5.0..size[1] - 5.0);
        let (west, east) = ([5.0, side_y(&mut rng)], [size[0] - 5.0, side_y(&mut rng)]);
        let (start, goal) = if rng.random_bool(0.5) {
            (west, east)
        } else {
            (east, west)
        };
        let wanted = rng.random_range(1..=3);
        let mut buildings: Vec<Building> = Vec::new();
        for _ in 0..200 {
            if buildings.len() == wanted {
                break;
            }
            let (w, h) = (rng.random_range(6.0..14.0), rng.random_range(6.0..14.0));
            let lo = [BUILDING_GAP_M, BUILDING_GAP_M];
            let hi = [size[0] - BUILDING_GAP_M - w, size[1] - BUILDING_GAP_M - h];
            if hi[0] <= lo[0] || hi[1] <= lo[1] {
                continue;
            }
            let min = [
                rng.random_range(lo[0]..hi[0]),
                rng.random_range(lo[1]..hi[1]),
            ];
            let b = Building {
                min,
                max: [min[0] + w, min[1] + h],
                wall_db: rng.random_range(8.0..15.0),
            };
            let clear = !b.near(start, CLEAR_OF_ENDS_M)
                && !b.near(goal, CLEAR_OF_ENDS_M)
                && buildings.iter().all(|o| !b.overlaps(o, BUILDING_GAP_M));
            if clear {
                buildings.push(b);
            }
        }
        let n_aps = rng.random_range(1..=2);
        let mut aps = Vec::new();
        while aps.len() < n_aps {
            let at = [
                rng.random_range(1.0..size[0] - 1.0),
                rng.random_range(1.0..size[1] - 1.0),
            ];
            if buildings.iter().all(|b| !b.near(at, 1.0)) {
                aps.push(Ap {
                    at,
                    rss_d0_dbm: rng.random_range(-40.0..-25.0),
                });
            }
        }
        let path_loss_exponent = rng.random_range(2.6..3.4);
        // The loop starts on the side away from the goal, so it never drives the route.
        let away = (start[1] - goal[1]).atan2(start[0] - goal[0]);
        let survey = (0..LOOP_POINTS)
            .map(|k| {
                let a = away + std::f64::consts::TAU * k as f64 / LOOP_POINTS as f64;
                [
                    start[0] + LOOP_RADIUS_M * a.cos(),
                    start[1] + LOOP_RADIUS_M * a.sin(),
                ]
            })
            .chain(std::iter::once(start))
            .collect();
        let heading = (goal[1] - start[1]).atan2(goal[0] - start[0]);
        Self {
            seed,
            size,
            buildings,
            aps,
            path_loss_exponent,
            start: [start[0], start[1], heading],
            goal,
            survey,
        }
    }

    /// Straight-line distance from start to goal, m.
    pub fn span_m(&self) -> f64 {
        (self.goal[0] - self.start[0]).hypot(self.goal[1] - self.start[1])
    }

    /// The site as an `rcamp` mission file for `robot` (an absolute path, or one relative to
    /// where the file is written), its radio map with `map_mean` (`path_loss` or `constant`).
    pub fn mission_toml(&self, name: &str, robot: &Path, map_mean: &str) -> String {
        let mut s = String::new();
        // Writing into a String cannot fail.
        let _ = writeln!(
            s,
            "# A random site of the RCAMP layout benchmark (seed {}); `onboard rcamp bench` wrote it.\n\
             name = \"{name}\"\nrobot = {:?}\nseed = {}\nduration_s = 300\nkind = \"rcamp\"\n\
             start = {{ x = {:.3}, y = {:.3}, yaw = {:.4} }}\n\
             goals = [{{ x = {:.3}, y = {:.3}, tolerance_m = 0.5 }}]\n\n[world]\n\
             bounds = {{ min_x = 0.0, min_y = 0.0, max_x = {:.3}, max_y = {:.3} }}\npolygons = [",
            self.seed,
            robot.display().to_string(),
            self.seed,
            self.start[0],
            self.start[1],
            self.start[2],
            self.goal[0],
            self.goal[1],
            self.size[0],
            self.size[1],
        );
        for b in &self.buildings {
            let _ = writeln!(
                s,
                "  {{ points = [[{0:.3}, {1:.3}], [{2:.3}, {1:.3}], [{2:.3}, {3:.3}], [{0:.3}, {3:.3}]] }},",
                b.min[0], b.min[1], b.max[0], b.max[1]
            );
        }
        let _ = writeln!(
            s,
            "]\n\n[sim]\nplanner_reply_wait_ms = 60000\n\n[rcamp]\nobjective = \"hierarchical\"\n\
             rss_min_dbm = -80.0\nmap_mean = \"{map_mean}\"\nsurvey = ["
        );
        for p in &self.survey {
            let _ = writeln!(
                s,
                "  {{ x = {:.3}, y = {:.3}, tolerance_m = 0.6 }},",
                p[0], p[1]
            );
        }
        let _ = writeln!(
            s,
            "]\n\n[radio]\nchannel = {{ path_loss_exponent = {:.3} }}",
            self.path_loss_exponent
        );
        for (i, ap) in self.aps.iter().enumerate() {
            let _ = writeln!(
                s,
                "\n[[radio.aps]]\nname = \"AP{}\"\nbssid = \"02:00:00:00:00:{:02x}\"\nx_m = {:.3}\ny_m = {:.3}\nrss_d0_dbm = {:.2}",
                i + 1,
                i + 1,
                ap.at[0],
                ap.at[1],
                ap.rss_d0_dbm
            );
        }
        for b in &self.buildings {
            let c = [
                [b.min[0], b.min[1]],
                [b.max[0], b.min[1]],
                [b.max[0], b.max[1]],
                [b.min[0], b.max[1]],
            ];
            for k in 0..4 {
                let (p, q) = (c[k], c[(k + 1) % 4]);
                let _ = writeln!(
                    s,
                    "\n[[radio.walls]]\nx0_m = {:.3}\ny0_m = {:.3}\nx1_m = {:.3}\ny1_m = {:.3}\nattenuation_db = {:.2}",
                    p[0], p[1], q[0], q[1], b.wall_db
                );
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_are_reproducible_and_keep_their_rules() {
        for seed in 0..200 {
            let l = Layout::random(seed);
            assert_eq!(l, Layout::random(seed));
            assert!((1..=3).contains(&l.buildings.len()), "seed {seed}");
            assert!((1..=2).contains(&l.aps.len()));
            assert!(l.span_m() > 20.0, "start and goal on opposite sides");
            for (i, b) in l.buildings.iter().enumerate() {
                assert!(!b.near([l.start[0], l.start[1]], CLEAR_OF_ENDS_M));
                assert!(!b.near(l.goal, CLEAR_OF_ENDS_M));
                for o in &l.buildings[i + 1..] {
                    assert!(!b.overlaps(o, BUILDING_GAP_M));
                }
                for p in &l.survey {
                    assert!(!b.near(*p, 1.0), "the loop is clear of buildings");
                }
            }
            // The loop never heads towards the goal first, and it comes back to the start.
            let first = l.survey[0];
            let d = |p: [f64; 2]| (p[0] - l.goal[0]).hypot(p[1] - l.goal[1]);
            assert!(d(first) > d([l.start[0], l.start[1]]));
            assert_eq!(l.survey.last(), Some(&[l.start[0], l.start[1]]));
        }
        assert_ne!(Layout::random(1), Layout::random(2));
    }

    #[test]
    fn a_layout_is_a_valid_mission() {
        let dir = std::env::temp_dir().join(format!("layout-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let robot = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/robots/ugv.toml");
        for seed in [3, 17, 40] {
            let path = dir.join(format!("l{seed}.toml"));
            std::fs::write(
                &path,
                Layout::random(seed).mission_toml("l", &robot, "path_loss"),
            )
            .expect("write");
            let (m, _) = settings::load_mission(&path).expect("a valid mission");
            assert_eq!(m.seed, seed);
            let r = m.radio.expect("radio");
            assert_eq!(r.walls.len(), 4 * Layout::random(seed).buildings.len());
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
