//! What every UGV mission shares: the lock-step world and its adapters, the loop built from the
//! robot file's graph, the slots a mission reads, and the navigation hooks (planner faults, map
//! updates, plans, the safe-state log, the goal).

use std::path::{Path, PathBuf};

use drivers::MonotonicClock;
use hal::clock::{Nanos, nanos_to_secs, secs_to_nanos};
use iceoryx2::port::publisher::Publisher;
use ipc::{IpcNode, MapUpdate, Plan, Pong, RobotState, Transport};
use pictures::MissionTrace;
use runtime::assemble::build_graph;
use runtime::ipc_ports::IpcSetup;
use runtime::{BuildContext, ControlLoop, SlotRef};
use settings::mission::Goal;
use settings::{MissionConfig, RobotConfig};
use sim_hal::paced::PacedClock;
use sim_hal::{LockstepClock, LockstepWorld, Truth, UgvWorld};

use crate::children::{ChildProcess, PLANNER_START_TIMEOUT, handshake};
use crate::driver::{Flow, Hooks, Loop, RunOutcome, Waiter};
use crate::error::MissionError;
use crate::report::{RunFacts, SafeStateLog};
use crate::sim::{SharedWifi, UgvDevices};

/// A mission file with its robot file, and where the run's services live.
#[derive(Debug, Clone)]
pub struct MissionFiles {
    /// The mission file.
    pub mission_path: PathBuf,
    /// The robot file it names.
    pub robot_path: PathBuf,
    /// The mission.
    pub mission: MissionConfig,
    /// The robot.
    pub robot: RobotConfig,
    /// The iceoryx2 configuration.
    pub iceoryx2: Option<PathBuf>,
}

impl MissionFiles {
    /// Loads and checks `mission_path` and its robot.
    pub fn load(mission_path: &Path) -> Result<Self, MissionError> {
        let (mission, robot) = settings::load_mission(mission_path)?;
        Ok(Self {
            robot_path: settings::robot_path(mission_path, &mission),
            iceoryx2: crate::paths::iceoryx2_config(mission_path),
            mission_path: mission_path.to_path_buf(),
            mission,
            robot,
        })
    }

    /// The services of a run in namespace `namespace`.
    pub fn ipc(&self, namespace: String) -> IpcSetup {
        IpcSetup {
            config: self.iceoryx2.clone(),
            namespace,
            robot: self.robot.name.clone(),
        }
    }

    /// The mission's simulated WiFi adapters (none without `[radio]`); a bad radio section is a
    /// configuration error naming the mission file.
    pub fn sim_wifi(
        &self,
        mission: &MissionConfig,
        robot: &RobotConfig,
    ) -> Result<Option<sim_radio::SimWifi>, MissionError> {
        sim_radio::SimWifi::from_mission(mission, robot).map_err(|e| {
            MissionError::Config(settings::ConfigError::Invalid {
                path: self.mission_path.clone(),
                key: e.key,
                reason: e.reason,
            })
        })
    }
}

/// A lock-step UGV world and its adapters.
pub fn ugv_world(
    files: &MissionFiles,
    mission: &MissionConfig,
    robot: &RobotConfig,
) -> Result<UgvDevices, MissionError> {
    let mut w = UgvWorld::new(mission, robot);
    let tracks = match (
        sim_hal::tracks::SimTracks::new(mission, robot),
        drivers::tracks::TrackedBaseConfig::from_robot(robot),
    ) {
        (Some(t), Some(cfg)) => {
            w.attach_tracks(t);
            let start = hal::base::Odometry {
                x_m: mission.start.x,
                y_m: mission.start.y,
                yaw_rad: mission.start.yaw,
                ..Default::default()
            };
            Some((cfg, start))
        }
        _ => None,
    };
    let world = LockstepWorld::new(w);
    let wifi = SharedWifi::new(world.wifi(files.sim_wifi(mission, robot)?));
    Ok(UgvDevices {
        world,
        wifi,
        tracks,
    })
}

