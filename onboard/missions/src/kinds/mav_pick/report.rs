//! The figures of `mav_pick` trials: per trial, and per mission as table IV reports them
//! (success rate, trials, pick-up tries) with the time to delivery and the pulse energy.

use runtime::stats::StatsSummary;
use serde::Serialize;
use tasks::mav::PickPhase;

use super::setup::TrialDraw;
use crate::report::RecordInfo;

/// One trial.
#[derive(Debug, Clone, Serialize)]
pub struct TrialFigures {
    /// What the trial drew.
    pub draw: TrialDraw,
    /// The object ended in the drop zone (the world's truth).
    pub success: bool,
    /// The pick task's last state.
    pub phase: PickPhase,
    /// Pick-ups the controller tried (final descents ending with the magnet on).
    pub pick_attempts: u32,
    /// Times the magnet switched on (truth).
    pub magnet_on: u32,
    /// Of those, on the object (truth).
    pub grips_on_object: u32,
    /// The grips' offsets from the object's CoG, m (truth).
    pub grip_offsets_m: Vec<f64>,
    /// Objects lost in flight (truth).
    pub losses_in_flight: u32,
    /// Times the controller lost sight during an approach.
    pub sight_losses: u32,
    /// From the start (on the ground) to the release into the drop zone, s.
    pub time_to_delivery_s: Option<f64>,
    /// Pulse energy the board accounted, J.
    pub pulse_energy_j: f64,
    /// The strongest horizontal wind of the trial, m/s (truth, sampled every cycle).
    pub wind_peak_mps: f64,
    /// Frames the detector processed.
    pub frames: u32,
    /// Of those, frames with at least one detection.
    pub frames_with_object: u32,
    /// SET_POSITION_TARGET_LOCAL_NED arrivals at the autopilot after the first 2 s, Hz.
    pub setpoint_rate_hz: f64,
    /// Datagrams the autopilot could not decode.
    pub bad_datagrams: u32,
    /// Simulated time the trial ran, s.
    pub duration_s: f64,
    /// Most allocations in one cycle.
    pub alloc_per_cycle_max: u64,
    /// Stopped by a signal.
    pub interrupted: bool,
}

/// A set of trials (one configuration: tracking or not).
#[derive(Debug, Clone, Serialize)]
pub struct TrialSet {
    /// Tracking on.
    pub tracking: bool,
    /// Trials run.
    pub trials: u32,
    /// Delivered.
    pub successes: u32,
    /// Pick-ups tried over all trials (table IV's "pick up tries").
    pub pick_attempts: u32,
    /// successes / trials.
    pub success_rate: f64,
    /// Mean time to delivery over the successes, s.
    pub mean_time_to_delivery_s: Option<f64>,
    /// Pulse energy over all trials, J.
    pub pulse_energy_j: f64,
    /// Mean pulse energy per switch, mWh.
    pub energy_per_switch_mwh: Option<f64>,
    /// Lowest setpoint rate of any trial, Hz.
    pub setpoint_rate_min_hz: f64,
    /// Objects lost in flight.
    pub losses_in_flight: u32,
    /// The trials.
    pub runs: Vec<TrialFigures>,
}

impl TrialSet {
    /// Sums `runs`.
    pub fn of(tracking: bool, runs: Vec<TrialFigures>) -> Self {
        let n = runs.len() as u32;
        let ok: Vec<&TrialFigures> = runs.iter().filter(|r| r.success).collect();
        let times: Vec<f64> = ok.iter().filter_map(|r| r.time_to_delivery_s).collect();
        let energy: f64 = runs.iter().map(|r| r.pulse_energy_j).sum();
        // Each trial's board powers up once; its pulses are the magnet's switches plus the
        // demagnetizing ones (the power-up release, misses, the delivery).
        let switches: u32 = runs.iter().map(|r| r.magnet_on * 2 + 1).sum();
        Self {
            tracking,
            trials: n,
            successes: ok.len() as u32,
            pick_attempts: runs.iter().map(|r| r.pick_attempts).sum(),
            success_rate: if n == 0 {
                0.0
            } else {
                ok.len() as f64 / f64::from(n)
            },
            mean_time_to_delivery_s: (!times.is_empty())
                .then(|| times.iter().sum::<f64>() / times.len() as f64),
            pulse_energy_j: energy,
            energy_per_switch_mwh: (switches > 0).then(|| energy / f64::from(switches) / 3.6),
            setpoint_rate_min_hz: runs
                .iter()
                .map(|r| r.setpoint_rate_hz)
                .fold(f64::INFINITY, f64::min),
            losses_in_flight: runs.iter().map(|r| r.losses_in_flight).sum(),
            runs,
        }
    }
}

/// The mission's report.
#[derive(Debug, Clone, Serialize)]
pub struct MavPickReport {
    /// Mission name.
    pub mission: String,
    /// Every trial delivered and no cycle allocated.
    pub success: bool,
    /// With the tracker (the product's configuration).
    pub tracked: TrialSet,
    /// The same seeds without it (the reference's frame-to-frame detection), when asked for.
    pub without_tracking: Option<TrialSet>,
    /// Most allocations in one cycle over every trial.
    pub alloc_per_cycle_max: u64,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// The record, when one was written.
    pub record: Option<RecordInfo>,
    /// Loop statistics of the first trial.
    pub stats: Option<StatsSummary>,
}

impl MavPickReport {
    /// Prints the report: JSON on one line, or a summary.
    pub fn print(&self, json: bool) {
        if json {
            crate::report::print_json_line(self);
            return;
        }
        let line = |s: &TrialSet| {
            format!(
                "{} of {} delivered ({:.1} %), {} pick-up tries, mean time to delivery {}, \
                 {:.3} J of pulses ({} mWh a switch), {} lost in flight",
                s.successes,
                s.trials,
                100.0 * s.success_rate,
                s.pick_attempts,
                s.mean_time_to_delivery_s
                    .map_or("-".into(), |t| format!("{t:.1} s")),
                s.pulse_energy_j,
                s.energy_per_switch_mwh
                    .map_or("-".into(), |e| format!("{e:.2}")),
                s.losses_in_flight
            )
        };
        println!(
            "mission {}: tracking: {}",
            self.mission,
            line(&self.tracked)
        );
        if let Some(b) = &self.without_tracking {
            println!("mission {}: without tracking: {}", self.mission, line(b));
        }
        println!(
            "allocations per cycle at most {}; wall time {:.1} s",
            self.alloc_per_cycle_max, self.wall_time_s
        );
    }
}
