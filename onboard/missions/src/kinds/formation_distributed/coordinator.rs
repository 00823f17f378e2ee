//! `onboard sim MISSION` for a `formation_carry_distributed` mission: the team's coordinator.
//!
//! Start-up: a Zenoh session listening on a free loopback port; the formation planner process
//! (in the coordinator's own iceoryx2 namespace); per robot, its controller process
//! (`formation-member`, in a namespace of its own) and its bridge (`bridge --robot NAME
//! --connect ENDPOINT`). The team's mission clock starts (Unix time E, handed to every robot).
//! The coordinator asks its planner for the plan, waits until every robot's state has come
//! over Zenoh, stamps the plan with a common start (`formation.distributed.start_lead_s` from
//! now, mission time) and puts it to every robot's `tradr/{robot}/formation_plan`. Then it
//! watches the states until every robot rests on its final slot, the mission's duration ends,
//! a robot falls silent, or a process fails; it stops the robots (each writes its ground
//! truth), their bridges and the planner.
//!
//! The figures:
//! - from the robots' own reports (ground truth, as the single-process mission measures it):
//!   formation error (true position against its slot on the plan at the same time since the
//!   common start, every cycle), clearance (every 1 ms of world time), obstacle contacts, the
//!   loops' allocations and deadline misses;
//! - from the states over Zenoh (measured positions, 50 Hz, no robot sees another's truth):
//!   formation error, clearance, the robots' separation and robot-robot contacts (each robot's
//!   world holds that robot alone, so only the states show two robots touching), the state's age
//!   on arrival, and the Zenoh traffic per robot in kB/s.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::mpsc::{Receiver, TrySendError, sync_channel};
use std::time::{Duration, Instant};

use hal::clock::{nanos_to_secs, secs_to_nanos};
use ipc::{FormationMemberState, FormationPlan, formation_status};
use serde::Serialize;
use settings::formation::{DistributedTeam, FormationMission};
use settings::world::Circle;
use tasks::formation::TimedPath;
use zenoh::Wait;

use super::member::MemberReport;
use super::{REQUEST_SEQ, mission_circles, team};
use crate::children::{ChildProcess, start_planner};
use crate::error::MissionError;
use crate::kinds::formation_carry::plan_request;
use crate::kinds::ugv::MissionFiles;
use crate::run_sim::SimOptions;

/// Wall time the planner gets for the plan (as the single-process mission).
const PLAN_WAIT: Duration = Duration::from_secs(120);
/// Wall time every robot gets to come up and be heard over Zenoh.
const TEAM_START: Duration = Duration::from_secs(60);
/// States queued between Zenoh's thread and the coordinator (five robots at 50 Hz: 16 s).
const STATE_QUEUE: usize = 4096;
/// A state older than this is not extrapolated to another robot's time stamp, s.
const EXTRAPOLATION_LIMIT_S: f64 = 0.1;

