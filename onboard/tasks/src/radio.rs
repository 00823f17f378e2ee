//! `radio`: every WiFi adapter's reading and the direction of arrival (annex C).
//!
//! Each cycle it runs the DoA task of the `doa` crate on the cycle's readings at the estimated
//! pose. When a new WiFi sample has arrived (a stamp newer than the last one) it gives out a
//! [`RadioSample`] for the radio planner and the operator station: the estimated pose, the link
//! (centre) adapter's state and AP, and every adapter's RSS, status and AP. When the DoA output
//! is new (a newer RSS stamp, or a change of status) it gives out a [`DoaReport`] for the
//! operator station. Allocation-free and panic-free whatever the readings hold.

use doa::{Doa, DoaConfig, DoaOutput};
use hal::base::Odometry;
use hal::wifi::{Bssid, LinkState, MAX_ADAPTERS, RssSample, WifiReadings};
use hal::{ErrorKind, Nanos, Reading, Status};
use ipc::{BssidBytes, DoaReport, Point2, Pose2, RADIO_MAX_ADAPTERS, RadioSample, link_code};
use runtime::task::read_section;
use runtime::{
    BuildContext, ConfigIssue, Context, Fault, GraphError, Input, Io, Output, PortBinder, Task,
};
use serde::{Deserialize, Serialize};

use crate::ugv::EstimatedState;

/// What the radio task is built from: its section (the DoA settings: `estimator`, filters,
/// fit) with the robot's adapters (`[radio]` of the robot file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RadioTaskConfig {
    /// The DoA task, with the robot's adapters in reading order.
    pub doa: DoaConfig,
    /// Index of the link (centre) adapter.
    pub link_adapter: u32,
}

/// The radio task.
pub struct RadioTask {
    wifi: Input<WifiReadings>,
    estimate: Input<EstimatedState>,
    sample_out: Output<Option<RadioSample>>,
    doa_out: Output<Option<DoaReport>>,
    doa: Doa,
    link_adapter: usize,
    last_sample_ns: Option<Nanos>,
    sample_seq: u64,
    last_doa: Option<(Nanos, u8)>,
    doa_seq: u64,
}

fn bssid_bytes(b: Bssid) -> BssidBytes {
    let mut out = [0u8; 8];
    out[..6].copy_from_slice(&b.0);
    out
}

/// A reading that was taken at a sample: fresh, or the adapter heard nothing at that sample.
fn sampled(r: &Reading<RssSample>) -> bool {
    matches!(r.status, Status::Fresh | Status::Failed(ErrorKind::Timeout))
}

impl Task for RadioTask {
    const KIND: &'static str = "radio";
    type Config = RadioTaskConfig;

    fn configure(
        section: &toml::Table,
        ctx: &BuildContext<'_>,
    ) -> Result<RadioTaskConfig, ConfigIssue> {
        if section.contains_key("adapters") {
            return Err(ConfigIssue::new(
                "adapters",
                "give the adapters once, in the robot file's [radio] section",
            ));
        }
        let mut doa: DoaConfig = read_section(section)?;
        let radio = ctx.robot.radio_or_default();
        doa.adapters = radio.adapters.iter().take(MAX_ADAPTERS).copied().collect();
        doa.validate()
            .map_err(|e| ConfigIssue::new(e.key, e.reason))?;
        Ok(RadioTaskConfig {
            doa,
            link_adapter: radio.link_adapter().unwrap_or(0) as u32,
        })
    }

    fn new(c: &RadioTaskConfig, p: &mut PortBinder<'_>) -> Result<Self, GraphError> {
        let doa = Doa::new(&c.doa).map_err(|e| GraphError {
            key: format!("{}.config.{}", p.key(), e.key),
            reason: e.reason.to_string(),
        })?;
        Ok(Self {
            wifi: p.input("wifi")?,
            estimate: p.input("estimate")?,
            sample_out: p.output("sample"),
            doa_out: p.output("doa"),
            doa,
            link_adapter: c.link_adapter as usize,
            last_sample_ns: None,
            sample_seq: 0,
            last_doa: None,
            doa_seq: 0,
        })
    }

