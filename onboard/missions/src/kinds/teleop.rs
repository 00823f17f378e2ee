//! `onboard sim` of a `teleop` mission (§1.3.4, annex C §4-5): an operator drives the UGV through
//! a maze from the web station (`onboard station`), looking for symbols on the walls without
//! losing the link, as in the user study (fig. 6).
//!
//! The run is paced in real time, the world in this process (an operator drives, so nothing can
//! run faster than the wall clock). The robot file's graph takes the operator's commands
//! (`ipc.operator_command`, a `teleop` task); the forward camera's frames are rendered from the
//! true pose and the teleop task's pan and published on iceoryx2; the Zenoh bridge named by
//! `[teleop] bridge` runs as a child process and carries both to the station. As in the study,
//! the run ends at the time limit or when the link is lost (`stop_on_signal_lost`).
//!
//! The figures are the study's (§5.2): symbols found, execution time, collisions, coverage of
//! 15 cm squares, and where the link was lost, all from ground truth.

use std::collections::BTreeSet;
use std::path::Path;

use hal::clock::{nanos_to_secs, secs_to_nanos};
use ipc::{CameraFrameMsg, OperatorCommand, RadioSample};
use serde::Serialize;
use settings::teleop::TeleopMission;
use sim_hal::Truth;
use sim_hal::fpv_camera::{FpvCamera, FpvCameraConfig, WallSymbol};

use super::ugv::{MissionFiles, need_slot, paced_loop};
use crate::children::ChildProcess;
use crate::error::MissionError;
use crate::run_sim::SimOptions;

/// What `--json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct TeleopReport {
    /// Mission name.
    pub mission: String,
    /// Seed of the world's random processes.
    pub seed: u64,
    /// Why the run ended: `time limit`, `signal lost` or `interrupted`.
    pub ended_by: &'static str,
    /// Execution time, s (the study's §5.2.2).
    pub execution_time_s: f64,
    /// The time limit, s.
    pub time_limit_s: f64,
    /// Symbols seen by the camera within its range (the study's §5.2.1).
    pub symbols_found: usize,
    /// Symbols on the walls.
    pub symbols_total: usize,
    /// Which: indices into `[teleop] symbols`.
    pub symbols: Vec<usize>,
    /// Times the body touched a wall (§5.2.3).
    pub collisions: u64,
    /// Squares of `coverage_cell_m` visited by the robot's centre (§5.2.5).
    pub coverage_cells: usize,
    /// The same, as an area, m².
    pub coverage_m2: f64,
    /// Cells visited per region, in the order of `[teleop] regions`.
    pub coverage_by_region: Vec<(String, usize)>,
    /// When the link was lost, s (none: never).
    pub signal_lost_at_s: Option<f64>,
    /// The region it was lost in.
    pub signal_lost_region: Option<String>,
    /// Times the link was lost (without `stop_on_signal_lost`, more than once is possible).
    pub link_losses: u32,
    /// Distance driven (ground truth), m.
    pub path_length_m: f64,
    /// Camera frames published.
    pub camera_frames: u64,
    /// Distinct operator commands the loop received.
    pub operator_commands: u64,
    /// Cycles run.
    pub cycles: u64,
    /// Cycles that ended after their deadline.
    pub deadline_misses: u64,
    /// Wake-up lateness p99, µs.
    pub jitter_p99_us: f64,
    /// Most allocations in one cycle.
    pub alloc_per_cycle_max: u64,
}

