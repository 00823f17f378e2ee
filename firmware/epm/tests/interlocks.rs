//! Every interlock of the pulse driver, and its state machine, against a scripted power stage.

mod common;

use common::FakeStage;
use epm_firmware::{
    Config, Faults, MagnetState, Param, Polarity, PulseDriver, PulseOutcome, Refusal, ResetCause,
};

const MAG: Polarity = Polarity::Magnetize;
const DEMAG: Polarity = Polarity::Demagnetize;

fn driver(stage: FakeStage) -> PulseDriver<FakeStage> {
    PulseDriver::new(Config::default(), stage, ResetCause::PowerOn)
}

/// Fires a pulse at `t` and ends it normally, the capacitor dropping to `end_mv`.
fn full_pulse(d: &mut PulseDriver<FakeStage>, p: Polarity, t: u64, end_mv: u32) {
    d.pulse(p, t).expect("pulse allowed");
    d.poll(t + 1_000);
    d.power_mut().capacitor_mv = end_mv;
    d.poll(t + 2_500);
    assert!(!d.is_pulsing());
    d.power_mut().capacitor_mv = 15_000;
}

#[test]
fn magnet_state_is_unknown_after_power_up() {
    let d = driver(FakeStage::charged());
    assert_eq!(d.magnet(), MagnetState::Unknown);
    assert!(d.faults().is_empty());
    assert!(!d.power().charger_on && d.power().driving.is_none());
}

#[test]
fn no_charge_refuses_the_pulse_and_never_drives_the_bridge() {
    let mut d = driver(FakeStage {
        capacitor_mv: 14_281, // one millivolt below the 14.282 V ready voltage
        ..FakeStage::default()
    });
    d.poll(0);
    let e = d.pulse(MAG, 10).expect_err("not charged");
    assert_eq!(e.reason, Refusal::NotCharged);
    assert_eq!(e.detail, 142); // 14.2 V in units of 100 mV
    assert_eq!(d.power().drives, 0);
    assert_eq!(d.last_refusal(), Some(Refusal::NotCharged));
    d.power_mut().capacitor_mv = 14_282;
    assert_eq!(d.pulse(MAG, 20), Ok(()));
}

#[test]
fn pulse_runs_its_width_then_sets_the_magnet_and_accounts_energy() {
    let mut d = driver(FakeStage::charged());
    d.poll(0);
    d.pulse(MAG, 1_000).expect("charged");
    assert_eq!(d.power().driving, Some(MAG));
    d.power_mut().capacitor_mv = 13_000;
    d.poll(3_499);
    assert!(d.is_pulsing(), "2.499 ms into a 2.5 ms pulse");
    d.poll(3_500);
    assert!(!d.is_pulsing());
    assert_eq!(d.power().driving, None);
    assert_eq!(d.magnet(), MagnetState::On);
    let last = d.last_pulse();
    assert_eq!(last.width_us, 2_500);
    assert_eq!(last.peak_ma, 80_000);
    assert_eq!(last.outcome, PulseOutcome::Completed);
    // ½ · 0.1 F · (15² − 13²) V² = 2.8 J.
    assert_eq!(last.energy_uj, 2_800_000);
    assert_eq!(d.energy_uj(), 2_800_000);
    assert_eq!(d.pulse_count(), 1);
}

#[test]
fn too_soon_refuses_until_the_minimum_interval_has_passed() {
    let mut d = driver(FakeStage::charged());
    full_pulse(&mut d, MAG, 0, 13_000);
    // The pulse ended at 2.5 ms; the interval is 1 s from there.
    let e = d.pulse(DEMAG, 500_000).expect_err("too soon");
    assert_eq!(e.reason, Refusal::TooSoon);
    assert_eq!(e.detail, 51); // 502.5 ms left, in 10 ms units rounded up
    assert_eq!(
        d.pulse(DEMAG, 1_002_499).map_err(|e| e.reason),
        Err(Refusal::TooSoon)
    );
    assert_eq!(d.pulse(DEMAG, 1_002_500), Ok(()));
}

