//! The frame codec: fixed-buffer encoding (no allocation) and checked decoding (no panics on
//! any bytes; fuzzed).

use hal::base::{Odometry, VelocityCommand};
use hal::wifi::{Bssid, LinkState, MAX_ADAPTERS, RssSample, WifiReadings};
use hal::{ErrorKind, Reading, Status};
use ipc::{
    DoaReport, MAX_WAYPOINTS, Ping, Plan, PlanRequest, Point2, Pong, Pose2, RADIO_MAX_ADAPTERS,
    RadioSample, RobotState,
};

use crate::ugv::{UgvInputs, UgvOutputs};

/// The largest encoded frame: a full plan, every WiFi adapter, a radio sample and a DoA report,
/// plus everything else.
pub const MAX_FRAME: usize = 1024 + MAX_WAYPOINTS * 16;

/// An encoded frame.
pub type Frame = heapless::Vec<u8, MAX_FRAME>;

/// Why a frame did not decode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// The bytes ended inside a field.
    #[error("frame ends inside a field at byte {0}")]
    Truncated(usize),
    /// A field holds a value no encoder writes.
    #[error("invalid value at byte {0}")]
    Invalid(usize),
}

struct Writer<'a> {
    buf: &'a mut Frame,
    overflow: bool,
}

impl Writer<'_> {
    fn bytes(&mut self, b: &[u8]) {
        if self.buf.extend_from_slice(b).is_err() {
            self.overflow = true;
        }
    }
    fn u8(&mut self, v: u8) {
        self.bytes(&[v]);
    }
    fn u32(&mut self, v: u32) {
        self.bytes(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.bytes(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn f32(&mut self, v: f32) {
        self.u32(v.to_bits());
    }
    fn pose(&mut self, p: &Pose2) {
        self.f64(p.x);
        self.f64(p.y);
        self.f64(p.yaw);
    }
    fn point(&mut self, p: &Point2) {
        self.f64(p.x);
        self.f64(p.y);
    }
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], DecodeError> {
        let end = self
            .at
            .checked_add(N)
            .ok_or(DecodeError::Truncated(self.at))?;
        let s = self
            .b
            .get(self.at..end)
            .ok_or(DecodeError::Truncated(self.at))?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        self.at = end;
        Ok(a)
    }
    fn u8(&mut self) -> Result<u8, DecodeError> {
        Ok(self.take::<1>()?[0])
    }
    fn u32(&mut self) -> Result<u32, DecodeError> {
        Ok(u32::from_le_bytes(self.take()?))
    }
    fn u64(&mut self) -> Result<u64, DecodeError> {
        Ok(u64::from_le_bytes(self.take()?))
    }
    fn f64(&mut self) -> Result<f64, DecodeError> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn f32(&mut self) -> Result<f32, DecodeError> {
        Ok(f32::from_bits(self.u32()?))
    }
    fn flag(&mut self) -> Result<bool, DecodeError> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(DecodeError::Invalid(self.at - 1)),
        }
    }
    fn pose(&mut self) -> Result<Pose2, DecodeError> {
        Ok(Pose2 {
            x: self.f64()?,
            y: self.f64()?,
            yaw: self.f64()?,
        })
    }
    fn point(&mut self) -> Result<Point2, DecodeError> {
        Ok(Point2 {
            x: self.f64()?,
            y: self.f64()?,
        })
    }
}

/// Encodes one cycle's inputs and outputs into `buf` (cleared first); false if it did not fit.
pub fn encode_frame(inputs: &UgvInputs, outputs: &UgvOutputs, buf: &mut Frame) -> bool {
    buf.clear();
    let mut w = Writer {
        buf,
        overflow: false,
    };
    encode_inputs(&mut w, inputs);
    encode_outputs(&mut w, outputs);
    !w.overflow
}

