//! The child processes of a run (a planner, the world of a hardware-in-the-loop run): how the
//! controller starts, kills, restarts and stops them, and waits for a planner to answer.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use ipc::catalogue::Service;
use ipc::{Ping, Pong};
use runtime::ipc_ports::IpcSetup;

use crate::error::MissionError;

/// A child process of this run (the planner or the world).
pub struct ChildProcess {
    role: &'static str,
    args: Vec<String>,
    child: Option<Child>,
    restarts: u32,
}

impl ChildProcess {
    /// Starts `onboard <role> MISSION --ns NS`.
    pub fn spawn(role: &'static str, mission: &Path, ns: &str) -> Result<Self, MissionError> {
        Self::spawn_with(role, mission, ns, &[])
    }

    /// Starts `onboard <role> MISSION --ns NS EXTRA...`.
    pub fn spawn_with(
        role: &'static str,
        mission: &Path,
        ns: &str,
        extra: &[String],
    ) -> Result<Self, MissionError> {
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

    fn start(&mut self) -> Result<(), MissionError> {
        let exe = std::env::current_exe()
            .map_err(|e| MissionError::Runtime(format!("cannot find own executable: {e}")))?;
        let child = Command::new(exe)
            .args(&self.args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(|e| {
                MissionError::Runtime(format!("cannot start the {} process: {e}", self.role))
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
    pub fn restart(&mut self) -> Result<(), MissionError> {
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
pub const PLANNER_START_TIMEOUT: Duration = Duration::from_secs(20);

/// Start-up: pings `ping` (sequence 0, which no task uses) until `pong` answers or `timeout` of
/// wall time passes; true when it answered. Uses endpoints of its own on the calling thread, made
/// and dropped here (start-up may allocate).
pub fn handshake(
    setup: &IpcSetup,
    ping: &'static Service<Ping>,
    pong: &'static Service<Pong>,
    timeout: Duration,
) -> Result<bool, MissionError> {
    let node = ipc::open_node(
        &format!("handshake-{}", std::process::id()),
        setup.config.as_deref(),
    )?;
    let pings = ping.publisher(&node, &setup.namespace, &setup.robot)?;
    let pongs = pong.subscriber(&node, &setup.namespace, &setup.robot)?;
    let start = Instant::now();
    while start.elapsed() < timeout {
        let _ = pings.send_copy(Ping {
            seq: 0,
            stamp_ns: 0,
        });
        let until = Instant::now() + Duration::from_millis(20);
        while Instant::now() < until {
            while let Ok(Some(p)) = pongs.receive() {
                if p.seq == 0 {
                    return Ok(true);
                }
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }
    Ok(false)
}

/// Starts planner process `role` for `mission` (extra arguments `extra`) and waits until it
/// answers on `ping`/`pong`.
pub fn start_planner(
    role: &'static str,
    mission: &Path,
    setup: &IpcSetup,
    extra: &[String],
    ping: &'static Service<Ping>,
    pong: &'static Service<Pong>,
) -> Result<ChildProcess, MissionError> {
    let planner = ChildProcess::spawn_with(role, mission, &setup.namespace, extra)?;
    if !handshake(setup, ping, pong, PLANNER_START_TIMEOUT)? {
        return Err(MissionError::Runtime(format!(
            "the {role} process did not answer within {PLANNER_START_TIMEOUT:?}"
        )));
    }
    Ok(planner)
}

/// `onboard planner`, `radio-planner`, `formation-planner`: runs a planner process's `main`
/// (one of `planners::mains`) until SIGTERM.
pub fn planner_main(
    mission: &Path,
    ns: &str,
    main: impl FnOnce(&planners::ProcessArgs) -> Result<(), planners::PlannersError>,
) -> Result<bool, MissionError> {
    crate::signals::install();
    let iox = crate::paths::iceoryx2_config(mission);
    main(&planners::ProcessArgs {
        mission,
        namespace: ns,
        iceoryx2_config: iox.as_deref(),
        stop: crate::signals::stop_flag(),
    })?;
    Ok(true)
}
