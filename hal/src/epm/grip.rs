//! The grip check: does the gripper hold an object?
//!
//! The aerial-picking paper detects a successful grasp from the MAV controller's external-force
//! estimate (§IV-C, eq. 5): F̂_z ≥ F_th, "where F̂_z is the z component of the estimated external
//! force expressed in world frame and F_th is a user defined threshold". Its z axis points along
//! gravity (the MAV approaches "in z-direction, i.e., the direction of the gravity vector"), so
//! F̂_z is the load hanging from the MAV; in `hal`'s ENU frame (z up) that is −F_ext,z
//! ([`load_n`]).
//!
//! [`GripDetector`] combines eq. 5 with the magnet's state, which eq. 5 takes for granted: a load
//! only counts while the EPM is magnetized, and the answer is `Unknown` while either reading is
//! not fresh. The estimate is noisy, so a crossing must last [`GripConfig::confirm_ns`] before it
//! counts, and letting go needs the load to fall [`GripConfig::hysteresis_n`] below F_th. A grip
//! that ends while the magnet is still on is [`Grip::Lost`]: fig. 4's "object lost" that sends
//! the MAV back to re-detect and re-pick. Allocation-free, one [`GripDetector::update`] a cycle.

use serde::{Deserialize, Serialize};

use crate::clock::Nanos;
use crate::epm::{EpmState, EpmStatus};
use crate::mav::MavState;
use crate::reading::Reading;

/// What the grip check concludes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Grip {
    /// A reading is not fresh, or the magnet's state is not known (or a pulse is on).
    #[default]
    Unknown,
    /// The magnet is demagnetized: nothing can be held.
    Released,
    /// Magnetized, but no load has met eq. 5 since it was: the pick missed.
    Empty,
    /// Magnetized and eq. 5 holds: the object hangs from the gripper.
    Holding,
    /// Magnetized, it held, and the load is gone: the object was lost.
    Lost,
}

/// The grip check's thresholds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GripConfig {
    /// F_th of eq. 5, N. Default 2.5 N (ours: the reference leaves it to the user; half the
    /// weight of the lighter object of its table III, 0.52 kg · 9.81 m/s² = 5.1 N).
    pub threshold_n: f64,
    /// How far below F_th the load must fall to count as gone, N. Default 0.5 N (ours: keeps the
    /// estimator's noise from chattering the answer).
    pub hysteresis_n: f64,
    /// How long a crossing must last, ns. Default 200 ms (ours: a few updates of the force
    /// estimate; short against the ascent of fig. 4's final approach).
    pub confirm_ns: Nanos,
}

impl Default for GripConfig {
    fn default() -> Self {
        Self {
            threshold_n: 2.5,
            hysteresis_n: 0.5,
            confirm_ns: 200_000_000,
        }
    }
}

/// F̂_z of eq. 5: the load hanging from the MAV, N (the downward external force; ENU z is up).
pub fn load_n(mav: &MavState) -> f64 {
    -mav.external_force_n[2]
}

/// Eq. 5: F̂_z ≥ F_th.
pub fn eq5_grasped(load_n: f64, threshold_n: f64) -> bool {
    load_n >= threshold_n
}

/// The grip check's state between cycles.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GripDetector {
    config: GripConfig,
    held: bool,
    ever_held: bool,
    crossing_since: Option<Nanos>,
}

impl GripDetector {
    /// A detector with `config`, holding nothing.
    pub fn new(config: GripConfig) -> Self {
        Self {
            config,
            ..Self::default()
        }
    }

