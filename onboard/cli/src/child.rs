//! The planner and world child processes: how the controller starts, kills and restarts them,
//! and their own `main`s.

use std::path::Path;
use std::process::{Child, Command, ExitCode, Stdio};

use crate::error::CliError;
use crate::{paths, signals};

/// A child process of this run (the planner or the world).
pub struct ChildProcess {
    role: &'static str,
    args: Vec<String>,
    child: Option<Child>,
    restarts: u32,
}

impl ChildProcess {
    /// Starts `onboard <role> MISSION --ns NS`.
    pub fn spawn(role: &'static str, mission: &Path, ns: &str) -> Result<Self, CliError> {
        Self::spawn_with(role, mission, ns, &[])
    }

    /// Starts `onboard <role> MISSION --ns NS EXTRA...`.
    pub fn spawn_with(
        role: &'static str,
        mission: &Path,
        ns: &str,
        extra: &[String],
    ) -> Result<Self, CliError> {
        let mut args = vec![
            role.to_string(),
            mission.display().to_string(),
            "--ns".into(),
            ns.to_string(),
        ];
        args.extend_from_slice(extra);
        let mut c = Self {
            role,
            args,
            child: None,
            restarts: 0,
        };
        c.start()?;
        Ok(c)
    }

    fn start(&mut self) -> Result<(), CliError> {
        let exe = std::env::current_exe()
            .map_err(|e| CliError::Runtime(format!("cannot find own executable: {e}")))?;
        let child = Command::new(exe)
            .args(&self.args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(|e| {
                CliError::Runtime(format!("cannot start the {} process: {e}", self.role))
            })?;
        log::info!("{} process started (pid {})", self.role, child.id());
        self.child = Some(child);
        Ok(())
    }

    /// Kills the process at once (fault injection).
    pub fn kill(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
            log::warn!("{} process killed", self.role);
        }
    }

    /// Starts it again after a kill.
    pub fn restart(&mut self) -> Result<(), CliError> {
        self.kill();
        self.restarts += 1;
        self.start()
    }

    /// Times it was restarted.
    pub fn restarts(&self) -> u32 {
        self.restarts
    }

    /// Asks it to stop (SIGTERM), waits briefly, then kills it.
    pub fn stop(&mut self) {
        if let Some(mut c) = self.child.take() {
            // SAFETY: plain syscall on our own child's pid.
            unsafe { libc::kill(c.id() as libc::pid_t, libc::SIGTERM) };
            let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
            while std::time::Instant::now() < deadline {
                if let Ok(Some(_)) = c.try_wait() {
                    return;
                }
                std::thread::sleep(std::time::Duration::from_millis(10));
            }
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

impl Drop for ChildProcess {
    fn drop(&mut self) {
        self.stop();
    }
}

/// Wall time a planner gets to come up and answer its first ping.
pub const PLANNER_START_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(20);

/// Starts the planner process for `mission` and waits until it answers on `ports`.
pub fn start_planner(
    mission: &Path,
    ns: &str,
    ports: &mut controller::ports::ControllerPorts,
) -> Result<ChildProcess, CliError> {
    let planner = ChildProcess::spawn("planner", mission, ns)?;
    if !ports.handshake(PLANNER_START_TIMEOUT) {
        return Err(CliError::Runtime(format!(
            "the planner did not answer within {PLANNER_START_TIMEOUT:?}"
        )));
    }
    Ok(planner)
}

/// `onboard planner`, `radio-planner`, `formation-planner`: runs the planner process's `main`
/// (one of [`planners::mains`]) until SIGTERM.
pub fn planner_main(
    mission: &Path,
    ns: &str,
    main: impl FnOnce(&planners::ProcessArgs) -> Result<(), planners::PlannersError>,
) -> Result<ExitCode, CliError> {
    signals::install();
    let iox = paths::iceoryx2_config(mission);
    main(&planners::ProcessArgs {
        mission,
        namespace: ns,
        iceoryx2_config: iox.as_deref(),
        stop: signals::stop_flag(),
    })?;
    Ok(ExitCode::SUCCESS)
}

/// `onboard world`: the simulated world in real time until SIGTERM.
pub fn world_main(mission_path: &Path, ns: &str) -> Result<ExitCode, CliError> {
    signals::install();
    let (mission, robot) = settings::load_mission(mission_path)?;
    let cfg = paths::iceoryx2_config(mission_path);
    let node = ipc::open_node(&format!("world-{}", std::process::id()), cfg.as_deref())?;
    let world = sim_hal::UgvWorld::new(&mission, &robot);
    sim_hal::hil::run_world(world, &node, ns, &robot.name, signals::stop_flag())?;
    Ok(ExitCode::SUCCESS)
}
