//! Helpers for the mission tests: build and run the `onboard` command, parse its JSON line.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

/// The workspace root; `ONBOARD_TEST_ROOT` points the tests at another checkout (with
/// `ONBOARD_TEST_BIN`, to measure an older revision against today's tests).
pub fn root() -> PathBuf {
    std::env::var_os("ONBOARD_TEST_ROOT")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
}

/// The `onboard` binary, or `ONBOARD_TEST_BIN` when set.
///
/// It is the one `cargo test --workspace` builds for `onboard/cli/tests/cli.rs`, with the
/// features of the whole workspace. Once per test process this runs `cargo test --workspace
/// --no-run`: inside a workspace test run everything is fresh and it takes seconds; a `cargo
/// build -p onboard` here would resolve the features of `onboard` alone (no dev-dependencies) and
/// rebuild most of the dependency tree a second time (about 15 minutes on CI's two cores).
pub fn onboard() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        if let Some(bin) = std::env::var_os("ONBOARD_TEST_BIN") {
            return PathBuf::from(bin);
        }
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let status = Command::new(cargo)
            .args(["test", "--workspace", "--no-run", "--quiet"])
            .current_dir(root())
            .status()
            .expect("cargo runs");
        assert!(status.success(), "building the workspace's tests failed");
        let target = std::env::var_os("CARGO_TARGET_DIR")
            .map(PathBuf::from)
            .unwrap_or_else(|| root().join("target"));
        let bin = target.join("debug").join("onboard");
        assert!(bin.is_file(), "{} was not built", bin.display());
        bin
    })
}

/// The longest one `onboard` command of a test may take (`ONBOARD_TEST_TIMEOUT_S`, default
/// 300 s): a hung command fails its test rather than the whole suite's time budget.
pub fn command_timeout() -> std::time::Duration {
    let s = std::env::var("ONBOARD_TEST_TIMEOUT_S")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(300);
    std::time::Duration::from_secs(s)
}

/// Runs `onboard ARGS` in the workspace root; killed (and the test failed) after
/// [`command_timeout`].
pub fn run(args: &[&str]) -> Output {
    let child = spawn(args);
    let pid = child.id();
    let timeout = command_timeout();
    let (done_tx, done_rx) = std::sync::mpsc::channel::<()>();
    let killer = std::thread::spawn(move || {
        if done_rx.recv_timeout(timeout).is_err() {
            // The command hung: end it so that the test fails with what it printed.
            let _ = Command::new("kill").args(["-9", &pid.to_string()]).status();
            return true;
        }
        false
    });
    let out = child.wait_with_output().expect("onboard runs");
    let _ = done_tx.send(());
    assert!(
        !killer.join().unwrap_or(false),
        "onboard {args:?} did not end within {timeout:?}; stderr:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Starts `onboard ARGS` in the workspace root with its output piped, for tests that signal it
/// or its children while it runs.
pub fn spawn(args: &[&str]) -> std::process::Child {
    Command::new(onboard())
        .args(args)
        .current_dir(root())
        .env("RUST_LOG", "warn")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("onboard runs")
}

/// The last stdout line parsed as JSON.
pub fn last_json(out: &Output) -> serde_json::Value {
    let stdout = String::from_utf8_lossy(&out.stdout);
    let Some(line) = stdout.lines().last() else {
        panic!(
            "no stdout; stderr:\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    };
    serde_json::from_str(line).unwrap_or_else(|e| panic!("last line is not JSON ({e}): {line}"))
}

/// Standard error as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A fresh scratch path under the target folder.
pub fn scratch(name: &str) -> PathBuf {
    let dir = root().join("target").join("mission-tests");
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir.join(format!("{}-{name}", std::process::id()))
}

/// A copy of the mission at `mission` (relative to the repository) with its seed replaced by
/// `seed` and its robot path made absolute, in a scratch file: one scenario over many seeds.
pub fn seeded_mission(mission: &str, seed: u64) -> PathBuf {
    let src = root().join(mission);
    let text = std::fs::read_to_string(&src).expect("mission readable");
    let dir = src.parent().expect("mission folder");
    let mut seen_seed = false;
    let lines: Vec<String> = text
        .lines()
        .map(|line| {
            if line.starts_with("seed = ") {
                seen_seed = true;
                format!("seed = {seed}")
            } else if let Some(rel) = line.strip_prefix("robot = ") {
                let rel = rel.trim().trim_matches('"');
                format!("robot = {:?}", dir.join(rel).display().to_string())
            } else {
                line.to_string()
            }
        })
        .collect();
    assert!(seen_seed, "{mission} has no top-level `seed = ` line");
    let stem = src
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("mission");
    let out = scratch(&format!("{stem}-seed{seed}.toml"));
    std::fs::write(&out, lines.join("\n")).expect("seeded mission written");
    out
}

/// The number at `key` of a JSON object; panics naming the key and the object when missing.
pub fn num(v: &serde_json::Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

/// Runs an offline mission (`onboard sim MISSION --json --out <scratch>/<out>`) and returns its
/// report, checking what every report must hold: exit 0 when the targets were met, 1
/// when missed, and `success` saying the same.
pub fn offline_report(mission: &str, out: &str) -> serde_json::Value {
    let dir = scratch(out);
    let o = run(&[
        "sim",
        mission,
        "--json",
        "--out",
        dir.to_str().expect("utf-8"),
    ]);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", stderr(&o));
    let v = last_json(&o);
    assert_eq!(v["success"] == true, o.status.code() == Some(0), "{v}");
    v
}
