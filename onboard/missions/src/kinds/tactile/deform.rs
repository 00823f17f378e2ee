//! `onboard sim MISSION` for a `deform` mission (annex E table I): each case over `runs`
//! seeds. A run: the seed's foams (`sim_hal::tabletop::scenarios::deform_table1`), the depth
//! camera's cloud of the surface to the β-field planner, then push after push where the planner
//! asks — the arm over CAN holding the set normal force ([`super::probe`]), the camera observing
//! the dent with the stick and hand in view, both to the planner, which answers the push's β
//! and the next push — until the planner finds no region above the variance threshold.
//!
//! Scoring from the truth the planner never sees: the regions the pushes' β show against the
//! table's distinct foams, and whether β rises as the pushed foam's hardness falls.

use std::path::Path;
use std::rc::Rc;
use std::time::Instant;

use ipc::{PointCloudMsg, cloud_role, tactile_status, touch_end};
use planners::deform_service::{DeformState, PushResult};
use settings::tactile::DeformMission;
use sim_hal::arm::ArmTruth;
use sim_hal::tabletop::{
    ArmOccluder, CameraConfig, DeformScenario, DepthCamera, OPTOFORCE_TIP_RADIUS_M, SceneContact,
    deform_table1, write_ply,
};

use super::cloud::voxel_downsample;
use super::link::{DeformLink, PlannerKind, ProcessLink};
use super::probe::{TouchEnd, TouchTarget, arm_parts, scene_world, touch, touch_report};
use super::report::{DeformCase, DeformReport, DeformRun, PushFigure};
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

/// How many regions a run's β show: the pushes' β sorted, a new region at every gap wider than
/// `gap`.
pub fn count_regions(betas: &[f64], gap: f64) -> usize {
    let mut b: Vec<f64> = betas.iter().copied().filter(|x| x.is_finite()).collect();
    if b.is_empty() {
        return 0;
    }
    b.sort_by(f64::total_cmp);
    1 + b.windows(2).filter(|w| w[1] - w[0] > gap).count()
}

/// Whether β falls as hardness rises over `pushes` (hardness in N, rigid as infinite): every
/// pair pushed on different hardness has the softer one's β above the harder one's.
pub fn beta_ordered(pushes: &[(f64, f64)]) -> bool {
    pushes.iter().all(|(h1, b1)| {
        pushes
            .iter()
            .all(|(h2, b2)| h1 >= h2 || b1 > b2 || (h1 - h2).abs() < 1e-9)
    })
}

/// Runs every case and seed and scores them.
pub fn evaluate(files: &MissionFiles, o: &SimOptions) -> Result<DeformReport, MissionError> {
    let mission = &files.mission;
    let m = super::section(files, mission.deform.as_ref(), "deform")?;
    let wall = Instant::now();
    let out = super::out_folder(files, o)?;
    let mut process = if m.planner_process {
        Some(ProcessLink::start(files, PlannerKind::Deform, &[])?)
    } else {
        None
    };
    let mut record = crate::recording::create(o.record.as_deref(), mission)?;
    let mut cases = Vec::new();
    let mut seq = 0u64;
    let mut interrupted = false;
    'cases: for &case in &m.cases {
        let mut runs = Vec::new();
        let mut nominal = Vec::new();
        for i in 0..m.runs {
            let seed = super::explore::run_seed(mission.seed, case, i);
            let sc = deform_table1(u8::try_from(case).unwrap_or(u8::MAX), seed)
                .map_err(|e| MissionError::Usage(format!("[deform] cases: {e}")))?;
            if nominal.is_empty() {
                nominal = sc
                    .regions
                    .iter()
                    .map(|r| (r.foam, r.nominal_hardness_n.unwrap_or(0.0)))
                    .collect();
            }
            // Each run's surface starts the planner afresh.
            let mut link = match process.take() {
                Some(p) => DeformLink::Process(Box::new(p)),
                None => DeformLink::Local(Box::new(DeformState::new(m.planner, mission.seed))),
            };
            let r = run_once(
                files,
                m,
                &sc,
                &mut link,
                &mut seq,
                out.as_deref(),
                record.as_mut(),
            );
            if let DeformLink::Process(p) = link {
                process = Some(*p);
            }
            let r = r?;
            log::info!(
                "case {case} seed {seed}: {} pushes, β {:?}, {} of {} regions",
                r.pushes.len(),
                r.pushes.iter().map(|p| p.beta).collect::<Vec<_>>(),
                r.regions_found,
                r.regions_true
            );
            let stop = r.interrupted;
            runs.push(r);
            if stop {
                interrupted = true;
                break 'cases;
            }
        }
        // The nominal hardness of each slab index (the layout's order varies, so per run).
        let nominal_all: Vec<(usize, f64)> = nominal;
        cases.push(DeformCase::of(case, runs, &m.targets, &nominal_all));
    }
    let record_info = record.map(|r| r.finish()).transpose()?;
    let alloc = cases
        .iter()
        .flat_map(|c| &c.detail)
        .map(|r| r.alloc_per_cycle_max)
        .max()
        .unwrap_or(0);
    Ok(DeformReport {
        mission: mission.name.clone(),
        success: !interrupted && alloc == 0 && cases.iter().all(|c| c.targets_met),
        targets: m.targets,
        cases,
        alloc_per_cycle_max: alloc,
        interrupted,
        wall_time_s: wall.elapsed().as_secs_f64(),
        record: record_info,
        out,
    })
}

