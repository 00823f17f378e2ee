//! The firmware against the simulated power stage, over the simulated line.

use epm_firmware::frame::{FrameDecoder, encode_frame};
use epm_firmware::{ByteLink, Command, Faults, Polarity, Refusal, Reply};

use super::*;

const MS: Nanos = 1_000_000;

struct Host {
    board: SimEpmBoard,
    link: SimEpmLink,
    decoder: FrameDecoder,
    now: Nanos,
    seq: u8,
}

impl Host {
    fn new(config: SimBoardConfig) -> Self {
        let (board, link) = SimEpmBoard::new(config);
        Self {
            board,
            link,
            decoder: FrameDecoder::new(),
            now: 0,
            seq: 0,
        }
    }

    fn run_for(&mut self, dt: Nanos) {
        self.now += dt;
        self.board.advance_to(self.now);
    }

    /// Sends a command and returns every reply to it within 20 ms.
    fn ask(&mut self, make: impl FnOnce(u8) -> Command) -> Vec<Reply> {
        self.seq = self.seq.wrapping_add(1);
        let cmd = make(self.seq);
        self.link
            .write(&encode_frame(&cmd.encode()))
            .expect("sim line");
        let mut out = Vec::new();
        for _ in 0..20 {
            self.run_for(MS);
            let mut buf = [0u8; 64];
            let n = self.link.read(&mut buf).expect("sim line");
            for &b in &buf[..n] {
                if let Some(Ok(m)) = self.decoder.push(b) {
                    out.push(Reply::decode(&m).expect("known reply"));
                }
            }
        }
        assert!(out.iter().all(|r| r.seq() == self.seq), "{out:?}");
        out
    }

    fn status(&mut self) -> Vec<Reply> {
        let r = self.ask(|seq| Command::Status { seq });
        assert_eq!(r.len(), 4, "{r:?}");
        r
    }

    fn pulse(&mut self, polarity: Polarity) -> Reply {
        self.ask(|seq| Command::Pulse { seq, polarity })[0]
    }
}

fn charged_host() -> Host {
    let mut h = Host::new(SimBoardConfig::default());
    assert!(matches!(
        h.ask(|seq| Command::SetCharging { seq, on: true })[..],
        [Reply::Ack { .. }]
    ));
    h.run_for(2_000 * MS);
    h
}

#[test]
fn magnetize_and_demagnetize_switch_the_simulated_alnico() {
    let mut h = Host::new(SimBoardConfig::default());
    // Power-up: empty capacitor, the firmware does not know the magnet.
    assert!(matches!(
        h.status()[0],
        Reply::Status {
            magnet: MagnetState::Unknown,
            ..
        }
    ));
    assert!(matches!(
        h.pulse(Polarity::Magnetize),
        Reply::Nack {
            reason: Refusal::NotCharged,
            ..
        }
    ));
    h.ask(|seq| Command::SetCharging { seq, on: true });
    h.run_for(2_000 * MS);
    assert!(matches!(h.pulse(Polarity::Magnetize), Reply::Ack { .. }));
    assert_eq!(h.board.truth().magnet, MagnetState::On);
    let s = h.status();
    assert!(matches!(
        s[0],
        Reply::Status {
            magnet: MagnetState::On,
            faults: Faults::NONE,
            ..
        }
    ));
    // ½ C (V0² − V1²) of the simulated 2.5 ms pulse: about 2.6 J (the reference: 0.8 mWh, 2.9 J).
    let Reply::Energy {
        total_mj, last_mj, ..
    } = s[1]
    else {
        panic!("{s:?}")
    };
    assert!((2_400..2_800).contains(&last_mj), "{last_mj} mJ");
    assert_eq!(total_mj, u32::from(last_mj));
    h.run_for(1_000 * MS);
    assert!(matches!(h.pulse(Polarity::Demagnetize), Reply::Ack { .. }));
    assert_eq!(h.board.truth().magnet, MagnetState::Off);
    assert!(matches!(
        h.status()[0],
        Reply::Status {
            magnet: MagnetState::Off,
            ..
        }
    ));
}

#[test]
fn pulse_width_error_is_under_one_main_loop_pass() {
    let mut h = charged_host();
    let step = SimBoardConfig::default().pulse_step_us;
    for k in 0..12u64 {
        // Start each pulse at another phase of the idle pass.
        h.run_for(1_100 * MS + k * 37_000);
        assert!(
            matches!(h.pulse(Polarity::Magnetize), Reply::Ack { .. }),
            "pulse {k}"
        );
        let t = h.board.truth();
        let err = t.last_width_us as i64 - 2_500;
        assert!(
            (0..step as i64).contains(&err),
            "pulse {k}: {} µs",
            t.last_width_us
        );
        let fw = h.board.firmware().driver().last_pulse();
        assert_eq!(
            fw.width_us, t.last_width_us,
            "firmware and plant agree on the width"
        );
    }
}

#[test]
fn shorted_coil_trips_over_current_before_the_alnico_switches() {
    let mut h = charged_host();
    h.board.power_mut().faults.coil_shorted = true;
    assert!(matches!(h.pulse(Polarity::Magnetize), Reply::Ack { .. }));
    let s = h.status();
    assert!(matches!(
        s[0],
        Reply::Status {
            magnet: MagnetState::Unknown,
            faults: Faults::OVER_CURRENT,
            ..
        }
    ));
    // Cut short long before the 1 ms switching time: the Alnico kept its state.
    assert_eq!(h.board.truth().magnet, MagnetState::Off);
    assert!(
        h.board.truth().last_width_us < 300,
        "{}",
        h.board.truth().last_width_us
    );
    h.board.power_mut().faults.coil_shorted = false;
    assert!(matches!(
        h.ask(|seq| Command::ClearFaults { seq })[..],
        [Reply::Ack { .. }]
    ));
}

#[test]
fn dead_charger_latches_not_charging_after_the_timeout() {
    let mut h = Host::new(SimBoardConfig::default());
    h.board.power_mut().faults.charger_dead = true;
    h.ask(|seq| Command::SetCharging { seq, on: true });
    h.run_for(4_900 * MS);
    assert!(matches!(
        h.status()[0],
        Reply::Status {
            faults: Faults::NONE,
            ..
        }
    ));
    h.run_for(200 * MS);
    assert!(matches!(
        h.status()[0],
        Reply::Status {
            faults: Faults::NOT_CHARGING,
            ..
        }
    ));
}

#[test]
fn the_line_runs_at_the_uart_rate_and_can_be_cut() {
    let (mut board, mut link) = SimEpmBoard::new(SimBoardConfig::default());
    link.write(&encode_frame(&Command::Status { seq: 1 }.encode()))
        .expect("sim line");
    // 6 bytes in, 48 bytes out at 87 µs a byte: the last reply byte arrives after 4.7 ms.
    board.advance_to(4 * MS);
    let mut buf = [0u8; 64];
    let early = link.read(&mut buf).expect("sim line");
    assert!(early > 0 && early < 48, "{early} bytes after 4 ms");
    board.advance_to(6 * MS);
    assert_eq!(early + link.read(&mut buf).expect("sim line"), 48);
    board.set_link_up(false);
    link.write(&encode_frame(&Command::Status { seq: 2 }.encode()))
        .expect("sim line");
    board.advance_to(20 * MS);
    assert_eq!(link.read(&mut buf).expect("sim line"), 0);
}
