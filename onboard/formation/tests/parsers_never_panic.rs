//! World files (`onboard formation plan --world`) are outside text: a seeded mutation loop over
//! the shipped world and a larger one (a few thousand damaged copies, on the stable toolchain,
//! as part of `cargo test`; the same checks as the `world_json` fuzz target) never panics, every
//! refusal names the file, and every world that loads survives a write and a second read.

use std::path::Path;

use formation::World;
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
    b"-1e308",
    b"1e400",
    b"-1",
    b"0",
    b"null",
    b"true",
    b"\"x\":",
    b"{\"x\":0,\"y\":0,\"r\":1}",
    b"\\u0000",
];

/// The body of the `world_json` fuzz target; true when the world loaded.
fn world_checks(text: &str) -> bool {
    let path = Path::new("FUZZ.json");
    match World::from_json(text, path) {
        Ok(w) => {
            let again = World::from_json(&w.to_json(), path).expect("a written world reads back");
            assert_eq!(again, w);
            true
        }
        Err(e) => {
            assert!(e.to_string().contains("FUZZ.json"), "{e}");
            false
        }
    }
}

#[test]
fn damaged_world_files_never_panic() {
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("worlds/single_obstacle.json"),
    )
    .expect("shipped world");
    let seeds = [
        shipped,
        r#"{"obstacles":[{"x":0.0,"y":0.0,"r":1.0},{"x":3.0,"y":-2.0,"r":0.5}],
        "start":{"x":-5.0,"y":-5.0,"theta":0.0},"goal":{"x":5.0,"y":5.0,"theta":1.5},
        "formation":[{"x":0.0,"y":0.0},{"x":1.0,"y":1.0},{"x":-1.0,"y":0.5}],"clearance":0.5}"#
            .to_string(),
    ];
    let mut m = Mutator(0x2545_f491_4f6c_dd1d);
    let (mut n, mut loaded) = (0, 0);
    for s in &seeds {
        assert!(world_checks(s));
        for _ in 0..2000 {
            if let Ok(t) = String::from_utf8(m.mutate(s.as_bytes(), TOKENS)) {
                loaded += usize::from(world_checks(&t));
                n += 1;
            }
        }
    }
    assert!(n > 3000 && loaded > 10, "{n} mutants, {loaded} loaded");
}
