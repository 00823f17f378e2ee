//! One `arm_touch` run in lock-step: the arm graph in the one control loop against the
//! simulated arm, the scripted faults injected between cycles, and the figures taken from
//! ground truth the controller never sees.
//!
//! Figures (F_n = the true contact force along −approach, t_c = the first instant of true
//! contact, sampled every control period):
//! - settling time: from t_c to the last sample outside |F_n − F_set| ≤ target band, over the
//!   hold window [t_c, t_c + hold_s];
//! - force error: mean and max of |F_n − F_set| over [t_c + settle target, t_c + hold_s]
//!   (after the time the target allows for settling), and the largest F_n overall;
//! - orthogonal position error: the true tip's distance from the approach line through the
//!   target, mean and max over the hold window.

use hal::clock::{nanos_to_secs, secs_to_nanos};
use ipc::SafeReasons;
use runtime::SlotRef;
use runtime::stats::StatsSummary;
use settings::arm_touch::{ArmTouchMission, TouchSim};
use sim_hal::arm::{ArmClock, ArmLockstep, ArmTruth};
use tasks::arm::{TouchPhase, TouchStatus};

use super::faults::{FaultScript, FaultTracker};
use super::report::RunFigures;
use super::setup::{ArmDevices, arm_config, sensor_config, world};
use crate::driver::{Flow, Hooks, Loop, Waiter};
use crate::error::MissionError;
use crate::kinds::ugv::{MissionFiles, need_slot};
use crate::lockstep_run;
use crate::recording::Recording;
use crate::report::SafeStateLog;

struct TouchHooks {
    world: ArmLockstep,
    status: SlotRef<TouchStatus>,
    guard: SlotRef<SafeReasons>,
    m: ArmTouchMission,
    period_s: f64,
    a: [f64; 3],
    line: [f64; 3],
    contact_ns: Option<u64>,
    samples: Vec<(u64, f64, f64)>,
    peak_n: f64,
    safe: SafeStateLog,
    faults: FaultTracker,
    script: FaultScript,
    cycle: u64,
    last_status: TouchStatus,
}

impl TouchHooks {
    fn truth(&self) -> ArmTruth {
        self.world.with(ArmTruth::default(), |w| *w.truth())
    }
}

impl Hooks<ArmClock> for TouchHooks {
    fn before_cycle(&mut self, _: &mut Loop<ArmClock>, _: &mut Waiter) -> Result<(), MissionError> {
        let now = self.world.with(0, |w| w.now());
        self.script
            .apply(&self.world, now, &mut self.faults, self.cycle);
        Ok(())
    }

    fn after_cycle(&mut self, lp: &mut Loop<ArmClock>, _: &mut Waiter) -> Flow {
        let t = self.truth();
        let status = lp.read(self.status).map_or(self.last_status, |s| *s);
        self.last_status = status;
        let reasons = lp.read(self.guard).map_or(SafeReasons::NONE, |r| *r);
        self.safe.observe(reasons.0, self.period_s);
        self.faults
            .observe(self.cycle, t.now_ns, reasons, status.phase);
        self.cycle += 1;
        let fnorm =
            -(t.force_n[0] * self.a[0] + t.force_n[1] * self.a[1] + t.force_n[2] * self.a[2]);
        if self.contact_ns.is_none() && t.depth_m > 0.0 {
            self.contact_ns = Some(t.now_ns);
        }
        if let Some(tc) = self.contact_ns {
            let p = t.tip;
            let s = p[0] * self.a[0] + p[1] * self.a[1] + p[2] * self.a[2];
            let d: [f64; 3] = core::array::from_fn(|k| p[k] - self.a[k] * s - self.line[k]);
            let orth = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            self.samples.push((t.now_ns - tc, fnorm, orth));
            self.peak_n = self.peak_n.max(fnorm);
            if t.now_ns - tc >= secs_to_nanos(self.m.hold_s) {
                return Flow::Stop;
            }
        }
        Flow::Continue
    }

    fn progress(&self, _: &Loop<ArmClock>) -> Option<String> {
        Some(format!(
            "phase {:?}, normal force {:.2} N",
            self.last_status.phase, self.last_status.normal_force_n
        ))
    }
}

/// What one run gives besides its figures.
pub struct RunResult {
    /// The figures.
    pub figures: RunFigures,
    /// Loop statistics.
    pub stats: StatsSummary,
}

/// Runs the mission once with surface `sim` and `seed`.
pub fn run_once(
    files: &MissionFiles,
    m: &ArmTouchMission,
    sim: &TouchSim,
    seed: u64,
    mut record: Option<&mut Recording>,
    run_name: &str,
) -> Result<RunResult, MissionError> {
    let (mission, robot) = (&files.mission, &files.robot);
    let bad = |key: &str| {
        MissionError::Usage(format!(
            "{}: key `{key}`: an arm_touch mission needs it in the robot file",
            files.robot_path.display()
        ))
    };
    let arm = robot.arm.as_ref().ok_or_else(|| bad("arm"))?;
    let fs = robot
        .force_sensor
        .as_ref()
        .ok_or_else(|| bad("force_sensor"))?;
    let world = world(arm, fs, m, sim, seed).map_err(MissionError::Runtime)?;
    let period_ns = robot.period_ns();
    let mut devices = ArmDevices {
        world: world.clone(),
        arm: arm_config(arm).map_err(|k| bad(&k))?,
        sensor: sensor_config(fs),
    };
    let mut lp = lockstep_run::start(
        files,
        robot,
        &mut devices,
        world.clock(),
        record.as_deref_mut(),
        run_name,
    )?;
    let a = unit(m.approach);
    let ta = m.target[0] * a[0] + m.target[1] * a[1] + m.target[2] * a[2];
    let mut hooks = TouchHooks {
        world: world.clone(),
        status: need_slot(&lp, files, "touch.status", "an arm_touch task named touch")?,
        guard: need_slot(&lp, files, "guard.reasons", "an arm_guard task named guard")?,
        m: *m,
        period_s: nanos_to_secs(period_ns),
        a,
        line: core::array::from_fn(|k| m.target[k] - a[k] * ta),
        contact_ns: None,
        samples: Vec::new(),
        peak_n: 0.0,
        safe: SafeStateLog::default(),
        faults: FaultTracker::new(&m.faults),
        script: FaultScript::new(&m.faults),
        cycle: 0,
        last_status: TouchStatus::default(),
    };
    let outcome = lockstep_run::run(files, &mut lp, &mut hooks, mission.duration_s)?;
    let stats = lp.summary();
    let sink = lp.shut_down();
    if let Some(r) = record {
        r.detach(sink);
    }
    let (load, p99) = world.with((0.0, None), |w| w.bus_figures());
    let figures = RunFigures::score(
        m,
        sim,
        seed,
        hooks.contact_ns,
        &hooks.samples,
        hooks.peak_n,
        hooks.last_status.phase == TouchPhase::Force,
        hooks.last_status.stiffness_npm,
        load,
        p99,
        hooks.safe,
        hooks.faults.finish(),
        outcome.interrupted,
        stats.alloc_per_cycle_max,
    );
    Ok(RunResult { figures, stats })
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / n, v[1] / n, v[2] / n]
}
