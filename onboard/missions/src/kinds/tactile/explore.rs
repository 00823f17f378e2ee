//! `onboard sim MISSION` for an `explore` mission (annex D): each case of the table over
//! `runs` seeds. A run: the seed's scene (`sim_hal::tabletop::scenarios`), the depth camera's
//! cloud of the visible reachable surface, one exploration step of the planner (the random
//! field, Delaunay, the most uncertain triangles), a touch of every target through the CAN path
//! ([`super::probe`]), each touch's measurements to the planner, then the threshold classifier
//! asked about the table's two regions, and the iso-surface.
//!
//! The query regions are the scenario's (the reference's classifier, too, averaged heights
//! "centred on the query regions" it had laid out); the labels come from the model alone.

use std::path::Path;
use std::rc::Rc;
use std::time::Instant;

use ipc::{PointCloudMsg, QueryRegion, RegionQueryMsg, region_label, tactile_status};
use planners::explore_service::{ExploreState, MeshOutput, explore_config};
use settings::tactile::{ExploreMission, ExploreTable};
use sim_hal::tabletop::{
    CameraConfig, DepthCamera, ExploreScenario, OPTOFORCE_TIP_RADIUS_M, SceneContact, TerrainLabel,
    explore_table1, explore_table2, write_ply,
};

use super::cloud::voxel_downsample;
use super::link::{ExploreLink, PlannerKind, ProcessLink};
use super::probe::{TouchEnd, TouchTarget, arm_parts, end_code, scene_world, touch, touch_report};
use super::report::{ExploreCase, ExploreReport, ExploreRun, RegionResult};
use crate::error::MissionError;
use crate::kinds::ugv::MissionFiles;
use crate::recording::Recording;
use crate::run_sim::SimOptions;

/// Runs the mission and prints its figures; true when every target was met.
pub fn run(files: &MissionFiles, o: &SimOptions) -> Result<bool, MissionError> {
    let report = evaluate(files, o)?;
    report.print(o.json);
    Ok(report.success)
}

/// The seed of run `i` of `case`: apart for every case and run.
pub fn run_seed(mission_seed: u64, case: u32, i: u32) -> u64 {
    mission_seed
        .wrapping_add(1000 * u64::from(case))
        .wrapping_add(u64::from(i))
}

fn scenario(table: ExploreTable, case: u32, seed: u64) -> Result<ExploreScenario, MissionError> {
    let c = u8::try_from(case).unwrap_or(u8::MAX);
    match table {
        ExploreTable::Table1 => explore_table1(c, seed),
        ExploreTable::Table2 => explore_table2(c, seed),
    }
    .map_err(|e| MissionError::Usage(format!("[explore] cases: {e}")))
}

fn label_name(l: u32) -> &'static str {
    match l {
        region_label::HOLE => "hole",
        region_label::FLAT => "flat",
        region_label::OBJECT => "object",
        _ => "unknown",
    }
}

fn truth_name(l: TerrainLabel) -> &'static str {
    match l {
        TerrainLabel::Hole => "hole",
        TerrainLabel::Flat => "flat",
        TerrainLabel::Object => "object",
    }
}

