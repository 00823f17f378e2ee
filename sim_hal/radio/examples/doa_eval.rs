//! Runs the DoA evaluation of annex C §3.4 in the simulated radio world and prints it as JSON.
//!
//! `cargo run --release -p sim_radio --example doa_eval [-- TRIALS [SECONDS [SEED]]]`

use sim_radio::eval::{EvalConfig, run};

fn main() {
    let mut cfg = EvalConfig::default();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let parse = |i: usize| args.get(i).and_then(|s| s.parse::<f64>().ok());
    if let Some(t) = parse(0) {
        cfg.trials = t as usize;
    }
    if let Some(s) = parse(1) {
        cfg.trial_duration_s = s;
    }
    if let Some(s) = parse(2) {
        cfg.seed = s as u64;
    }
    match run(&cfg) {
        Ok(report) => match serde_json::to_string_pretty(&report) {
            Ok(s) => println!("{s}"),
            Err(e) => {
                eprintln!("doa_eval: cannot write the report: {e}");
                std::process::exit(1);
            }
        },
        Err(e) => {
            eprintln!("doa_eval: {e}");
            std::process::exit(2);
        }
    }
}