fn encode_inputs(w: &mut Writer<'_>, i: &UgvInputs) {
    w.u64(i.now_ns);
    let o = &i.odometry;
    for v in [
        o.value.x_m,
        o.value.y_m,
        o.value.yaw_rad,
        o.value.linear_mps,
        o.value.angular_radps,
    ] {
        w.f64(v);
    }
    w.u8(o.status.to_u8());
    w.u64(o.stamp_ns);
    match &i.plan {
        Some(p) => {
            w.u8(1);
            w.u64(p.request_seq);
            w.u64(p.plan_seq);
            w.u64(p.map_epoch);
            w.u32(p.status);
            let path = p.path();
            w.u32(path.len() as u32);
            for q in path {
                w.point(q);
            }
        }
        None => w.u8(0),
    }
    match &i.pong {
        Some(p) => {
            w.u8(1);
            w.u64(p.seq);
            w.u64(p.stamp_ns);
            w.u64(p.map_epoch);
        }
        None => w.u8(0),
    }
    w.u32(i.overrun_streak);
    w.u8(i.base_fault.map_or(0, |k| k as u8));
    encode_wifi(w, &i.wifi);
}

fn encode_wifi(w: &mut Writer<'_>, wifi: &WifiReadings) {
    let r = wifi.as_slice();
    w.u8(r.len() as u8);
    for a in r {
        w.f32(a.value.rss_dbm);
        w.u8(match a.value.link {
            LinkState::Disconnected => 0,
            LinkState::Connected => 1,
        });
        w.bytes(&a.value.bssid.0);
        w.u8(a.status.to_u8());
        w.u64(a.stamp_ns);
    }
}

fn decode_wifi(r: &mut Reader<'_>) -> Result<WifiReadings, DecodeError> {
    let mut wifi = WifiReadings::default();
    let count_at = r.at;
    let count = r.u8()?;
    if count as usize > MAX_ADAPTERS {
        return Err(DecodeError::Invalid(count_at));
    }
    wifi.count = count;
    for slot in wifi.adapters.iter_mut().take(count as usize) {
        let rss_dbm = r.f32()?;
        let link_at = r.at;
        let link = match r.u8()? {
            0 => LinkState::Disconnected,
            1 => LinkState::Connected,
            _ => return Err(DecodeError::Invalid(link_at)),
        };
        let bssid = Bssid(r.take::<6>()?);
        let status_at = r.at;
        let status = Status::from_u8(r.u8()?).ok_or(DecodeError::Invalid(status_at))?;
        *slot = Reading {
            value: RssSample {
                rss_dbm,
                link,
                bssid,
            },
            status,
            stamp_ns: r.u64()?,
        };
    }
    Ok(wifi)
}

fn encode_radio_sample(w: &mut Writer<'_>, s: &RadioSample) {
    w.u64(s.seq);
    w.u64(s.stamp_ns);
    w.pose(&s.pose);
    w.u32(s.count);
    w.u32(s.link_adapter);
    w.u32(s.link_state);
    w.bytes(&s.link_bssid);
    for v in s.rss_dbm {
        w.f32(v);
    }
    w.bytes(&s.status);
    for b in &s.bssid {
        w.bytes(b);
    }
}

fn decode_radio_sample(r: &mut Reader<'_>) -> Result<RadioSample, DecodeError> {
    let mut s = RadioSample {
        seq: r.u64()?,
        stamp_ns: r.u64()?,
        pose: r.pose()?,
        count: r.u32()?,
        link_adapter: r.u32()?,
        link_state: r.u32()?,
        link_bssid: r.take()?,
        ..RadioSample::default()
    };
    for v in s.rss_dbm.iter_mut() {
        *v = r.f32()?;
    }
    s.status = r.take::<RADIO_MAX_ADAPTERS>()?;
    for b in s.bssid.iter_mut() {
        *b = r.take()?;
    }
    Ok(s)
}