/// The loop of `robot`'s graph for `goals` on `devices`' world, activated (start-up).
pub fn lockstep_loop(
    files: &MissionFiles,
    mission: &MissionConfig,
    robot: &RobotConfig,
    goals: &[Goal],
    devices: &mut UgvDevices,
    ipc: &IpcSetup,
) -> Result<Loop<LockstepClock>, MissionError> {
    let ctx = BuildContext {
        robot,
        mission: Some(mission),
        goals,
        period_ns: robot.period_ns(),
    };
    let graph = build_graph(&robot.graph, &ctx, devices, ipc)
        .map_err(|e| MissionError::graph(&files.robot_path, e))?;
    let clock = devices.world.clock();
    let mut lp =
        ControlLoop::new(clock, graph, false).map_err(|e| MissionError::Runtime(e.to_string()))?;
    lp.activate()
        .map_err(|e| MissionError::Runtime(e.to_string()))?;
    Ok(lp)
}

/// The mission's world and the loop of its robot's graph, paced in real time (the world advances
/// with the wall clock): built, not yet activated, so that the caller can find its slots and
/// bring up what the loop talks to first.
pub fn paced_loop(
    files: &MissionFiles,
    ipc: &IpcSetup,
) -> Result<(UgvDevices, Loop<PacedClock<MonotonicClock>>), MissionError> {
    let mut devices = ugv_world(files, &files.mission, &files.robot)?;
    let ctx = BuildContext {
        robot: &files.robot,
        mission: Some(&files.mission),
        goals: &files.mission.goals,
        period_ns: files.robot.period_ns(),
    };
    let graph = build_graph(&files.robot.graph, &ctx, &mut devices, ipc)
        .map_err(|e| MissionError::graph(&files.robot_path, e))?;
    let clock = PacedClock::new(devices.world.clone(), MonotonicClock);
    let lp =
        ControlLoop::new(clock, graph, true).map_err(|e| MissionError::Runtime(e.to_string()))?;
    Ok((devices, lp))
}

/// The slots a UGV mission reads between cycles.
#[derive(Clone, Copy)]
pub struct UgvSlots {
    /// Plans received this cycle.
    pub plan: SlotRef<Option<Plan>>,
    /// The planner's pong received this cycle.
    pub pong: SlotRef<Option<Pong>>,
    /// The robot state of this cycle.
    pub state: SlotRef<Option<RobotState>>,
}

impl UgvSlots {
    /// Finds them; an error naming the robot file when its graph lacks one.
    pub fn find<C: hal::Clock>(lp: &Loop<C>, files: &MissionFiles) -> Result<Self, MissionError> {
        Ok(Self {
            plan: need_slot(
                lp,
                files,
                "ipc.plan",
                "the plan service ([[graph.subscribe]] plan)",
            )?,
            pong: need_slot(
                lp,
                files,
                "ipc.planner_pong",
                "the planner's pongs ([[graph.subscribe]] planner_pong)",
            )?,
            state: need_slot(
                lp,
                files,
                "robot_state.state",
                "a robot state (a ugv_state task)",
            )?,
        })
    }
}

/// Slot `name` of `lp`; an error naming the robot file and `what` the mission needs when the
/// graph lacks it.
pub fn need_slot<C: hal::Clock, S: runtime::Signal>(
    lp: &Loop<C>,
    files: &MissionFiles,
    name: &str,
    what: &str,
) -> Result<SlotRef<S>, MissionError> {
    lp.slot(name).map_err(|e| {
        MissionError::Usage(format!(
            "{}: a mission of kind {} needs {what}: {e}",
            files.robot_path.display(),
            kind_name(files.mission.kind)
        ))
    })
}

/// What a UGV navigation run observes every cycle, whichever driver runs it: plans received, the
/// safe-state log, the robot state, and when the last goal was reached.
pub struct UgvProgress {
    slots: UgvSlots,
    period_s: f64,
    /// Safe-state log.
    pub safe: SafeStateLog,
    /// Plans received.
    pub plans_received: u64,
    /// Mission time when the last goal was reached, s.
    pub time_to_goal_s: Option<f64>,
    /// The last robot state.
    pub last_state: RobotState,
}

impl UgvProgress {
    /// Progress of a run of `files`' robot on `lp`.
    pub fn new<C: hal::Clock>(lp: &Loop<C>, files: &MissionFiles) -> Result<Self, MissionError> {
        Ok(Self {
            slots: UgvSlots::find(lp, files)?,
            period_s: nanos_to_secs(files.robot.period_ns()),
            safe: SafeStateLog::default(),
            plans_received: 0,
            time_to_goal_s: None,
            last_state: RobotState::default(),
        })
    }

