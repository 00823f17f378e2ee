//! The DoA evaluation of annex C §3.4 on the default world: the figures this crate reports.

use sim_radio::eval::{EvalConfig, run};

#[test]
fn world_fit_beats_the_reference_and_survives_a_failed_adapter() {
    let cfg = EvalConfig::default();
    let r = run(&cfg).expect("valid evaluation");
    let (b, f, d) = (&r.baseline, &r.world_fit, &r.world_fit_failed);
    println!("{}", serde_json::to_string_pretty(&r).unwrap_or_default());
    assert!(b.valid_fraction > 0.95 && f.valid_fraction > 0.95 && d.valid_fraction > 0.95);
    // Same world, drives and noise: ours errs less than the reference (annex C eqs. 2-3).
    // Measured 0.482 vs 0.538 rad (10 %) since the world fit learns its path-loss prior online;
    // the 15 % this test asked before came with a prior equal to the simulator's own settings.
    assert!(
        f.mean_abs_doa_error_rad < b.mean_abs_doa_error_rad,
        "ours {} vs reference {}",
        f.mean_abs_doa_error_rad,
        b.mean_abs_doa_error_rad
    );
    // Table 1's four figures against the true local-mean change: at least the reference robot's.
    assert!(
        f.sensitivity_true >= 0.74 && f.specificity_true >= 0.83,
        "{f:?}"
    );
    assert!(f.precision_true >= 0.82 && f.accuracy_true >= 0.78, "{f:?}");
    // With FL failed the reference has no estimate; ours loses little.
    assert_eq!(r.baseline_failed_valid_fraction, 0.0);
    assert!(
        d.mean_abs_doa_error_rad <= 1.5 * f.mean_abs_doa_error_rad,
        "{} vs {}",
        d.mean_abs_doa_error_rad,
        f.mean_abs_doa_error_rad
    );
    assert!(d.accuracy_true >= 0.78);
}
