//! The figures of `arm_touch` runs and their distribution over an evaluation: what `--json`
//! prints, and the summary that says which targets were missed.

use hal::clock::nanos_to_secs;
use runtime::stats::StatsSummary;
use serde::Serialize;
use settings::arm_touch::{ArmTouchMission, TouchSim};

use super::faults::FaultFigure;
use crate::report::{RecordInfo, SafeStateLog};

/// One run's figures.
#[derive(Debug, Clone, Serialize)]
pub struct RunFigures {
    /// Seed.
    pub seed: u64,
    /// True surface stiffness, N/m.
    pub stiffness_npm: f64,
    /// True tilt of the surface, rad.
    pub tilt_rad: f64,
    /// True offset of the surface beyond the target, m.
    pub offset_m: f64,
    /// The tip touched the surface.
    pub contact: bool,
    /// Mission time of the first contact, s.
    pub contact_at_s: Option<f64>,
    /// Holding the force at the end.
    pub holding: bool,
    /// From contact to the last sample outside the force band, s (`None`: never inside).
    pub settling_time_s: Option<f64>,
    /// Mean |F_n − F_set| after the settling allowance, N.
    pub force_error_mean_n: f64,
    /// Max |F_n − F_set| after the settling allowance, N.
    pub force_error_max_n: f64,
    /// Largest normal force, N.
    pub force_peak_n: f64,
    /// Mean orthogonal position error in contact, m.
    pub position_error_mean_m: f64,
    /// Max orthogonal position error in contact, m.
    pub position_error_max_m: f64,
    /// The controller's stiffness estimate at the end, N/m.
    pub stiffness_estimate_npm: f64,
    /// Every target met.
    pub targets_met: bool,
    /// Mean bus load over the run at 1 Mbit/s.
    pub bus_load_mean: f64,
    /// Frame latency p99 (queued to received), µs.
    pub frame_latency_p99_us: Option<f64>,
    /// Safe-state entries and reasons.
    pub safe_state: SafeStateLog,
    /// The scripted faults.
    pub faults: Vec<FaultFigure>,
    /// Most allocations in one cycle.
    pub alloc_per_cycle_max: u64,
    /// Stopped by a signal.
    pub interrupted: bool,
}

