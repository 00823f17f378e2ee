//! The board's side of the protocol: frames in, replies out, through `Firmware::step`.

mod common;

use common::{FakeStage, MemLink};
use epm_firmware::frame::{FrameDecoder, encode_frame};
use epm_firmware::message::flags;
use epm_firmware::{
    Command, Config, Faults, Firmware, MagnetState, Polarity, PulseDriver, Refusal, Reply,
    ResetCause,
};

type Board = Firmware<FakeStage, MemLink>;

fn board() -> Board {
    Firmware::new(
        PulseDriver::new(Config::default(), FakeStage::charged(), ResetCause::PowerOn),
        MemLink::new(),
    )
}

fn send(b: &mut Board, cmd: Command) {
    b.link_mut().rx.extend(encode_frame(&cmd.encode()).iter());
}

/// Steps the board once at `now` and decodes everything it wrote.
fn replies(b: &mut Board, now: u64) -> Vec<Reply> {
    b.step(now);
    let tx = std::mem::take(&mut b.link_mut().tx);
    let mut d = FrameDecoder::new();
    tx.iter()
        .filter_map(|&x| d.push(x))
        .map(|r| Reply::decode(&r.expect("board frames are good")).expect("known reply"))
        .collect()
}

#[test]
fn status_request_answers_with_four_telemetry_messages() {
    let mut b = board();
    send(&mut b, Command::Status { seq: 9 });
    let r = replies(&mut b, 0);
    assert_eq!(r.len(), 4);
    assert!(r.iter().all(|m| m.seq() == 9));
    assert_eq!(
        r[0],
        Reply::Status {
            seq: 9,
            magnet: MagnetState::Unknown,
            flags: flags::READY,
            faults: Faults::NONE,
            capacitor_mv: 15_000,
            last_refusal: 0,
        }
    );
    assert!(matches!(r[1], Reply::Energy { total_mj: 0, .. }));
    assert!(matches!(
        r[2],
        Reply::Counters {
            pulses: 0,
            bad_frames: 0,
            ..
        }
    ));
    assert!(matches!(r[3], Reply::LastPulse { width_us: 0, .. }));
}

#[test]
fn magnetize_is_acked_then_reported_in_status() {
    let mut b = board();
    send(&mut b, Command::SetCharging { seq: 1, on: true });
    send(
        &mut b,
        Command::Pulse {
            seq: 2,
            polarity: Polarity::Magnetize,
        },
    );
    let r = replies(&mut b, 0);
    assert_eq!(
        r,
        [
            Reply::Ack {
                seq: 1,
                command: 0x02
            },
            Reply::Ack {
                seq: 2,
                command: 0x03
            }
        ]
    );
    b.driver_mut().power_mut().capacitor_mv = 13_000;
    b.step(2_500);
    send(&mut b, Command::Status { seq: 3 });
    let r = replies(&mut b, 2_600);
    let Reply::Status {
        magnet, flags: f, ..
    } = r[0]
    else {
        panic!("status first: {r:?}");
    };
    assert_eq!(magnet, MagnetState::On);
    assert_eq!(f & flags::CHARGE_ENABLED, flags::CHARGE_ENABLED);
    assert_eq!(f & flags::READY, 0, "13 V is below the ready voltage");
    assert_eq!(
        r[1],
        Reply::Energy {
            seq: 3,
            total_mj: 2_800,
            last_mj: 2_800
        }
    );
    assert!(matches!(r[2], Reply::Counters { pulses: 1, .. }));
    assert!(matches!(
        r[3],
        Reply::LastPulse {
            width_us: 2_500,
            peak_10ma: 8_000,
            ..
        }
    ));
}

#[test]
fn refusal_is_nacked_with_its_reason_and_remembered_in_status() {
    let mut b = board();
    b.driver_mut().power_mut().capacitor_mv = 9_000;
    send(
        &mut b,
        Command::Pulse {
            seq: 5,
            polarity: Polarity::Demagnetize,
        },
    );
    send(&mut b, Command::Status { seq: 6 });
    let r = replies(&mut b, 0);
    assert_eq!(
        r[0],
        Reply::Nack {
            seq: 5,
            command: 0x04,
            reason: Refusal::NotCharged,
            detail: 90
        }
    );
    assert!(matches!(
        r[1],
        Reply::Status {
            last_refusal: 1,
            ..
        }
    ));
}