/// The figures of the distributed mission: what `--json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct DistributedReport {
    /// Every robot at rest on its final slot within the time limit, no collision, no allocation
    /// in any robot's cycles, formation error within `formation.formation_error_limit_m`, no
    /// robot lost and no process failed.
    pub success: bool,
    /// Mission name.
    pub mission: String,
    /// `sim-distributed`.
    pub mode: &'static str,
    /// Seed of the world (robot i's world: seed + i).
    pub seed: u64,
    /// Robots in the formation.
    pub robots: usize,
    /// Wall time the planner took, s.
    pub planning_time_s: f64,
    /// Duration of the timed plan, s.
    pub planned_duration_s: f64,
    /// Mission time of the common start, s.
    pub motion_start_s: Option<f64>,
    /// Every robot came to rest on its final slot.
    pub reached_goal: bool,
    /// Time from the common start until every robot rested on its final slot, s (from the
    /// states; the single-process mission counts from the start of the run, which there is
    /// the motion's start).
    pub time_to_goal_s: Option<f64>,
    /// Largest formation error, ground truth, m.
    pub formation_error_max_m: f64,
    /// Root mean square of the formation error, ground truth, m.
    pub formation_error_rms_m: f64,
    /// Largest distance of a robot from its final slot at the end, ground truth, m.
    pub final_slot_error_max_m: f64,
    /// Smallest distance from a robot's disc to an obstacle surface, ground truth, m.
    pub min_clearance_m: f64,
    /// Robot-obstacle contacts (ground truth) plus robot-robot contacts (from the states).
    pub collisions: u64,
    /// Robot-obstacle contacts, ground truth.
    pub obstacle_collisions: u64,
    /// Robot-robot contacts, from the states over Zenoh.
    pub robot_collisions: u64,
    /// Smallest gap between two robots' discs, from the states over Zenoh, m.
    pub min_separation_m: f64,
    /// Largest lag of any robot's setpoints behind the plan's schedule, s.
    pub schedule_lag_max_s: f64,
    /// Most allocations in one cycle of any robot.
    pub alloc_per_cycle_max: u64,
    /// Cycles after their deadline, all robots.
    pub deadline_misses: u64,
    /// The same figures from the states over Zenoh.
    pub over_zenoh: ZenohFigures,
    /// Per robot: its report and its traffic.
    pub members: Vec<MemberSummary>,
    /// Why the mission could not run or was cut short, when it was.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// A stop was asked for (SIGINT, SIGTERM) before the mission was over.
    pub interrupted: bool,
    /// Wall time, s.
    pub wall_time_s: f64,
}

/// What the coordinator measured from the states alone.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ZenohFigures {
    /// States received.
    pub states: u64,
    /// States that did not parse.
    pub refused: u64,
    /// States dropped because the coordinator's queue was full.
    pub queue_full: u64,
    /// Largest formation error of a measured position, m.
    pub formation_error_max_m: f64,
    /// Root mean square of the same, m.
    pub formation_error_rms_m: f64,
    /// Smallest disc-to-obstacle distance of a measured position, m.
    pub min_clearance_m: f64,
    /// Robot-obstacle contacts seen in the states.
    pub obstacle_collisions: u64,
    /// A state's age when it reached the coordinator (robot's cycle -> bridge -> Zenoh), ms.
    pub state_age_ms: Percentiles,
}

/// p50, p99 and max.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
}

impl Percentiles {
    fn of(mut v: Vec<f64>) -> Self {
        if v.is_empty() {
            return Self::default();
        }
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        Self {
            p50: at(0.5),
            p99: at(0.99),
            max: v[v.len() - 1],
        }
    }
}

/// One robot in the report.
#[derive(Debug, Clone, Serialize)]
pub struct MemberSummary {
    /// Its name.
    pub name: String,
    /// States received from it.
    pub states: u64,
    /// Zenoh payload received from it per second of the run, kB/s (states).
    pub state_kbps: f64,
    /// Zenoh payload sent to it, bytes (the plan).
    pub plan_bytes: u64,
    /// Mission time it rested on its final slot, from its states, s.
    pub complete_at_s: Option<f64>,
    /// Its own report (absent when it did not write one).
    pub report: Option<MemberReport>,
}

impl DistributedReport {
    /// A short summary on stderr, and the JSON line on stdout when asked.
    pub fn print(&self, json: bool) {
        eprintln!(
            "sim {}: {} — {} robots in their own processes, time to goal {}, formation error \
             max {:.3} m rms {:.3} m (over Zenoh {:.3} m), min clearance {:.3} m, min separation \
             {:.3} m, collisions {}, state age p99 {:.1} ms, Zenoh {:.1} kB/s per robot, {} \
             allocations/cycle max, {:.1} s wall",
            self.mission,
            if self.success { "SUCCESS" } else { "FAILED" },
            self.robots,
            self.time_to_goal_s
                .map_or("-".to_string(), |t| format!("{t:.1} s")),
            self.formation_error_max_m,
            self.formation_error_rms_m,
            self.over_zenoh.formation_error_max_m,
            self.min_clearance_m,
            self.min_separation_m,
            self.collisions,
            self.over_zenoh.state_age_ms.p99,
            self.members.iter().map(|m| m.state_kbps).sum::<f64>()
                / self.members.len().max(1) as f64,
            self.alloc_per_cycle_max,
            self.wall_time_s,
        );
        if let Some(e) = &self.error {
            eprintln!("error: {e}");
        }
        if json {
            match serde_json::to_string(self) {
                Ok(s) => println!("{s}"),
                Err(e) => eprintln!("error: report not serialisable: {e}"),
            }
        }
    }
}

