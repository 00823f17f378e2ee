//! The arm robot file and what its `[arm]` and `[force_sensor]` refuse, by key.

use std::path::Path;

use crate::RobotConfig;

const ARM: &str = include_str!("../../../../config/robots/arm.toml");

fn err(text: &str) -> Option<(String, String)> {
    let r: RobotConfig = match crate::parse_toml(Path::new("arm.toml"), text) {
        Ok(r) => r,
        Err(e) => return Some(("parse".into(), e.to_string())),
    };
    r.validate().err()
}

#[test]
fn the_shipped_arm_robot_is_valid() {
    assert_eq!(err(ARM), None);
}

#[test]
fn overlapping_sensor_fields_are_refused_naming_the_field() {
    let t = ARM.replace(
        "{ offset = 4, len = 2, endian",
        "{ offset = 3, len = 2, endian",
    );
    let (key, reason) = err(&t).expect("refused");
    assert_eq!(key, "force_sensor.frame.force[1]");
    assert!(reason.contains("overlaps"), "{reason}");
}

#[test]
fn unknown_layout_keys_are_refused() {
    let t = ARM.replace(
        "counter = { offset = 0, len = 1 }",
        "counter = { offset = 0, len = 1, bits = 3 }",
    );
    let (key, reason) = err(&t).expect("refused");
    assert_eq!(key, "parse");
    assert!(reason.contains("bits"), "{reason}");
}

#[test]
fn arm_values_are_checked_by_key() {
    let t = ARM.replace("node = 14", "node = 13");
    assert_eq!(err(&t).expect("refused").0, "arm.joints[3].node");
    let t = ARM.replace("home_rad = [-1.5512, 1.6712,", "home_rad = [-1.5512, 0.1,");
    assert_eq!(err(&t).expect("refused").0, "arm.home_rad[1]");
    let t = ARM.replace(
        "counts_per_n = [652.8, 658.1, 98.4]",
        "counts_per_n = [652.8, 0.0, 98.4]",
    );
    assert_eq!(err(&t).expect("refused").0, "force_sensor.counts_per_n[1]");
    let t = ARM.replace("lost_ms = 10.0", "lost_ms = 1.0");
    assert_eq!(err(&t).expect("refused").0, "force_sensor.lost_ms");
}
