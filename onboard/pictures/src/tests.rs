//! The pictures are written, decode, have the size they claim, and show their title, legend
//! names, colour-bar units and shapes.

use std::path::{Path, PathBuf};

use super::*;

/// A scratch file; with `PICTURES_TEST_OUT=DIR` the pictures are kept in DIR to look at.
fn tmp(name: &str) -> PathBuf {
    match std::env::var_os("PICTURES_TEST_OUT") {
        Some(dir) => PathBuf::from(dir).join(name),
        None => std::env::temp_dir().join(format!("pictures-{}-{name}", std::process::id())),
    }
}

fn done(file: PathBuf) {
    if std::env::var_os("PICTURES_TEST_OUT").is_none() {
        let _ = std::fs::remove_file(file);
    }
}

/// Decodes a PNG file: its size and RGB pixels.
fn decode_png(path: &Path) -> image::RgbImage {
    let bytes = std::fs::read(path).expect("written");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
        .expect("decodes")
        .to_rgb8()
}

/// A 40 m × 30 m map: the mean rises to the east, the variance to the north.
fn ramp_map() -> RadioMapPicture {
    let grid = HeatGrid {
        origin_m: [0.0, 0.0],
        cell_m: 0.5,
        nx: 80,
        ny: 60,
    };
    let n = grid.nx * grid.ny;
    let mean = (0..n).map(|k| -95.0 + (k % grid.nx) as f64 * 0.6).collect();
    let var = (0..n).map(|k| (k / grid.nx) as f64 * 0.4).collect();
    let mut m = RadioMapPicture::new("radio map test", grid, mean, var);
    m.paths = vec![
        NamedPath::solid(
            "RCAMP",
            vec![[4.0, 13.0], [20.0, 25.0], [36.0, 13.0]],
            palette(0),
        ),
        NamedPath::solid(
            "baseline",
            vec![[4.0, 13.0], [20.0, 3.0], [36.0, 13.0]],
            palette(1),
        ),
    ];
    m.aps = vec![[20.0, 28.5]];
    m.buildings = vec![vec![[14.0, 8.0], [26.0, 8.0], [26.0, 20.0], [14.0, 20.0]]];
    m.walls = vec![[[14.0, 8.0], [26.0, 8.0]]];
    m
}

/// The trimmed contents of every `<text>` element of an SVG document.
fn texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let body = &t[t.find('>')? + 1..];
            Some(body[..body.find("</text>")?].trim().to_string())
        })
        .collect()
}

/// Whether the SVG shows `text` as one of its text elements.
fn shows(svg: &str, text: &str) -> bool {
    texts(svg).iter().any(|t| t == text)
}

/// Asserts that the SVG shows every one of `wanted` as a text element.
fn assert_shows(svg: &str, wanted: &[&str]) {
    for text in wanted {
        assert!(shows(svg, text), "{text:?} missing in {:?}", texts(svg));
    }
}

fn is_dark(p: &image::Rgb<u8>) -> bool {
    p.0.iter().all(|&c| c < 90)
}

#[test]
fn radio_map_png_decodes_at_its_size_with_both_colour_maps() {
    let pic = ramp_map();
    let file = tmp("radio_map.png");
    write(&file, &pic).expect("writes");
    let img = decode_png(&file);
    assert_eq!(img.dimensions(), pic.size());
    let (w, h) = pic.size();
    assert!(w > 1000 && h > 400, "two panels side by side: {w} x {h}");
    // Somewhere in each half there are viridis purples (mean) and inferno near-blacks (var).
    let count = |x0: u32, x1: u32, f: &dyn Fn(&image::Rgb<u8>) -> bool| {
        (x0..x1)
            .flat_map(|x| (0..h).map(move |y| (x, y)))
            .filter(|&(x, y)| f(img.get_pixel(x, y)))
            .count()
    };
    let purple = |p: &image::Rgb<u8>| p.0[0] < 90 && p.0[1] < 30 && p.0[2] > 70;
    assert!(count(0, w / 2, &purple) > 1000, "the mean panel is viridis");
    let near_black = |p: &image::Rgb<u8>| p.0[0] < 20 && p.0[1] < 20 && p.0[2] < 40;
    assert!(
        count(w / 2, w, &near_black) > 1000,
        "the variance panel is inferno"
    );
    // The title's text is drawn in the top strip: dark pixels there come only from the font.
    let title_px = (0..w)
        .flat_map(|x| (0..20).map(move |y| (x, y)))
        .filter(|&(x, y)| is_dark(img.get_pixel(x, y)))
        .count();
    assert!(title_px > 50, "title text rendered: {title_px} dark px");
    done(file);
}

