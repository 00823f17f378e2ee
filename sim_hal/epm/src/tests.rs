//! The circuit model against its closed forms and the reference's pulse.

use super::*;

fn stage(v0: f32) -> SimPowerStage {
    SimPowerStage::new(PlantParams::default(), v0, MagnetState::Off)
}

/// Drives one pulse of `width_us` from `start`, then lets the coil current die out.
fn pulse(s: &mut SimPowerStage, p: Polarity, start: Micros, width_us: Micros) {
    s.advance_to(start);
    s.drive(p);
    s.advance_to(start + width_us);
    s.off();
    s.advance_to(start + width_us + 1_000);
}

#[test]
fn charger_follows_the_rc_curve() {
    let mut s = stage(0.0);
    s.set_enabled(true);
    // One time constant (5 Ω · 0.1 F = 0.5 s): 63.2 % of 15 V.
    s.advance_to(500_000);
    assert!((s.capacitor_v() - 15.0 * (1.0 - libm::expf(-1.0))).abs() < 1e-3);
    // The firmware's 14.282 V ready voltage after τ ln(15 / 0.718) = 1.52 s.
    s.advance_to(1_510_000);
    assert!(s.capacitor_v() < 14.282);
    s.advance_to(1_530_000);
    assert!(s.capacitor_v() > 14.282);
    // Off: it holds.
    s.set_enabled(false);
    let v = s.capacitor_v();
    s.advance_to(10_000_000);
    assert_eq!(s.capacitor_v(), v);
}

#[test]
fn the_reference_pulse_flips_the_alnico_at_about_80_amperes() {
    let mut s = stage(15.0);
    pulse(&mut s, Polarity::Magnetize, 100, 2_500);
    let t = s.truth();
    assert_eq!(t.magnet, MagnetState::On);
    assert_eq!(t.last_width_us, 2_500);
    // The current rises in L/R ≈ 0.1 ms while the capacitor sags, so it peaks a little under
    // 15 V / 0.1875 Ω = 80 A.
    assert!(
        t.last_peak_a > 76.0 && t.last_peak_a < 80.0,
        "{}",
        t.last_peak_a
    );
    // 2.5 ms from 15 V through R C = 18.75 ms: about 13.1 V left; ½ C (V0² − V1²) ≈ 2.6 J,
    // 0.73 mWh against the reference's "0.8 mWh per switch" at constant current.
    let v = s.capacitor_v();
    assert!(v > 13.0 && v < 13.3, "{v}");
    let e = 0.5 * 0.1 * (15.0 * 15.0 - v * v);
    assert!(e > 2.5 && e < 2.8, "{e} J");
    assert_eq!(s.coil_current_a(), 0.0, "the diodes stop at zero current");
    pulse(&mut s, Polarity::Demagnetize, 10_000, 2_500);
    assert_eq!(s.truth().magnet, MagnetState::Off);
    assert_eq!(s.truth().pulses, 2);
}

#[test]
fn a_short_or_weak_pulse_does_not_flip_it() {
    let mut s = stage(15.0);
    pulse(&mut s, Polarity::Magnetize, 0, 900);
    assert_eq!(
        s.truth().magnet,
        MagnetState::Off,
        "0.9 ms is under the 1 ms switching time"
    );
    let mut weak = stage(9.0);
    pulse(&mut weak, Polarity::Magnetize, 0, 2_500);
    assert_eq!(
        weak.truth().magnet,
        MagnetState::Off,
        "9 V drives 48 A, under 60 A"
    );
}

#[test]
fn injected_faults_show_in_what_the_firmware_measures() {
    let mut s = stage(15.0);
    s.faults.coil_shorted = true;
    s.drive(Polarity::Magnetize);
    s.advance_to(300);
    assert!(s.coil_current_ma() > 100_000, "{} mA", s.coil_current_ma());
    s.off();
    s.faults.bridge_fault_pin = true;
    assert!(s.fault());
    let mut dead = stage(3.0);
    dead.faults.charger_dead = true;
    dead.set_enabled(true);
    dead.advance_to(5_000_000);
    assert_eq!(dead.capacitor_v(), 3.0);
}

#[test]
fn adc_quantises_to_twelve_bits() {
    let mut s = stage(14.282);
    let mv = s.capacitor_mv();
    assert!(mv.abs_diff(14_282) <= 3, "{mv}");
    let mut full = stage(25.0);
    assert_eq!(full.capacitor_mv(), 20_000);
}