    /// The slots it reads.
    pub fn slots(&self) -> UgvSlots {
        self.slots
    }

    /// Takes a cycle in at mission time `t_s`; true once every goal is reached.
    pub fn observe<C: hal::Clock>(&mut self, lp: &Loop<C>, t_s: f64) -> bool {
        if lp.read(self.slots.plan).is_some_and(|p| p.is_some()) {
            self.plans_received += 1;
        }
        let state = lp
            .read(self.slots.state)
            .and_then(|s| *s)
            .unwrap_or(self.last_state);
        self.last_state = state;
        self.safe.observe(state.safe_state, self.period_s);
        let complete = state.mission_complete != 0;
        if complete {
            self.time_to_goal_s = Some(t_s);
        }
        complete
    }

    /// The run's facts for its report.
    pub fn facts(
        &self,
        mode: &'static str,
        sim_time_s: f64,
        run: &RunOutcome,
        planner_restarts: u32,
    ) -> RunFacts {
        RunFacts {
            mode,
            sim_time_s,
            wall_time_s: run.wall_time_s,
            reached_goal: self.last_state.mission_complete != 0,
            goals_reached: self.last_state.goal_index,
            time_to_goal_s: self.time_to_goal_s,
            safe_state: self.safe.clone(),
            plans_received: self.plans_received,
            planner_restarts,
            interrupted: run.interrupted,
            world_lost: None,
        }
    }
}

/// Starts the A* planner process of `files`' mission on `setup` and waits for its answer.
pub fn start_astar(files: &MissionFiles, setup: &IpcSetup) -> Result<ChildProcess, MissionError> {
    crate::children::start_planner(
        "planner",
        &files.mission_path,
        setup,
        &[],
        &ipc::catalogue::PLANNER_PING,
        &ipc::catalogue::PLANNER_PONG,
    )
}

/// The mission kind's name as written in mission files.
pub fn kind_name(k: settings::mission::MissionKind) -> &'static str {
    use settings::mission::MissionKind::*;
    match k {
        UgvNavigation => "ugv_navigation",
        Rcamp => "rcamp",
        DoaEvaluation => "doa_evaluation",
        FormationCarry => "formation_carry",
        FormationCarryDistributed => "formation_carry_distributed",
        ArmTouch => "arm_touch",
        MavPick => "mav_pick",
        Xview => "xview",
        Registration => "registration",
        Explore => "explore",
        Deform => "deform",
        Teleop => "teleop",
    }
}

/// What a mission adds to navigation (the DoA scoring): it sees every cycle, world frozen.
pub trait CycleObserver {
    /// Once the loop is built, before its first cycle: find slots, open endpoints on the run's
    /// services.
    fn start(
        &mut self,
        _lp: &Loop<LockstepClock>,
        _files: &MissionFiles,
        _setup: &IpcSetup,
    ) -> Result<(), MissionError> {
        Ok(())
    }

    /// After each cycle, with the ground truth at the cycle's read.
    fn after_cycle(&mut self, _lp: &Loop<LockstepClock>, _truth: &Truth, _wifi: &SharedWifi) {}
}

/// The plain navigation mission observes nothing.
impl CycleObserver for () {}

/// The hooks of a lock-step UGV navigation run: the planner's faults and map updates before a
/// cycle; plans, the driven path, the safe-state log and the goal after it.
pub struct NavHooks<'o> {
    world: LockstepWorld,
    wifi: SharedWifi,
    setup: IpcSetup,
    _node: IpcNode,
    map_pub: Publisher<Transport, MapUpdate, ()>,
    planner: ChildProcess,
    kill_at: Option<Nanos>,
    restart_at: Option<Nanos>,
    map_epoch: u64,
    observer: &'o mut dyn CycleObserver,
    /// Plans, safe state, goal.
    pub progress: UgvProgress,
    /// The picture's trace.
    pub trace: MissionTrace,
}

