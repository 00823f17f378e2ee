//! One encode and decode round trip of the two messages of every MAV cycle through the
//! driver's own code: SET_POSITION_TARGET_LOCAL_NED (what we send) and LOCAL_POSITION_NED
//! (what the autopilot sends), each serialized into a MAVLink 2 frame with its CRC, then found,
//! CRC-checked and decoded by the driver's stream parser. Unsigned and signed (SHA-256/48).
//!
//! `cargo bench -p drivers --bench mav_codec`.

use std::hint::black_box;
use std::time::Instant;

use drivers::mav::parser::{self, FrameParser, NoSigning};
use drivers::mav::signing::Signer;
use mavlink::dialects::common::{
    LOCAL_POSITION_NED_DATA, MavFrame, MavMessage, PositionTargetTypemask,
    SET_POSITION_TARGET_LOCAL_NED_DATA,
};
use mavlink::{MAVLinkV2MessageRaw, MavHeader};

const WARM_UP: usize = 10_000;
const MEASURED: usize = 200_000;

fn setpoint(i: usize) -> MavMessage {
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        time_boot_ms: i as u32,
        x: 1.0 + i as f32 * 1e-4,
        y: 2.0,
        z: -2.0,
        vx: 0.1,
        vy: 0.0,
        vz: 0.0,
        yaw: 0.5,
        target_system: 1,
        target_component: 1,
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
        type_mask: PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AX_IGNORE
            | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AY_IGNORE
            | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AZ_IGNORE,
        ..SET_POSITION_TARGET_LOCAL_NED_DATA::default()
    })
}

fn position(i: usize) -> MavMessage {
    MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
        time_boot_ms: i as u32,
        x: 2.0,
        y: 1.0 + i as f32 * 1e-4,
        z: -2.0,
        vx: 0.01,
        vy: 0.02,
        vz: -0.03,
    })
}

fn bench(name: &str, make: fn(usize) -> MavMessage, mut signer: Option<Signer>) {
    let header = MavHeader {
        system_id: 1,
        component_id: 191,
        sequence: 0,
    };
    let mut raw = MAVLinkV2MessageRaw::new();
    let mut p = FrameParser::new();
    let mut rx = signer.clone();
    let mut times = Vec::with_capacity(MEASURED);
    let mut decoded = 0usize;
    for i in 0..WARM_UP + MEASURED {
        let msg = make(i);
        let start = Instant::now();
        let n = match signer.as_mut() {
            Some(s) => s.encode(header, black_box(&msg), &mut raw, i as u64 * 20_000_000),
            None => parser::encode(header, black_box(&msg), &mut raw),
        };
        let bytes = &raw.raw_bytes()[..n];
        match rx.as_mut() {
            Some(v) => p.push(black_box(bytes), v, |_, m| {
                decoded += 1;
                black_box(m);
            }),
            None => p.push(black_box(bytes), &mut NoSigning, |_, m| {
                decoded += 1;
                black_box(m);
            }),
        }
        let dt = start.elapsed().as_nanos() as f64;
        if i >= WARM_UP {
            times.push(dt);
        }
    }
    assert_eq!(decoded, WARM_UP + MEASURED, "{:?}", p.stats());
    times.sort_by(f64::total_cmp);
    let q = |f: f64| times[((times.len() - 1) as f64 * f).round() as usize];
    println!(
        "mav_codec {name}: encode+decode median {:.0} ns, p99 {:.0} ns over {} round trips",
        q(0.5),
        q(0.99),
        times.len()
    );
}

fn main() {
    bench("SET_POSITION_TARGET_LOCAL_NED", setpoint, None);
    bench("LOCAL_POSITION_NED", position, None);
    bench(
        "SET_POSITION_TARGET_LOCAL_NED signed",
        setpoint,
        Some(Signer::new([3; 32], 0)),
    );
}
