//! One DoA cycle of each estimator: median and p99 over many cycles after a warm-up.
//!
//! `cargo bench -p doa --bench doa_cycle`. A cycle with new readings ingests every adapter (the
//! world fit refits); a cycle without has nothing new (it turns the last fit into the robot frame).

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::time::Instant;

use common::{Synth, odom, weave};
use doa::{Doa, DoaConfig, EstimatorKind};

const WARM_UP: usize = 2_000;
const MEASURED: usize = 20_000;

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn report(kind: EstimatorKind, what: &str, times: &mut [f64], valid: usize) {
    times.sort_by(f64::total_cmp);
    println!(
        "{kind:?} {what}: median {:.2} us, p90 {:.2} us, p99 {:.2} us, max {:.2} us ({} cycles, {} valid)",
        percentile(times, 0.5),
        percentile(times, 0.9),
        percentile(times, 0.99),
        times.last().copied().unwrap_or(f64::NAN),
        times.len(),
        valid
    );
}

/// Runs `kind` in a 20 Hz loop with new readings every `new_every` cycles; reports the cycles
/// with new readings and, if any, those without.
fn bench(kind: EstimatorKind, new_every: usize) {
    let cfg = DoaConfig {
        estimator: kind,
        ..DoaConfig::default()
    };
    let mut doa = Box::new(Doa::new(&cfg).expect("valid config"));
    let mut synth = Synth::new(&cfg, [0.8, -0.6], 3.0);
    let total = WARM_UP + MEASURED;
    // The synthetic field is linear without bound: stay within 100 s of the weave.
    let poses: Vec<[f64; 3]> = (0..total)
        .map(|k| weave((k % 2_000) as f64 / 20.0))
        .collect();
    let readings: Vec<_> = (0..total)
        .map(|k| {
            let s = k - k % new_every;
            synth.readings(poses[s], s as u64 * 50_000_000, &[])
        })
        .collect();
    let (mut sample, mut hold) = (Vec::with_capacity(MEASURED), Vec::with_capacity(MEASURED));
    let (mut valid_sample, mut valid_hold) = (0usize, 0usize);
    for k in 0..total {
        let od = odom(poses[k], 0.3);
        let start = Instant::now();
        let out = doa.update(
            black_box(k as u64 * 50_000_000),
            black_box(&od),
            black_box(&readings[k]),
        );
        let dt = start.elapsed().as_secs_f64() * 1e6;
        black_box(&out);
        if k < WARM_UP {
            continue;
        }
        if k % new_every == 0 {
            sample.push(dt);
            valid_sample += usize::from(out.is_valid());
        } else {
            hold.push(dt);
            valid_hold += usize::from(out.is_valid());
        }
    }
    let rate = 20.0 / new_every as f64;
    report(
        kind,
        &format!("cycle with new readings ({rate} Hz samples)"),
        &mut sample,
        valid_sample,
    );
    if !hold.is_empty() {
        report(
            kind,
            &format!("cycle without ({rate} Hz samples)"),
            &mut hold,
            valid_hold,
        );
    }
}

fn main() {
    for kind in [EstimatorKind::FiniteDifference, EstimatorKind::WorldFit] {
        // Every cycle brings a sample (worst case), and a 20 Hz loop over 5 Hz samples.
        bench(kind, 1);
        bench(kind, 4);
    }
}
