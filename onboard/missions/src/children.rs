//! The child processes of a run (a planner, the world of a hardware-in-the-loop run): how the
//! controller starts, kills, restarts and stops them, and waits for a planner to answer.

use std::io::BufRead;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use ipc::catalogue::Service;
use ipc::{Ping, Pong};
use runtime::ipc_ports::IpcSetup;

use crate::error::MissionError;

/// The environment variable that tells a child its parent's pid (see [`watch_parent`]).
pub const PARENT_PID_ENV: &str = "ONBOARD_PARENT_PID";

/// A child process of this run (the planner or the world).
pub struct ChildProcess {
    role: &'static str,
    args: Vec<String>,
    child: Option<Child>,
    restarts: u32,
    /// The child's last `error: ...` line, which the parent prints instead of the child.
    error_line: Arc<Mutex<Option<String>>>,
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
            error_line: Arc::new(Mutex::new(None)),
        };
        c.start()?;
        Ok(c)
    }

    fn start(&mut self) -> Result<(), MissionError> {
        let exe = std::env::current_exe()
            .map_err(|e| MissionError::Runtime(format!("cannot find own executable: {e}")))?;
        // SAFETY: plain syscall, async-signal-safe.
        let parent = unsafe { libc::getpid() };
        let mut command = Command::new(exe);
        command
            .args(&self.args)
            .env(PARENT_PID_ENV, parent.to_string())
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            // Its own process group: Ctrl-C reaches this process only, which then stops the
            // child in order (the world must outlive the controller's last truth read).
            .process_group(0);
        // SAFETY: between fork and exec only async-signal-safe calls (prctl, getppid, _exit).
        unsafe {
            command.pre_exec(move || {
                // Dies with this process, whatever kills it (kill -9 included).
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                // The parent died before the line above: nothing will send the signal.
                if libc::getppid() != parent {
                    libc::_exit(1);
                }
                Ok(())
            });
        }
        let mut child = command.spawn().map_err(|e| {
            MissionError::Runtime(format!("cannot start the {} process: {e}", self.role))
        })?;
        log::info!("{} process started (pid {})", self.role, child.id());
        if let Some(err) = child.stderr.take() {
            *self.error_line.lock().unwrap_or_else(|p| p.into_inner()) = None;
            let last = self.error_line.clone();
            // Forwards the child's log lines; keeps its error line for the parent's message.
            std::thread::Builder::new()
                .name(format!("{}-stderr", self.role))
                .spawn(move || {
                    for line in std::io::BufReader::new(err).lines() {
                        let Ok(line) = line else { break };
                        match line.strip_prefix("error: ") {
                            Some(e) => {
                                *last.lock().unwrap_or_else(|p| p.into_inner()) = Some(e.into())
                            }
                            None => eprintln!("{line}"),
                        }
                    }
                })
                .map_err(|e| MissionError::Runtime(format!("cannot start a thread: {e}")))?;
        }
        self.child = Some(child);
        Ok(())
    }

    /// The child's failure, once it has exited on its own: its error line (or exit status) as
    /// this process's error, with the child's exit reason (2 for bad input, else 1).
    pub fn failure(&mut self) -> Option<MissionError> {
        let status = self.child.as_mut()?.try_wait().ok()??;
        self.child = None;
        // Let the stderr thread read the last line the child wrote.
        std::thread::sleep(Duration::from_millis(50));
        let line = self
            .error_line
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .take();
        let msg = format!(
            "the {} process stopped ({}){}",
            self.role,
            describe_exit(status),
            line.map(|l| format!(": {l}")).unwrap_or_default()
        );
        Some(match status.code() {
            Some(2) => MissionError::Usage(msg),
            _ => MissionError::Runtime(msg),
        })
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

/// How a child ended, in words.
fn describe_exit(status: std::process::ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(c), _) => format!("exit status {c}"),
        (None, Some(s)) => format!("killed by signal {s}"),
        _ => "ended".into(),
    }
}

/// Start-up: pings `ping` (sequence 0, which no task uses) until `pong` answers or `timeout` of
/// wall time passes; true when it answered. Uses endpoints of its own on the calling thread, made
/// and dropped here (start-up may allocate). When `child` (the process that should answer)
/// exits meanwhile, its failure is the error at once.
pub fn handshake(
    setup: &IpcSetup,
    ping: &'static Service<Ping>,
    pong: &'static Service<Pong>,
    timeout: Duration,
    mut child: Option<&mut ChildProcess>,
) -> Result<bool, MissionError> {
    let node = ipc::open_node(
        &format!("handshake-{}", std::process::id()),
        setup.config.as_deref(),
    )?;
    let pings = ping.publisher(&node, &setup.namespace, &setup.robot)?;
    let pongs = pong.subscriber(&node, &setup.namespace, &setup.robot)?;
    let start = Instant::now();
    while start.elapsed() < timeout {
        if let Some(e) = child.as_deref_mut().and_then(ChildProcess::failure) {
            return Err(e);
        }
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
    let mut planner = ChildProcess::spawn_with(role, mission, &setup.namespace, extra)?;
    if !handshake(setup, ping, pong, PLANNER_START_TIMEOUT, Some(&mut planner))? {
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
    watch_parent();
    let iox = crate::paths::iceoryx2_config(mission);
    main(&planners::ProcessArgs {
        mission,
        namespace: ns,
        iceoryx2_config: iox.as_deref(),
        stop: crate::signals::stop_flag(),
    })?;
    Ok(true)
}

/// In a child process: panics are reported as an error line for the parent; and when the
/// parent that started it is gone (killed, even by `kill -9`),
/// stop like on SIGTERM, and exit for good if that has not ended the process within
/// [`ORPHAN_GRACE`] (a planner deep in one long search). `PR_SET_PDEATHSIG` covers most cases;
/// this covers a parent that died before it was set, or a thread that exited.
pub fn watch_parent() {
    // A panic (a defect) in a child still reaches the parent as one error line.
    std::panic::set_hook(Box::new(|info| {
        let what = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        // One line: the parent keeps the last `error:` line as the child's reason.
        eprintln!(
            "error: panicked{at}: {} (a defect: please report it)",
            what.replace('\n', " ")
        );
    }));
    let Some(parent) = std::env::var(PARENT_PID_ENV)
        .ok()
        .and_then(|p| p.parse::<libc::pid_t>().ok())
    else {
        return;
    };
    let spawned = std::thread::Builder::new()
        .name("parent-watch".into())
        .spawn(move || {
            // SAFETY: plain syscall.
            while unsafe { libc::getppid() } == parent {
                std::thread::sleep(Duration::from_millis(100));
            }
            log::warn!("the parent process (pid {parent}) is gone: stopping");
            crate::signals::request_stop();
            std::thread::sleep(ORPHAN_GRACE);
            std::process::exit(1);
        });
    if let Err(e) = spawned {
        log::warn!("cannot watch the parent process: {e}");
    }
}

/// How long an orphaned child may take to stop before it exits without cleaning up.
pub const ORPHAN_GRACE: Duration = Duration::from_secs(3);