/// Runs the mission; true when no cycle allocated.
pub fn run(files: &MissionFiles, o: &SimOptions) -> Result<bool, MissionError> {
    if o.record.is_some() {
        return Err(MissionError::Usage(format!(
            "--record: {} is of kind teleop, paced in real time by an operator; it cannot be \
             replayed bit for bit, so it is not recorded",
            files.mission_path.display()
        )));
    }
    let t =
        files.mission.teleop.as_ref().ok_or_else(|| {
            MissionError::Usage("a teleop mission needs a [teleop] section".into())
        })?;
    let bridge_path = files
        .mission_path
        .parent()
        .unwrap_or(Path::new("."))
        .join(&t.bridge);
    check_bridge_robot(&bridge_path, &files.robot.name)?;
    let setup = files.ipc(crate::paths::run_namespace());
    let (devices, mut lp) = paced_loop(files, &setup)?;
    let node = ipc::open_node(
        &format!("teleop-camera-{}", std::process::id()),
        setup.config.as_deref(),
    )?;
    let camera_port =
        ipc::catalogue::CAMERA_FRAME.publisher(&node, &setup.namespace, &setup.robot)?;
    let camera = FpvCamera::new(
        FpvCameraConfig {
            fov_rad: t.camera_fov_deg.to_radians(),
            ..FpvCameraConfig::default()
        },
        &files.mission.world.initial_obstacles(),
        t.symbols
            .iter()
            .map(|s| WallSymbol {
                x: s.x,
                y: s.y,
                size_m: s.size_m,
                rgb: s.rgb,
            })
            .collect(),
    );
    let mut bridge = ChildProcess::spawn("bridge", &bridge_path, &setup.namespace)?;
    let pan_slot = need_slot::<_, f64>(&lp, files, "teleop.camera_pan", "a teleop task")?;
    let sample_slot = need_slot::<_, Option<RadioSample>>(
        &lp,
        files,
        "radio.sample",
        "the radio task's samples (a radio task)",
    )?;
    let command_slot = need_slot::<_, Option<OperatorCommand>>(
        &lp,
        files,
        "ipc.operator_command",
        "the operator's commands ([[graph.subscribe]] operator_command)",
    )?;
    wait_for_bridge(&mut bridge, &node, &setup)?;
    // The loop's subscriber connects to the bridge's publisher here, not in a cycle.
    lp.between_cycles();
    lp.activate()
        .map_err(|e| MissionError::Runtime(e.to_string()))?;
    eprintln!(
        "teleop: {} running in real time for {} s; start `onboard station` to drive",
        files.mission.name, files.mission.duration_s
    );
    let mut tally = Tally::new(t);
    let mut frame = Box::<CameraFrameMsg>::default();
    let frame_period = secs_to_nanos(1.0 / t.camera_rate_hz);
    let mut next_frame = 0;
    let end = secs_to_nanos(files.mission.duration_s);
    let mut ended_by = "time limit";
    let mut last_truth = Truth::default();
    lp.between_cycles();
    loop {
        if crate::signals::stop_requested() {
            ended_by = "interrupted";
            break;
        }
        if let Some(e) = bridge.failure() {
            lp.safe_state();
            lp.shut_down();
            return Err(e);
        }
        lp.cycle();
        lp.log_events();
        lp.between_cycles();
        let truth = devices.world.with(Truth::default(), |w| w.truth());
        last_truth = truth;
        tally.visit(truth.x_m, truth.y_m);
        if let Some(c) = lp.read(command_slot).and_then(|c| *c) {
            tally.command(c.seq);
        }
        if let Some(s) = lp.read(sample_slot).and_then(|s| *s)
            && tally.link(s.connected(), truth)
            && t.stop_on_signal_lost
        {
            ended_by = "signal lost";
            break;
        }
        if truth.now_ns >= next_frame {
            next_frame = truth.now_ns + frame_period;
            let pan = lp.read(pan_slot).map_or(0.0, |p| *p);
            frame.seq += 1;
            frame.stamp_ns = truth.now_ns;
            frame.pan_rad = pan;
            let (w, h) = (frame.width as usize, frame.height as usize);
            tally.seen |= camera.render(
                truth.x_m,
                truth.y_m,
                truth.yaw_rad + pan,
                w,
                h,
                &mut frame.rgb,
            );
            if camera_port.send_copy(*frame).is_err() {
                log::warn!("camera frame {} not published", frame.seq);
            }
        }
        if truth.now_ns >= end {
            break;
        }
        lp.sleep();
    }
    lp.safe_state();
    let stats = lp.summary();
    lp.shut_down();
    bridge.stop();
    let symbols: Vec<usize> = (0..t.symbols.len())
        .filter(|&i| tally.seen & (1 << i) != 0)
        .collect();
    let cell_area = t.coverage_cell_m * t.coverage_cell_m;
    let report = TeleopReport {
        mission: files.mission.name.clone(),
        seed: files.mission.seed,
        ended_by,
        execution_time_s: nanos_to_secs(last_truth.now_ns),
        time_limit_s: files.mission.duration_s,
        symbols_found: symbols.len(),
        symbols_total: t.symbols.len(),
        symbols,
        collisions: last_truth.collisions,
        coverage_cells: tally.cells.len(),
        coverage_m2: tally.cells.len() as f64 * cell_area,
        coverage_by_region: tally.by_region(),
        signal_lost_at_s: tally.lost_at.as_ref().map(|(s, _)| *s),
        signal_lost_region: tally.lost_at.as_ref().and_then(|(_, r)| r.clone()),
        link_losses: tally.losses,
        path_length_m: last_truth.path_length_m,
        camera_frames: frame.seq,
        operator_commands: tally.commands,
        cycles: stats.cycles,
        deadline_misses: stats.deadline_misses,
        jitter_p99_us: stats.jitter_us.p99,
        alloc_per_cycle_max: stats.alloc_per_cycle_max,
    };
    eprintln!(
        "teleop {}: ended by {} after {:.1} s; {} of {} symbols found, {} collisions, \
         coverage {:.2} m², {} operator commands, {} camera frames; {} allocations/cycle max",
        report.mission,
        report.ended_by,
        report.execution_time_s,
        report.symbols_found,
        report.symbols_total,
        report.collisions,
        report.coverage_m2,
        report.operator_commands,
        report.camera_frames,
        report.alloc_per_cycle_max
    );
    if o.json {
        println!(
            "{}",
            serde_json::to_string(&report).map_err(|e| MissionError::Runtime(e.to_string()))?
        );
    }
    Ok(report.alloc_per_cycle_max == 0)
}

