//! Writes the table-top scenarios' camera clouds as PLY files (arm base frame, m) with their
//! truth as JSON, to look at in Open3D or CloudCompare:
//! `cargo run -p sim_hal --example tabletop_ply -- OUT_DIR [SEED] [DECIMATION]`.
//! Annex D tables I (5 cases) and II (3) from annex D's camera; annex E table I (6) from annex
//! E's, before and while the tip pushes 2 N at the surface's centre (the stick and hand seen).

use std::path::PathBuf;

use sim_hal::tabletop::{
    ArmOccluder, CameraConfig, DepthCamera, OPTOFORCE_TIP_RADIUS_M, deform_table1, explore_table1,
    explore_table2, write_ply,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(
        args.next()
            .ok_or("usage: tabletop_ply OUT_DIR [SEED] [DECIMATION]")?,
    );
    let seed: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(1);
    let decimation: u32 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(2);
    std::fs::create_dir_all(&out)?;
    let config = CameraConfig {
        decimation,
        ..CameraConfig::default()
    };
    let mut explore = Vec::new();
    for (table, cases) in [(1u8, 1..=5u8), (2, 1..=3)] {
        for case in cases {
            let s = if table == 1 {
                explore_table1(case, seed)?
            } else {
                explore_table2(case, seed)?
            };
            let cam = DepthCamera::new(config, s.camera_pose().ok_or("pose")?);
            let pts = cam.capture(&s.scene, None, Some(&s.crop()), seed);
            let name = format!("explore_t{table}_c{case}.ply");
            write_ply(&out.join(&name), &pts)?;
            println!("{name}: {} points", pts.len());
            explore.push(s);
        }
    }
    std::fs::write(
        out.join("explore_truth.json"),
        serde_json::to_string_pretty(&explore)?,
    )?;
    let mut deform = Vec::new();
    for case in 1..=6u8 {
        let s = deform_table1(case, seed)?;
        let cam = DepthCamera::new(config, s.camera_pose().ok_or("pose")?);
        let before = cam.capture(&s.scene, None, Some(&s.crop()), seed);
        // Push 2 N at the centre: the depth of the foam (or board) there, the tip on it.
        let (x, y) = (0.0, -0.5);
        let r = OPTOFORCE_TIP_RADIUS_M;
        let top = s.scene.height_at(x, y).ok_or("no surface")?;
        let depth = s
            .scene
            .foam_at(x, y)
            .and_then(|i| s.scene.foams[i].mechanics())
            .map_or(0.0, |m| m.depth_for_force(r, 2.0));
        let tip = [x, y, top + r - depth];
        let pushed = s.scene.with_indent([x, y, top], depth, r);
        let arm = ArmOccluder::annex_e(tip, [0.0, 0.0, 1.0]);
        let during = cam.capture(&pushed, Some(&arm), Some(&s.crop()), seed + 1);
        write_ply(&out.join(format!("deform_c{case}_before.ply")), &before)?;
        write_ply(&out.join(format!("deform_c{case}_pushed.ply")), &during)?;
        println!(
            "deform_c{case}: {} points before, {} while pushed ({:.1} mm dent)",
            before.len(),
            during.len(),
            depth * 1e3
        );
        deform.push(pushed);
    }
    std::fs::write(
        out.join("deform_truth.json"),
        serde_json::to_string_pretty(&deform)?,
    )?;
    Ok(())
}