/// Runs every case and seed and scores them.
pub fn evaluate(files: &MissionFiles, o: &SimOptions) -> Result<ExploreReport, MissionError> {
    let mission = &files.mission;
    let m = super::section(files, mission.explore.as_ref(), "explore")?;
    let wall = Instant::now();
    let out = super::out_folder(files, o)?;
    let mut link = if m.planner_process {
        let mut extra = Vec::new();
        if let Some(d) = &out {
            extra.extend([
                "--out".to_string(),
                d.display().to_string(),
                "--cell".to_string(),
                m.planner.iso_spacing_m.to_string(),
            ]);
        }
        ExploreLink::Process(Box::new(ProcessLink::start(
            files,
            PlannerKind::Explore,
            &extra,
        )?))
    } else {
        ExploreLink::Local(Box::new(ExploreState::new(explore_config(
            &m.planner,
            m.probe.contact_n,
        ))))
    };
    let mut record = crate::recording::create(o.record.as_deref(), mission)?;
    let mut cases = Vec::new();
    let mut seq = 0u64;
    let mut interrupted = false;
    'cases: for &case in &m.cases {
        let mut runs = Vec::new();
        for i in 0..m.runs {
            let seed = run_seed(mission.seed, case, i);
            let r = run_once(
                files,
                m,
                case,
                seed,
                &mut link,
                &mut seq,
                out.as_deref(),
                record.as_mut(),
            )?;
            log::info!(
                "case {case} seed {seed}: {} touches, labels {:?}, step {:.0} ms",
                r.touches.len(),
                r.regions
                    .iter()
                    .map(|g| (g.truth, g.label))
                    .collect::<Vec<_>>(),
                r.step_ms
            );
            let stop = r.interrupted;
            runs.push(r);
            if stop {
                interrupted = true;
                break 'cases;
            }
        }
        let limit = m
            .targets
            .interactions
            .get(case as usize - 1)
            .copied()
            .unwrap_or(0);
        cases.push(ExploreCase::of(case, limit, runs, &m.targets));
    }
    let record_info = record.map(|r| r.finish()).transpose()?;
    Ok(ExploreReport::new(
        mission.name.clone(),
        m,
        cases,
        interrupted,
        wall.elapsed().as_secs_f64(),
        record_info,
        out,
    ))
}