impl RunFigures {
    /// Scores one run from its samples (time since contact, F_n, orthogonal error).
    #[allow(clippy::too_many_arguments)]
    pub fn score(
        m: &ArmTouchMission,
        sim: &TouchSim,
        seed: u64,
        contact_ns: Option<u64>,
        samples: &[(u64, f64, f64)],
        peak_n: f64,
        holding: bool,
        stiffness_estimate: f64,
        bus_load: f64,
        p99_ns: Option<u64>,
        safe: SafeStateLog,
        faults: Vec<FaultFigure>,
        interrupted: bool,
        alloc: u64,
    ) -> Self {
        let t = &m.targets;
        let band = t.force_error_n;
        let outside: Vec<u64> = samples
            .iter()
            .filter(|(_, f, _)| (f - m.force_n).abs() > band)
            .map(|(dt, _, _)| *dt)
            .collect();
        let last_inside = samples
            .last()
            .is_some_and(|(_, f, _)| (f - m.force_n).abs() <= band);
        let settling = if !last_inside {
            None
        } else {
            Some(outside.last().map_or(0.0, |&dt| nanos_to_secs(dt)))
        };
        let allow = (t.settle_s * 1e9) as u64;
        let after: Vec<f64> = samples
            .iter()
            .filter(|(dt, _, _)| *dt >= allow)
            .map(|(_, f, _)| (f - m.force_n).abs())
            .collect();
        let mean = |v: &[f64]| {
            if v.is_empty() {
                f64::NAN
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        };
        let max = |v: &[f64]| v.iter().copied().fold(f64::NAN, f64::max);
        let orth: Vec<f64> = samples.iter().map(|s| s.2).collect();
        let mut f = Self {
            seed,
            stiffness_npm: sim.stiffness_npm,
            tilt_rad: sim.tilt_rad,
            offset_m: sim.offset_m,
            contact: contact_ns.is_some(),
            contact_at_s: contact_ns.map(nanos_to_secs),
            holding,
            settling_time_s: settling,
            force_error_mean_n: mean(&after),
            force_error_max_n: max(&after),
            force_peak_n: peak_n,
            position_error_mean_m: mean(&orth),
            position_error_max_m: max(&orth),
            stiffness_estimate_npm: stiffness_estimate,
            targets_met: false,
            bus_load_mean: bus_load,
            frame_latency_p99_us: p99_ns.map(|n| n as f64 * 1e-3),
            safe_state: safe,
            faults,
            alloc_per_cycle_max: alloc,
            interrupted,
        };
        f.targets_met = f.contact
            && f.settling_time_s.is_some_and(|s| s <= t.settle_s)
            && f.force_error_max_n <= band
            && f.position_error_max_m <= t.position_error_m;
        f
    }
}

/// Quantiles of one figure over the runs.
#[derive(Debug, Clone, Serialize)]
pub struct Spread {
    /// Smallest.
    pub min: f64,
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// Largest.
    pub max: f64,
    /// Mean.
    pub mean: f64,
}

impl Spread {
    fn of(mut v: Vec<f64>) -> Option<Self> {
        v.retain(|x| x.is_finite());
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
        Some(Self {
            min: v[0],
            p50: q(0.5),
            p90: q(0.9),
            max: v[v.len() - 1],
            mean: v.iter().sum::<f64>() / v.len() as f64,
        })
    }
}

/// The distribution over the runs, and how many met each target.
#[derive(Debug, Clone, Serialize)]
pub struct Distribution {
    /// Runs.
    pub runs: usize,
    /// Runs that touched.
    pub contacts: usize,
    /// Runs that met every target.
    pub targets_met: usize,
    /// Runs that settled within the target time.
    pub settled_in_time: usize,
    /// Runs whose force error stayed within the band after the settling allowance.
    pub force_within_band: usize,
    /// Runs whose orthogonal error stayed within its bound.
    pub position_within_bound: usize,
    /// Settling time, s (runs that settled).
    pub settling_time_s: Option<Spread>,
    /// Force error mean per run, N.
    pub force_error_mean_n: Option<Spread>,
    /// Force error max per run, N.
    pub force_error_max_n: Option<Spread>,
    /// Peak force per run, N.
    pub force_peak_n: Option<Spread>,
    /// Orthogonal error max per run, m.
    pub position_error_max_m: Option<Spread>,
    /// True stiffness, N/m.
    pub stiffness_npm: Option<Spread>,
    /// The seeds of the runs that missed a target.
    pub missed_seeds: Vec<u64>,
}

impl Distribution {
    /// Over `runs`.
    pub fn of(m: &ArmTouchMission, runs: &[RunFigures]) -> Self {
        let t = &m.targets;
        let col = |f: &dyn Fn(&RunFigures) -> f64| Spread::of(runs.iter().map(f).collect());
        Self {
            runs: runs.len(),
            contacts: runs.iter().filter(|r| r.contact).count(),
            targets_met: runs.iter().filter(|r| r.targets_met).count(),
            settled_in_time: runs
                .iter()
                .filter(|r| r.settling_time_s.is_some_and(|s| s <= t.settle_s))
                .count(),
            force_within_band: runs
                .iter()
                .filter(|r| r.force_error_max_n <= t.force_error_n)
                .count(),
            position_within_bound: runs
                .iter()
                .filter(|r| r.position_error_max_m <= t.position_error_m)
                .count(),
            settling_time_s: col(&|r| r.settling_time_s.unwrap_or(f64::NAN)),
            force_error_mean_n: col(&|r| r.force_error_mean_n),
            force_error_max_n: col(&|r| r.force_error_max_n),
            force_peak_n: col(&|r| r.force_peak_n),
            position_error_max_m: col(&|r| r.position_error_max_m),
            stiffness_npm: col(&|r| r.stiffness_npm),
            missed_seeds: runs
                .iter()
                .filter(|r| !r.targets_met)
                .map(|r| r.seed)
                .collect(),
        }
    }
}

/// The report of an `arm_touch` mission.
#[derive(Debug, Clone, Serialize)]
pub struct ArmTouchReport {
    /// Every run touched and held the force, nothing allocated in a cycle, no fault went
    /// undetected or without its safe state within 2 cycles (targets are reported apart).
    pub success: bool,
    /// Every run met every target.
    pub targets_met: bool,
    /// Mission name.
    pub mission: String,
    /// `sim`.
    pub mode: &'static str,
    /// The targets.
    pub targets: settings::arm_touch::TouchTargets,
    /// Set force, N.
    pub force_n: f64,
    /// Per run.
    pub runs: Vec<RunFigures>,
    /// Over the runs.
    pub distribution: Distribution,
    /// Most allocations in one cycle, any run.
    pub alloc_per_cycle_max: u64,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// The record, when one was written.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub record: Option<RecordInfo>,
    /// Loop statistics of the first run.
    pub stats: Option<StatsSummary>,
}

fn fmt(s: &Option<Spread>, scale: f64, unit: &str) -> String {
    s.as_ref().map_or("-".into(), |s| {
        format!(
            "p50 {:.3} p90 {:.3} max {:.3} {unit}",
            s.p50 * scale,
            s.p90 * scale,
            s.max * scale
        )
    })
}

impl ArmTouchReport {
    /// A summary on stderr, and the JSON line on stdout when asked.
    pub fn print(&self, json: bool) {
        let d = &self.distribution;
        let t = &self.targets;
        let verdict = |n: usize| if n == d.runs { "met" } else { "MISSED" };
        eprintln!(
            "sim {}: {} — {} runs, {} touched; targets {}/{} runs; alloc/cycle max {}; {:.1} s wall",
            self.mission,
            if self.success { "SUCCESS" } else { "FAILED" },
            d.runs,
            d.contacts,
            d.targets_met,
            d.runs,
            self.alloc_per_cycle_max,
            self.wall_time_s
        );
        eprintln!(
            "  settling ≤ {} s: {} ({}/{}); settling time {}",
            t.settle_s,
            verdict(d.settled_in_time),
            d.settled_in_time,
            d.runs,
            fmt(&d.settling_time_s, 1.0, "s")
        );
        eprintln!(
            "  |F − {} N| ≤ {} N after settling: {} ({}/{}); error mean {}; max {}",
            self.force_n,
            t.force_error_n,
            verdict(d.force_within_band),
            d.force_within_band,
            d.runs,
            fmt(&d.force_error_mean_n, 1.0, "N"),
            fmt(&d.force_error_max_n, 1.0, "N")
        );
        eprintln!(
            "  orthogonal error ≤ {} mm: {} ({}/{}); max {}",
            t.position_error_m * 1e3,
            verdict(d.position_within_bound),
            d.position_within_bound,
            d.runs,
            fmt(&d.position_error_max_m, 1e3, "mm")
        );
        for r in &self.runs {
            for f in &r.faults {
                eprintln!(
                    "  fault {:?} (seed {}): injected {:.3} s, detected {} ({} cycles), safe state {} cycles after detection, pushing again {}",
                    f.fault,
                    r.seed,
                    f.injected_at_s,
                    f.detected_at_s
                        .map_or("never".into(), |s| format!("{s:.3} s")),
                    f.detection_cycles.map_or("-".into(), |c| c.to_string()),
                    f.cycles_to_safe.map_or("-".into(), |c| c.to_string()),
                    f.recovered_at_s
                        .map_or("never".into(), |s| format!("{s:.3} s")),
                );
            }
        }
        if json {
            match serde_json::to_string(self) {
                Ok(s) => println!("{s}"),
                Err(e) => eprintln!("error: report not serialisable: {e}"),
            }
        }
    }
}