impl<'o> NavHooks<'o> {
    /// The hooks of a run of `files`' mission with `planner` answering on `setup`.
    pub fn new(
        files: &MissionFiles,
        lp: &Loop<LockstepClock>,
        devices: &UgvDevices,
        setup: IpcSetup,
        planner: ChildProcess,
        observer: &'o mut dyn CycleObserver,
    ) -> Result<Self, MissionError> {
        let node = ipc::open_node(
            &format!("mapping-{}", std::process::id()),
            setup.config.as_deref(),
        )?;
        let map_pub =
            ipc::catalogue::MAP_UPDATE.publisher(&node, &setup.namespace, &setup.robot)?;
        let f = &files.mission.faults;
        Ok(Self {
            progress: UgvProgress::new(lp, files)?,
            world: devices.world.clone(),
            wifi: devices.wifi.clone(),
            setup,
            _node: node,
            map_pub,
            planner,
            kill_at: f.planner_kill_at_s.map(secs_to_nanos),
            restart_at: f.planner_restart_at_s.map(secs_to_nanos),
            map_epoch: 0,
            observer,
            trace: MissionTrace::default(),
        })
    }

    /// Times the planner was restarted.
    pub fn planner_restarts(&self) -> u32 {
        self.planner.restarts()
    }

    /// Stops the planner (after the run).
    pub fn stop_planner(&mut self) {
        self.planner.stop();
    }

    /// Ground truth now.
    pub fn truth(&self) -> Truth {
        self.world.with(Truth::default(), |w| w.truth())
    }
}

impl Hooks<LockstepClock> for NavHooks<'_> {
    fn before_cycle(
        &mut self,
        lp: &mut Loop<LockstepClock>,
        waiter: &mut Waiter,
    ) -> Result<(), MissionError> {
        let now = self.world.with(0, |w| w.now());
        // A planner that stopped on its own (not the injected kill below) ends the run with its
        // error, rather than a run that waits on answers that cannot come.
        if let Some(e) = self.planner.failure() {
            return Err(e);
        }
        if self.kill_at.is_some_and(|t| now >= t) {
            self.kill_at = None;
            self.planner.kill();
        }
        if self.restart_at.is_some_and(|t| now >= t) {
            self.restart_at = None;
            self.planner.restart()?;
            let ok = handshake(
                &self.setup,
                &ipc::catalogue::PLANNER_PING,
                &ipc::catalogue::PLANNER_PONG,
                PLANNER_START_TIMEOUT,
                Some(&mut self.planner),
            )?;
            waiter.set_responsive(ok);
        }
        // The mapping side: world changes reach the planner before the next cycle.
        let mut expect_epoch = None;
        for event in self.world.with(Vec::new(), |w| w.take_fired_events()) {
            self.map_epoch += 1;
            self.trace.added.extend(event.circles.iter().copied());
            if self
                .map_pub
                .send_copy(sim_hal::hil::map_update(self.map_epoch, &event.circles))
                .is_err()
            {
                log::warn!("map update {} not delivered", self.map_epoch);
            }
            expect_epoch = Some(self.map_epoch);
        }
        if let Some(ep) = expect_epoch {
            waiter.acknowledged(lp, ipc::catalogue::PLANNER_PONG.name, ep);
        }
        Ok(())
    }

    fn after_cycle(&mut self, lp: &mut Loop<LockstepClock>, waiter: &mut Waiter) -> Flow {
        let truth = self.truth();
        self.observer.after_cycle(lp, &truth, &self.wifi);
        let slots = self.progress.slots();
        if let Some(plan) = lp.read(slots.plan).and_then(|p| *p)
            && !plan.path().is_empty()
        {
            self.trace
                .push_plan(plan.path().iter().map(|p| (p.x, p.y)).collect());
        }
        // Ground truth for the picture, every 0.1 s.
        if truth.now_ns.is_multiple_of(100_000_000) {
            self.trace.push_driven((truth.x_m, truth.y_m));
        }
        if lp.read(slots.pong).is_some_and(|p| p.is_some()) {
            waiter.set_responsive(true);
        }
        if self.progress.observe(lp, nanos_to_secs(truth.now_ns)) {
            return Flow::Stop;
        }
        Flow::Continue
    }

    fn progress(&self, _lp: &Loop<LockstepClock>) -> Option<String> {
        let t = self.truth();
        Some(format!(
            "at ({:.1}, {:.1}), goal {}",
            t.x_m, t.y_m, self.progress.last_state.goal_index
        ))
    }
}