#[test]
fn duty_limit_refuses_a_burst_and_cooling_lets_it_pass_again() {
    let mut d = driver(FakeStage::charged());
    d.set_param(Param::MinIntervalMs as u8, 0).expect("valid");
    d.set_param(Param::HeatCapacityMj as u8, 6_000)
        .expect("valid");
    // Each pulse delivers 2.8 J; the check uses the 3 J a pulse may take.
    full_pulse(&mut d, MAG, 0, 13_000);
    full_pulse(&mut d, DEMAG, 10_000, 13_000);
    let e = d.pulse(MAG, 20_000).expect_err("5.6 J + 3 J > 6 J");
    assert_eq!(e.reason, Refusal::Duty);
    assert_eq!(e.detail, 93); // 5.6 J of 6 J, in per cent
    // 500 mW sheds 2.6 J in 5.2 s.
    assert_eq!(
        d.pulse(MAG, 5_000_000).map_err(|e| e.reason),
        Err(Refusal::Duty)
    );
    d.poll(5_300_000);
    assert_eq!(d.pulse(MAG, 5_300_000), Ok(()));
}

#[test]
fn busy_while_pulsing_and_config_is_locked() {
    let mut d = driver(FakeStage::charged());
    d.pulse(MAG, 0).expect("charged");
    assert_eq!(d.pulse(DEMAG, 10).map_err(|e| e.reason), Err(Refusal::Busy));
    assert_eq!(
        d.set_param(Param::PulseWidthUs as u8, 1_000)
            .map_err(|e| e.reason),
        Err(Refusal::Busy)
    );
    assert_eq!(d.clear_faults(10).map_err(|e| e.reason), Err(Refusal::Busy));
}

#[test]
fn charger_is_off_during_a_pulse_and_back_on_after() {
    let mut d = driver(FakeStage::charged());
    d.set_charging(true, 0).expect("no fault");
    assert!(d.power().charger_on);
    d.pulse(MAG, 0).expect("charged");
    assert!(!d.power().charger_on);
    d.poll(1_000);
    assert!(!d.power().charger_on);
    d.poll(2_500);
    assert!(d.power().charger_on);
}

#[test]
fn over_current_cuts_the_pulse_and_latches_until_cleared() {
    let mut d = driver(FakeStage::charged());
    d.set_charging(true, 0).expect("no fault");
    d.pulse(MAG, 0).expect("charged");
    d.power_mut().current_ma = 100_001;
    d.poll(300);
    assert!(!d.is_pulsing());
    assert_eq!(d.power().driving, None);
    assert_eq!(d.faults(), Faults::OVER_CURRENT);
    assert_eq!(d.magnet(), MagnetState::Unknown);
    assert_eq!(d.last_pulse().outcome, PulseOutcome::Aborted);
    assert_eq!(d.last_pulse().width_us, 300);
    assert!(!d.power().charger_on && !d.charge_requested());
    // Latched: no pulse, no charging, until cleared.
    let e = d.pulse(MAG, 2_000_000).expect_err("faulted");
    assert_eq!(
        (e.reason, e.detail),
        (Refusal::Faulted, Faults::OVER_CURRENT.0)
    );
    assert_eq!(
        d.set_charging(true, 2_000_000).map_err(|e| e.reason),
        Err(Refusal::Faulted)
    );
    d.poll(3_000_000);
    assert_eq!(
        d.faults(),
        Faults::OVER_CURRENT,
        "a latch does not clear itself"
    );
    assert_eq!(d.clear_faults(3_000_000), Ok(()));
    assert!(d.faults().is_empty());
    assert!(!d.power().charger_on, "charging waits for the host");
    assert_eq!(d.pulse(DEMAG, 3_000_000), Ok(()));
}

#[test]
fn bridge_fault_cannot_be_cleared_while_its_pin_is_asserted() {
    let mut d = driver(FakeStage::charged());
    d.pulse(MAG, 0).expect("charged");
    d.power_mut().fault = true;
    d.poll(100);
    assert_eq!(d.faults(), Faults::BRIDGE);
    assert!(!d.is_pulsing());
    let e = d.clear_faults(200).expect_err("pin still asserted");
    assert_eq!((e.reason, e.detail), (Refusal::Unsafe, Faults::BRIDGE.0));
    d.power_mut().fault = false;
    assert_eq!(d.clear_faults(300), Ok(()));
}

