//! SVG pictures of a world, the planner's tree(s) and formation snapshots along the path, in the
//! style of annex A's figures (clearance disks in blue with a black centre, robots as green
//! squares, tree nodes as blue marks).

use crate::rrt::PlanResult;
use crate::state::State;
use crate::world::World;
use std::fmt::Write;

/// What to draw and how large.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SvgOptions {
    /// Pixels per metre.
    pub px_per_m: f64,
    /// Margin around the world's box, m.
    pub margin_m: f64,
    /// Whether to draw the tree(s).
    pub draw_tree: bool,
    /// At most this many tree edges are drawn (the first ones), so huge LI-RRT trees stay
    /// viewable.
    pub max_tree_edges: usize,
    /// A formation snapshot every this many path states (0: none).
    pub snapshot_every: usize,
}

impl Default for SvgOptions {
    fn default() -> Self {
        // Chosen: 30 px/m gives a 720 px picture of the 20 m square plus margins; a snapshot
        // every 25 states is every 5 s of motion at the 0.2 s step.
        Self {
            px_per_m: 30.0,
            margin_m: 2.0,
            draw_tree: true,
            max_tree_edges: 20_000,
            snapshot_every: 25,
        }
    }
}

/// Maps world metres to picture pixels (y up in the world, down in SVG).
struct View {
    x0: f64,
    y1: f64,
    s: f64,
}

impl View {
    fn x(&self, x: f64) -> f64 {
        (x - self.x0) * self.s
    }
    fn y(&self, y: f64) -> f64 {
        (self.y1 - y) * self.s
    }
}

/// Draws the world and, when given, the plan's tree(s), path and formation snapshots.
pub fn render_svg(world: &World, plan: Option<&PlanResult>, opts: &SvgOptions) -> String {
    let (mut lo, mut hi) = world.bounds();
    let reach = world.formation.iter().map(|d| d.norm()).fold(0.0, f64::max);
    lo = [lo[0] - reach - opts.margin_m, lo[1] - reach - opts.margin_m];
    hi = [hi[0] + reach + opts.margin_m, hi[1] + reach + opts.margin_m];
    let s = if opts.px_per_m.is_finite() && opts.px_per_m > 0.0 {
        opts.px_per_m
    } else {
        30.0
    };
    let v = View {
        x0: lo[0],
        y1: hi[1],
        s,
    };
    let (w, h) = ((hi[0] - lo[0]) * s, (hi[1] - lo[1]) * s);
    let mut out = String::new();
    // Writing into a String cannot fail, so the fmt::Results below are ignored.
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.1} {h:.1}">"#
    );
    let _ = writeln!(
        out,
        r##"<rect width="100%" height="100%" fill="#ffffff"/>"##
    );
    let _ = writeln!(
        out,
        r##"<g fill="#9ecae1" fill-opacity="0.6" stroke="#3182bd" stroke-width="0.8">"##
    );
    for o in &world.obstacles {
        let _ = writeln!(
            out,
            r#"<circle cx="{:.2}" cy="{:.2}" r="{:.2}"/>"#,
            v.x(o.x),
            v.y(o.y),
            (o.r + world.clearance) * s
        );
    }
    let _ = writeln!(out, "</g>");
    let _ = writeln!(out, r##"<g fill="#000000">"##);
    for o in &world.obstacles {
        let r = (o.r * s).max(1.5);
        let _ = writeln!(
            out,
            r#"<circle cx="{:.2}" cy="{:.2}" r="{r:.2}"/>"#,
            v.x(o.x),
            v.y(o.y)
        );
    }
    let _ = writeln!(out, "</g>");
    if let Some(p) = plan {
        if opts.draw_tree {
            draw_trees(&mut out, &v, p, opts);
        }
        draw_path(&mut out, &v, world, &p.path, opts);
    }
    for (pose, colour) in [(&world.start, "#31a354"), (&world.goal, "#e6550d")] {
        let st = State::in_formation(*pose, &world.formation);
        draw_formation(&mut out, &v, &st, colour, 1.0);
    }
    let _ = writeln!(out, "</svg>");
    out
}