#[test]
fn retried_command_is_answered_from_memory_not_fired_twice() {
    let mut b = board();
    let pulse = Command::Pulse {
        seq: 7,
        polarity: Polarity::Magnetize,
    };
    send(&mut b, pulse);
    assert_eq!(replies(&mut b, 0), [Reply::Ack { seq: 7, command: 3 }]);
    b.step(2_500);
    // The host lost the ack and sends the same bytes again: same answer, no second pulse.
    send(&mut b, pulse);
    assert_eq!(replies(&mut b, 50_000), [Reply::Ack { seq: 7, command: 3 }]);
    assert_eq!(b.driver().power().drives, 1);
    // A new command (new sequence number) is run: here refused, too soon.
    send(
        &mut b,
        Command::Pulse {
            seq: 8,
            polarity: Polarity::Magnetize,
        },
    );
    assert!(matches!(
        replies(&mut b, 60_000)[..],
        [Reply::Nack {
            seq: 8,
            reason: Refusal::TooSoon,
            ..
        }]
    ));
    // Past the window the same bytes are a new command again.
    send(&mut b, pulse);
    assert_eq!(
        replies(&mut b, 1_200_000),
        [Reply::Ack { seq: 7, command: 3 }]
    );
    assert_eq!(b.driver().power().drives, 2);
}

#[test]
fn garbage_is_counted_and_the_next_frame_is_answered() {
    let mut b = board();
    let mut junk = encode_frame(&Command::Status { seq: 1 }.encode()).to_vec();
    junk[2] ^= 0x40; // CRC mismatch
    b.link_mut().rx.extend(junk);
    b.link_mut().rx.extend([0x55; 30]); // no delimiter for too long
    b.link_mut().rx.push_back(0);
    send(&mut b, Command::Status { seq: 2 });
    let r = replies(&mut b, 0);
    assert_eq!(r.len(), 4);
    assert!(matches!(
        r[2],
        Reply::Counters {
            seq: 2,
            bad_frames: 2,
            ..
        }
    ));
}

#[test]
fn unknown_or_malformed_command_is_nacked_with_its_sequence_number() {
    let mut b = board();
    let mut m = heapless::Vec::<u8, 8>::new();
    m.extend_from_slice(&[0x42, 17, 1]).expect("short");
    b.link_mut().rx.extend(encode_frame(&m).iter());
    m.clear();
    m.extend_from_slice(&[0x03, 18, 0]).expect("short"); // magnetize with a byte too many
    b.link_mut().rx.extend(encode_frame(&m).iter());
    let r = replies(&mut b, 0);
    assert_eq!(
        r,
        [
            Reply::Nack {
                seq: 17,
                command: 0x42,
                reason: Refusal::BadCommand,
                detail: 3
            },
            Reply::Nack {
                seq: 18,
                command: 0x03,
                reason: Refusal::BadCommand,
                detail: 3
            }
        ]
    );
    assert_eq!(b.driver().power().drives, 0);
}

#[test]
fn a_full_link_drops_whole_frames_and_sends_the_rest_later() {
    let mut b = board();
    b.link_mut().tx_room = 5;
    send(&mut b, Command::Status { seq: 1 });
    b.step(0);
    assert_eq!(b.link_mut().tx.len(), 5, "the link took what it could");
    b.link_mut().tx_room = usize::MAX;
    let rest = replies(&mut b, 10);
    // The first frame's first 5 bytes went out before; its tail completes it here.
    assert_eq!(rest.len(), 4, "{rest:?}");
    // Ten status requests at once are more than the queue holds: whole frames are dropped.
    for seq in 0..10 {
        send(&mut b, Command::Status { seq });
    }
    b.link_mut().tx_room = 0;
    b.step(20);
    assert!(b.tx_dropped() > 0);
    b.link_mut().tx_room = usize::MAX;
    let r = replies(&mut b, 30);
    assert_eq!(r.len() % 4, 2, "whole frames only: {} decoded", r.len());
}

#[test]
fn get_and_set_param_over_the_link() {
    let mut b = board();
    send(&mut b, Command::GetParam { seq: 1, param: 11 });
    send(
        &mut b,
        Command::SetParam {
            seq: 2,
            param: 1,
            value: 50,
        },
    );
    let r = replies(&mut b, 0);
    assert_eq!(
        r,
        [
            Reply::ParamValue {
                seq: 1,
                param: 11,
                value: 14_282
            },
            Reply::Nack {
                seq: 2,
                command: 0x06,
                reason: Refusal::BadValue,
                detail: 1
            }
        ]
    );
}
