//! The board's telemetry as `hal` status: the four replies to one status request, taken as one
//! snapshot so that the state, the voltage and the counters always belong together.

use epm_firmware::message::flags;
use epm_firmware::{MagnetState, Refusal, Reply};
use hal::epm::{EpmFaults, EpmRefusal, EpmState, EpmStatus};

/// Everything one status request tells, `hal`'s part and the board's details.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BoardStatus {
    /// The `hal` status.
    pub status: EpmStatus,
    /// Width of the last pulse, µs.
    pub last_width_us: u16,
    /// Peak coil current of the last pulse, A.
    pub last_peak_a: f32,
    /// Energy of the last pulse, J.
    pub last_energy_j: f32,
    /// Coil heat as a fraction of the duty limit (1.0: the next pulse is refused).
    pub heat: f32,
    /// Frames the board received damaged since its power-up.
    pub bad_frames_at_board: u16,
}

/// The `hal` refusal of a board refusal.
pub fn refusal(r: Refusal) -> EpmRefusal {
    match r {
        Refusal::NotCharged => EpmRefusal::NotCharged,
        Refusal::TooSoon => EpmRefusal::TooSoon,
        Refusal::Duty => EpmRefusal::Duty,
        Refusal::Faulted => EpmRefusal::Faulted,
        Refusal::Busy => EpmRefusal::Busy,
        Refusal::BadCommand | Refusal::BadParam | Refusal::BadValue => EpmRefusal::Invalid,
        Refusal::Unsafe => EpmRefusal::Unsafe,
    }
}

/// The four replies of one status request as they arrive.
#[derive(Debug, Clone, Copy, Default)]
pub struct Snapshot {
    seq: u8,
    parts: [Option<Reply>; 4],
}

impl Snapshot {
    /// Waits for the replies to the status request `seq`.
    pub fn start(seq: u8) -> Self {
        Self {
            seq,
            parts: [None; 4],
        }
    }

    /// Takes a reply; returns the status once all four of this request have arrived. Replies
    /// of another request, and other replies, are not taken (`Err` gives them back).
    pub fn take(&mut self, r: Reply) -> Result<Option<BoardStatus>, Reply> {
        let slot = match r {
            Reply::Status { .. } => 0,
            Reply::Energy { .. } => 1,
            Reply::Counters { .. } => 2,
            Reply::LastPulse { .. } => 3,
            _ => return Err(r),
        };
        if r.seq() != self.seq {
            return Err(r);
        }
        self.parts[slot] = Some(r);
        Ok(self.complete())
    }

    fn complete(&self) -> Option<BoardStatus> {
        let [
            Some(Reply::Status {
                magnet,
                flags: f,
                faults,
                capacitor_mv,
                last_refusal,
                ..
            }),
            Some(Reply::Energy {
                total_mj, last_mj, ..
            }),
            Some(Reply::Counters {
                pulses, bad_frames, ..
            }),
            Some(Reply::LastPulse {
                width_us,
                peak_10ma,
                heat_permille,
                ..
            }),
        ] = self.parts
        else {
            return None;
        };
        let state = if f & flags::PULSING != 0 {
            EpmState::Pulsing
        } else {
            match magnet {
                MagnetState::On => EpmState::Magnetized,
                MagnetState::Off => EpmState::Demagnetized,
                MagnetState::Unknown if !faults.is_empty() => EpmState::Fault,
                MagnetState::Unknown => EpmState::Unknown,
            }
        };
        Some(BoardStatus {
            status: EpmStatus {
                state,
                capacitor_v: f32::from(capacitor_mv) / 1_000.0,
                pulse_count: pulses,
                ready: f & flags::READY != 0,
                charging: f & flags::CHARGER_ON != 0,
                faults: EpmFaults(faults.0),
                energy_used_j: total_mj as f32 / 1_000.0,
                last_refusal: Refusal::from_u8(last_refusal).map(refusal),
            },
            last_width_us: width_us,
            last_peak_a: f32::from(peak_10ma) / 100.0,
            last_energy_j: f32::from(last_mj) / 1_000.0,
            heat: f32::from(heat_permille) / 1_000.0,
            bad_frames_at_board: bad_frames,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use epm_firmware::Faults;

    fn replies(seq: u8, magnet: MagnetState, f: u8, faults: Faults) -> [Reply; 4] {
        [
            Reply::Status {
                seq,
                magnet,
                flags: f,
                faults,
                capacitor_mv: 14_500,
                last_refusal: Refusal::TooSoon as u8,
            },
            Reply::Energy {
                seq,
                total_mj: 5_000,
                last_mj: 2_500,
            },
            Reply::Counters {
                seq,
                pulses: 2,
                bad_frames: 1,
            },
            Reply::LastPulse {
                seq,
                width_us: 2_502,
                peak_10ma: 7_700,
                heat_permille: 170,
            },
        ]
    }

    #[test]
    fn four_replies_of_one_request_make_one_status_in_any_order() {
        let mut s = Snapshot::start(4);
        let r = replies(
            4,
            MagnetState::On,
            flags::READY | flags::CHARGER_ON,
            Faults::NONE,
        );
        assert_eq!(s.take(r[3]), Ok(None));
        assert_eq!(s.take(r[0]), Ok(None));
        assert_eq!(
            s.take(Reply::Ack { seq: 4, command: 3 }),
            Err(Reply::Ack { seq: 4, command: 3 })
        );
        let other = replies(5, MagnetState::Off, 0, Faults::NONE)[1];
        assert_eq!(s.take(other), Err(other), "another request's reply");
        assert_eq!(s.take(r[2]), Ok(None));
        let b = s.take(r[1]).expect("taken").expect("complete");
        assert_eq!(b.status.state, EpmState::Magnetized);
        assert!(b.status.ready && b.status.charging);
        assert_eq!(b.status.capacitor_v, 14.5);
        assert_eq!(b.status.energy_used_j, 5.0);
        assert_eq!(b.status.pulse_count, 2);
        assert_eq!(b.status.last_refusal, Some(EpmRefusal::TooSoon));
        assert_eq!(
            (b.last_width_us, b.last_peak_a, b.heat),
            (2_502, 77.0, 0.17)
        );
    }

    #[test]
    fn pulsing_and_faults_map_to_hal_states() {
        let state = |m, f, faults| {
            let mut s = Snapshot::start(1);
            let mut out = None;
            for r in replies(1, m, f, faults) {
                out = s.take(r).expect("taken");
            }
            out.expect("complete").status.state
        };
        assert_eq!(
            state(MagnetState::On, flags::PULSING, Faults::NONE),
            EpmState::Pulsing
        );
        assert_eq!(
            state(MagnetState::Unknown, 0, Faults::OVER_CURRENT),
            EpmState::Fault
        );
        assert_eq!(
            state(MagnetState::Unknown, 0, Faults::NONE),
            EpmState::Unknown
        );
        // A fault that leaves the magnet known reports the magnet.
        assert_eq!(
            state(MagnetState::On, 0, Faults::NOT_CHARGING),
            EpmState::Magnetized
        );
        assert_eq!(refusal(Refusal::BadValue), EpmRefusal::Invalid);
    }
}