    /// One cycle: the EPM's and the MAV's latest readings at `now`.
    pub fn update(
        &mut self,
        epm: &Reading<EpmStatus>,
        mav: &Reading<MavState>,
        now: Nanos,
    ) -> Grip {
        if !epm.is_fresh() || !mav.is_fresh() {
            self.crossing_since = None;
            return Grip::Unknown;
        }
        match epm.value.state {
            EpmState::Magnetized => {}
            EpmState::Demagnetized => {
                *self = Self::new(self.config);
                return Grip::Released;
            }
            EpmState::Unknown | EpmState::Pulsing | EpmState::Fault => {
                self.crossing_since = None;
                return Grip::Unknown;
            }
        }
        let c = &self.config;
        let load = load_n(&mav.value);
        let crossing = if self.held {
            load < c.threshold_n - c.hysteresis_n
        } else {
            eq5_grasped(load, c.threshold_n)
        };
        if crossing {
            let since = *self.crossing_since.get_or_insert(now);
            if now.saturating_sub(since) >= c.confirm_ns {
                self.held = !self.held;
                self.ever_held |= self.held;
                self.crossing_since = None;
            }
        } else {
            self.crossing_since = None;
        }
        match (self.held, self.ever_held) {
            (true, _) => Grip::Holding,
            (false, true) => Grip::Lost,
            (false, false) => Grip::Empty,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::ErrorKind;

    const MS: Nanos = 1_000_000;

    fn epm(state: EpmState, t: Nanos) -> Reading<EpmStatus> {
        Reading::fresh(
            EpmStatus {
                state,
                ..EpmStatus::default()
            },
            t,
        )
    }

    /// A MAV carrying `load` newtons (the external force points down in ENU).
    fn mav(load: f64, t: Nanos) -> Reading<MavState> {
        Reading::fresh(
            MavState {
                external_force_n: [0.3, -0.2, -load],
                ..MavState::default()
            },
            t,
        )
    }

    fn run(d: &mut GripDetector, state: EpmState, load: f64, from: Nanos, to: Nanos) -> Grip {
        let mut g = Grip::Unknown;
        let mut t = from;
        while t <= to {
            g = d.update(&epm(state, t), &mav(load, t), t);
            t += 10 * MS;
        }
        g
    }

    #[test]
    fn eq5_counts_the_downward_load_only() {
        assert!(eq5_grasped(load_n(&mav(2.5, 0).value), 2.5));
        assert!(
            !eq5_grasped(load_n(&mav(-5.0, 0).value), 2.5),
            "an upward push is no load"
        );
    }

    #[test]
    fn a_confirmed_load_with_the_magnet_on_is_a_grip() {
        let mut d = GripDetector::new(GripConfig::default());
        use EpmState::Magnetized as On;
        assert_eq!(run(&mut d, On, 0.0, 0, 100 * MS), Grip::Empty);
        // 190 ms above F_th is not yet 200 ms.
        assert_eq!(run(&mut d, On, 5.1, 110 * MS, 300 * MS), Grip::Empty);
        assert_eq!(run(&mut d, On, 5.1, 310 * MS, 320 * MS), Grip::Holding);
    }

    #[test]
    fn a_short_spike_is_not_a_grip_and_a_dip_is_not_a_loss() {
        let mut d = GripDetector::new(GripConfig::default());
        use EpmState::Magnetized as On;
        run(&mut d, On, 9.0, 0, 150 * MS);
        assert_eq!(run(&mut d, On, 0.0, 160 * MS, 400 * MS), Grip::Empty);
        assert_eq!(run(&mut d, On, 5.0, 410 * MS, 700 * MS), Grip::Holding);
        // Inside the hysteresis band (2.0-2.5 N) the grip stays, however long.
        assert_eq!(run(&mut d, On, 2.1, 710 * MS, 2_000 * MS), Grip::Holding);
        // A dip shorter than the confirmation time stays a grip.
        assert_eq!(run(&mut d, On, 0.0, 2_010 * MS, 2_150 * MS), Grip::Holding);
        assert_eq!(run(&mut d, On, 5.0, 2_160 * MS, 2_200 * MS), Grip::Holding);
    }

    #[test]
    fn a_load_that_goes_away_with_the_magnet_on_is_lost() {
        let mut d = GripDetector::new(GripConfig::default());
        use EpmState::Magnetized as On;
        assert_eq!(run(&mut d, On, 5.0, 0, 300 * MS), Grip::Holding);
        assert_eq!(run(&mut d, On, 0.0, 310 * MS, 600 * MS), Grip::Lost);
        // Picked again: holding again.
        assert_eq!(run(&mut d, On, 5.0, 610 * MS, 900 * MS), Grip::Holding);
        // Released on purpose: not lost, and a fresh start for the next pick.
        assert_eq!(
            run(&mut d, EpmState::Demagnetized, 5.0, 910 * MS, 920 * MS),
            Grip::Released
        );
        assert_eq!(run(&mut d, On, 0.0, 930 * MS, 1_300 * MS), Grip::Empty);
    }

    #[test]
    fn stale_or_failed_readings_and_unknown_magnets_say_unknown() {
        let mut d = GripDetector::new(GripConfig::default());
        use EpmState::Magnetized as On;
        assert_eq!(run(&mut d, On, 5.0, 0, 300 * MS), Grip::Holding);
        let stale = epm(On, 0).aged(400 * MS, 100 * MS);
        assert_eq!(
            d.update(&stale, &mav(5.0, 400 * MS), 400 * MS),
            Grip::Unknown
        );
        let lost = Reading::failed(MavState::default(), ErrorKind::Timeout, 410 * MS);
        assert_eq!(d.update(&epm(On, 410 * MS), &lost, 410 * MS), Grip::Unknown);
        for s in [EpmState::Unknown, EpmState::Pulsing, EpmState::Fault] {
            assert_eq!(run(&mut d, s, 5.0, 420 * MS, 430 * MS), Grip::Unknown);
        }
        // The grip itself is remembered through a gap in the readings.
        assert_eq!(run(&mut d, On, 5.0, 440 * MS, 450 * MS), Grip::Holding);
    }
}