fn cloud_message(
    seq: u64,
    role: u32,
    points: &[[f32; 3]],
) -> Result<Box<PointCloudMsg>, MissionError> {
    let mut msg = Box::<PointCloudMsg>::default();
    msg.seq = seq;
    msg.role = role;
    msg.fill(points).map_err(MissionError::Runtime)?;
    Ok(msg)
}

fn run_once(
    files: &MissionFiles,
    m: &DeformMission,
    sc: &DeformScenario,
    link: &mut DeformLink,
    seq: &mut u64,
    out: Option<&Path>,
    mut record: Option<&mut Recording>,
) -> Result<DeformRun, MissionError> {
    let (case, seed) = (u32::from(sc.case), sc.seed);
    let pose = sc
        .camera_pose()
        .ok_or_else(|| MissionError::Runtime("annex E's camera pose is degenerate".into()))?;
    let camera = DepthCamera::new(CameraConfig::default(), pose);
    let crop = sc.crop();
    let cam_seed = |k: u64| seed ^ 0xDE70_u64.rotate_left(40) ^ k;
    let cloud = voxel_downsample(
        &camera.capture(&sc.scene, None, Some(&crop), cam_seed(0)),
        m.voxel_m,
    );
    let tag = format!("case{case}_seed{seed}");
    if let Some(d) = out {
        let p = d.join(format!("{tag}_surface.ply"));
        write_ply(&p, &cloud)
            .map_err(|e| MissionError::Runtime(format!("{}: {e}", p.display())))?;
    }
    *seq += 1;
    let mut plan = link.surface(&*cloud_message(*seq, cloud_role::SURFACE, &cloud)?)?;
    if plan.status != tactile_status::OK {
        return Err(MissionError::Runtime(format!(
            "case {case} seed {seed}: the β-field planner could not use the surface (status {})",
            plan.status
        )));
    }
    let mut run = DeformRun {
        case,
        seed,
        cloud_points: cloud.len(),
        pushes: Vec::new(),
        regions_found: 0,
        regions_true: sc.distinct_regions,
        beta_ordered: true,
        step_ms: vec![plan.times_ms[5]],
        touch_time_s: 0.0,
        alloc_per_cycle_max: 0,
        interrupted: false,
    };
    let (arm, fs) = arm_parts(files)?;
    let contact = Rc::new(SceneContact {
        scene: sc.scene.clone(),
        tip_radius_m: OPTOFORCE_TIP_RADIUS_M,
    });
    let mut k = 0u64;
    while plan.done == 0 && plan.targets_len > 0 && k < u64::from(m.planner.max_pushes) {
        let t = plan.targets[0];
        let target = TouchTarget {
            point: t.point,
            approach: t.approach,
        };
        let world = scene_world(
            arm,
            fs,
            &m.probe,
            &target,
            &contact,
            seed.wrapping_mul(31).wrapping_add(k),
        )?;
        let result = touch(
            files,
            &m.probe,
            &target,
            &world,
            record.as_deref_mut(),
            &format!("{tag}_push{k}"),
        )?;
        k += 1;
        run.touch_time_s += result.duration_s;
        run.alloc_per_cycle_max = run
            .alloc_per_cycle_max
            .max(result.stats.as_ref().map_or(0, |s| s.alloc_per_cycle_max));
        if result.end == TouchEnd::Interrupted {
            run.interrupted = true;
            break;
        }
        let truth: ArmTruth = world.with(ArmTruth::default(), |w| *w.truth());
        let region = truth.foam;
        let hardness_n = region.and_then(|f| {
            sc.regions
                .iter()
                .find(|r| r.foam == f)
                .and_then(|r| r.hardness_n)
        });
        let mut figure = PushFigure {
            target: t.point,
            end: match result.end {
                TouchEnd::Held => "held",
                TouchEnd::NoContact => "no_contact",
                TouchEnd::Unreachable => "unreachable",
                _ => "timed_out",
            },
            beta: None,
            error_m: None,
            hardness_n,
            region,
            at: result.samples.last().map(|s| [s.tip[0], s.tip[1]]),
        };
        if result.end != TouchEnd::Held {
            // Out of reach, or no contact held: the planner is told and plans another.
            log::warn!("{tag} push {k}: {}", figure.end);
            run.pushes.push(figure);
            *seq += 1;
            let report = touch_report(*seq, (k - 1) as usize, touch_end::ABORTED, &target, &[]);
            plan = link.push_failed(&report)?;
            continue;
        }
        // The camera sees the dent while the tip holds the force, the stick and hand in view.
        let scene = match truth.contact_point {
            Some(p) => sc
                .scene
                .with_indent(p, truth.depth_m, OPTOFORCE_TIP_RADIUS_M),
            None => sc.scene.clone(),
        };
        let a = t.approach;
        let occluder = ArmOccluder::annex_e(truth.tip, [-a[0], -a[1], -a[2]]);
        let observed = voxel_downsample(
            &camera.capture(&scene, Some(&occluder), Some(&crop), cam_seed(k)),
            m.voxel_m,
        );
        if let Some(d) = out {
            let p = d.join(format!("{tag}_push{k}.ply"));
            write_ply(&p, &observed)
                .map_err(|e| MissionError::Runtime(format!("{}: {e}", p.display())))?;
        }
        *seq += 1;
        let report = touch_report(
            *seq,
            (k - 1) as usize,
            touch_end::HELD,
            &target,
            &result.samples,
        );
        *seq += 1;
        plan = link.push(
            &report,
            &*cloud_message(*seq, cloud_role::DEFORMED, &observed)?,
        )?;
        run.step_ms.push(plan.times_ms[5]);
        if plan.status == tactile_status::OK && plan.beta.is_finite() {
            figure.beta = Some(plan.beta);
            figure.error_m = Some(plan.beta_error_m);
        } else {
            log::warn!("{tag} push {k}: no β (status {})", plan.status);
        }
        run.pushes.push(figure);
    }
    if let Some(d) = out {
        let pushes: Vec<PushResult> = run
            .pushes
            .iter()
            .filter_map(|p| {
                Some(PushResult {
                    xy: p.at?,
                    depth_m: f64::NAN,
                    beta: p.beta?,
                    error_m: p.error_m?,
                })
            })
            .collect();
        super::pictures::beta_field(
            &d.join(format!("{tag}_beta.png")),
            &format!("annex E table I case {case}, seed {seed}: β-field"),
            &m.planner,
            &cloud,
            &pushes,
        )?;
    }
    let betas: Vec<f64> = run.pushes.iter().filter_map(|p| p.beta).collect();
    run.regions_found = count_regions(&betas, m.planner.region_gap);
    let by_hardness: Vec<(f64, f64)> = run
        .pushes
        .iter()
        .filter_map(|p| p.beta.map(|b| (p.hardness_n.unwrap_or(f64::INFINITY), b)))
        .collect();
    run.beta_ordered = beta_ordered(&by_hardness);
    Ok(run)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_are_counted_at_gaps_in_beta() {
        assert_eq!(count_regions(&[], 0.1), 0);
        assert_eq!(count_regions(&[0.5, 0.52, 0.48], 0.1), 1);
        assert_eq!(count_regions(&[0.1, 0.5, 0.52, 0.9], 0.1), 3);
        assert_eq!(count_regions(&[0.1, f64::NAN, 0.35], 0.2), 2);
    }

    #[test]
    fn beta_must_rise_as_hardness_falls() {
        assert!(beta_ordered(&[
            (60.0, 0.8),
            (150.0, 0.4),
            (f64::INFINITY, 0.1)
        ]));
        assert!(beta_ordered(&[(60.0, 0.8), (60.0, 0.7)]));
        assert!(!beta_ordered(&[(60.0, 0.4), (150.0, 0.5)]));
        assert!(!beta_ordered(&[(110.0, 0.3), (f64::INFINITY, 0.3)]));
    }
}