/// Runs the mission and prints its figures; true when it succeeded.
pub fn run(files: &MissionFiles, o: &SimOptions) -> Result<bool, MissionError> {
    if o.record.is_some() {
        return Err(MissionError::Usage(format!(
            "--record: {} runs one control loop per robot process, none in this one to record",
            files.mission_path.display()
        )));
    }
    let report = run_team(files)?;
    report.print(o.json);
    Ok(report.success)
}

/// Unix time, ns.
fn unix_ns() -> u64 {
    bridge::clock::unix_ns()
}

/// A state from a robot, as it arrived.
struct Arrival {
    member: usize,
    bytes: Vec<u8>,
    unix_ns: u64,
}

/// The processes of the run; stopped in order when dropped (robots first, so that their
/// reports are written while their bridges still run, then bridges, then the planner).
struct Team {
    members: Vec<ChildProcess>,
    bridges: Vec<ChildProcess>,
    planner: Option<ChildProcess>,
}

impl Team {
    fn failure(&mut self) -> Option<MissionError> {
        self.members
            .iter_mut()
            .chain(self.bridges.iter_mut())
            .chain(self.planner.iter_mut())
            .find_map(ChildProcess::failure)
    }

    fn stop(&mut self) {
        for m in &mut self.members {
            m.stop();
        }
        for b in &mut self.bridges {
            b.stop();
        }
        if let Some(p) = &mut self.planner {
            p.stop();
        }
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        self.stop();
    }
}

/// A loopback port free now (the coordinator's Zenoh session listens on it).
fn free_port() -> Result<u16, MissionError> {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .map_err(|e| MissionError::Runtime(format!("no free loopback port: {e}")))
}

fn zenoh_error(what: &str, e: impl std::fmt::Display) -> MissionError {
    MissionError::Runtime(format!("zenoh: {what}: {e}"))
}

