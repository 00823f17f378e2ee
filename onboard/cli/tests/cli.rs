//! The command's surface as a user meets it: every subcommand is listed, an option it does not
//! have is refused with status 2, and a missing mission file is one `error:` line naming it.
//!
//! This is also the test that makes `cargo test --workspace` build `target/debug/onboard` (cargo
//! builds a package's binaries for its integration tests), with the features of the whole
//! workspace: the mission tests (`tests/`) run that binary instead of building their own.

use std::process::{Command, Output};

fn onboard(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_onboard"))
        .args(args)
        .output()
        .expect("the onboard binary runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

#[test]
fn help_lists_every_subcommand_and_the_exit_codes() {
    // The planner processes' own subcommands (`planner`, `radio-planner`, ...) are hidden: the
    // missions start them.
    let out = onboard(&["--help"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let help = text(&out.stdout);
    for sub in [
        "sim",
        "hil",
        "timing",
        "replay",
        "station",
        "run",
        "formation",
        "rcamp",
        "wmg",
        "register",
        "bridge",
    ] {
        assert!(
            help.lines().any(|l| l.trim_start().starts_with(sub)),
            "`onboard --help` does not list {sub}:\n{help}"
        );
    }
    assert!(help.contains("Exit status: 0 success"), "{help}");
}

#[test]
fn an_option_it_does_not_have_is_refused_with_status_2() {
    let out = onboard(&[
        "sim",
        "--no-such-option",
        "config/missions/rcamp_survey.toml",
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("--no-such-option"));
    let out = onboard(&["no-such-subcommand"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
}

#[test]
fn a_missing_mission_file_is_one_error_line_naming_it() {
    let missing = "/no/such/dir/mission.toml";
    let out = onboard(&["sim", missing]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    let stderr = text(&out.stderr);
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 1, "{stderr}");
    assert!(errors[0].contains(missing), "{stderr}");
}