fn draw_trees(out: &mut String, v: &View, p: &PlanResult, opts: &SvgOptions) {
    let mut budget = opts.max_tree_edges;
    for tree in &p.trees {
        let mut d = String::new();
        for (i, parent) in tree.parents.iter().enumerate() {
            let Some(par) = parent else { continue };
            if budget == 0 {
                break;
            }
            budget -= 1;
            let (Some(a), Some(b)) = (tree.poses.get(*par as usize), tree.poses.get(i)) else {
                continue;
            };
            let _ = write!(
                d,
                "M{:.1} {:.1}L{:.1} {:.1}",
                v.x(a.x),
                v.y(a.y),
                v.x(b.x),
                v.y(b.y)
            );
        }
        let _ = writeln!(
            out,
            r##"<path d="{d}" stroke="#636363" stroke-width="0.6" fill="none"/>"##
        );
        if tree.poses.len() <= 5000 {
            let _ = writeln!(out, r##"<g fill="#3182bd">"##);
            for n in &tree.poses {
                let (x, y) = (v.x(n.x), v.y(n.y));
                let _ = writeln!(out, r#"<path d="M{:.1} {:.1}l3 5h-6z"/>"#, x, y - 3.0);
            }
            let _ = writeln!(out, "</g>");
        }
    }
}

fn draw_path(out: &mut String, v: &View, world: &World, path: &[State], opts: &SvgOptions) {
    if path.is_empty() {
        return;
    }
    for i in 0..world.formation.len() {
        let pts: Vec<String> = path
            .iter()
            .filter_map(|s| s.robot(i))
            .map(|p| format!("{:.1},{:.1}", v.x(p[0]), v.y(p[1])))
            .collect();
        let _ = writeln!(
            out,
            r##"<polyline points="{}" stroke="#74c476" stroke-width="1" fill="none"/>"##,
            pts.join(" ")
        );
    }
    let pts: Vec<String> = path
        .iter()
        .map(|s| s.pose())
        .map(|p| format!("{:.1},{:.1}", v.x(p.x), v.y(p.y)))
        .collect();
    let _ = writeln!(
        out,
        r##"<polyline points="{}" stroke="#de2d26" stroke-width="1.5" fill="none"/>"##,
        pts.join(" ")
    );
    if opts.snapshot_every > 0 {
        for s in path.iter().step_by(opts.snapshot_every) {
            draw_formation(out, v, s, "#31a354", 0.8);
        }
    }
}

fn draw_formation(out: &mut String, v: &View, s: &State, colour: &str, opacity: f64) {
    let robots: Vec<[f64; 2]> = (0..s.robots()).filter_map(|i| s.robot(i)).collect();
    // The virtual structure as spokes from its origin to every robot.
    let c = s.pose();
    let mut d = String::new();
    for p in &robots {
        let _ = write!(
            d,
            "M{:.1} {:.1}L{:.1} {:.1}",
            v.x(c.x),
            v.y(c.y),
            v.x(p[0]),
            v.y(p[1])
        );
    }
    let _ = writeln!(
        out,
        r#"<path d="{d}" stroke="{colour}" stroke-opacity="{opacity}" stroke-width="0.6" fill="none"/>"#
    );
    for p in &robots {
        let _ = writeln!(
            out,
            r#"<rect x="{:.1}" y="{:.1}" width="5" height="5" fill="{colour}" fill-opacity="{opacity}"/>"#,
            v.x(p[0]) - 2.5,
            v.y(p[1]) - 2.5
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rrt::{PlanConfig, plan};
    use crate::world::random_world;

    #[test]
    fn picture_holds_world_tree_and_path() {
        let world = random_world(15, 5).expect("world");
        let r = plan(&world, &PlanConfig::default()).expect("plan");
        assert!(r.success);
        let svg = render_svg(&world, Some(&r), &SvgOptions::default());
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        // One clearance disk and one centre dot per obstacle.
        assert_eq!(svg.matches("<circle").count(), 2 * world.obstacles.len());
        // Robot trajectories and the virtual structure's path.
        assert_eq!(svg.matches("<polyline").count(), world.formation.len() + 1);
        let snapshots = r.path.len().div_ceil(25) + 2;
        assert_eq!(
            svg.matches("<rect x=").count(),
            snapshots * world.formation.len()
        );
        let bare = render_svg(&world, None, &SvgOptions::default());
        assert!(!bare.contains("<polyline"));
    }
}
