//! The tactile messages' JSON (a touch's measurements beside an explore run's cloud, read back
//! by `explore_replay`) is outside text: a seeded mutation loop over real messages never panics
//! the parser, and every message it accepts respects its capacity.

use ipc::{
    MAX_CLOUD_POINTS, MAX_TOUCH_SAMPLES, PointCloudMsg, TouchReportMsg, TouchSampleMsg, cloud_role,
    touch_end,
};
use testkit::Mutator;

const TOKENS: &[&[u8]] = &[
    b"{",
    b"}",
    b"[",
    b"]",
    b",",
    b":",
    b"\"",
    b"1e308",
    b"-1",
    b"nan",
    b"null",
    b"true",
    b"\"samples\":",
    b"\"points\":",
    b"[0.1,0.2,0.3]",
    b"18446744073709551616",
];

fn seeds() -> Vec<Vec<u8>> {
    let mut touch = Box::<TouchReportMsg>::default();
    touch.seq = 7;
    touch.end = touch_end::HELD;
    touch.target_point = [0.1, -0.5, 0.15];
    touch.approach = [0.0, 0.0, -1.0];
    let samples: Vec<TouchSampleMsg> = (0..20)
        .map(|i| TouchSampleMsg {
            t_ns: i * 5_000_000,
            tip: [0.1, -0.5, 0.2 - 0.001 * i as f64],
            force_n: [0.0, 0.0, 0.1 * i as f64],
        })
        .collect();
    touch.fill(&samples);
    let mut cloud = Box::<PointCloudMsg>::default();
    cloud.seq = 3;
    cloud.role = cloud_role::SURFACE;
    cloud
        .fill(&[[0.1, -0.5, 0.15], [0.2, -0.4, 0.151], [0.0, -0.6, 0.149]])
        .expect("fits");
    vec![
        serde_json::to_vec(&*touch).expect("serialises"),
        serde_json::to_vec(&*cloud).expect("serialises"),
    ]
}

#[test]
fn damaged_tactile_messages_never_panic_the_parser() {
    let mut m = Mutator(0x5eed_7ac7);
    let mut accepted = 0;
    for seed in seeds() {
        for _ in 0..3000 {
            let bytes = m.mutate(&seed, TOKENS);
            if let Ok(t) = serde_json::from_slice::<TouchReportMsg>(&bytes) {
                assert!(t.samples().len() <= MAX_TOUCH_SAMPLES);
                accepted += 1;
            }
            if let Ok(c) = serde_json::from_slice::<PointCloudMsg>(&bytes) {
                assert!(c.points().len() <= MAX_CLOUD_POINTS);
                accepted += 1;
            }
        }
    }
    // The loop reached the parsers' success paths, not only their errors.
    assert!(accepted > 0);
}

#[test]
fn a_message_over_its_capacity_is_refused() {
    let many = vec![[0.0f32; 3]; MAX_CLOUD_POINTS + 1];
    let text = format!(
        "{{\"seq\":1,\"stamp_ns\":0,\"role\":1,\"points\":{}}}",
        serde_json::to_string(&many).expect("serialises")
    );
    let e = serde_json::from_str::<PointCloudMsg>(&text).expect_err("too many points");
    assert!(e.to_string().contains("more than a message carries"), "{e}");
}