    fn process(&mut self, cx: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault> {
        let est = *io.read(self.estimate)?;
        let w = io.read(self.wifi)?;
        let readings = w.as_slice();
        let newest = readings
            .iter()
            .filter(|r| sampled(r))
            .map(|r| r.stamp_ns)
            .max();
        let mut sample = None;
        if let Some(stamp) = newest
            && self.last_sample_ns.is_none_or(|t| stamp > t)
        {
            self.last_sample_ns = Some(stamp);
            self.sample_seq += 1;
            sample = Some(self.sample(stamp, &est, readings));
        }
        io.write(self.sample_out, sample)?;
        // An estimate that is not current must not place readings anywhere: the DoA then
        // reports an invalid pose and ingests nothing.
        let nan = f64::NAN;
        let odom = if est.valid {
            Odometry {
                x_m: est.x_m,
                y_m: est.y_m,
                yaw_rad: est.yaw_rad,
                linear_mps: est.linear_mps,
                angular_radps: est.angular_radps,
            }
        } else {
            Odometry {
                x_m: nan,
                y_m: nan,
                yaw_rad: nan,
                linear_mps: nan,
                angular_radps: nan,
            }
        };
        let o = self.doa.update(cx.now_ns, &odom, &w);
        let key = (o.stamp_ns, o.status as u8);
        let mut report_out = None;
        if o.stamp_ns != 0 && self.last_doa != Some(key) {
            self.last_doa = Some(key);
            self.doa_seq += 1;
            report_out = Some(report(self.doa_seq, &o));
        }
        io.write(self.doa_out, report_out)
    }

    fn safe_output(&mut self, _: &mut Context<'_>, io: &Io<'_>) {
        let _ = io.write(self.sample_out, None);
        let _ = io.write(self.doa_out, None);
    }
}

impl RadioTask {
    fn sample(
        &self,
        stamp: Nanos,
        est: &EstimatedState,
        readings: &[Reading<RssSample>],
    ) -> RadioSample {
        let mut s = RadioSample {
            seq: self.sample_seq,
            stamp_ns: stamp,
            pose: Pose2 {
                x: est.x_m,
                y: est.y_m,
                yaw: est.yaw_rad,
            },
            count: readings.len().min(RADIO_MAX_ADAPTERS).min(MAX_ADAPTERS) as u32,
            link_adapter: self.link_adapter as u32,
            ..RadioSample::default()
        };
        for (i, r) in readings.iter().enumerate().take(RADIO_MAX_ADAPTERS) {
            s.status[i] = r.status.to_u8();
            if r.is_fresh() && r.value.rss_dbm.is_finite() {
                s.rss_dbm[i] = r.value.rss_dbm;
                s.bssid[i] = bssid_bytes(r.value.bssid);
            }
        }
        if let Some(r) = readings.get(self.link_adapter)
            && r.is_fresh()
            && r.value.link == LinkState::Connected
        {
            s.link_state = link_code::CONNECTED;
            s.link_bssid = bssid_bytes(r.value.bssid);
        }
        s
    }
}

/// The operator station's message of a DoA output.
pub fn report(seq: u64, o: &DoaOutput) -> DoaReport {
    DoaReport {
        seq,
        stamp_ns: o.stamp_ns,
        status: o.status as u32,
        estimator: o.estimator as u32,
        doa_robot_rad: o.doa_robot_rad,
        doa_camera_rad: o.doa_camera_rad,
        confidence: o.confidence,
        gradient_robot: Point2 {
            x: o.gradient_db_per_m[0],
            y: o.gradient_db_per_m[1],
        },
        corner_rss_dbm: o.corner_rss_dbm,
        centre_rss_dbm: o.centre_rss_dbm,
        adapters_used: u32::from(o.adapters_used),
        bssid: bssid_bytes(o.bssid),
    }
}
