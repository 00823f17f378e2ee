//! The picture of a formation plan (annex A's figures): obstacles with their clearance halos,
//! the RRT tree(s) as thin grey segments, every robot's planned slot path dashed, the virtual
//! structure's path, and the formation's robot discs at the start, the goal and along the path.

use formation::{PlanResult, State, World};

use crate::Point;
use crate::style::palette;
use crate::world::{Disc, Marker, MarkerKind, NamedPath, WorldPicture};

/// What the formation picture includes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FormationPictureOptions {
    /// Margin around the world's box and the formation's reach, m.
    pub margin_m: f64,
    /// At most this many tree edges are drawn (the first ones), so huge LI-RRT trees stay
    /// viewable.
    pub max_tree_edges: usize,
    /// A formation snapshot every this many path states (0: none).
    pub snapshot_every: usize,
    /// Radius of a robot's disc, m.
    pub robot_radius_m: f64,
}

impl Default for FormationPictureOptions {
    fn default() -> Self {
        // Chosen: 2 m of margin as before; a snapshot every 25 states is every 5 s of motion at
        // the 0.2 s step; 0.2 m discs stay apart at annex A's 1 m formation spacing.
        Self {
            margin_m: 2.0,
            max_tree_edges: 20_000,
            snapshot_every: 25,
            robot_radius_m: 0.2,
        }
    }
}

/// Light blue halos and black cores, as in annex A.
const HALO: [u8; 3] = [158, 202, 225];
const CORE: [u8; 3] = [0, 0, 0];
const STRUCTURE: [u8; 3] = [222, 45, 38];

fn robots(s: &State) -> impl Iterator<Item = (usize, Point)> + '_ {
    (0..s.robots()).filter_map(|i| s.robot(i).map(|p| (i, p)))
}

/// The picture of `world` and, when given, the plan's trees, paths and snapshots.
pub fn formation_plan_picture(
    world: &World,
    plan: Option<&PlanResult>,
    opts: &FormationPictureOptions,
) -> WorldPicture {
    let (lo, hi) = world.bounds();
    let reach = world.formation.iter().map(|d| d.norm()).fold(0.0, f64::max);
    let m = reach + opts.margin_m.max(0.0);
    let title = match plan {
        Some(p) => format!(
            "{} plan: {}, {} nodes, path {:.1} m",
            p.method.name(),
            if p.success { "found" } else { "not found" },
            p.nodes,
            p.path_length_m
        ),
        None => "formation world".to_string(),
    };
    let mut pic = WorldPicture::new(title, [[lo[0] - m, lo[1] - m], [hi[0] + m, hi[1] + m]]);
    for o in &world.obstacles {
        pic.discs.push(
            Disc::filled([o.x, o.y], o.r + world.clearance, HALO)
                .opacity(0.6)
                .labelled("clearance"),
        );
    }
    for o in &world.obstacles {
        pic.discs
            .push(Disc::filled([o.x, o.y], o.r, CORE).labelled("obstacle"));
    }
    let r = opts.robot_radius_m;
    let formation_discs = |s: &State, label: &str| -> Vec<Disc> {
        robots(s)
            .map(|(i, p)| Disc::ring(p, r, palette(i)).labelled(label))
            .collect()
    };
    for (pose, label) in [
        (&world.start, "start formation"),
        (&world.goal, "goal formation"),
    ] {
        let st = State::in_formation(*pose, &world.formation);
        pic.discs.extend(formation_discs(&st, label));
    }
    pic.markers
        .push(Marker::new(MarkerKind::Start, world.start.xy(), "start"));
    pic.markers
        .push(Marker::new(MarkerKind::Goal, world.goal.xy(), "goal"));
    let Some(p) = plan else { return pic };
    pic.segments = p
        .trees
        .iter()
        .flat_map(|t| {
            t.parents.iter().enumerate().filter_map(|(i, parent)| {
                let a = t.poses.get((*parent)? as usize)?;
                let b = t.poses.get(i)?;
                Some([a.xy(), b.xy()])
            })
        })
        .take(opts.max_tree_edges)
        .collect();
    pic.segments_label = "RRT tree".into();
    if opts.snapshot_every > 0 {
        for s in p.path.iter().step_by(opts.snapshot_every) {
            pic.discs.extend(formation_discs(s, "formation snapshot"));
        }
    }
    for i in 0..world.formation.len() {
        let slots = p.path.iter().filter_map(|s| s.robot(i)).collect();
        pic.paths
            .push(NamedPath::dashed(format!("robot {i} slot"), slots, palette(i)).width(2));
    }
    let centre = p.path.iter().map(|s| s.pose().xy()).collect();
    pic.paths
        .push(NamedPath::solid("virtual structure", centre, STRUCTURE));
    pic
}
