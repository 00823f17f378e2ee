//! The bridge file's refusals name the file, the key and the reason; the shipped file loads.

use std::path::Path;

use bridge::config::{Overrides, load, parse, parse_with};

const GOOD: &str = r#"
robot = "ugv1"
[zenoh]
listen = ["tcp/127.0.0.1:7447"]
[[out]]
service = "doa"
max_rate_hz = 10.0
[[out]]
service = "camera_frame"
max_rate_hz = 15.0
jpeg_quality = 70
[[in]]
service = "operator_command"
[link]
gate = "radio_sample"
"#;

/// The error line for `GOOD` with `from` replaced by `to`.
fn refusal(from: &str, to: &str) -> String {
    assert!(GOOD.contains(from), "{from}");
    let text = GOOD.replacen(from, to, 1);
    match parse(Path::new("cfg/b.toml"), &text) {
        Ok(c) => panic!("accepted {to:?}: {c:?}"),
        Err(e) => e.to_string(),
    }
}

fn assert_names(line: &str, parts: &[&str]) {
    assert!(line.starts_with("cfg/b.toml: "), "{line}");
    assert!(!line.contains('\n'), "{line}");
    for p in parts {
        assert!(line.contains(p), "{line:?} does not say {p:?}");
    }
}

#[test]
fn a_good_file_and_the_shipped_one_load() {
    let c = parse(Path::new("cfg/b.toml"), GOOD).expect("valid");
    assert_eq!(c.robot, "ugv1");
    assert_eq!(c.out.len(), 2);
    assert_eq!(c.out[1].jpeg_quality, Some(70));
    assert_eq!(c.link.map(|l| l.gate).as_deref(), Some("radio_sample"));
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/bridge/ugv_teleop.toml");
    let s = load(&shipped).expect("the shipped bridge file loads");
    let rates: Vec<(&str, f64)> = s
        .out
        .iter()
        .map(|o| (o.service.as_str(), o.max_rate_hz))
        .collect();
    assert_eq!(
        rates,
        [
            ("robot_state", 10.0),
            ("telemetry", 2.0),
            ("radio_sample", 5.0),
            ("doa", 10.0),
            ("camera_frame", 15.0)
        ]
    );
    assert_eq!(s.inbound[0].service, "operator_command");
}

#[test]
fn the_defaults_are_the_contracts() {
    let c = parse(
        Path::new("b.toml"),
        "robot = \"ugv1\"\n[[out]]\nservice = \"doa\"\nmax_rate_hz = 5.0\n",
    )
    .expect("valid");
    assert_eq!(c.zenoh.listen, ["tcp/127.0.0.1:7447"]);
    assert!(c.zenoh.connect.is_empty() && c.link.is_none());
}

#[test]
fn an_unknown_service_is_refused_with_the_known_ones() {
    let line = refusal("service = \"doa\"", "service = \"doa_v2\"");
    assert_names(
        &line,
        &[
            "out[0].service",
            "doa_v2",
            "known:",
            "robot_state",
            "camera_frame",
        ],
    );
    let line = refusal(
        "service = \"operator_command\"",
        "service = \"hil_base_command\"",
    );
    assert_names(
        &line,
        &["in[0].service", "hil_base_command", "operator_command"],
    );
    let line = refusal("gate = \"radio_sample\"", "gate = \"doa\"");
    assert_names(&line, &["link.gate", "radio_sample"]);
}

#[test]
fn rates_that_are_not_positive_are_refused() {
    for bad in ["0.0", "-1.0", "nan", "inf"] {
        let line = refusal("max_rate_hz = 10.0", &format!("max_rate_hz = {bad}"));
        assert_names(&line, &["out[0].max_rate_hz", "positive"]);
    }
}

