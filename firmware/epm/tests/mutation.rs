//! A seeded mutation loop: random and damaged bytes never panic the frame decoder, the message
//! decoders or the firmware, and never break the power stage's invariants.
//!
//! The fuzz target (`fuzz/fuzz_targets/epm_frame.rs`) searches wider; this runs on every
//! `cargo test`, with fixed seeds so that a failure reproduces.

mod common;

use common::{FakeStage, MemLink};
use epm_firmware::driver::STALL_MARGIN_US;
use epm_firmware::frame::{FrameDecoder, encode_frame};
use epm_firmware::{Command, Config, Firmware, Polarity, PulseDriver, Reply, ResetCause};
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_command(rng: &mut ChaCha8Rng) -> Command {
    let seq = rng.random();
    match rng.random_range(0..7) {
        0 => Command::Status { seq },
        1 => Command::SetCharging {
            seq,
            on: rng.random(),
        },
        2 => Command::Pulse {
            seq,
            polarity: Polarity::Magnetize,
        },
        3 => Command::Pulse {
            seq,
            polarity: Polarity::Demagnetize,
        },
        4 => Command::ClearFaults { seq },
        5 => Command::SetParam {
            seq,
            param: rng.random_range(0..13),
            // Mostly plausible values, sometimes anything.
            value: if rng.random_bool(0.8) {
                rng.random_range(0..20_000)
            } else {
                rng.random()
            },
        },
        _ => Command::GetParam {
            seq,
            param: rng.random(),
        },
    }
}

/// A command's frame, sometimes damaged: a bit flipped, a byte lost or added, or plain noise.
fn mutated_frame(rng: &mut ChaCha8Rng) -> Vec<u8> {
    let mut f = encode_frame(&random_command(rng).encode()).to_vec();
    match rng.random_range(0..8) {
        0 => {
            let i = rng.random_range(0..f.len());
            f[i] ^= 1 << rng.random_range(0..8);
        }
        1 => {
            f.remove(rng.random_range(0..f.len()));
        }
        2 => f.insert(rng.random_range(0..f.len()), rng.random()),
        3 => {
            f = vec![0; rng.random_range(0..40)];
            rng.fill_bytes(&mut f);
        }
        _ => {}
    }
    f
}

#[test]
fn random_bytes_never_panic_the_decoders_and_good_messages_are_canonical() {
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let mut d = FrameDecoder::new();
    let (mut frames, mut good) = (0, 0);
    for _ in 0..20_000 {
        let mut chunk = vec![0u8; rng.random_range(0..64)];
        rng.fill_bytes(&mut chunk);
        // Zeros are rare in uniform bytes; add some so that frames end often.
        for b in chunk.iter_mut() {
            if rng.random_bool(0.05) {
                *b = 0;
            }
        }
        for &b in &chunk {
            let Some(r) = d.push(b) else { continue };
            frames += 1;
            let Ok(m) = r else { continue };
            good += 1;
            if let Ok(c) = Command::decode(&m) {
                assert_eq!(c.encode(), m, "command {c:?}");
            }
            if let Ok(r) = Reply::decode(&m) {
                assert_eq!(r.encode(), m, "reply {r:?}");
            }
        }
    }
    assert!(frames > 10_000, "{frames} frames ended");
    // Random bytes almost never carry a valid CRC; the loop still exercised the path.
    assert!(good < frames / 100, "{good} of {frames} passed the CRC");
}

/// A power stage with a crude plant: the capacitor recharges when the charger is on and drops
/// while the bridge is on; sometimes the gate driver's fault pin flickers.
fn plant_step(s: &mut FakeStage, rng: &mut ChaCha8Rng, dt_us: u64) {
    if s.driving.is_some() {
        s.capacitor_mv = s.capacitor_mv.saturating_sub((dt_us as u32) / 2);
    } else if s.charger_on {
        s.capacitor_mv = (s.capacitor_mv + dt_us as u32 / 10).min(15_000);
    }
    // A fault now and then, which goes away again soon.
    if rng.random_bool(if s.fault { 0.01 } else { 0.0002 }) {
        s.fault = !s.fault;
    }
    if s.driving.is_some() && rng.random_bool(0.01) {
        s.current_ma = rng.random_range(-120_000..120_000);
    }
}

#[test]
fn mutated_command_streams_keep_the_firmware_safe() {
    for seed in 0..8 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let driver = PulseDriver::new(Config::default(), FakeStage::default(), ResetCause::PowerOn);
        let mut fw = Firmware::new(driver, MemLink::new());
        let mut out = FrameDecoder::new();
        let mut now = 0u64;
        let mut pulse_started: Option<u64> = None;
        for _ in 0..20_000 {
            if rng.random_bool(0.3) {
                let f = mutated_frame(&mut rng);
                fw.link_mut().rx.extend(f);
            }
            // Fine steps, and between pulses now and then a long idle stretch.
            let dt = if !fw.driver().is_pulsing() && rng.random_bool(0.02) {
                rng.random_range(10_000..500_000)
            } else {
                rng.random_range(1..400)
            };
            now += dt;
            plant_step(fw.driver_mut().power_mut(), &mut rng, dt);
            fw.step(now);
            let d = fw.driver();
            let s = d.power();
            // The bridge is on only inside a pulse the driver knows of, never past its width
            // plus the stall margin, and never with a fault latched.
            assert_eq!(s.driving.is_some(), d.is_pulsing(), "seed {seed} t {now}");
            if s.driving.is_some() {
                let start = *pulse_started.get_or_insert(now);
                let limit = u64::from(d.config().pulse_width_us) + STALL_MARGIN_US + 400;
                assert!(
                    now - start <= limit,
                    "seed {seed}: on for {} µs",
                    now - start
                );
                assert!(d.faults().is_empty());
            } else {
                pulse_started = None;
            }
            if !d.faults().is_empty() {
                assert!(
                    !s.charger_on,
                    "seed {seed}: charger on with {:?}",
                    d.faults()
                );
            }
            // Whatever the board sends is a well-formed reply.
            for b in std::mem::take(&mut fw.link_mut().tx) {
                if let Some(r) = out.push(b) {
                    let m = r.expect("the board's frames are never damaged");
                    Reply::decode(&m).expect("the board sends only known replies");
                }
            }
        }
        assert!(
            fw.driver().pulse_count() >= 5,
            "seed {seed}: {} pulses",
            fw.driver().pulse_count()
        );
    }
}
