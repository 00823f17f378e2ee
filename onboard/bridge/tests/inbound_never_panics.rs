//! What comes in over Zenoh is outside bytes: a seeded mutation loop over valid operator
//! commands and formation plans (a few thousand damaged copies each, on the stable toolchain, as
//! part of `cargo test`; the fuzz target `bridge_inbound` goes further) never panics the
//! decoder, and whatever it lets in passes the message's own check.

use bridge::inbound::{Refusal, decode};
use ipc::teleop_messages::control_mode;
use ipc::{FormationPlan, FormationState, OperatorCommand, formation_status};
use testkit::Mutator;

const TOKENS: &[&[u8]] = &[
    b"{",
    b"}",
    b"[",
    b"]",
    b",",
    b":",
    b"\"",
    b"-",
    b"0",
    b"1e308",
    b"-1e308",
    b"NaN",
    b"null",
    b"true",
    b"4294967295",
    b"18446744073709551615",
    b"\"len\":",
    b"\"states\":",
    b"\"t_s\":",
    b"\xc3\xa9",
];

fn plan() -> FormationPlan {
    let mut p = FormationPlan {
        request_seq: 1,
        plan_seq: 1,
        dt_s: 0.2,
        start_ns: 3_000_000_000,
        status: formation_status::OK,
        len: 30,
        ..FormationPlan::default()
    };
    for (i, s) in p.states[..30].iter_mut().enumerate() {
        *s = FormationState {
            t_s: 0.2 * i as f64,
            x: 0.1 * i as f64,
            y: 1.0,
            theta: 0.01 * i as f64,
        };
    }
    p
}

fn command() -> OperatorCommand {
    OperatorCommand {
        seq: 7,
        sent_unix_ns: 1_700_000_000_000_000_000,
        mode: control_mode::TANK,
        reserved: 0,
        forward: 0.5,
        turn: -0.25,
        pan: 0.1,
    }
}

/// Decodes `n` mutants of `seed`; returns how many were let in and how many refused for each
/// reason.
fn mutate<T: ipc::Message>(seed: &[u8], n: usize, check: impl Fn(&T) -> bool) -> [usize; 3] {
    let mut m = Mutator(0x5eed_b41d);
    let mut counts = [0; 3];
    for _ in 0..n {
        let bytes = m.mutate(seed, TOKENS);
        match decode::<T>(&bytes) {
            Ok(msg) => {
                assert!(
                    check(&msg),
                    "let in but not valid: {:?}",
                    String::from_utf8_lossy(&bytes)
                );
                counts[0] += 1;
            }
            Err((Refusal::Parse, why)) => {
                assert!(why.starts_with("not its JSON"), "{why}");
                counts[1] += 1;
            }
            Err((Refusal::Invalid, why)) => {
                assert!(
                    why.len() < 400,
                    "the refusal's line is bounded: {} chars",
                    why.len()
                );
                counts[2] += 1;
            }
        }
    }
    counts
}

#[test]
fn damaged_formation_plans_are_refused_never_panic_and_valid_ones_pass_whole() {
    let p = plan();
    let json = serde_json::to_vec(&p).expect("JSON");
    assert_eq!(decode::<FormationPlan>(&json).expect("the valid plan"), p);
    let counts = mutate::<FormationPlan>(&json, 3000, FormationPlan::is_valid);
    // The loop exercises every way out.
    assert!(counts.iter().all(|&c| c > 0), "{counts:?}");
}

#[test]
fn damaged_operator_commands_are_refused_never_panic() {
    let c = command();
    assert!(c.is_valid());
    let json = serde_json::to_vec(&c).expect("JSON");
    assert_eq!(
        decode::<OperatorCommand>(&json).expect("the valid command"),
        c
    );
    let counts = mutate::<OperatorCommand>(&json, 3000, OperatorCommand::is_valid);
    assert!(counts[1] > 0 && counts[0] + counts[2] > 0, "{counts:?}");
}