fn encode_doa(w: &mut Writer<'_>, d: &DoaReport) {
    w.u64(d.seq);
    w.u64(d.stamp_ns);
    w.u32(d.status);
    w.u32(d.estimator);
    w.f64(d.doa_robot_rad);
    w.f64(d.doa_camera_rad);
    w.f64(d.confidence);
    w.point(&d.gradient_robot);
    for v in d.corner_rss_dbm {
        w.f32(v);
    }
    w.f32(d.centre_rss_dbm);
    w.u32(d.adapters_used);
    w.bytes(&d.bssid);
}

fn decode_doa(r: &mut Reader<'_>) -> Result<DoaReport, DecodeError> {
    let mut d = DoaReport {
        seq: r.u64()?,
        stamp_ns: r.u64()?,
        status: r.u32()?,
        estimator: r.u32()?,
        doa_robot_rad: r.f64()?,
        doa_camera_rad: r.f64()?,
        confidence: r.f64()?,
        gradient_robot: r.point()?,
        ..DoaReport::default()
    };
    for v in d.corner_rss_dbm.iter_mut() {
        *v = r.f32()?;
    }
    d.centre_rss_dbm = r.f32()?;
    d.adapters_used = r.u32()?;
    d.bssid = r.take()?;
    Ok(d)
}

fn encode_outputs(w: &mut Writer<'_>, o: &UgvOutputs) {
    w.f64(o.command.linear_mps);
    w.f64(o.command.angular_radps);
    let s = &o.state;
    w.u64(s.stamp_ns);
    w.u64(s.cycle);
    w.pose(&s.pose);
    w.f64(s.linear_mps);
    w.f64(s.angular_radps);
    w.point(&s.goal);
    w.u32(s.goal_index);
    w.u32(s.safe_state);
    w.u32(s.mission_complete);
    match &o.plan_request {
        Some(r) => {
            w.u8(1);
            w.u64(r.seq);
            w.u64(r.stamp_ns);
            w.pose(&r.start);
            w.point(&r.goal);
            w.f64(r.goal_tolerance_m);
        }
        None => w.u8(0),
    }
    match &o.ping {
        Some(p) => {
            w.u8(1);
            w.u64(p.seq);
            w.u64(p.stamp_ns);
        }
        None => w.u8(0),
    }
    match &o.radio_sample {
        Some(s) => {
            w.u8(1);
            encode_radio_sample(w, s);
        }
        None => w.u8(0),
    }
    match &o.doa {
        Some(d) => {
            w.u8(1);
            encode_doa(w, d);
        }
        None => w.u8(0),
    }
}

/// Encodes only the outputs (what replay compares).
pub fn encode_outputs_only(outputs: &UgvOutputs, buf: &mut Frame) -> bool {
    buf.clear();
    let mut w = Writer {
        buf,
        overflow: false,
    };
    encode_outputs(&mut w, outputs);
    !w.overflow
}

/// Decodes a frame: the inputs, and the byte offset where the outputs start.
pub fn decode_frame(bytes: &[u8]) -> Result<(UgvInputs, usize), DecodeError> {
    let mut r = Reader { b: bytes, at: 0 };
    let now_ns = r.u64()?;
    let value = Odometry {
        x_m: r.f64()?,
        y_m: r.f64()?,
        yaw_rad: r.f64()?,
        linear_mps: r.f64()?,
        angular_radps: r.f64()?,
    };
    let status_at = r.at;
    let status = Status::from_u8(r.u8()?).ok_or(DecodeError::Invalid(status_at))?;
    let stamp_ns = r.u64()?;
    let plan = if r.flag()? {
        let mut p = Plan {
            request_seq: r.u64()?,
            plan_seq: r.u64()?,
            map_epoch: r.u64()?,
            status: r.u32()?,
            ..Plan::default()
        };
        let len_at = r.at;
        let len = r.u32()? as usize;
        if len > MAX_WAYPOINTS {
            return Err(DecodeError::Invalid(len_at));
        }
        for slot in p.waypoints.iter_mut().take(len) {
            *slot = r.point()?;
        }
        p.len = len as u32;
        Some(p)
    } else {
        None
    };
    let pong = if r.flag()? {
        Some(Pong {
            seq: r.u64()?,
            stamp_ns: r.u64()?,
            map_epoch: r.u64()?,
        })
    } else {
        None
    };
    let overrun_streak = r.u32()?;
    let fault_at = r.at;
    let base_fault = match r.u8()? {
        0 => None,
        k => Some(ErrorKind::from_u8(k).ok_or(DecodeError::Invalid(fault_at))?),
    };
    let wifi = decode_wifi(&mut r)?;
    let inputs = UgvInputs {
        now_ns,
        odometry: Reading {
            value,
            status,
            stamp_ns,
        },
        plan,
        pong,
        overrun_streak,
        base_fault,
        wifi,
    };
    // Check the outputs part decodes too, so a frame is whole or rejected.
    let outputs_at = r.at;
    decode_outputs(&bytes[outputs_at..]).map_err(|e| match e {
        DecodeError::Truncated(n) => DecodeError::Truncated(outputs_at + n),
        DecodeError::Invalid(n) => DecodeError::Invalid(outputs_at + n),
    })?;
    Ok((inputs, outputs_at))
}

