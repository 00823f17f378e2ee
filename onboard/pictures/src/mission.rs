//! Pictures of a mission from its configuration (`settings`) and what the run recorded: the
//! world's obstacles, the plans received, the path driven, start and goals; the formation-carry
//! variant with every robot's planned and driven path; the mission world over a radio map.

use settings::MissionConfig;
use settings::world::{Circle, Obstacle};

use crate::style::{GOAL, OBSTACLE, palette};
use crate::world::{Disc, Marker, MarkerKind, NamedPath, Polygon, WorldPicture};
use crate::{Point, RadioMapPicture};

/// What a mission run leaves for its picture.
#[derive(Debug, Default)]
pub struct MissionTrace {
    /// True positions, sampled (at most [`MAX_DRIVEN`] through [`Self::push_driven`]).
    pub driven: Vec<(f64, f64)>,
    /// The plans received, in order (at most [`MAX_PLANS`] through [`Self::push_plan`]).
    pub plans: Vec<Vec<(f64, f64)>>,
    /// Obstacles that appeared during the run.
    pub added: Vec<Circle>,
}

/// Positions and plans a trace holds at most: a picture needs no more, and a run of any length
/// (the soak: 10^7 cycles) keeps its memory bounded.
pub const MAX_DRIVEN: usize = 50_000;
/// Plans a trace holds at most (the first plans and the newest are kept).
pub const MAX_PLANS: usize = 500;

impl MissionTrace {
    /// Adds a sampled true position; at [`MAX_DRIVEN`], every second one held is dropped, so a
    /// long run is drawn whole, its older parts at a coarser step.
    pub fn push_driven(&mut self, p: (f64, f64)) {
        if self.driven.len() >= MAX_DRIVEN {
            let mut k = 0;
            self.driven.retain(|_| {
                k += 1;
                k % 2 == 1
            });
        }
        self.driven.push(p);
    }

    /// Adds a received plan; past [`MAX_PLANS`], the oldest plan after the first half is
    /// dropped (the picture draws old plans faintly and the newest strongly).
    pub fn push_plan(&mut self, plan: Vec<(f64, f64)>) {
        if self.plans.len() >= MAX_PLANS {
            self.plans.remove(MAX_PLANS / 2);
        }
        self.plans.push(plan);
    }
}

/// Colours of debris, plans and the driven path.
const DEBRIS: [u8; 3] = [192, 57, 43];
const OLD_PLAN: [u8; 3] = [120, 140, 165];
const LAST_PLAN: [u8; 3] = [0, 114, 178];
const DRIVEN: [u8; 3] = [0, 158, 115];

fn xy(points: &[(f64, f64)]) -> Vec<Point> {
    points.iter().map(|&(x, y)| [x, y]).collect()
}

/// The mission's box, initial obstacles and goals (rings of their tolerance and crosses).
fn world_of(mission: &MissionConfig, title: String) -> WorldPicture {
    let b = &mission.world.bounds;
    let mut pic = WorldPicture::new(title, [[b.min_x, b.min_y], [b.max_x, b.max_y]]);
    for o in mission.world.initial_obstacles() {
        match o {
            Obstacle::Circle(c) => pic
                .discs
                .push(Disc::filled([c.x, c.y], c.r, OBSTACLE).labelled("obstacle")),
            Obstacle::Polygon(p) => pic.polygons.push(Polygon {
                points: p.points,
                colour: OBSTACLE,
                label: "obstacle".into(),
            }),
        }
    }
    for g in &mission.goals {
        pic.discs.push(Disc::ring([g.x, g.y], g.tolerance_m, GOAL));
        pic.markers
            .push(Marker::new(MarkerKind::Goal, [g.x, g.y], "goal"));
    }
    pic
}

/// The picture of a UGV mission: obstacles (debris that appeared during the run in red), the
/// robot's footprint along the driven path as a pale band, every plan thin and dashed over it
/// (the last one darker), the driven path, start and goals.
pub fn mission_picture(
    mission: &MissionConfig,
    robot_radius_m: f64,
    trace: &MissionTrace,
) -> WorldPicture {
    let mut pic = world_of(mission, format!("mission {}", mission.name));
    for c in &trace.added {
        pic.discs.push(
            Disc::filled([c.x, c.y], c.r, DEBRIS)
                .opacity(0.8)
                .labelled("debris (appeared)"),
        );
    }
    let driven = xy(&trace.driven);
    let footprint_px = pic.px_per_m() * 2.0 * robot_radius_m;
    if footprint_px >= 3.0 {
        let mut band = NamedPath::solid("robot footprint", driven.clone(), [200, 235, 215]);
        band.style.width_px = footprint_px.round() as u32;
        pic.paths.push(band);
    }
    let n = trace.plans.len();
    for (i, plan) in trace.plans.iter().enumerate() {
        pic.paths.push(if i + 1 == n {
            NamedPath::dashed("last plan", xy(plan), LAST_PLAN).width(2)
        } else {
            NamedPath::dashed("earlier plans", xy(plan), OLD_PLAN)
        });
    }
    pic.paths.push(NamedPath::solid("driven", driven, DRIVEN));
    let st = mission.start;
    pic.markers
        .insert(0, Marker::new(MarkerKind::Start, [st.x, st.y], "start"));
    pic
}

/// The picture of a formation-carry mission: obstacles, every robot's planned slot path dashed
/// and driven path solid in its colour, with its disc (radius `robot_radius_m`) at the start
/// and the end of the drive.
pub fn carry_picture(
    mission: &MissionConfig,
    obstacles: &[Circle],
    robot_radius_m: f64,
    planned: &[Vec<Point>],
    driven: &[Vec<Point>],
) -> WorldPicture {
    let mut pic = world_of(mission, format!("formation carry {}", mission.name));
    pic.discs.extend(
        obstacles
            .iter()
            .map(|c| Disc::filled([c.x, c.y], c.r, OBSTACLE).labelled("obstacle")),
    );
    for (i, p) in planned.iter().enumerate() {
        pic.paths
            .push(NamedPath::dashed(format!("robot {i} planned"), p.clone(), palette(i)).width(2));
    }
    for (i, p) in driven.iter().enumerate() {
        pic.paths.push(NamedPath::solid(
            format!("robot {i} driven"),
            p.clone(),
            palette(i),
        ));
        for q in [p.first(), p.last()].into_iter().flatten() {
            pic.discs.push(Disc::ring(*q, robot_radius_m, palette(i)));
        }
    }
    pic
}

impl RadioMapPicture {
    /// Adds the mission's buildings (polygon obstacles), radio walls and APs.
    pub fn add_mission_world(&mut self, mission: &MissionConfig) {
        for o in mission.world.initial_obstacles() {
            if let Obstacle::Polygon(p) = o {
                self.buildings.push(p.points);
            }
        }
        if let Some(r) = &mission.radio {
            self.aps.extend(r.aps.iter().map(|a| [a.x_m, a.y_m]));
            self.walls
                .extend(r.walls.iter().map(|w| [[w.x0_m, w.y0_m], [w.x1_m, w.y1_m]]));
        }
    }
}