#[test]
fn radio_map_svg_names_runs_units_and_aps() {
    let svg = render_svg(&ramp_map()).expect("draws");
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert_shows(
        &svg,
        &[
            "radio map test",
            "RCAMP",
            "baseline",
            "access point",
            "building",
            "wall",
            "mean (dBm)",
            "variance (dB²)",
            "x (m)",
            "y (m)",
        ],
    );
    // 80 × 60 cells per panel, plus the colour bars.
    assert!(svg.matches("<rect").count() >= 2 * 80 * 60);
    assert!(svg.contains("<polyline") || svg.contains("<path"));
    // Legend drawn once (on the variance panel), paths drawn in both panels.
    assert_eq!(texts(&svg).iter().filter(|t| *t == "RCAMP").count(), 1);
}

#[test]
fn radio_map_refuses_mismatched_data() {
    let mut pic = ramp_map();
    pic.var.pop();
    assert!(matches!(
        write(&tmp("bad.png"), &pic),
        Err(PictureError::Empty(_))
    ));
    assert!(!tmp("bad.png").exists(), "no file for a bad picture");
    pic.grid.nx = 0;
    assert!(render_svg(&pic).is_err());
}

fn rss_picture() -> SeriesPicture {
    SeriesPicture::new(
        "link RSS",
        vec![
            Series {
                name: "baseline".into(),
                points: (0..=120)
                    .map(|t| (t as f64, -50.0 - t as f64 * 0.4))
                    .collect(),
            },
            Series {
                name: "RCAMP".into(),
                points: (0..=100).map(|t| (t as f64, -60.0)).collect(),
            },
        ],
        Some(-85.0),
    )
}

#[test]
fn rss_series_png_and_svg() {
    let pic = rss_picture();
    let file = tmp("rss.png");
    write(&file, &pic).expect("writes");
    let img = decode_png(&file);
    assert_eq!(img.dimensions(), pic.size());
    // The RCAMP line at -60 dBm is palette(1) (second series).
    let c = palette(1);
    let hits = img.pixels().filter(|p| p.0 == c).count();
    assert!(hits > 300, "the RCAMP line is drawn: {hits} px");
    let svg = render_svg(&pic).expect("draws");
    assert_shows(
        &svg,
        &[
            "link RSS",
            "RCAMP",
            "baseline",
            "link threshold -85 dBm",
            "time (s)",
            "RSS (dBm)",
        ],
    );
    assert!(svg.matches("<polyline").count() >= 2);
    done(file);
}

#[test]
fn empty_or_unknown_pictures_are_refused() {
    let empty = SeriesPicture::new("none", vec![], None);
    assert!(matches!(render_svg(&empty), Err(PictureError::Empty(_))));
    let nan = SeriesPicture::new(
        "nan",
        vec![Series {
            name: "x".into(),
            points: vec![(f64::NAN, -50.0)],
        }],
        None,
    );
    assert!(render_rgb(&nan).is_err());
    let e = write(Path::new("/tmp/picture.jpg"), &rss_picture()).expect_err("jpg");
    assert!(matches!(e, PictureError::UnknownFormat { .. }));
    assert!(e.to_string().contains("picture.jpg"));
    assert_eq!(Format::of(Path::new("a/B.SVG")), Some(Format::Svg));
    let flat = WorldPicture::new("flat", [[0.0, 0.0], [10.0, 0.0]]);
    assert!(render_svg(&flat).is_err());
    let e = write(Path::new("/nonexistent-dir/x.png"), &rss_picture()).expect_err("no dir");
    assert!(e.to_string().contains("/nonexistent-dir/x.png"), "{e}");
}

fn demo_mission() -> settings::MissionConfig {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/missions/demo.toml");
    settings::load_mission(&path).expect("demo mission loads").0
}