#[test]
fn capacitor_that_does_not_charge_latches_not_charging() {
    let mut d = driver(FakeStage {
        capacitor_mv: 5_000,
        ..FakeStage::default()
    });
    d.set_charging(true, 0).expect("no fault");
    d.poll(5_000_000);
    assert!(d.faults().is_empty(), "5 s is the limit, not yet past");
    d.poll(5_000_001);
    assert_eq!(d.faults(), Faults::NOT_CHARGING);
    assert!(!d.power().charger_on && !d.charge_requested());
    // A charger that gets there in time does not trip.
    let mut ok = driver(FakeStage {
        capacitor_mv: 5_000,
        ..FakeStage::default()
    });
    ok.set_charging(true, 0).expect("no fault");
    ok.power_mut().capacitor_mv = 14_500;
    ok.poll(4_000_000);
    ok.poll(9_000_000);
    assert!(ok.faults().is_empty());
}

#[test]
fn stalled_loop_during_a_pulse_latches_watchdog() {
    let mut d = driver(FakeStage::charged());
    d.pulse(MAG, 0).expect("charged");
    // The next poll comes 3.001 ms after the start: 501 µs past the 2.5 ms width.
    d.poll(3_001);
    assert_eq!(d.faults(), Faults::WATCHDOG);
    assert_eq!(d.magnet(), MagnetState::Unknown);
    assert_eq!(d.power().driving, None);
    // 500 µs late is still a completed pulse.
    let mut late = driver(FakeStage::charged());
    late.pulse(MAG, 0).expect("charged");
    late.poll(3_000);
    assert!(late.faults().is_empty());
    assert_eq!(late.magnet(), MagnetState::On);
}

#[test]
fn watchdog_reset_latches_at_power_up() {
    let mut d = PulseDriver::new(
        Config::default(),
        FakeStage::charged(),
        ResetCause::Watchdog,
    );
    assert_eq!(d.faults(), Faults::WATCHDOG);
    assert_eq!(d.pulse(MAG, 0).map_err(|e| e.reason), Err(Refusal::Faulted));
    assert_eq!(d.clear_faults(0), Ok(()));
    assert_eq!(d.pulse(MAG, 0), Ok(()));
}

#[test]
fn weak_pulse_leaves_the_magnet_unknown() {
    let mut d = driver(FakeStage::charged());
    full_pulse(&mut d, MAG, 0, 13_000);
    assert_eq!(d.magnet(), MagnetState::On);
    d.pulse(DEMAG, 2_000_000).expect("allowed");
    d.power_mut().current_ma = -39_999; // below half the nominal 80 A: an open coil?
    d.poll(2_002_500);
    assert_eq!(d.last_pulse().outcome, PulseOutcome::Completed);
    assert_eq!(d.magnet(), MagnetState::Unknown);
}

#[test]
fn parameters_are_validated_and_change_the_ready_voltage() {
    let mut d = driver(FakeStage::charged());
    assert_eq!(d.get_param(Param::ReadyMv as u8), Ok(14_282));
    let e = d
        .set_param(Param::PulseWidthUs as u8, 5_000)
        .expect_err("needs 16.2 V");
    assert_eq!(
        (e.reason, e.detail),
        (Refusal::BadValue, Param::ReadyMv as u8)
    );
    assert_eq!(
        d.set_param(Param::ReadyMv as u8, 1).map_err(|e| e.reason),
        Err(Refusal::BadParam)
    );
    assert_eq!(d.set_param(99, 1).map_err(|e| e.detail), Err(99));
    d.set_param(Param::PulseWidthUs as u8, 1_000)
        .expect("valid");
    // 1.2 J: √(12² + 2 · 1.2 / 0.1) = 12.96 V.
    assert_eq!(d.get_param(Param::ReadyMv as u8), Ok(12_961));
    assert_eq!(d.config().pulse_width_us, 1_000);
}

#[test]
fn invalid_start_up_config_falls_back_to_the_default() {
    let bad = Config {
        pulse_width_us: 0,
        ..Config::default()
    };
    let d = PulseDriver::new(bad, FakeStage::charged(), ResetCause::PowerOn);
    assert_eq!(*d.config(), Config::default());
}