#[test]
fn jpeg_quality_out_of_range_missing_or_misplaced_is_refused() {
    let line = refusal("jpeg_quality = 70", "jpeg_quality = 0");
    assert_names(&line, &["out[1].jpeg_quality", "1..=100"]);
    let line = refusal("jpeg_quality = 70", "jpeg_quality = 101");
    assert_names(&line, &["out[1].jpeg_quality", "1..=100"]);
    let line = refusal("jpeg_quality = 70", "");
    assert_names(&line, &["out[1].jpeg_quality", "missing"]);
    let line = refusal(
        "max_rate_hz = 10.0",
        "max_rate_hz = 10.0\njpeg_quality = 50",
    );
    assert_names(&line, &["out[0].jpeg_quality", "only for camera_frame"]);
}

#[test]
fn unknown_keys_are_refused() {
    let line = refusal("max_rate_hz = 10.0", "max_rate_hz = 10.0\ncolour = 1");
    assert_names(&line, &["out[0]", "unknown field", "colour"]);
    let line = refusal("[zenoh]", "[zenoh]\nmulticast = true");
    assert_names(&line, &["zenoh", "unknown field", "multicast"]);
    let line = refusal("robot = \"ugv1\"", "robot = \"ugv1\"\nrobots = 2");
    assert_names(&line, &["unknown field", "robots"]);
}

#[test]
fn bad_endpoints_robot_names_and_duplicates_are_refused() {
    let line = refusal("tcp/127.0.0.1:7447", "udp/127.0.0.1:7447");
    assert_names(&line, &["zenoh.listen[0]", "tcp/HOST:PORT"]);
    let line = refusal("tcp/127.0.0.1:7447", "tcp/127.0.0.1:port");
    assert_names(&line, &["zenoh.listen[0]"]);
    let line = refusal("robot = \"ugv1\"", "robot = \"ugv/1\"");
    assert_names(&line, &["robot", "ugv/1"]);
    let line = refusal(
        "[[in]]",
        "[[out]]\nservice = \"doa\"\nmax_rate_hz = 1.0\n[[in]]",
    );
    assert_names(&line, &["out[2].service", "twice"]);
}

#[test]
fn a_missing_file_names_it() {
    let e = load(Path::new("no/such/bridge.toml")).expect_err("missing");
    assert!(e.to_string().starts_with("no/such/bridge.toml: "), "{e}");
}

#[test]
fn the_command_line_names_the_robot_and_the_teams_endpoint_and_is_validated() {
    let o = Overrides {
        robot: Some("carrier3".into()),
        connect: vec!["tcp/127.0.0.1:7500".into()],
    };
    let c = parse_with(Path::new("cfg/b.toml"), GOOD, &o).expect("valid");
    assert_eq!(c.robot, "carrier3");
    assert_eq!(c.zenoh.connect, ["tcp/127.0.0.1:7500"]);
    assert_eq!(
        c.zenoh.listen,
        ["tcp/127.0.0.1:7447"],
        "listen is the file's"
    );
    // An override is checked like the file's value, under the key it replaced.
    let bad = Overrides {
        robot: Some("carrier/3".into()),
        ..Overrides::default()
    };
    let line = parse_with(Path::new("cfg/b.toml"), GOOD, &bad)
        .expect_err("refused")
        .to_string();
    assert_names(&line, &["robot", "carrier/3"]);
    let bad = Overrides {
        connect: vec!["127.0.0.1:7500".into()],
        ..Overrides::default()
    };
    let line = parse_with(Path::new("cfg/b.toml"), GOOD, &bad)
        .expect_err("refused")
        .to_string();
    assert_names(&line, &["zenoh.connect[0]", "tcp/HOST:PORT"]);
}

#[test]
fn formation_plans_may_come_in_and_path_plans_may_not() {
    let text = GOOD.replacen(
        "[[in]]\nservice = \"operator_command\"",
        "[[in]]\nservice = \"formation_plan\"",
        1,
    );
    assert!(text.contains("formation_plan"));
    let c = parse(Path::new("cfg/b.toml"), &text).expect("valid");
    assert_eq!(c.inbound[0].service, "formation_plan");
    let line = refusal("service = \"operator_command\"", "service = \"plan\"");
    assert_names(&line, &["in[0].service", "\"plan\"", "formation_plan"]);
}
