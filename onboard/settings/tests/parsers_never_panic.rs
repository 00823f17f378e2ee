//! Mission and robot files are outside text: a seeded mutation loop over the shipped files
//! (a few thousand damaged copies each, on the stable toolchain, as part of `cargo test`) never
//! panics the parser or the checks, and every refusal names the file.

use std::path::{Path, PathBuf};

use settings::{MissionConfig, RobotConfig, parse_toml};
use testkit::Mutator;

const TOKENS: &[&[u8]] = &[
    b"=",
    b"[",
    b"]",
    b"{",
    b"}",
    b"\"",
    b"'''",
    b"\n",
    b",",
    b".",
    b"1e300",
    b"-1",
    b"0",
    b"nan",
    b"inf",
    b"-inf",
    b"true",
    b"\"\"",
    b"[[goals]]\n",
    b"[world]\n",
    b"[[graph.tasks]]\n",
    b"x = 1e308\n",
    b"name = \"../../x\"\n",
    b"\xc3\xa9",
];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn seeds(dirs: &[&str]) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for d in dirs {
        let mut files: Vec<_> = std::fs::read_dir(root().join(d))
            .expect("dir")
            .map(|e| e.expect("entry").path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        files.sort();
        out.extend(files.iter().map(|p| std::fs::read(p).expect("read")));
    }
    assert!(!out.is_empty());
    out
}

/// Mutates every seed `per_seed` times and hands each valid UTF-8 mutant to `check`.
fn mutants(seeds: &[Vec<u8>], per_seed: usize, mut check: impl FnMut(&str)) -> usize {
    let mut m = Mutator(0x9e37_79b9_7f4a_7c15);
    let mut n = 0;
    for s in seeds {
        for _ in 0..per_seed {
            if let Ok(text) = String::from_utf8(m.mutate(s, TOKENS)) {
                check(&text);
                n += 1;
            }
        }
    }
    n
}

#[test]
fn damaged_mission_files_never_panic_and_name_the_file() {
    let robot = settings::load_robot(&root().join("config/robots/ugv.toml")).expect("robot");
    let path = Path::new("mutant.toml");
    let (mut ok, mut refused) = (0, 0);
    let n = mutants(
        &seeds(&["config/missions", "tests/missions"]),
        400,
        |text| match parse_toml::<MissionConfig>(path, text) {
            Ok(m) => {
                if m.validate().is_ok() && m.validate_against(&robot).is_ok() {
                    ok += 1;
                }
            }
            Err(e) => {
                assert!(e.to_string().contains("mutant.toml"), "{e}");
                refused += 1;
            }
        },
    );
    assert!(n > 3000, "{n} mutants");
    // The loop reaches both sides: mutants that still load, and refusals.
    assert!(ok > 0 && refused > 0, "{ok} accepted, {refused} refused");
}

#[test]
fn damaged_robot_files_never_panic_and_name_the_file() {
    let path = Path::new("mutant.toml");
    let (mut ok, mut refused) = (0, 0);
    let n = mutants(&seeds(&["config/robots"]), 1000, |text| {
        match parse_toml::<RobotConfig>(path, text) {
            Ok(r) => ok += usize::from(r.validate().is_ok()),
            Err(e) => {
                assert!(e.to_string().contains("mutant.toml"), "{e}");
                refused += 1;
            }
        }
    });
    assert!(n > 3000, "{n} mutants");
    assert!(ok > 0 && refused > 0, "{ok} accepted, {refused} refused");
}