/// How long the bridge may take to come up (its Zenoh session and iceoryx2 ports), wall time.
const BRIDGE_START: std::time::Duration = std::time::Duration::from_secs(20);

/// Waits until the bridge publishes the operator's commands; its error when it fails first.
fn wait_for_bridge(
    bridge: &mut ChildProcess,
    node: &ipc::IpcNode,
    setup: &runtime::ipc_ports::IpcSetup,
) -> Result<(), MissionError> {
    let start = std::time::Instant::now();
    loop {
        if let Some(e) = bridge.failure() {
            return Err(e);
        }
        if ipc::catalogue::OPERATOR_COMMAND.publishers(node, &setup.namespace, &setup.robot)? > 0 {
            return Ok(());
        }
        if start.elapsed() > BRIDGE_START {
            return Err(MissionError::Runtime(format!(
                "the bridge process did not publish operator_command within {BRIDGE_START:?}"
            )));
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// The bridge file must name this mission's robot: otherwise it would bridge another robot's
/// services and the station would show nothing.
fn check_bridge_robot(path: &Path, robot: &str) -> Result<(), MissionError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        MissionError::Usage(format!(
            "{}: cannot read the bridge file: {e}",
            path.display()
        ))
    })?;
    let table: toml::Table = text.parse().map_err(|e| {
        MissionError::Usage(format!("{}: not a TOML bridge file: {e}", path.display()))
    })?;
    match table.get("robot").and_then(|r| r.as_str()) {
        Some(r) if r == robot => Ok(()),
        other => Err(MissionError::Usage(format!(
            "{}: robot = {:?}, but the mission's robot is {robot:?}",
            path.display(),
            other.unwrap_or("(none)")
        ))),
    }
}

/// The figures gathered between cycles.
struct Tally<'a> {
    t: &'a TeleopMission,
    cells: BTreeSet<(i64, i64)>,
    seen: u64,
    commands: u64,
    last_seq: u64,
    connected: bool,
    losses: u32,
    lost_at: Option<(f64, Option<String>)>,
}

impl<'a> Tally<'a> {
    fn new(t: &'a TeleopMission) -> Self {
        Self {
            t,
            cells: BTreeSet::new(),
            seen: 0,
            commands: 0,
            last_seq: 0,
            connected: false,
            losses: 0,
            lost_at: None,
        }
    }

    fn visit(&mut self, x: f64, y: f64) {
        let c = self.t.coverage_cell_m;
        self.cells
            .insert(((x / c).floor() as i64, (y / c).floor() as i64));
    }

    fn command(&mut self, seq: u64) {
        if seq != self.last_seq {
            self.last_seq = seq;
            self.commands += 1;
        }
    }

    /// The link adapter's state this cycle; true when the link was just lost (it must have
    /// been up first: the adapter starts unassociated).
    fn link(&mut self, connected: bool, truth: Truth) -> bool {
        let lost = self.connected && !connected;
        self.connected = connected;
        if lost {
            self.losses += 1;
            let region = self
                .t
                .regions
                .iter()
                .find(|r| r.contains(truth.x_m, truth.y_m))
                .map(|r| r.name.clone());
            self.lost_at
                .get_or_insert((nanos_to_secs(truth.now_ns), region));
        }
        lost
    }

    fn by_region(&self) -> Vec<(String, usize)> {
        let c = self.t.coverage_cell_m;
        self.t
            .regions
            .iter()
            .map(|r| {
                let n = self
                    .cells
                    .iter()
                    .filter(|&&(i, j)| r.contains((i as f64 + 0.5) * c, (j as f64 + 0.5) * c))
                    .count();
                (r.name.clone(), n)
            })
            .collect()
    }
}