/// Decodes the outputs part of a frame.
pub fn decode_outputs(bytes: &[u8]) -> Result<UgvOutputs, DecodeError> {
    let mut r = Reader { b: bytes, at: 0 };
    let command = VelocityCommand {
        linear_mps: r.f64()?,
        angular_radps: r.f64()?,
    };
    let state = RobotState {
        stamp_ns: r.u64()?,
        cycle: r.u64()?,
        pose: r.pose()?,
        linear_mps: r.f64()?,
        angular_radps: r.f64()?,
        goal: r.point()?,
        goal_index: r.u32()?,
        safe_state: r.u32()?,
        mission_complete: r.u32()?,
        reserved: 0,
    };
    let plan_request = if r.flag()? {
        Some(PlanRequest {
            seq: r.u64()?,
            stamp_ns: r.u64()?,
            start: r.pose()?,
            goal: r.point()?,
            goal_tolerance_m: r.f64()?,
        })
    } else {
        None
    };
    let ping = if r.flag()? {
        Some(Ping {
            seq: r.u64()?,
            stamp_ns: r.u64()?,
        })
    } else {
        None
    };
    let radio_sample = if r.flag()? {
        Some(decode_radio_sample(&mut r)?)
    } else {
        None
    };
    let doa = if r.flag()? {
        Some(decode_doa(&mut r)?)
    } else {
        None
    };
    if r.at != bytes.len() {
        return Err(DecodeError::Invalid(r.at));
    }
    Ok(UgvOutputs {
        command,
        state,
        plan_request,
        ping,
        radio_sample,
        doa,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> (UgvInputs, UgvOutputs) {
        let mut plan = Plan {
            request_seq: 3,
            plan_seq: 9,
            map_epoch: 1,
            status: 0,
            len: 3,
            ..Plan::default()
        };
        plan.waypoints[0] = Point2 { x: 1.0, y: 2.0 };
        plan.waypoints[1] = Point2 { x: 3.0, y: -4.5 };
        plan.waypoints[2] = Point2 {
            x: f64::NAN,
            y: 0.0,
        };
        let inputs = UgvInputs {
            now_ns: 123_456,
            odometry: Reading {
                value: Odometry {
                    x_m: 1.5,
                    yaw_rad: -0.3,
                    ..Odometry::default()
                },
                status: Status::Failed(ErrorKind::Timeout),
                stamp_ns: 99,
            },
            plan: Some(plan),
            pong: Some(Pong {
                seq: 4,
                stamp_ns: 5,
                map_epoch: 6,
            }),
            overrun_streak: 2,
            base_fault: Some(ErrorKind::Busy),
            wifi: {
                let mut w = WifiReadings {
                    count: 3,
                    ..WifiReadings::default()
                };
                w.adapters[0] = Reading::fresh(
                    RssSample {
                        rss_dbm: -61.0,
                        link: LinkState::Connected,
                        bssid: Bssid([2, 0, 0, 0, 0, 1]),
                    },
                    77,
                );
                w.adapters[1].value.rss_dbm = f32::NAN;
                w.adapters[2].status = Status::Stale;
                w
            },
        };
        let outputs = UgvOutputs {
            command: VelocityCommand {
                linear_mps: 0.5,
                angular_radps: -0.1,
            },
            state: RobotState {
                stamp_ns: 1,
                cycle: 2,
                safe_state: 3,
                ..RobotState::default()
            },
            plan_request: Some(PlanRequest {
                seq: 7,
                ..PlanRequest::default()
            }),
            ping: None,
            radio_sample: Some(RadioSample {
                seq: 4,
                count: 3,
                link_state: 1,
                ..RadioSample::default()
            }),
            doa: Some(DoaReport {
                seq: 2,
                doa_robot_rad: 0.5,
                ..DoaReport::default()
            }),
        };
        (inputs, outputs)
    }

    #[test]
    fn frame_round_trips_bit_for_bit() {
        let (i, o) = sample();
        let mut buf = Frame::new();
        assert!(encode_frame(&i, &o, &mut buf));
        let (di, at) = decode_frame(&buf).expect("decodes");
        let mut a = Frame::new();
        let mut b = Frame::new();
        assert!(encode_frame(
            &di,
            &decode_outputs(&buf[at..]).expect("outputs"),
            &mut a
        ));
        assert!(encode_frame(&i, &o, &mut b));
        assert_eq!(a, b);
        assert_eq!(di.odometry.status, Status::Failed(ErrorKind::Timeout));
        assert_eq!(di.plan.map(|p| p.len), Some(3));
        assert_eq!(di.wifi.count, 3);
        assert_eq!(di.wifi.adapters[0], i.wifi.adapters[0]);
        assert!(di.wifi.adapters[1].value.rss_dbm.is_nan());
        let o2 = decode_outputs(&buf[at..]).expect("outputs");
        assert_eq!(o2.radio_sample.map(|s| s.seq), Some(4));
        assert_eq!(o2.doa.map(|d| d.doa_robot_rad), Some(0.5));
    }

    #[test]
    fn every_truncation_is_an_error_not_a_panic() {
        let (i, o) = sample();
        let mut buf = Frame::new();
        assert!(encode_frame(&i, &o, &mut buf));
        for n in 0..buf.len() {
            assert!(decode_frame(&buf[..n]).is_err(), "prefix {n} decoded");
        }
    }

    #[test]
    fn random_and_mutated_bytes_never_panic() {
        // A stable-toolchain stand-in for the fuzz target `fuzz/fuzz_targets/record_frame.rs`.
        let (i, o) = sample();
        let mut valid = Frame::new();
        assert!(encode_frame(&i, &o, &mut valid));
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for _ in 0..20_000 {
            let mut bytes = valid.to_vec();
            for _ in 0..(next() % 4 + 1) {
                let at = (next() as usize) % bytes.len();
                bytes[at] = next() as u8;
            }
            if let Ok((di, at)) = decode_frame(&bytes) {
                let mut again = Frame::new();
                assert!(encode_frame(
                    &di,
                    &decode_outputs(&bytes[at..]).expect("checked"),
                    &mut again
                ));
                assert_eq!(again.as_slice(), bytes.as_slice());
            }
            let len = (next() % 1200) as usize;
            let noise: Vec<u8> = (0..len).map(|_| next() as u8).collect();
            let _ = decode_frame(&noise);
        }
    }

    #[test]
    fn full_plan_fits_in_a_frame() {
        let (mut i, o) = sample();
        if let Some(p) = i.plan.as_mut() {
            p.len = MAX_WAYPOINTS as u32;
        }
        i.wifi.count = MAX_ADAPTERS as u8;
        let mut buf = Frame::new();
        assert!(encode_frame(&i, &o, &mut buf));
    }
}
