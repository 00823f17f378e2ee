//! A picture of a mission: the world's obstacles, the plans received, and the path driven.

use std::fmt::Write as _;
use std::path::Path;

use settings::MissionConfig;
use settings::world::Obstacle;

/// What a mission drew.
#[derive(Debug, Default)]
pub struct MissionTrace {
    /// True positions, sampled.
    pub driven: Vec<(f64, f64)>,
    /// Every plan received, in order.
    pub plans: Vec<Vec<(f64, f64)>>,
    /// Obstacles that appeared during the run.
    pub added: Vec<settings::world::Circle>,
}

/// Writes the picture of `mission` with `trace` as SVG.
pub fn write_mission_svg(
    path: &Path,
    mission: &MissionConfig,
    robot_radius: f64,
    trace: &MissionTrace,
) -> std::io::Result<()> {
    let b = &mission.world.bounds;
    let scale = 800.0 / (b.max_x - b.min_x).max(b.max_y - b.min_y);
    let (w, h) = ((b.max_x - b.min_x) * scale, (b.max_y - b.min_y) * scale);
    // World (ENU, y up) to SVG (y down).
    let px = |x: f64| (x - b.min_x) * scale;
    let py = |y: f64| (b.max_y - y) * scale;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.1} {h:.1}">"#
    );
    let _ = writeln!(
        s,
        r##"<rect width="100%" height="100%" fill="#f7f7f2" stroke="#333"/>"##
    );
    for o in mission.world.initial_obstacles() {
        match o {
            Obstacle::Circle(c) => {
                let _ = writeln!(
                    s,
                    r##"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" fill="#8c7b6b"/>"##,
                    px(c.x),
                    py(c.y),
                    c.r * scale
                );
            }
            Obstacle::Polygon(p) => {
                let pts: Vec<String> = p
                    .points
                    .iter()
                    .map(|q| format!("{:.1},{:.1}", px(q[0]), py(q[1])))
                    .collect();
                let _ = writeln!(
                    s,
                    r##"<polygon points="{}" fill="#6b7b8c"/>"##,
                    pts.join(" ")
                );
            }
        }
    }
    for c in &trace.added {
        let _ = writeln!(
            s,
            r##"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" fill="#c0392b" fill-opacity="0.8"/>"##,
            px(c.x),
            py(c.y),
            c.r * scale
        );
    }
    let polyline = |s: &mut String, pts: &[(f64, f64)], style: &str| {
        let p: Vec<String> = pts
            .iter()
            .map(|(x, y)| format!("{:.1},{:.1}", px(*x), py(*y)))
            .collect();
        let _ = writeln!(
            s,
            r#"<polyline points="{}" fill="none" {style}/>"#,
            p.join(" ")
        );
    };
    let n = trace.plans.len();
    for (i, plan) in trace.plans.iter().enumerate() {
        let last = i + 1 == n;
        let style = if last {
            r##"stroke="#2e86c1" stroke-width="2" stroke-dasharray="6 4""##
        } else {
            r##"stroke="#aab7c4" stroke-width="1.5" stroke-dasharray="4 4""##
        };
        polyline(&mut s, plan, style);
    }
    // The driven path with the robot's footprint as a translucent band.
    polyline(
        &mut s,
        &trace.driven,
        &format!(
            r##"stroke="#27ae60" stroke-opacity="0.25" stroke-width="{:.1}" stroke-linecap="round""##,
            2.0 * robot_radius * scale
        ),
    );
    polyline(
        &mut s,
        &trace.driven,
        r##"stroke="#1e8449" stroke-width="2""##,
    );
    let st = mission.start;
    let _ = writeln!(
        s,
        r##"<circle cx="{:.1}" cy="{:.1}" r="6" fill="#1e8449"/>"##,
        px(st.x),
        py(st.y)
    );
    for g in &mission.goals {
        let _ = writeln!(
            s,
            r##"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" fill="none" stroke="#c0392b" stroke-width="3"/>"##,
            px(g.x),
            py(g.y),
            (g.tolerance_m * scale).max(6.0)
        );
    }
    let _ = writeln!(
        s,
        r##"<text x="8" y="18" font-family="sans-serif" font-size="14" fill="#333">{}: driven (green), plans (blue, last dashed), debris (red)</text>"##,
        mission.name
    );
    s.push_str("</svg>\n");
    std::fs::write(path, s)
}