#[test]
fn mission_picture_shows_obstacles_plans_driven_path_start_and_goal() {
    let mission = demo_mission();
    let trace = MissionTrace {
        driven: vec![(mission.start.x, mission.start.y), (5.0, 5.0), (9.0, 7.0)],
        plans: vec![vec![(1.0, 1.0), (8.0, 8.0)], vec![(2.0, 2.0), (9.0, 7.0)]],
        added: vec![settings::world::Circle {
            x: 6.0,
            y: 6.0,
            r: 0.5,
        }],
    };
    let pic = mission_picture(&mission, 0.3, &trace);
    let labels = pic.legend_labels();
    for l in [
        "driven",
        "last plan",
        "earlier plans",
        "robot footprint",
        "start",
        "goal",
    ] {
        assert!(labels.iter().any(|x| x == l), "{l:?} not in {labels:?}");
    }
    let svg = render_svg(&pic).expect("draws");
    assert!(shows(&svg, &format!("mission {}", mission.name)));
    assert_shows(&svg, &labels.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(svg.contains("<circle"), "obstacle and goal discs");
    assert!(svg.contains("<polyline"), "paths");
    let file = tmp("mission.svg");
    write(&file, &pic).expect("writes");
    assert_eq!(std::fs::read_to_string(&file).expect("written"), svg);
    done(file);
}

#[test]
fn carry_picture_names_every_robot() {
    let mission = demo_mission();
    let planned = vec![vec![[1.0, 1.0], [5.0, 5.0]], vec![[1.0, 2.0], [5.0, 6.0]]];
    let driven = vec![vec![[1.0, 1.0], [4.9, 5.1]], vec![[1.0, 2.0], [5.1, 6.0]]];
    let obstacles = [settings::world::Circle {
        x: 3.0,
        y: 3.0,
        r: 0.4,
    }];
    let pic = carry_picture(&mission, &obstacles, 0.25, &planned, &driven);
    let svg = render_svg(&pic).expect("draws");
    assert_shows(
        &svg,
        &[
            "robot 0 planned",
            "robot 1 planned",
            "robot 0 driven",
            "robot 1 driven",
            "obstacle",
        ],
    );
    // Start and end ring per robot, plus the obstacle.
    assert!(svg.matches("<circle").count() >= 5);
}

#[test]
fn formation_plan_picture_has_tree_snapshots_and_slot_paths() {
    let world = formation::random_world(15, 5).expect("world");
    let plan = formation::plan(&world, &formation::PlanConfig::default()).expect("plan");
    assert!(plan.success);
    let opts = FormationPictureOptions::default();
    let pic = formation_plan_picture(&world, Some(&plan), &opts);
    assert!(!pic.segments.is_empty(), "the RRT tree");
    let robots = world.formation.len();
    let snapshots = plan.path.len().div_ceil(opts.snapshot_every);
    // Halo and core per obstacle, the start and goal formations and the snapshots.
    assert_eq!(
        pic.discs.len(),
        2 * world.obstacles.len() + (2 + snapshots) * robots
    );
    assert_eq!(pic.paths.len(), robots + 1);
    let svg = render_svg(&pic).expect("draws");
    assert_shows(
        &svg,
        &[
            "RRT tree",
            "robot 0 slot",
            "virtual structure",
            "obstacle",
            "clearance",
        ],
    );
    assert!(svg.matches("<circle").count() >= pic.discs.len());
    let file = tmp("formation.png");
    write(&file, &pic).expect("writes");
    assert_eq!(decode_png(&file).dimensions(), pic.size());
    done(file);
    let bare = formation_plan_picture(&world, None, &opts);
    assert!(bare.paths.is_empty() && bare.segments.is_empty());
}

#[test]
fn a_trace_of_any_length_stays_bounded_and_keeps_both_ends() {
    let mut t = MissionTrace::default();
    for k in 0..1_000_000 {
        t.push_driven((k as f64, 0.0));
    }
    assert!(t.driven.len() <= crate::mission::MAX_DRIVEN);
    assert!(t.driven.len() > crate::mission::MAX_DRIVEN / 2);
    assert_eq!(t.driven[0], (0.0, 0.0));
    assert_eq!(t.driven.last(), Some(&(999_999.0, 0.0)));
    assert!(t.driven.windows(2).all(|w| w[0].0 < w[1].0), "in order");
    for k in 0..2_000 {
        t.push_plan(vec![(k as f64, 1.0)]);
    }
    assert_eq!(t.plans.len(), crate::mission::MAX_PLANS);
    assert_eq!(
        (t.plans[0][0].0, t.plans[t.plans.len() - 1][0].0),
        (0.0, 1999.0)
    );
}
