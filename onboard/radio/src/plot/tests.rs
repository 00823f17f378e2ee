//! The pictures: pixels where they belong, and PNG files that decode.

use super::*;
use crate::geom::GridSpec;
use crate::wmg::RadioMap;

fn ramp_map() -> RadioMap {
    let grid = GridSpec {
        origin_m: [0.0, 0.0],
        resolution_m: 1.0,
        nx: 40,
        ny: 20,
    };
    // Mean rises to the east, variance to the north.
    let mean = (0..grid.len())
        .map(|k| -90.0 + (k % grid.nx) as f64)
        .collect();
    let var = (0..grid.len()).map(|k| (k / grid.nx) as f64).collect();
    RadioMap::from_parts(grid, mean, var, 20.0).expect("sizes match")
}

fn tmp(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("radio-plot-{}-{name}", std::process::id()))
}

#[test]
fn colour_maps_run_from_dark_to_light() {
    let lum = |c: Rgb| 0.2126 * c[0] as f64 + 0.7152 * c[1] as f64 + 0.0722 * c[2] as f64;
    assert!(lum(viridis(0.0)) < lum(viridis(0.5)) && lum(viridis(0.5)) < lum(viridis(1.0)));
    assert!(lum(inferno(0.0)) < lum(inferno(1.0)));
    assert_eq!(viridis(-3.0), viridis(0.0));
    assert_eq!(viridis(f64::NAN), viridis(0.0));
}

#[test]
fn radio_map_picture_places_cells_paths_and_aps() {
    let map = ramp_map();
    let path = vec![[2.0, 10.0], [38.0, 10.0]];
    let overlay = MapOverlay {
        paths: vec![(path, PALETTE[4])],
        aps: vec![[30.0, 15.0]],
        ..MapOverlay::default()
    };
    let c = render_radio_map(&map, &overlay).expect("non-empty map");
    // 40 cells wide → 10 px per cell; the mean panel starts at x = 10, y = 24.
    let west = c.get(10 + 5, 24 + 15).expect("inside");
    let east = c.get(10 + 395, 24 + 15).expect("inside");
    assert_eq!(west, viridis(0.0));
    assert_eq!(east, viridis(1.0));
    // The path runs along y = 10 m, i.e. 100 px below the panel top.
    assert_eq!(c.get(10 + 200, 24 + 100), Some(PALETTE[4]));
    // The AP marker at (30, 15) m.
    assert_eq!(c.get(10 + 300, 24 + 50), Some([220, 20, 60]));
    let file = tmp("map.png");
    write_radio_map_png(&file, &map, &overlay).expect("writes");
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&file).expect("written"),
    ));
    let reader = decoder.read_info().expect("valid PNG");
    assert_eq!(reader.info().width as usize, c.width());
    assert_eq!(reader.info().height as usize, c.height());
    let _ = std::fs::remove_file(file);
}

#[test]
fn rss_plot_draws_series_and_threshold() {
    let a = Series {
        label: "rcamp".into(),
        colour: PALETTE[2],
        points: (0..=60).map(|t| (t as f64, -60.0)).collect(),
    };
    let b = Series {
        label: "pp".into(),
        colour: PALETTE[4],
        points: (0..=60)
            .map(|t| (t as f64, -60.0 - t as f64 * 0.5))
            .collect(),
    };
    let c = render_rss_plot(&[a, b], Some(-85.0), 640, 320).expect("has data");
    // y range is [-90, -60]: the threshold lies 5/6 of the way down the plot area.
    let ph: f64 = 320.0 - 16.0 - 36.0;
    let y_thr = (16.0 + 25.0 / 30.0 * ph).round() as usize;
    let red = (56..624)
        .filter(|&x| c.get(x, y_thr) == Some([220, 20, 60]))
        .count();
    assert!(red > 200, "dashed threshold line: {red} px");
    let y_flat = 16;
    assert!(
        (100..600)
            .all(|x| c.get(x, y_flat) == Some(PALETTE[2])
                || c.get(x, y_flat + 1) == Some(PALETTE[2]))
    );
    assert!(render_rss_plot(&[], Some(-85.0), 640, 320).is_err());
    let file = tmp("rss.png");
    write_rss_plot_png(
        &file,
        &[Series {
            label: "x".into(),
            colour: PALETTE[0],
            points: vec![(0.0, -50.0)],
        }],
        None,
        300,
        200,
    )
    .expect("writes");
    assert!(std::fs::metadata(&file).expect("written").len() > 100);
    let _ = std::fs::remove_file(file);
}
