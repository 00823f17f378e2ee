//! The command's path (what `onboard bridge` runs): a bad file is one line naming file, key and
//! reason with exit status 2; a good one runs until the stop flag and returns its counts.

mod common;

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use bridge::command::{BridgeArgs, run};
use bridge::config::Overrides;
use common::{PATIENCE, free_port, unique_ns};

fn write(name: &str, text: &str) -> std::path::PathBuf {
    let p = std::env::temp_dir().join(format!("bridge-cmd-{}-{name}", std::process::id()));
    std::fs::write(&p, text).expect("written");
    p
}

/// Sets the flag when dropped.
struct StopOnDrop<'a>(&'a AtomicBool);

impl Drop for StopOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

#[test]
fn a_bad_file_is_one_line_naming_file_key_and_reason_with_status_2() {
    let path = write(
        "bad.toml",
        "robot = \"ugv1\"\n[[out]]\nservice = \"sonar\"\nmax_rate_hz = 1.0\n",
    );
    let stop = AtomicBool::new(true);
    let args = BridgeArgs {
        file: &path,
        namespace: "unused",
        iceoryx2_config: None,
        json: false,
        stop: &stop,
        overrides: &Overrides::default(),
    };
    let e = run(&args).expect_err("refused");
    let line = e.to_string();
    assert_eq!(e.exit_code(), 2);
    assert!(!line.contains('\n'), "{line}");
    for part in [
        path.display().to_string().as_str(),
        "out[0].service",
        "sonar",
        "known:",
    ] {
        assert!(line.contains(part), "{line:?} does not say {part:?}");
    }
    let e = run(&BridgeArgs {
        file: Path::new("/no/such/bridge.toml"),
        ..args
    })
    .expect_err("missing");
    assert_eq!(e.exit_code(), 2);
    std::fs::remove_file(path).ok();
}

#[test]
fn a_good_file_runs_until_the_stop_flag_and_returns_its_counts() {
    let port = free_port();
    let path = write(
        "good.toml",
        &format!(
            "robot = \"ugv7\"\n[zenoh]\nlisten = [\"tcp/127.0.0.1:{port}\"]\n\
             [[out]]\nservice = \"telemetry\"\nmax_rate_hz = 2.0\n\
             [[in]]\nservice = \"operator_command\"\n"
        ),
    );
    let stop = AtomicBool::new(false);
    let ns = unique_ns("cmd");
    let (port_taken, report) = std::thread::scope(|s| {
        let h = s.spawn(|| {
            run(&BridgeArgs {
                file: &path,
                namespace: &ns,
                iceoryx2_config: None,
                json: true,
                stop: &stop,
                overrides: &Overrides::default(),
            })
        });
        // The stop flag is set however this closure ends: a panic here must not leave the
        // scope waiting for a bridge that never stops (a hung CI run).
        let _stop_on_exit = StopOnDrop(&stop);
        // The port is the bridge's while it runs (a slow machine takes a while to open it).
        let deadline = Instant::now() + PATIENCE;
        let port_taken = loop {
            if std::net::TcpListener::bind(("127.0.0.1", port)).is_err() {
                break true;
            }
            if Instant::now() > deadline || h.is_finished() {
                break false;
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        std::thread::sleep(Duration::from_millis(250));
        stop.store(true, Ordering::Relaxed);
        (port_taken, h.join().expect("joins"))
    });
    assert!(port_taken, "the bridge never listened on {port}");
    let report = report.expect("runs");
    assert_eq!(report.robot, "ugv7");
    assert!(
        report.out.contains_key("telemetry") && report.inbound.contains_key("operator_command")
    );
    assert!(report.gate.is_none() && report.seconds > 0.2, "{report:?}");
    std::fs::remove_file(path).ok();
}