fn run_team(files: &MissionFiles) -> Result<DistributedReport, MissionError> {
    let wall = Instant::now();
    let (f, t) = team(files)?;
    let circles = mission_circles(files, f)?;
    let dir = files
        .mission_path
        .parent()
        .unwrap_or_else(|| Path::new("."));
    let bridge_path = dir.join(&t.bridge);
    let endpoint = format!("tcp/127.0.0.1:{}", free_port()?);
    // Every robot's bridge file as its bridge will read it: a bad file is this run's usage
    // error, before any process starts.
    for name in &t.members {
        bridge::config::load_with(
            &bridge_path,
            &bridge::config::Overrides {
                robot: Some(name.clone()),
                connect: vec![endpoint.clone()],
            },
        )
        .map_err(|e| MissionError::Usage(e.to_string()))?;
    }
    let config = bridge::session::zenoh_config(std::slice::from_ref(&endpoint), &[])
        .map_err(|e| MissionError::Runtime(e.to_string()))?;
    let session = zenoh::open(config)
        .wait()
        .map_err(|e| zenoh_error(&format!("opening the session on {endpoint}"), e))?;
    let (tx, states) = sync_channel::<Arrival>(STATE_QUEUE);
    let queue_full = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    let full = queue_full.clone();
    let names = t.members.clone();
    let _sub = session
        .declare_subscriber(bridge::session::key(
            "*",
            ipc::catalogue::FORMATION_MEMBER_STATE.name,
        ))
        .callback(move |sample| {
            // tradr/{robot}/formation_member_state: the robot is the key's middle segment.
            let key = sample.key_expr().as_str();
            let Some(member) = key
                .split('/')
                .nth(1)
                .and_then(|r| names.iter().position(|n| n == r))
            else {
                return;
            };
            let a = Arrival {
                member,
                bytes: sample.payload().to_bytes().into_owned(),
                unix_ns: unix_ns(),
            };
            if let Err(TrySendError::Full(_)) = tx.try_send(a) {
                full.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
        })
        .wait()
        .map_err(|e| zenoh_error("subscribing to the robots' states", e))?;

    // The team's mission clock starts now.
    let epoch = unix_ns();
    let mission_now = || unix_ns().saturating_sub(epoch);
    let run_ns = crate::paths::run_namespace();
    let setup = files.ipc(run_ns.clone());
    let reports = std::env::temp_dir().join(format!("{run_ns}-reports"));
    std::fs::create_dir_all(&reports)
        .map_err(|e| MissionError::Runtime(format!("{}: cannot create: {e}", reports.display())))?;
    let report_path = |i: usize| reports.join(format!("member{i}.json"));
    let mut team = Team {
        members: Vec::new(),
        bridges: Vec::new(),
        planner: None,
    };
    for (i, name) in t.members.iter().enumerate() {
        let ns = format!("{run_ns}-{name}");
        team.members.push(ChildProcess::spawn_with(
            "formation-member",
            &files.mission_path,
            &ns,
            &[
                "--member".into(),
                i.to_string(),
                "--epoch-unix-ns".into(),
                epoch.to_string(),
                "--report".into(),
                report_path(i).display().to_string(),
            ],
        )?);
        team.bridges.push(ChildProcess::spawn_with(
            "bridge",
            &bridge_path,
            &ns,
            &[
                "--robot".into(),
                name.clone(),
                "--connect".into(),
                endpoint.clone(),
            ],
        )?);
    }
    team.planner = Some(start_planner(
        "formation-planner",
        &files.mission_path,
        &setup,
        &[],
        &ipc::catalogue::FORMATION_PING,
        &ipc::catalogue::FORMATION_PONG,
    )?);
    let plan_wall = Instant::now();
    let mut plan = request_plan(files, f, &setup, &mut team)?;
    let planning_time_s = plan_wall.elapsed().as_secs_f64();
    let mut watch = Watch::new(f, t, &circles);
    let mut error = None;
    if plan.status != formation_status::OK {
        error = Some(format!(
            "the formation planner answered status {} with {} states",
            plan.status, plan.len
        ));
    }
    // Every robot heard from before the plan goes out. From here on a failure ends the run
    // with a report: the robots that still run are stopped in order and write theirs.
    let heard = Instant::now();
    while error.is_none() && watch.heard.iter().any(|h| !h) {
        if let Some(e) = team.failure() {
            error = Some(e.to_string());
            break;
        }
        if heard.elapsed() > TEAM_START {
            let silent: Vec<&str> = t
                .members
                .iter()
                .zip(&watch.heard)
                .filter(|(_, h)| !**h)
                .map(|(n, _)| n.as_str())
                .collect();
            error = Some(format!(
                "no state over Zenoh from {} within {TEAM_START:?}",
                silent.join(", ")
            ));
            break;
        }
        watch.drain(&states, None, epoch);
        std::thread::sleep(Duration::from_millis(5));
    }
    let path = (plan.status == formation_status::OK).then(|| TimedPath::from_plan(&plan));
    let mut plan_bytes = vec![0u64; t.members.len()];
    let mut start_ns = None;
    let mut interrupted = false;
    if error.is_none()
        && let Some(p) = &path
    {
        // On the robots' cycle grid (they start their loops on whole periods of mission time),
        // so that frame k applies at start + k periods on every robot, as in one loop.
        let period = files.robot.period_ns();
        let start = (mission_now() + secs_to_nanos(t.start_lead_s)).div_ceil(period) * period;
        plan.start_ns = start;
        start_ns = Some(start);
        let text = serde_json::to_vec(&plan)
            .map_err(|e| MissionError::Runtime(format!("the plan does not serialise: {e}")))?;
        for (i, name) in t.members.iter().enumerate() {
            let key = bridge::session::key(name, ipc::catalogue::FORMATION_PLAN.name);
            session
                .put(&key, text.clone())
                .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
                .wait()
                .map_err(|e| zenoh_error(&format!("putting the plan to {key}"), e))?;
            plan_bytes[i] = text.len() as u64;
        }
        log::info!(
            "plan of {} states ({:.1} s) sent to {} robots, {} bytes each; motion at {:.2} s",
            plan.len,
            p.duration_s(),
            t.members.len(),
            text.len(),
            nanos_to_secs(start)
        );
        let end = secs_to_nanos(files.mission.duration_s);
        loop {
            if crate::signals::stop_requested() {
                interrupted = true;
                break;
            }
            if let Some(e) = team.failure() {
                error = Some(e.to_string());
                break;
            }
            watch.drain(&states, Some((start, p)), epoch);
            if watch.all_complete() {
                break;
            }
            let now = mission_now();
            if let Some(lost) = watch.silent(now, secs_to_nanos(t.state_timeout_s)) {
                error = Some(format!(
                    "{} sent no state for {} s",
                    t.members[lost], t.state_timeout_s
                ));
                break;
            }
            if now >= end {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    // The robots write their reports on SIGTERM; their bridges and the planner go after them.
    for m in &mut team.members {
        m.stop();
    }
    watch.drain(&states, start_ns.zip(path.as_ref()), epoch);
    team.stop();
    let member_reports: Vec<Option<MemberReport>> = (0..t.members.len())
        .map(|i| {
            std::fs::read(report_path(i))
                .ok()
                .and_then(|b| serde_json::from_slice(&b).ok())
        })
        .collect();
    std::fs::remove_dir_all(&reports).ok();
    if error.is_none()
        && let Some(i) = member_reports.iter().position(Option::is_none)
    {
        error = Some(format!("{} wrote no report", t.members[i]));
    }
    let span_s = wall.elapsed().as_secs_f64();
    Ok(watch.report(
        files,
        f,
        Summary {
            planning_time_s,
            planned_duration_s: path.as_ref().map_or(0.0, TimedPath::duration_s),
            start_ns,
            member_reports,
            plan_bytes,
            span_s,
            queue_full: queue_full.load(std::sync::atomic::Ordering::Relaxed),
            error,
            interrupted,
        },
    ))
}

/// Asks the coordinator's planner for the plan and waits for it.
fn request_plan(
    files: &MissionFiles,
    f: &FormationMission,
    setup: &runtime::ipc_ports::IpcSetup,
    team: &mut Team,
) -> Result<Box<FormationPlan>, MissionError> {
    let req = plan_request(files, f, REQUEST_SEQ)?;
    let node = ipc::open_node(
        &format!("formation-coordinator-{}", std::process::id()),
        setup.config.as_deref(),
    )?;
    let plans = ipc::catalogue::FORMATION_PLAN.subscriber(&node, &setup.namespace, &setup.robot)?;
    let requests =
        ipc::catalogue::FORMATION_PLAN_REQUEST.publisher(&node, &setup.namespace, &setup.robot)?;
    requests
        .send_copy(req)
        .map_err(|e| MissionError::Runtime(format!("formation plan request not sent: {e:?}")))?;
    let start = Instant::now();
    loop {
        if let Some(e) = team.failure() {
            return Err(e);
        }
        match plans.receive() {
            Ok(Some(s)) if s.request_seq == REQUEST_SEQ => return Ok(Box::new(*s)),
            Ok(_) => {}
            Err(e) => {
                return Err(MissionError::Runtime(format!(
                    "formation plan not received: {e:?}"
                )));
            }
        }
        if start.elapsed() > PLAN_WAIT {
            return Err(MissionError::Runtime(format!(
                "the formation planner sent no plan within {PLAN_WAIT:?}"
            )));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// What the run adds to the watch's figures.
struct Summary {
    planning_time_s: f64,
    planned_duration_s: f64,
    start_ns: Option<u64>,
    member_reports: Vec<Option<MemberReport>>,
    plan_bytes: Vec<u64>,
    span_s: f64,
    queue_full: u64,
    error: Option<String>,
    interrupted: bool,
}

/// A robot's newest state.
#[derive(Clone, Copy)]
struct Latest {
    stamp_ns: u64,
    p: [f64; 2],
    v: [f64; 2],
}

/// The figures taken from the states as they arrive.
struct Watch<'a> {
    names: &'a [String],
    offsets: Vec<[f64; 2]>,
    radius_m: f64,
    circles: &'a [Circle],
    heard: Vec<bool>,
    latest: Vec<Option<Latest>>,
    last_arrival_ns: Vec<u64>,
    complete_at: Vec<Option<u64>>,
    states: Vec<u64>,
    bytes: Vec<u64>,
    refused: u64,
    errors: super::super::formation_carry::ErrorStats,
    min_clearance_m: f64,
    in_contact: Vec<bool>,
    obstacle_collisions: u64,
    min_separation_m: f64,
    pair_contact: BTreeMap<(usize, usize), bool>,
    robot_collisions: u64,
    ages_ms: Vec<f64>,
}

impl<'a> Watch<'a> {
    fn new(f: &FormationMission, t: &'a DistributedTeam, circles: &'a [Circle]) -> Self {
        let m = t.members.len();
        Self {
            names: &t.members,
            offsets: f.offsets.clone(),
            radius_m: f.robot_radius_m,
            circles,
            heard: vec![false; m],
            latest: vec![None; m],
            last_arrival_ns: vec![0; m],
            complete_at: vec![None; m],
            states: vec![0; m],
            bytes: vec![0; m],
            refused: 0,
            errors: Default::default(),
            min_clearance_m: f64::INFINITY,
            in_contact: vec![false; m],
            obstacle_collisions: 0,
            min_separation_m: f64::INFINITY,
            pair_contact: BTreeMap::new(),
            robot_collisions: 0,
            ages_ms: Vec::new(),
        }
    }

    fn all_complete(&self) -> bool {
        self.complete_at.iter().all(Option::is_some)
    }

    /// The first robot silent for longer than `timeout` (mission time), if any.
    fn silent(&self, now: u64, timeout: u64) -> Option<usize> {
        self.last_arrival_ns
            .iter()
            .position(|&t| now.saturating_sub(t) > timeout)
    }

    /// Takes every queued state; with the plan and its start, scores them.
    fn drain(&mut self, rx: &Receiver<Arrival>, plan: Option<(u64, &TimedPath)>, epoch: u64) {
        while let Ok(a) = rx.try_recv() {
            let i = a.member;
            self.bytes[i] += a.bytes.len() as u64;
            let s: FormationMemberState = match serde_json::from_slice(&a.bytes) {
                Ok(s) => s,
                Err(_) => {
                    self.refused += 1;
                    continue;
                }
            };
            self.states[i] += 1;
            self.heard[i] = true;
            let arrival = a.unix_ns.saturating_sub(epoch);
            self.last_arrival_ns[i] = arrival;
            self.ages_ms
                .push(arrival.saturating_sub(s.stamp_ns) as f64 / 1e6);
            let Some((start, path)) = plan else {
                continue;
            };
            if s.stamp_ns < start {
                continue;
            }
            self.score(i, &s, start, path);
        }
    }

    fn score(&mut self, i: usize, s: &FormationMemberState, start: u64, path: &TimedPath) {
        let tau = nanos_to_secs(s.stamp_ns - start);
        if let Some(q) = path.slot_at(tau, self.offsets[i]) {
            self.errors.add((s.p[0] - q[0]).hypot(s.p[1] - q[1]));
        }
        let r = self.radius_m;
        let clearance = self
            .circles
            .iter()
            .map(|c| (s.p[0] - c.x).hypot(s.p[1] - c.y) - c.r - r)
            .fold(f64::INFINITY, f64::min);
        self.min_clearance_m = self.min_clearance_m.min(clearance);
        let touching = clearance <= 0.0;
        if touching && !self.in_contact[i] {
            self.obstacle_collisions += 1;
        }
        self.in_contact[i] = touching;
        for (j, other) in self.latest.iter().enumerate() {
            let Some(o) = other else { continue };
            if j == i {
                continue;
            }
            let dt = (s.stamp_ns as f64 - o.stamp_ns as f64) / 1e9;
            if dt.abs() > EXTRAPOLATION_LIMIT_S {
                continue;
            }
            let pj = [o.p[0] + o.v[0] * dt, o.p[1] + o.v[1] * dt];
            let gap = (s.p[0] - pj[0]).hypot(s.p[1] - pj[1]) - 2.0 * r;
            self.min_separation_m = self.min_separation_m.min(gap);
            let pair = (i.min(j), i.max(j));
            let was = self.pair_contact.insert(pair, gap <= 0.0).unwrap_or(false);
            if gap <= 0.0 && !was {
                self.robot_collisions += 1;
            }
        }
        self.latest[i] = Some(Latest {
            stamp_ns: s.stamp_ns,
            p: s.p,
            v: s.v,
        });
        if s.complete == 1 && self.complete_at[i].is_none() {
            self.complete_at[i] = Some(s.stamp_ns);
        }
    }

    fn report(self, files: &MissionFiles, f: &FormationMission, run: Summary) -> DistributedReport {
        let reports: Vec<&MemberReport> = run.member_reports.iter().flatten().collect();
        let all = reports.len() == run.member_reports.len();
        let fold = |g: fn(&MemberReport) -> f64, init: f64, h: fn(f64, f64) -> f64| {
            reports.iter().map(|r| g(r)).fold(init, h)
        };
        let (sum_sq, n) = reports.iter().fold((0.0, 0u64), |(s, n), r| {
            (s + r.formation_error_sum_sq_m2, n + r.error_samples)
        });
        let obstacle_collisions: u64 = reports.iter().map(|r| r.obstacle_collisions).sum();
        let collisions = obstacle_collisions + self.robot_collisions;
        let formation_error_max_m = fold(|r| r.formation_error_max_m, 0.0, f64::max);
        let alloc_per_cycle_max = reports
            .iter()
            .map(|r| r.alloc_per_cycle_max)
            .max()
            .unwrap_or(0);
        let done = self
            .complete_at
            .iter()
            .copied()
            .collect::<Option<Vec<u64>>>();
        let time_to_goal_s = match (done, run.start_ns) {
            (Some(d), Some(s)) => d.iter().max().map(|&t| nanos_to_secs(t.saturating_sub(s))),
            _ => None,
        };
        let reached = time_to_goal_s.is_some();
        let span = run.span_s.max(1e-9);
        let members = run
            .member_reports
            .iter()
            .enumerate()
            .map(|(i, r)| MemberSummary {
                name: self.names[i].clone(),
                states: self.states[i],
                state_kbps: self.bytes[i] as f64 / 1e3 / span,
                plan_bytes: run.plan_bytes[i],
                complete_at_s: self.complete_at[i].map(nanos_to_secs),
                report: r.clone(),
            })
            .collect();
        DistributedReport {
            success: reached
                && all
                && collisions == 0
                && alloc_per_cycle_max == 0
                && formation_error_max_m <= f.formation_error_limit_m
                && run.error.is_none()
                && !run.interrupted,
            mission: files.mission.name.clone(),
            mode: "sim-distributed",
            seed: files.mission.seed,
            robots: self.offsets.len(),
            planning_time_s: run.planning_time_s,
            planned_duration_s: run.planned_duration_s,
            motion_start_s: run.start_ns.map(nanos_to_secs),
            reached_goal: reached,
            time_to_goal_s,
            formation_error_max_m,
            formation_error_rms_m: if n == 0 {
                0.0
            } else {
                (sum_sq / n as f64).sqrt()
            },
            final_slot_error_max_m: fold(|r| r.final_slot_error_m, 0.0, f64::max),
            min_clearance_m: fold(|r| r.min_clearance_m, f64::INFINITY, f64::min),
            collisions,
            obstacle_collisions,
            robot_collisions: self.robot_collisions,
            min_separation_m: self.min_separation_m,
            schedule_lag_max_s: fold(|r| r.schedule_lag_max_s, 0.0, f64::max),
            alloc_per_cycle_max,
            deadline_misses: reports.iter().map(|r| r.deadline_misses).sum(),
            over_zenoh: ZenohFigures {
                states: self.states.iter().sum(),
                refused: self.refused,
                queue_full: run.queue_full,
                formation_error_max_m: self.errors.max,
                formation_error_rms_m: self.errors.rms(),
                min_clearance_m: self.min_clearance_m,
                obstacle_collisions: self.obstacle_collisions,
                state_age_ms: Percentiles::of(self.ages_ms),
            },
            members,
            error: run.error,
            interrupted: run.interrupted,
            wall_time_s: run.span_s,
        }
    }
}