#[allow(clippy::too_many_arguments)]
fn run_once(
    files: &MissionFiles,
    m: &ExploreMission,
    case: u32,
    seed: u64,
    link: &mut ExploreLink,
    seq: &mut u64,
    out: Option<&Path>,
    mut record: Option<&mut Recording>,
) -> Result<ExploreRun, MissionError> {
    let sc = scenario(m.table, case, seed)?;
    let pose = sc
        .camera_pose()
        .ok_or_else(|| MissionError::Runtime("annex D's camera pose is degenerate".into()))?;
    let camera = DepthCamera::new(CameraConfig::default(), pose);
    let crop = sc.crop();
    let raw = camera.capture(
        &sc.scene,
        None,
        Some(&crop),
        seed ^ 0xCA3E_u64.rotate_left(40),
    );
    let cloud = voxel_downsample(&raw, m.voxel_m);
    let tag = format!("case{case}_seed{seed}");
    if let Some(d) = out {
        let p = d.join(format!("{tag}_cloud.ply"));
        write_ply(&p, &cloud)
            .map_err(|e| MissionError::Runtime(format!("{}: {e}", p.display())))?;
    }
    *seq += 1;
    let mut msg = Box::<PointCloudMsg>::default();
    msg.seq = *seq;
    msg.role = ipc::cloud_role::SURFACE;
    msg.fill(&cloud).map_err(MissionError::Runtime)?;
    let plan = link.cloud(&msg)?;
    if plan.status != tactile_status::OK {
        return Err(MissionError::Runtime(format!(
            "case {case} seed {seed}: the planner could not plan on the cloud (status {})",
            plan.status
        )));
    }
    let mut run = ExploreRun {
        case,
        seed,
        cloud_points: cloud.len(),
        step_ms: plan.times_ms[4],
        stage_ms: plan.times_ms[..5].to_vec(),
        update_ms: Vec::new(),
        touches: Vec::new(),
        regions: Vec::new(),
        touch_time_s: 0.0,
        alloc_per_cycle_max: 0,
        interrupted: false,
        mesh: None,
    };
    let (arm, fs) = arm_parts(files)?;
    let contact = Rc::new(SceneContact {
        scene: sc.scene.clone(),
        tip_radius_m: OPTOFORCE_TIP_RADIUS_M,
    });
    for (k, t) in plan.targets().iter().enumerate() {
        let target = TouchTarget {
            point: t.point,
            approach: t.approach,
        };
        let touch_seed = seed.wrapping_mul(31).wrapping_add(k as u64);
        let world = scene_world(arm, fs, &m.probe, &target, &contact, touch_seed)?;
        let result = touch(
            files,
            &m.probe,
            &target,
            &world,
            record.as_deref_mut(),
            &format!("{tag}_touch{k}"),
        )?;
        run.touches
            .push(super::report::TouchFigure::of(t.point, &result));
        if result.end == TouchEnd::Unreachable {
            // Out of reach: nothing measured, the planner is not told.
            log::warn!("{tag} touch {k}: the target is out of the arm's reach");
            continue;
        }
        run.touch_time_s += result.duration_s;
        run.alloc_per_cycle_max = run
            .alloc_per_cycle_max
            .max(result.stats.as_ref().map_or(0, |s| s.alloc_per_cycle_max));
        if result.end == TouchEnd::Interrupted {
            run.interrupted = true;
            return Ok(run);
        }
        *seq += 1;
        let report = touch_report(*seq, k, end_code(result.end), &target, &result.samples);
        if let Some(d) = out {
            // Every touch's measurements beside the cloud, for replays of the planner.
            let p = d.join(format!("{tag}_touch{k}.json"));
            let text = serde_json::to_string(&*report)
                .map_err(|e| MissionError::Runtime(format!("{}: {e}", p.display())))?;
            std::fs::write(&p, text)
                .map_err(|e| MissionError::Runtime(format!("{}: {e}", p.display())))?;
        }
        let ack = link.touch(&report)?;
        if ack.status != tactile_status::OK {
            log::warn!(
                "{tag} touch {k}: the planner refused it (status {})",
                ack.status
            );
        }
        run.update_ms.push(ack.times_ms[0]);
    }
    *seq += 1;
    let mut q = RegionQueryMsg {
        seq: *seq,
        len: sc.regions.len().min(ipc::MAX_QUERY_REGIONS) as u32,
        ..RegionQueryMsg::default()
    };
    for (slot, r) in q.regions.iter_mut().zip(&sc.regions) {
        // The disc inside the region: its smaller half extent (our choice: a label is the
        // region's, not its rim's).
        *slot = QueryRegion {
            x: r.centre[0],
            y: r.centre[1],
            radius_m: 0.6 * r.half_extent[0].min(r.half_extent[1]),
        };
    }
    let answer = link.query(&q)?;
    for ((r, l), qr) in sc.regions.iter().zip(answer.labels()).zip(q.regions()) {
        run.regions.push(RegionResult {
            name: r.name.clone(),
            query: [qr.x, qr.y, qr.radius_m],
            truth: truth_name(r.label),
            label: label_name(l.label),
            height_m: l.height_m - l.table_m,
        });
    }
    if let Some(d) = out {
        let path = d.join(format!("{tag}_iso.ply"));
        match link {
            ExploreLink::Local(state) => state
                .write_mesh(&path, m.planner.iso_spacing_m)
                .map_err(MissionError::Runtime)?,
            ExploreLink::Process(_) => {
                let written = MeshOutput {
                    dir: d.to_path_buf(),
                    cell_m: m.planner.iso_spacing_m,
                }
                .path(q.seq);
                std::fs::rename(&written, &path).map_err(|e| {
                    MissionError::Runtime(format!(
                        "{}: the planner's iso-surface: {e}",
                        written.display()
                    ))
                })?;
            }
        }
        let vertices: Vec<[f64; 3]> = ::registration::ply::read(&path)
            .map_err(|e| MissionError::Runtime(e.to_string()))?
            .points()
            .iter()
            .map(|p| p.map(f64::from))
            .collect();
        let table_m = answer
            .labels()
            .first()
            .map_or(sc.scene.table.z, |l| l.table_m);
        let title = format!("{} case {case}, seed {seed}", m.table_name());
        super::pictures::iso_surface(
            &d.join(format!("{tag}_iso.png")),
            &d.join(format!("{tag}_iso_side.png")),
            &title,
            &vertices,
            table_m,
            m.planner.classifier_threshold_m,
        )?;
        let ends: Vec<[f64; 3]> = run.touches.iter().filter_map(|t| t.end_tip).collect();
        let targets: Vec<[f64; 3]> = plan.targets().iter().map(|t| t.point).collect();
        super::pictures::targets(
            &d.join(format!("{tag}_targets.png")),
            &format!("{title}: targets and touches"),
            &cloud,
            &targets,
            &ends,
        )?;
        run.mesh = Some(path);
    }
    Ok(run)
}
