//! `onboard bridge BRIDGE.toml --ns NS [--robot NAME] [--connect ENDPOINT]... [--json]`: load
//! the file (the command line's robot and endpoints over its own), run the bridge until SIGINT
//! or SIGTERM, log the counts and print them as one JSON object.

use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;

use crate::bridge::Bridge;
use crate::counters::Report;
use crate::error::BridgeError;

/// What the command is started with.
#[derive(Debug, Clone, Copy)]
pub struct BridgeArgs<'a> {
    /// The bridge file.
    pub file: &'a Path,
    /// iceoryx2 namespace (the controller's `--ns`).
    pub namespace: &'a str,
    /// The iceoryx2 configuration file (`None`: iceoryx2's defaults).
    pub iceoryx2_config: Option<&'a Path>,
    /// Print the counts as one JSON object as the last line of stdout.
    pub json: bool,
    /// Set when the bridge should stop (the signal handlers' flag).
    pub stop: &'a AtomicBool,
    /// What the command line sets over the file.
    pub overrides: &'a crate::config::Overrides,
}

/// Runs the bridge; exit status 0 after a clean stop, 2 for a bad file, 1 when something could
/// not be set up (one `error:` line on stderr for either).
pub fn main(args: &BridgeArgs) -> ExitCode {
    match run(args) {
        Ok(report) => {
            if args.json {
                match serde_json::to_string(&report) {
                    Ok(line) => println!("{line}"),
                    Err(e) => {
                        eprintln!("error: the counts do not serialise: {e}");
                        return ExitCode::from(1);
                    }
                }
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// Loads the file, runs the bridge until `stop` and returns its counts (also logged).
pub fn run(args: &BridgeArgs) -> Result<Report, BridgeError> {
    let cfg = crate::config::load_with(args.file, args.overrides)?;
    let mut bridge = Bridge::open(&cfg, args.namespace, args.iceoryx2_config)?;
    log::info!(
        "bridge {} ({}): out [{}], in [{}], gate {}, zenoh listen {:?} connect {:?}",
        cfg.robot,
        args.namespace,
        cfg.out
            .iter()
            .map(|o| format!("{} {} Hz", o.service, o.max_rate_hz))
            .collect::<Vec<_>>()
            .join(", "),
        cfg.inbound
            .iter()
            .map(|i| i.service.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        cfg.link.as_ref().map_or("none", |l| l.gate.as_str()),
        cfg.zenoh.listen,
        cfg.zenoh.connect,
    );
    bridge.run(args.stop);
    let report = bridge.close();
    log::info!(
        "bridge stopped: {}",
        serde_json::to_string(&report).unwrap_or_else(|_| format!("{report:?}"))
    );
    Ok(report)
}
